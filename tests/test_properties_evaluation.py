"""Property-based tests (hypothesis) of the benchmark (``evaluation``) and its baselines (``baselines``).

Each property is one a docstring states or a reader of the tables relies on, checked over drawn
inputs rather than at hand-picked points: the intervals against their definitions and scipy, the
paired comparison against the exact binomial tail, small benchmark runs against their own episode
records, the schema and the printed tables, and the min-dispersion selection against brute force.
Every test is derandomized (tests/conftest.py): each run draws the same examples.
"""

from __future__ import annotations

import json
import math
import re
import string
from collections import Counter
from functools import cache
from itertools import combinations

import jsonschema
import numpy as np
import scipy.stats
from hypothesis import given, settings, strategies as st

from baselines import mindisp
from baselines.lane_change import LaneChangePrimitives
from evaluation.primitive_sets import Entry, PrimitiveSpec
from evaluation.runner import TIMING_FIELDS, BenchmarkResult, run_benchmark
from evaluation.scenarios import episode_seed, make_scenario
from evaluation.schema import RESULT_SCHEMA
from evaluation.stats import mean_interval, paired_comparison, wilson_interval
from evaluation.tables import format_tables
from planner import vehicle
from planner.primitives import OpenLoopPrimitives
from planner.road import CRUISE_SPEED, ROAD
from planner.scenario import GOAL_HEADING_TOL, GOAL_LATERAL_TOL
from planner.search import FAILURE_REASONS, PlanConfig

RUNS = settings(max_examples=100)  #: each example runs a small benchmark (three in the order and prefix test)
STATS = settings(max_examples=300)  #: pure arithmetic: cheap
ROUND = 0.05 + 1e-9  #: a figure printed with one decimal is within this of the JSON's


# --- stats --------------------------------------------------------------------------


@STATS
@given(trials=st.integers(1, 10**6), data=st.data(), z=st.floats(0.1, 4.0))
def test_the_wilson_interval_is_scipys(trials, data, z):
    """The Wilson score interval at any ``z`` is scipy's (``binomtest(...).proportion_ci(method="wilson")``)
    at confidence ``2 Phi(z) - 1``: an independent implementation of the same formula."""
    successes = data.draw(st.integers(0, trials))
    confidence = 2 * scipy.stats.norm.cdf(z) - 1
    ci = scipy.stats.binomtest(successes, trials).proportion_ci(confidence_level=confidence, method="wilson")
    np.testing.assert_allclose(wilson_interval(successes, trials, z), (ci.low, ci.high), rtol=0, atol=1e-9)


@STATS
@given(trials=st.integers(1, 10**6), data=st.data(), k=st.integers(2, 10))
def test_the_wilson_interval_holds_the_rate_is_symmetric_monotone_and_narrows_with_the_trials(trials, data, k):
    """The interval lies in [0, 1] and holds the observed rate (0 % and 100 % included, where rounding once put
    the bound an ulp inside: 44 of 44 gave 0.9999999999999999); swapping successes and failures mirrors it
    about 1/2; one more success moves both bounds up; and the same rate over ``k`` times the trials gives a
    narrower interval, by a factor in ``(1/k, 1)`` (about ``1/sqrt(k)`` once the trials are many)."""
    successes = data.draw(st.sampled_from([0, trials]) | st.integers(0, trials))  # the ends often
    low, high = wilson_interval(successes, trials)
    assert 0.0 <= low <= successes / trials <= high <= 1.0
    mirror_low, mirror_high = wilson_interval(trials - successes, trials)
    assert math.isclose(mirror_low, 1 - high, abs_tol=1e-12) and math.isclose(mirror_high, 1 - low, abs_tol=1e-12)
    if successes < trials:
        up_low, up_high = wilson_interval(successes + 1, trials)
        assert up_low > low and up_high > high
    more_low, more_high = wilson_interval(k * successes, k * trials)
    assert (high - low) / k < more_high - more_low < high - low


