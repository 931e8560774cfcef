"""Time per sample of the min-dispersion sets: ``python -m baselines.bench``.

A sample is one forward simulation of one primitive for 10 steps (REFERENCE
section 8). Two ways to produce them, measured side by side in one run:

* batched: all ``n`` primitives of a tree node in one ``rollout`` call, time / n;
* unbatched: one primitive per call (B = 1), as a planner expanding one sample
  at a time would.

Each figure is the median over ``--repeats`` timings of ``--calls`` calls. The
paper reports 5 us per sample for its min-dispersion sets.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from baselines.mindisp import REFERENCE_STATE, SHIPPED_N, load_min_dispersion
from planner.primitives import OpenLoopPrimitives

PAPER_US_PER_SAMPLE = 5.0


def us_per_sample(primitives: OpenLoopPrimitives, batch: int, calls: int, repeats: int) -> float:
    """Median over ``repeats`` of the time per sample (us) of ``calls`` rollouts of ``batch`` primitives."""
    states = np.repeat(REFERENCE_STATE[None], batch, axis=0)
    indices = np.arange(batch) % primitives.n_primitives
    primitives.rollout(states, indices)  # warm-up
    timings = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            primitives.rollout(states, indices)
        timings.append((time.perf_counter() - start) / (calls * batch))
    return 1e6 * float(np.median(timings))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m baselines.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=200, help="rollout calls per timing")
    parser.add_argument("--repeats", type=int, default=7, help="timings per figure (median reported)")
    args = parser.parse_args(argv)
    if args.calls < 1 or args.repeats < 1:
        parser.error("--calls and --repeats must be >= 1")

    print(f"us per sample (10-step rollout), median of {args.repeats} x {args.calls} calls; "
          f"paper: {PAPER_US_PER_SAMPLE:g} us")
    print(f"{'set':>20}  {'batched':>9}  {'B=1':>9}  {'B=1 / batched':>13}  {'batched / paper':>15}")
    for n in SHIPPED_N:
        primitives = load_min_dispersion(n)
        batched = us_per_sample(primitives, n, args.calls, args.repeats)
        single = us_per_sample(primitives, 1, args.calls, args.repeats)
        print(f"{primitives.name:>20}  {batched:9.2f}  {single:9.2f}  {single / batched:13.1f}  "
              f"{batched / PAPER_US_PER_SAMPLE:15.2f}")


if __name__ == "__main__":
    main()
