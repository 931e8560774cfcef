"""The planner's own cost per sample, primitive generation excluded: ``python -m planner.bench``.

With a trivial open-loop primitive set (steering profiles that change lanes by
different amounts), plans many random scenarios and reports, per sample, the time
in collision checking and search bookkeeping, separately from the time the
primitive set took to simulate. Both expansion modes ("all" primitives of a node
in one batched call, or "one" at a time) run side by side on the same scenarios.
Each figure is the median over ``--repeats`` runs. ``--controls`` adds open-loop
sets stored as ``.npz`` files with a ``controls`` array ``(P, T, 2)`` (such as the
shipped min-dispersion sets), so the search settings can be compared on them.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from planner.fields import int_between, ints_between, reader_may_stop
from planner.primitives import MAX_PRIMITIVES, OpenLoopPrimitives
from planner.scenario import Scenario
from planner.search import PlanConfig, check_horizon, plan

#: Steering amplitude that moves the ego one 3.7 m lane over a 2 s primitive at 21 m/s
#: and ends heading straight (tests/test_search.py checks both).
LANE_CHANGE_STEER = 0.6419
#: The most scenarios and runs the command takes: it builds every scenario before its first line
#: (10**11 grew in memory without a word).
MAX_SCENARIOS, MAX_REPEATS = 100_000, 1000


def lane_change_primitives(
    amplitudes: ArrayLike, n_steps: int = 10, name: str | None = None
) -> OpenLoopPrimitives:
    """Open-loop primitives that steer ``+a`` for the first half, ``-a`` for the second.

    Each ends heading straight again, shifted sideways by about
    ``a / LANE_CHANGE_STEER`` lanes (left for ``a > 0``); ``a = 0`` keeps the lane.
    """
    if n_steps < 2 or n_steps % 2:
        raise ValueError(f"n_steps must be an even number >= 2, got {n_steps}")
    column = np.asarray(amplitudes, dtype=float).reshape(-1, 1)
    half = n_steps // 2
    steer = np.concatenate([np.repeat(column, half, axis=1), np.repeat(-column, half, axis=1)], axis=1)
    controls = np.stack([np.zeros_like(steer), steer], axis=-1)
    return OpenLoopPrimitives(name or f"lane-change x{len(column)}", controls)


def load_controls(path: str) -> OpenLoopPrimitives:
    """An open-loop set from the ``controls`` array ``(P, T, 2)`` of an ``.npz`` file (no pickles)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            controls = np.array(data["controls"], dtype=float)
    except (OSError, KeyError, ValueError) as error:
        raise ValueError(f"cannot read a 'controls' array from {path!r}: {error}") from error
    return OpenLoopPrimitives(Path(path).stem, controls)


def run_once(primitives: OpenLoopPrimitives, config: PlanConfig, scenarios: list[Scenario]) -> dict[str, float]:
    """Plan every scenario once; totals of samples, solved samples and times."""
    totals = dict(samples=0, successes=0, solved_samples=0, t_primitives=0.0, t_collision=0.0, t_search=0.0, wall=0.0)
    start = time.perf_counter()
    for scenario in scenarios:
        result = plan(scenario, primitives, config)
        totals["samples"] += result.n_samples
        totals["successes"] += result.success
        totals["solved_samples"] += result.n_samples if result.success else 0
        totals["t_primitives"] += result.t_primitives
        totals["t_collision"] += result.t_collision
        totals["t_search"] += result.t_search
    totals["wall"] = time.perf_counter() - start
    return totals


@reader_may_stop()
def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="skillplan-planner-bench", description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=int_between(1, MAX_SCENARIOS), default=50,
                        help=f"random scenarios per run (at most {MAX_SCENARIOS})")
    parser.add_argument("--repeats", type=int_between(1, MAX_REPEATS), default=3,
                        help=f"runs; figures are medians over them (at most {MAX_REPEATS})")
    parser.add_argument("--primitives", type=ints_between(1, MAX_PRIMITIVES), default="10,100",
                        help=f"sizes of the lane-change sets, each at most {MAX_PRIMITIVES} ('' for none)")
    parser.add_argument("--controls", type=str, default="", help="comma-separated .npz files of open-loop sets")
    parser.add_argument("--budget", type=int, default=PlanConfig.budget)
    parser.add_argument("--horizon", type=int, default=PlanConfig.horizon)
    parser.add_argument("--epsilon", type=float, default=PlanConfig.epsilon)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    try:  # the seed is checked by PlanConfig before any scenario is drawn from it
        base = PlanConfig(budget=args.budget, horizon=args.horizon, epsilon=args.epsilon, seed=args.seed)
        sets = [lane_change_primitives(np.clip(np.linspace(-1.5, 1.5, n) * LANE_CHANGE_STEER, -1, 1))
                for n in args.primitives]
        sets += [load_controls(path) for path in args.controls.split(",") if path]
        if not sets:
            raise ValueError("no primitive set to time: give --primitives sizes or --controls files")
        for primitives in sets:
            check_horizon(base, primitives)
    except ValueError as error:
        parser.error(str(error))

    scenarios = [Scenario.from_seed((args.seed, i)) for i in range(args.scenarios)]
    print(f"config: budget={base.budget} horizon={base.horizon} epsilon={base.epsilon} seed={args.seed} "
          f"scenarios={args.scenarios} repeats={args.repeats} (medians over repeats)")
    print(f"{'set':>20} {'expand':>6} {'success':>8} {'samples/solved':>14} {'collision us':>12} "
          f"{'search us':>9} {'planner us':>10} {'primitive us':>12} {'wall s':>7}")
    for primitives in sets:
        planner_us = {}
        for expand in ("all", "one"):
            config = replace(base, expand=expand)
            runs = [run_once(primitives, config, scenarios) for _ in range(args.repeats)]
            med = {key: float(np.median([r[key] for r in runs])) for key in runs[0]}
            per_sample = {key: 1e6 * med[key] / med["samples"] for key in ("t_collision", "t_search", "t_primitives")}
            planner_us[expand] = float(
                np.median([1e6 * (r["t_collision"] + r["t_search"]) / r["samples"] for r in runs])
            )
            print(
                f"{primitives.name:>20} {expand:>6} {med['successes'] / len(scenarios):>8.1%} "
                f"{med['solved_samples'] / max(med['successes'], 1):>14.1f} {per_sample['t_collision']:>12.2f} "
                f"{per_sample['t_search']:>9.2f} {planner_us[expand]:>10.2f} {per_sample['t_primitives']:>12.2f} "
                f"{med['wall']:>7.2f}"
            )
        print(f"{'':>20} planner us/sample one / all: {planner_us['one'] / planner_us['all']:.1f}x; "
              f"target < 5 us with 'all': {'met' if planner_us['all'] < 5.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