#: samples per solved episode: small whole numbers with ties (as the benchmark's), or reals to 1e-3 (a spread
#: as small as the values' rounding, 1e6 and the next float, makes scipy's BCa acceleration 0 / 0, a NaN
#: interval: no benchmark figure is so close)
sample_lists = st.one_of(st.lists(st.integers(1, 2000).map(float), max_size=40),
                         st.lists(st.integers(-10**9, 10**9).map(lambda k: k / 1000), max_size=40))


@STATS
@given(values=sample_lists, seed=st.integers(0, 2**32))
def test_the_bootstrap_interval_holds_the_mean_within_the_values_and_is_fixed_by_its_seed(values, seed):
    """None for fewer than two values; otherwise ``low <= mean <= high``, inside ``[min, max]`` of the values
    (every resample's mean is), a point when they are all equal, and the same on every call with one seed
    (the tables are reproducible)."""
    interval = mean_interval(values, seed)
    if len(values) < 2:
        assert interval is None
        return
    x = np.array(values)
    low, high = interval
    slack = 1e-9 * max(1.0, float(np.abs(x).max()))  # the mean of a resample is rounded too
    assert x.min() - slack <= low <= x.mean() + slack and x.mean() - slack <= high <= x.max() + slack
    if np.all(x == x[0]):
        assert interval == [x[0], x[0]]
    assert mean_interval(values, seed) == interval


@STATS
@given(values=sample_lists.filter(lambda v: len(v) > 1), exponent=st.integers(-1000, 1000))
def test_the_bootstrap_interval_scales_with_the_values_at_any_size(values, exponent):
    """The interval of the values times a power of two (exact: the values are at most 1e6 and at least 1e-3
    in size) is theirs times it, however large or small they become: at hundreds of powers of ten BCa's sums
    of cubes overflowed or underflowed ([1e200, -1e200, 1e200] gave [nan, nan], [1e-160, 2e-160] too)."""
    assert mean_interval(np.ldexp(values, exponent)) == list(np.ldexp(mean_interval(values), exponent))


#: one episode of two sets: (a solved, a's samples, b solved, b's samples)
episode_pairs = st.lists(st.tuples(st.booleans(), st.integers(1, 2000), st.booleans(), st.integers(1, 2000)),
                         min_size=1, max_size=60)


def _paired_records(pairs: list[tuple[bool, int, bool, int]]) -> tuple[list[dict], list[dict]]:
    """The two sets' episode records of ``pairs``, as ``run_episode`` writes the fields the comparison reads."""
    a = [{"episode": i, "scenario_seed": 7 * i, "success": sa, "samples": na} for i, (sa, na, _, _) in enumerate(pairs)]
    b = [{"episode": i, "scenario_seed": 7 * i, "success": sb, "samples": nb} for i, (_, _, sb, nb) in enumerate(pairs)]
    return a, b


def _exact_mcnemar(only_a: int, only_b: int) -> float:
    """The exact two-sided McNemar p-value: twice the smaller binomial(only_a + only_b, 1/2) tail, at most 1."""
    m = only_a + only_b
    return min(1.0, 2 * sum(math.comb(m, i) for i in range(min(only_a, only_b) + 1)) / 2**m)


