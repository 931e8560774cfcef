"""Time per sample of every primitive set, side by side: ``python -m evaluation.bench_primitives``.

A sample is one forward simulation of one primitive for 10 steps (REFERENCE
section 8). Two ways to produce them, measured in one run on the same start
states for every set:

* batched: all ``n`` primitives of a tree node in one ``rollout`` call, as the
  planner expands a node; time / n;
* unbatched: one primitive per call (B = 1).

Each figure is the median over ``--repeats`` timings of ``--calls`` calls; the
last column is the ratio to the first set of ``--sets`` (by default min-dispersion
n = 10), batched. The paper reports 5 us (min-dispersion) and 23 us (learned
skills) per sample.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # tiny matrices: threads only spin-wait

import argparse
import time

import numpy as np

from evaluation.primitive_sets import PrimitiveSpec
from planner.fields import positive_int, reader_may_stop
from planner.primitives import PrimitiveSet
from planner.road import CRUISE_SPEED

DEFAULT_SETS = ("min-dispersion:10", "min-dispersion:50", "min-dispersion:100", "skills:diayn", "skills:diayn_prior")


def us_per_sample(primitives: PrimitiveSet, batch: int, calls: int, repeats: int, seed: int = 0) -> float:
    """Median over ``repeats`` of the time per sample (us) of ``calls`` rollouts of ``batch`` primitives."""
    rng = np.random.default_rng(seed)
    states = np.column_stack([np.zeros(batch), rng.uniform(1.0, 17.5, batch), np.zeros(batch), np.full(batch, CRUISE_SPEED)])
    indices = np.arange(batch) % primitives.n_primitives
    primitives.rollout(states, indices)  # warm-up
    timings = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            primitives.rollout(states, indices)
        timings.append((time.perf_counter() - start) / (calls * batch))
    return 1e6 * float(np.median(timings))


def parse_set(text: str) -> PrimitiveSpec:
    """``"min-dispersion:10"``, ``"skills:PATH_OR_NAME"`` or ``"lane-change:default"``."""
    kind, _, value = text.partition(":")
    return PrimitiveSpec(kind, value)


@reader_may_stop()
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="skillplan-bench-primitives", description=__doc__.splitlines()[0])
    parser.add_argument("--sets", default=",".join(DEFAULT_SETS), help="comma-separated KIND:VALUE list")
    parser.add_argument("--calls", type=positive_int, default=200, help="rollout calls per timing")
    parser.add_argument("--repeats", type=positive_int, default=7, help="timings per figure (median reported)")
    args = parser.parse_args(argv)
    try:
        sets = [parse_set(s).load() for s in args.sets.split(",")]
    except (ValueError, OSError) as error:  # a missing skill file is a FileNotFoundError
        parser.error(str(error))
    print(f"us per sample (10-step rollout), median of {args.repeats} x {args.calls} calls")
    print(f"{'set':>20}  {'batched':>9}  {'B=1':>9}  {'batched / first set':>19}")
    reference = None
    for primitives in sets:
        batched = us_per_sample(primitives, primitives.n_primitives, args.calls, args.repeats)
        single = us_per_sample(primitives, 1, args.calls, args.repeats)
        reference = reference or batched
        print(f"{primitives.name:>20}  {batched:9.2f}  {single:9.2f}  {batched / reference:19.2f}")


if __name__ == "__main__":
    main()
