"""Does the dispersion matter? Min-dispersion n = 10 against random subsets of the same candidates.

Green & Kelly choose the n paths that cover the candidates best (lowest dispersion);
the classical alternative is to sample n of them at random. Each random set here holds
the greedy's first path (straight at constant speed) and ``n - 1`` candidates drawn
uniformly (``baselines.mindisp.random_select``, draw k with seed k); all sets replay
open loop and meet the same benchmark scenarios as Table 1. ``--within-lanes L`` adds the
greedy's own choice from only the candidates whose path stays within L lane widths of the
start lane's centre, which leaves out the extreme paths the greedy picks first.

    python -m evaluation.random_paths --draws 10 --within-lanes 2 --episodes 1000 --workers 2 \
        --json docs/bench/random_paths.json
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from baselines import mindisp
from evaluation.cli import check_output_file, report_unwritten, write_output
from evaluation.primitive_sets import PrimitiveSpec
from evaluation.runner import BenchmarkResult, check_run_settings, run_benchmark
from planner.fields import int_between, path_option, positive_int, print_lines
from planner.primitives import OpenLoopPrimitives
from planner.road import ROAD

#: The most random sets one run draws (10**20 used to run silently without end).
MAX_DRAWS = 1000


def random_path_sets(
    n: int, draws: int, within_lanes: float | None = None,
) -> tuple[list[OpenLoopPrimitives], dict[str, float]]:
    """``draws`` random ``n``-path sets of the default candidates (and, with ``within_lanes``, the greedy
    set of the candidates that stay that close to the start lane's centre), and the dispersion (m) over
    all candidates of each set by name, min-dispersion's own included."""
    controls = mindisp.candidate_controls(mindisp.CandidateConfig(), mindisp.DEFAULT_SEED)
    paths = mindisp.reference_paths(controls)
    features = mindisp.path_features(paths)
    greedy, _ = mindisp.greedy_select(features, n)
    dispersions = {f"min-dispersion-{n}": mindisp.dispersion(features, greedy)}
    chosen_sets = {f"random-{n}-draw{k}": mindisp.random_select(len(controls), n, seed=k) for k in range(draws)}
    if within_lanes is not None:
        offset = np.abs(paths[:, :, 1] - mindisp.REFERENCE_STATE[1]).max(axis=1) / ROAD.lane_width
        near = np.flatnonzero(offset <= within_lanes)  # straight (candidate 0) first, as the greedy starts
        if len(near) < n:
            raise ValueError(f"only {len(near)} candidates stay within {within_lanes:g} lanes of the start lane's "
                             f"centre, fewer than the {n} paths of a set")
        name = f"min-dispersion-{n}-within-{within_lanes:g}-lanes"
        chosen_sets[name] = near[mindisp.greedy_select(features[near], n)[0]]
    sets = []
    for name, chosen in chosen_sets.items():
        sets.append(OpenLoopPrimitives(name, controls[chosen]))
        dispersions[name] = mindisp.dispersion(features, chosen)
    return sets, dispersions


def summary(report: BenchmarkResult, dispersions: dict[str, float]) -> dict:
    """Per set: dispersion, success and samples; and min-dispersion's paired comparison with each draw."""
    rows = [{"name": r["name"], "dispersion_m": dispersions[r["name"]], "success_rate": r["success_rate"],
             "success_ci95": r["success_ci95"], "avg_samples": r["avg_samples"]} for r in report.results]
    reference = report.results[0]["name"]
    return {"config": report.config, "sets": rows,
            "comparisons": [c for c in report.comparisons if c["a"] == reference]}


def table_lines(result: dict) -> list[str]:
    """The printed table of ``summary``'s ``result``: per set its dispersion, success and samples, then the
    random sets' range of success."""
    width = max(len(row["name"]) for row in result["sets"])
    lines = [f"{'set':>{width}}  {'dispersion':>10}  {'success':>8}  {'samples':>8}"]
    for row in result["sets"]:
        samples = "-" if row["avg_samples"] is None else f"{row['avg_samples']:8.1f}"
        lines.append(f"{row['name']:>{width}}  {row['dispersion_m']:8.2f} m  {100 * row['success_rate']:7.1f}%  "
                     f"{samples:>8}")
    rates = [row["success_rate"] for row in result["sets"] if row["name"].startswith("random-")]
    lines.append(f"random sets: success {100 * min(rates):.1f}-{100 * max(rates):.1f} % "
                 f"(median {100 * np.median(rates):.1f})")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.random_paths", description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=positive_int, default=10, help="paths per set (a shipped min-dispersion size)")
    parser.add_argument("--draws", type=int_between(1, MAX_DRAWS), default=10,
                        help=f"random sets, drawn with seeds 0, 1, ... (at most {MAX_DRAWS})")
    parser.add_argument("--within-lanes", type=float, metavar="L",
                        help="add the greedy set of the candidates within L lane widths of the start lane's centre")
    parser.add_argument("--episodes", type=positive_int, default=1000)
    parser.add_argument("--workers", type=positive_int, default=1)
    parser.add_argument("--json", type=path_option, help="write the summary here")
    args = parser.parse_args(argv)
    if args.n not in mindisp.SHIPPED_N:
        parser.error(f"--n must be a shipped min-dispersion size {list(mindisp.SHIPPED_N)}, got {args.n}")
    try:
        check_run_settings(args.episodes, 0, args.workers)
    except ValueError as error:
        parser.error(str(error))
    if args.within_lanes is not None and not args.within_lanes > 0:
        parser.error(f"--within-lanes must be > 0, got {args.within_lanes}")
    if args.json is not None:
        try:  # before the run, not after it
            check_output_file("--json", args.json)
        except ValueError as error:
            parser.error(str(error))
    try:
        sets, dispersions = random_path_sets(args.n, args.draws, args.within_lanes)
    except ValueError as error:
        parser.error(f"--within-lanes {args.within_lanes:g}: {error}")
    report = run_benchmark([PrimitiveSpec("min-dispersion", str(args.n)), *sets], episodes=args.episodes,
                           workers=args.workers, progress=False)
    result = summary(report, dispersions)
    unwritten = None if args.json is None else write_output(  # first: a closed stdout cannot lose it
        "--json", args.json, lambda path: path.write_text(json.dumps(result, indent=1) + "\n"))
    print_lines(table_lines(result))  # `... | head`: no traceback
    return report_unwritten(parser.prog, [] if unwritten is None else [unwritten])


if __name__ == "__main__":
    sys.exit(main())