@STATS
@given(pairs=episode_pairs)
def test_the_paired_comparison_counts_recompute_and_swap_with_the_sets(pairs):
    """The discordant counts, the exact McNemar p-value (the binomial tail by hand; exactly 1 when the
    discordant counts are equal), the means over the episodes both solved and who needed fewer samples
    recompute from the records and validate against the schema; comparing B with A swaps the counts and
    the means, negates the difference and keeps the p-value."""
    a, b = _paired_records(pairs)
    c = paired_comparison(a, b)
    jsonschema.validate({"a": "A", "b": "B", **c}, RESULT_SCHEMA["properties"]["comparisons"]["items"])
    only_a = sum(sa and not sb for sa, _, sb, _ in pairs)
    only_b = sum(sb and not sa for sa, _, sb, _ in pairs)
    both = [(na, nb) for sa, na, sb, nb in pairs if sa and sb]
    assert (c["episodes"], c["only_a_solved"], c["only_b_solved"], c["both_solved"]) == (len(pairs), only_a, only_b,
                                                                                         len(both))
    assert math.isclose(c["success_p"], _exact_mcnemar(only_a, only_b), rel_tol=1e-9)
    if only_a == only_b:
        assert c["success_p"] == 1.0
    assert (c["a_fewer"], c["b_fewer"]) == (sum(na < nb for na, nb in both), sum(nb < na for na, nb in both))
    if both:
        na, nb = np.array(both, dtype=float).T
        assert math.isclose(c["mean_samples_a"], na.mean()) and math.isclose(c["mean_samples_b"], nb.mean())
        assert math.isclose(c["mean_difference"], (nb - na).mean(), abs_tol=1e-9)
        assert c["difference_ci95"] == mean_interval(nb - na)
    else:
        assert c["mean_samples_a"] is c["mean_samples_b"] is c["mean_difference"] is c["difference_ci95"] is None
    swapped = paired_comparison(b, a)
    assert (swapped["only_a_solved"], swapped["only_b_solved"], swapped["both_solved"]) == (only_b, only_a, len(both))
    assert math.isclose(swapped["success_p"], c["success_p"], rel_tol=1e-12)
    assert (swapped["mean_samples_a"], swapped["mean_samples_b"]) == (c["mean_samples_b"], c["mean_samples_a"])
    assert (swapped["a_fewer"], swapped["b_fewer"]) == (c["b_fewer"], c["a_fewer"])
    if both:
        assert math.isclose(swapped["mean_difference"], -c["mean_difference"], abs_tol=1e-9)


# --- scenarios and benchmark runs -----------------------------------------------------


@settings(max_examples=100)
@given(run_seeds=st.sets(st.integers(0, 30) | st.integers(0, 2**64 - 1), min_size=2, max_size=5),
       episodes=st.integers(2, 40))
def test_episode_seeds_are_distinct_across_episodes_and_run_seeds(run_seeds, episodes):
    """Every (run seed, episode) pair of a grid gets a seed of its own, so no two episodes of any runs share
    traffic by construction (small, neighbouring run seeds included, where ``seed + episode``-like mixing
    would collide)."""
    seeds = [episode_seed(s, i) for s in run_seeds for i in range(episodes)]
    assert len(set(seeds)) == len(seeds) and all(0 <= s < 2**64 for s in seeds)


@cache
def _min_dispersion_50() -> np.ndarray:
    """The shipped 50-path set's controls: rows of it make cheap sets of the user's own."""
    return mindisp.load_min_dispersion(50).controls


#: a user's set name: printable characters, often only the markdown table's separator, escape and padding
set_names = (st.text(string.ascii_letters + string.digits + " _-+.()/@|\\", min_size=1, max_size=12)
             | st.text("|\\ a", min_size=1, max_size=6))


@st.composite
def user_sets(draw: st.DrawFn) -> Entry:
    """A set of the user's own (kind "custom"): lane changes of some shifts and accelerations, or open-loop
    replays of some min-dispersion paths; named with any printable characters."""
    name = draw(set_names)
    if draw(st.booleans()):
        shifts = draw(st.lists(st.integers(-2, 2), min_size=1, max_size=5, unique=True))
        accelerations = draw(st.lists(st.sampled_from([-0.5, 0.0, 0.5]), min_size=1, max_size=2, unique=True))
        return LaneChangePrimitives(tuple(shifts), tuple(accelerations), name=name)
    rows = draw(st.lists(st.integers(0, 49), min_size=1, max_size=12, unique=True))
    return OpenLoopPrimitives(name, _min_dispersion_50()[rows])


SPECS = (PrimitiveSpec("min-dispersion", "10"), PrimitiveSpec("min-dispersion", "50"),
         PrimitiveSpec("lane-change", "default"))
SPEC_NAMES = ("min-dispersion-10", "min-dispersion-50", "lane-change-5x2")


def _name(entry: Entry) -> str:
    """The name a benchmark entry's rows get."""
    return SPEC_NAMES[SPECS.index(entry)] if isinstance(entry, PrimitiveSpec) else entry.name


#: one to four distinct sets with distinct names, none taken for a spec's (so no set is renamed)
entry_lists = st.lists(st.sampled_from(SPECS) | user_sets(), min_size=1, max_size=4, unique_by=_name).filter(
    lambda entries: all(isinstance(e, PrimitiveSpec) or e.name not in SPEC_NAMES for e in entries))

#: search settings small enough for a run in milliseconds, and tight enough that episodes fail
plan_configs = st.builds(PlanConfig, budget=st.integers(1, 300), horizon=st.integers(10, 50),
                         epsilon=st.sampled_from([0.0, 0.3]), expand=st.sampled_from(["all", "one"]),
                         lattice=st.sampled_from([(), (8.0, 1.0, 0.1, 2.0)]))


def _without_timings(result: BenchmarkResult) -> tuple[dict, dict]:
    """Each set's summary and episode records by name, less the wall-clock fields."""
    drop = lambda record: {k: v for k, v in record.items() if k not in TIMING_FIELDS}  # noqa: E731
    return ({r["name"]: drop(r) for r in result.results},
            {name: [drop(r) for r in records] for name, records in result.episodes.items()})


@RUNS
@given(entries=entry_lists, episodes=st.integers(1, 6), seed=st.integers(0, 2**20), config=plan_configs)
def test_a_run_adds_up_to_its_episode_records_and_its_json_validates(entries, episodes, seed, config):
    """The JSON document (through ``json``) validates against the schema and holds the run's settings; each
    set's records are episodes 0..n-1 of the run's scenarios; successes and failures add up to the episodes,
    the failure reasons partition the failures; the rate, both intervals, the average samples and the split
    by lane distance recompute from the records; and every two sets' comparison is the paired comparison of
    their records, in the order the sets were given."""
    result = run_benchmark(entries, episodes, seed, config)
    doc = json.loads(json.dumps(result.to_json()))
    jsonschema.validate(doc, RESULT_SCHEMA)
    settings_used = (doc["config"]["episodes"], doc["config"]["seed"], doc["config"]["budget"])
    assert settings_used == (episodes, seed, config.budget)
    assert [r["name"] for r in result.results] == list(result.episodes) == [_name(e) for e in entries]
    scenarios = [make_scenario(seed, i) for i in range(episodes)]
    for summary in result.results:
        records = result.episodes[summary["name"]]
        assert [(r["episode"], r["scenario_seed"], r["start_lane"], r["goal_lane"]) for r in records] == [
            (i, episode_seed(seed, i), s.start_lane, s.goal_lane) for i, s in enumerate(scenarios)]
        solved = [r["samples"] for r in records if r["success"]]
        reasons = Counter(r["reason"] for r in records if not r["success"])
        assert all(r["reason"] == "" for r in records if r["success"]) and set(reasons) <= set(FAILURE_REASONS)
        assert summary["successes"] == len(solved) and len(solved) + sum(reasons.values()) == episodes
        assert summary["success_rate"] == len(solved) / episodes
        assert summary["success_ci95"] == list(wilson_interval(len(solved), episodes))
        assert summary["avg_samples"] == (float(np.mean(solved)) if solved else None)
        assert summary["samples_ci95"] == mean_interval(solved)
        split = summary["by_lane_distance"]
        for distance, part in split.items():
            group = [r for r in records if abs(r["goal_lane"] - r["start_lane"]) == int(distance)]
            group_solved = [r["samples"] for r in group if r["success"]]
            assert part == {"episodes": len(group), "successes": len(group_solved),
                            "success_rate": len(group_solved) / len(group),
                            "avg_samples": float(np.mean(group_solved)) if group_solved else None}
        assert sum(part["episodes"] for part in split.values()) == episodes
    names = list(result.episodes)
    assert [(c["a"], c["b"]) for c in result.comparisons] == list(combinations(names, 2))
    for c in result.comparisons:
        assert c == {"a": c["a"], "b": c["b"], **paired_comparison(result.episodes[c["a"]], result.episodes[c["b"]])}


@RUNS
@given(entries=entry_lists, data=st.data(), seed=st.integers(0, 2**20), config=plan_configs)
def test_results_depend_neither_on_the_order_of_the_sets_nor_on_the_number_of_episodes(entries, data, seed, config):
    """Every set meets the same scenarios and seeds its searches from (run seed, episode) alone: its summary
    and records are the same whatever order the sets are given in, and a run of ``n`` episodes is the first
    ``n`` of a longer run (episode i's scenario does not depend on how many were asked for)."""
    n = data.draw(st.integers(1, 4))
    more = data.draw(st.integers(n + 1, 7))
    order = data.draw(st.permutations(entries))
    summaries, records = _without_timings(run_benchmark(entries, n, seed, config))
    assert _without_timings(run_benchmark(order, n, seed, config)) == (summaries, records)
    _, longer = _without_timings(run_benchmark(entries, more, seed, config))
    assert {name: rows[:n] for name, rows in longer.items()} == records


def _cells(row: str) -> list[str]:
    """A markdown table row's cells: split at the pipes no backslash escapes, each without the one space of
    padding on either side, with its escaped pipes unescaped."""
    return [cell[1:-1].replace("\\|", "|") for cell in re.split(r"(?<!\\)\|", row)[1:-1]]


def _sections(tables: str) -> dict[str, list[list[str]]]:
    """The rows of each table ``format_tables`` printed, less the header and separator rows, by the start of
    the table's title: "Table 1", "Table 2", "By lane distance", "Paired comparisons"."""
    parts = tables.split("\n\n")
    return {title.strip("*").split(".")[0].split(" (")[0]: [_cells(row) for row in table.splitlines()[2:]]
            for title, table in zip(parts, parts[1:]) if title.startswith("**")}


def _numbers(cell: str) -> list[float]:
    """The numbers printed in a table cell, in order."""
    return [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", cell)]


def _near(printed: float, value: float) -> bool:
    """Whether ``printed`` is ``value`` to the one decimal the tables print."""
    return abs(printed - value) <= ROUND


@RUNS
@given(entries=entry_lists, episodes=st.integers(1, 6), seed=st.integers(0, 2**20), config=plan_configs)
def test_the_printed_tables_hold_every_set_with_the_figures_of_the_json(entries, episodes, seed, config):
    """Table 1 holds the smallest min-dispersion set and every other set, Table 2 (when there are several)
    every min-dispersion set by size, the lane-distance table every set; each row's name is the set's, whatever
    characters it has, and its figures are the JSON's to the printed decimal; the comparisons printed are
    those of Table 1's pairs, with the JSON's counts."""
    result = run_benchmark(entries, episodes, seed, config)
    sections = _sections(format_tables(result.results, result.config, result.comparisons))
    by_name = {r["name"]: r for r in result.results}
    mindisp_rows = sorted((r for r in result.results if r["kind"] == "min-dispersion"),
                          key=lambda r: r["n_primitives"])
    table1 = [r["name"] for r in mindisp_rows[:1]] + [r["name"] for r in result.results
                                                     if r["kind"] != "min-dispersion"]
    assert [row[0] for row in sections["Table 1"]] == table1
    table2 = sections.get("Table 2", [])
    assert [row[0] for row in table2] == ([r["name"] for r in mindisp_rows] if len(mindisp_rows) > 1 else [])
    for row in sections["Table 1"] + table2:
        r = by_name[row[0]]
        assert len(row) == 9
        success = _numbers(row[1])
        assert _near(success[0], 100 * r["success_rate"])
        assert all(map(_near, success[1:], np.multiply(100, r["success_ci95"])))
        samples = [r["avg_samples"], *(r["samples_ci95"] or [])] if r["avg_samples"] is not None else []
        assert len(_numbers(row[3])) == len(samples) and all(map(_near, _numbers(row[3]), samples))
        assert _near(float(row[5]), r["us_per_sample"]) and _near(float(row[7]), r["us_per_sample_total"])
    distance = sections["By lane distance"]
    assert [row[0] for row in distance] == table1 + [r["name"] for r in mindisp_rows[1:]]
    distances = sorted({int(d) for r in result.results for d in r["by_lane_distance"]})
    for row in distance:
        split = by_name[row[0]]["by_lane_distance"]
        assert len(row) == 1 + len(distances)
        for d, cell in zip(distances, row[1:]):
            part = split.get(str(d))
            if part is None:
                assert cell == "-"
                continue
            numbers = _numbers(cell)
            assert _near(numbers[0], 100 * part["success_rate"]) and numbers[-1] == part["episodes"]
            assert (part["avg_samples"] is None) == ("/ -" in cell)
    printed = [(row[0], row[1], _numbers(row[2])[:2], int(row[3])) for row in sections.get("Paired comparisons", [])]
    assert printed == [(c["a"], c["b"], [c["only_a_solved"], c["only_b_solved"]], c["both_solved"])
                       for c in result.comparisons if c["a"] in table1 and c["b"] in table1]


# --- baselines.mindisp ----------------------------------------------------------------


@st.composite
def candidate_features(draw: st.DrawFn, max_size: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Random candidate control sequences, some of them repeated, and the features of their paths from the
    reference state: ``(N, T, 2)`` controls and ``(N, T, 3)`` features."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32)))
    n = draw(st.integers(2, max_size))
    controls = rng.uniform(-1.0, 1.0, (n, mindisp.N_STEPS, 2))
    copies = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=2))
    for source, target in copies:
        controls[target] = controls[source]
    return controls, mindisp.path_features(mindisp.reference_paths(controls))


def _distance_matrix(features: np.ndarray) -> np.ndarray:
    """``(N, N)`` path distances, row ``i`` from ``mindisp.distances_to(features, i)``."""
    return np.array([mindisp.distances_to(features, i) for i in range(len(features))])


@settings(max_examples=150)
@given(candidates=candidate_features())
def test_the_path_metric_is_its_definition_and_a_metric(candidates):
    """The distance of two paths is the mean over t = 1..T of ``|(dx, dy, WHEELBASE * dtheta)|`` (the module's
    definition, from the paths themselves); it is symmetric, zero exactly on identical paths, positive between
    different ones, and obeys the triangle inequality (which the greedy's 2-approximation needs)."""
    controls, features = candidates
    d = _distance_matrix(features)
    paths = mindisp.reference_paths(controls)
    poses = paths[:, 1:, :3] * [1.0, 1.0, vehicle.WHEELBASE]
    by_definition = np.linalg.norm(poses[:, None] - poses[None], axis=-1).mean(axis=-1)
    np.testing.assert_allclose(d, by_definition, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(d, d.T)
    same = np.all(controls[:, None] == controls[None], axis=(2, 3))
    assert np.all(d[same] == 0.0) and np.all(d[~same] > 0.0)
    assert np.all(d[:, None, :] <= d[:, :, None] + d[None, :, :] + 1e-9)  # d(i, k) <= d(i, j) + d(j, k)


@settings(max_examples=150)
@given(candidates=candidate_features(max_size=9), data=st.data())
def test_greedy_selection_is_prefix_stable_farthest_point_and_within_twice_the_best_dispersion(candidates, data):
    """Farthest-point insertion from candidate ``first``: the ``n``-set and its dispersions are the start of the
    ``m``-set's (so the shipped 10 is the start of the 50); each insertion is a candidate farthest from its
    nearest chosen path; the dispersions never increase and are each prefix's true dispersion; and, the
    classical k-centre bound, none is more than twice the smallest dispersion of any set of that size
    (by brute force over all subsets)."""
    _, features = candidates
    size = len(features)
    m = data.draw(st.integers(1, size))
    n = data.draw(st.integers(1, m))
    first = data.draw(st.integers(0, size - 1))
    chosen, dispersions = mindisp.greedy_select(features, m, first)
    short, short_dispersions = mindisp.greedy_select(features, n, first)
    np.testing.assert_array_equal(short, chosen[:n])
    np.testing.assert_array_equal(short_dispersions, dispersions[:n])
    assert chosen[0] == first and np.all(np.diff(dispersions) <= 0.0)
    d = _distance_matrix(features)
    for k in range(1, m + 1):
        nearest = d[chosen[:k]].min(axis=0)
        assert math.isclose(dispersions[k - 1], nearest.max(), rel_tol=1e-12, abs_tol=1e-12)
        assert math.isclose(mindisp.dispersion(features, chosen[:k]), dispersions[k - 1], rel_tol=1e-12, abs_tol=1e-12)
        if k < m:
            assert math.isclose(nearest[chosen[k]], nearest.max(), rel_tol=1e-12, abs_tol=1e-12)
        if k <= 3:
            best = min(d[list(subset)].min(axis=0).max() for subset in combinations(range(size), k))
            assert dispersions[k - 1] <= 2 * best + 1e-9


@settings(max_examples=150)
@given(candidates=candidate_features(), data=st.data())
def test_dispersion_is_the_largest_nearest_distance_and_never_grows_with_more_paths(candidates, data):
    """``dispersion`` is the largest distance from a candidate to its nearest chosen path (brute force), is
    zero once every candidate is chosen, and choosing more paths never raises it."""
    _, features = candidates
    size = len(features)
    subset = data.draw(st.lists(st.integers(0, size - 1), min_size=1, unique=True))
    extra = data.draw(st.lists(st.integers(0, size - 1), unique=True))
    d = _distance_matrix(features)
    value = mindisp.dispersion(features, np.array(subset))
    assert math.isclose(value, d[subset].min(axis=0).max(), rel_tol=1e-12, abs_tol=1e-12)
    assert mindisp.dispersion(features, np.array(subset + extra)) <= value
    assert mindisp.dispersion(features, np.arange(size)) == 0.0


@settings(max_examples=150)
@given(n_candidates=st.integers(1, 5000), data=st.data(), seed=st.integers(0, 2**32))
def test_random_select_draws_without_replacement_from_the_candidates_and_is_fixed_by_its_seed(n_candidates, data,
                                                                                               seed):
    """``first``, then ``n - 1`` other candidates, all distinct and in range; all of them (a permutation) when
    ``n`` is the candidate count; the same draw for a seed and for a Generator made from it."""
    n = data.draw(st.integers(1, n_candidates))
    first = data.draw(st.integers(0, n_candidates - 1))
    drawn = mindisp.random_select(n_candidates, n, seed, first)
    assert drawn[0] == first and len(drawn) == n == len(set(drawn.tolist()))
    assert 0 <= drawn.min() and drawn.max() < n_candidates
    if n == n_candidates:
        assert sorted(drawn.tolist()) == list(range(n_candidates))
    np.testing.assert_array_equal(mindisp.random_select(n_candidates, n, np.random.default_rng(seed), first), drawn)
    np.testing.assert_array_equal(mindisp.random_select(n_candidates, n, seed, first), drawn)


# --- baselines.lane_change -------------------------------------------------------------

DEFAULT_LANE_CHANGE = LaneChangePrimitives()
#: lowest start speed (m/s) from which each |shift| of a default primitive reaches its lane in 2 s from any
#: state of the goal box (measured: 12.3 for one lane, 20.1 for two; below, the steering limit falls short)
REACHING_SPEED = {0: vehicle.MIN_SPEED, 1: 13.0, 2: CRUISE_SPEED}


@st.composite
def goal_box_starts(draw: st.DrawFn) -> tuple[int, np.ndarray]:
    """A default primitive whose target lane is on the road, and a start state in the goal box of its lane
    (within ``GOAL_LATERAL_TOL`` of the centre, ``GOAL_HEADING_TOL`` of straight: where plans and lane
    changes end) at a speed from which that primitive reaches its lane."""
    primitive = draw(st.integers(0, DEFAULT_LANE_CHANGE.n_primitives - 1))
    shift = int(DEFAULT_LANE_CHANGE.shifts[primitive])
    lane = draw(st.integers(max(0, -shift), min(ROAD.n_lanes, ROAD.n_lanes - shift) - 1))
    offset = draw(st.floats(-GOAL_LATERAL_TOL, GOAL_LATERAL_TOL))
    heading = draw(st.floats(-GOAL_HEADING_TOL, GOAL_HEADING_TOL))
    speed = draw(st.floats(REACHING_SPEED[abs(shift)], vehicle.MAX_SPEED))
    return primitive, np.array([draw(st.floats(-1e3, 1e3)), ROAD.lane_center(lane) + offset, heading, speed])


@settings(max_examples=200)
@given(case=goal_box_starts())
def test_a_lane_change_primitive_ends_in_the_lane_it_aims_at(case):
    """From the goal box of any lane, a default primitive whose target lies on the road ends its 2 s in the
    start lane shifted by its shift, never leaving the road on the way; lane keeping never leaves its lane."""
    primitive, state = case
    lane, shift = int(ROAD.lane_index(state[1])), int(DEFAULT_LANE_CHANGE.shifts[primitive])
    path = DEFAULT_LANE_CHANGE.rollout(state[None], np.array([primitive]))[0]
    assert int(ROAD.lane_index(path[-1, 1])) == lane + shift
    assert not ROAD.off_road(path[:, 1]).any()
    if shift == 0:
        assert np.all(ROAD.lane_index(path[:, 1]) == lane)


#: the mirror about the road's centre line: y -> width - y, heading -> -heading
MIRROR = np.array([1.0, -1.0, -1.0, 1.0])
MIRROR_SHIFT = np.array([0.0, ROAD.width, 0.0, 0.0])


@settings(max_examples=200)
@given(lane=st.integers(0, ROAD.n_lanes - 1), offset=st.floats(-1.8, 1.8), heading=st.floats(-0.2, 0.2),
       speed=st.floats(vehicle.MIN_SPEED, vehicle.MAX_SPEED), primitive=st.integers(0, 9))
def test_lane_change_primitives_are_mirror_symmetric_about_the_roads_centre_line(lane, offset, heading, speed,
                                                                                 primitive):
    """Mirrored about the road's centre line, a start in lane ``l`` is one in lane ``n - 1 - l``, and the
    primitive of shift ``s`` drives the mirror image of the path of shift ``-s`` (same acceleration): the set
    has no side of its own (a sign slip in the target lane or the steering would break this)."""
    state = np.array([0.0, ROAD.lane_center(lane) + offset, heading, speed])
    lc = DEFAULT_LANE_CHANGE
    partner = int(np.flatnonzero((lc.shifts == -lc.shifts[primitive])
                                 & (lc.accelerations == lc.accelerations[primitive]))[0])
    path = lc.rollout(state[None], np.array([primitive]))[0]
    image = lc.rollout((state * MIRROR + MIRROR_SHIFT)[None], np.array([partner]))[0]
    np.testing.assert_allclose(image * MIRROR + MIRROR_SHIFT, path, rtol=0, atol=1e-9)
