"""plan-bench: scenario derivation, worker-independence, JSON schema, CLI errors."""

import csv
import errno
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import scipy.stats

from baselines import mindisp
from evaluation.cli import build_parser, check_outputs, main
from evaluation.primitive_sets import PrimitiveSpec
from evaluation.runner import TIMING_FIELDS, run_benchmark, run_episode
from evaluation.scenarios import episode_seed, make_scenario, plan_episode
from evaluation.schema import RESULT_SCHEMA
from evaluation.stats import mean_interval, paired_comparison, wilson_interval
from evaluation.tables import PAPER_ROWS, format_comparison_table, format_table, format_tables, paper_row
from planner.road import ROAD
from planner.search import PlanConfig, plan

MD10 = PrimitiveSpec("min-dispersion", "10")
MD50 = PrimitiveSpec("min-dispersion", "50")


def _without_timings(doc: dict) -> dict:
    return {**doc, "results": [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in doc["results"]]}


def test_episode_seeds_are_distinct_and_reproducible():
    seeds = [episode_seed(0, i) for i in range(500)]
    assert len(set(seeds)) == 500
    assert seeds == [episode_seed(0, i) for i in range(500)]
    assert episode_seed(1, 0) != episode_seed(0, 0)
    a, b = make_scenario(3, 7), make_scenario(3, 7)
    np.testing.assert_array_equal(a.traffic.initial, b.traffic.initial)
    assert (a.start_lane, a.goal_lane) == (b.start_lane, b.goal_lane) and a.start_lane != a.goal_lane


@pytest.mark.parametrize("run_seed, episode, message", [
    (-1, 0, "run seed must be an integer >= 0, got -1"), (1.5, 0, "run seed must be an integer >= 0, got 1.5"),
    (0, -1, "episode index must be an integer >= 0, got -1"), (0, 2.0, "episode index must be an integer >= 0"),
    (True, 0, "run seed must be an integer"),
])
def test_episode_seeds_refuse_bad_run_seeds_and_episodes_by_name(run_seed, episode, message):
    # numpy said 'expected non-negative integer' / 'seed must be integer'
    for function in (episode_seed, make_scenario):
        with pytest.raises(ValueError, match=message):
            function(run_seed, episode)


def test_episode_planning_refuses_a_config_that_is_not_a_plan_config():
    for config in ({"budget": 100}, None):  # replace() failed with "should be called on dataclass instances"
        for function in (plan_episode, run_episode):
            with pytest.raises(ValueError, match="config must be a planner.search.PlanConfig"):
                function(MD10.load(), 0, 0, config)
    with pytest.raises(ValueError, match="progress must be True or False, got 'no'"):
        run_benchmark([MD10], episodes=1, progress="no")


def test_the_run_seed_changes_the_scenarios_and_each_episode_seeds_its_own_search():
    a, b = (run_benchmark([MD10], episodes=20, seed=s).episodes["min-dispersion-10"] for s in (0, 1))
    assert [r["scenario_seed"] for r in a] == [episode_seed(0, i) for i in range(20)]
    assert [(r["start_lane"], r["goal_lane"]) for r in a] != [(r["start_lane"], r["goal_lane"]) for r in b]
    # Under random node picks each episode's search draws from a seed of its own, not config.seed.
    config, primitives = PlanConfig(epsilon=0.5), MD10.load()
    samples = [r["samples"] for r in run_benchmark([MD10], episodes=10, config=config).episodes["min-dispersion-10"]]
    assert samples == [plan_episode(primitives, 0, i, config)[1].n_samples for i in range(10)]
    assert samples != [plan(make_scenario(0, i), primitives, config).n_samples for i in range(10)]


def test_goal_lanes_cover_all_other_lanes():
    pairs = {(make_scenario(0, i).start_lane, make_scenario(0, i).goal_lane) for i in range(400)}
    assert pairs == {(s, g) for s in range(5) for g in range(5) if s != g}


def test_json_identical_for_one_and_two_workers(tmp_path):
    docs = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}.json"
        assert main(["--min-dispersion", "10,50", "--episodes", "40", "--seed", "5", "--workers", str(workers),
                     "--quiet", "--json", str(out)]) == 0
        docs.append(json.loads(out.read_text()))
    assert _without_timings(docs[0]) == _without_timings(docs[1])
    jsonschema.validate(docs[0], RESULT_SCHEMA)
    assert docs[0]["results"][0]["episodes"] == 40


def test_workers_get_the_search_settings_and_learned_sets_too():
    config = PlanConfig(budget=300, expand="one", epsilon=0.3, lattice=(8.0, 1.0, 0.1, 2.0))
    sets = [PrimitiveSpec("skills", "diayn_prior"), MD10]
    one, two = (run_benchmark(sets, episodes=8, seed=3, config=config, workers=w) for w in (1, 2))
    assert _without_timings(one.to_json()) == _without_timings(two.to_json())
    strip = lambda records: [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in records]  # noqa: E731
    assert all(strip(one.episodes[name]) == strip(two.episodes[name]) for name in one.episodes)
    default = run_benchmark(sets, episodes=8, seed=3)
    assert strip(default.episodes["diayn_prior"]) != strip(one.episodes["diayn_prior"])  # the settings mattered


def test_primitive_sets_meet_identical_scenarios():
    result = run_benchmark([MD10, MD50], episodes=30, seed=2)
    first, second = result.episodes.values()
    keys = ("episode", "scenario_seed", "start_lane", "goal_lane")
    assert [tuple(r[k] for k in keys) for r in first] == [tuple(r[k] for k in keys) for r in second]
    # and the two sets really plan differently on them
    assert [r["samples"] for r in first] != [r["samples"] for r in second]


def test_summary_counts_match_episode_records():
    result = run_benchmark([MD10], episodes=50, seed=1)
    summary, records = result.results[0], result.episodes["min-dispersion-10"]
    solved = [r["samples"] for r in records if r["success"]]
    assert summary["successes"] == len(solved)
    assert summary["avg_samples"] == pytest.approx(np.mean(solved))
    assert summary["samples_ci95"] == mean_interval(solved)  # the interval of the solved episodes only
    samples = sum(r["samples"] for r in records)
    assert summary["us_per_sample"] == pytest.approx(1e6 * sum(r["t_primitives"] for r in records) / samples)
    total = sum(r["t_primitives"] + r["t_collision"] + r["t_search"] for r in records)
    assert summary["us_per_sample_total"] == pytest.approx(1e6 * total / samples)
    assert all(r["reason"] == "" for r in records if r["success"])
    assert all(r["reason"] in ("budget", "tree_exhausted", "horizon") for r in records if not r["success"])


def test_outcome_by_lane_distance_splits_the_episodes():
    from evaluation.runner import by_lane_distance
    from evaluation.tables import format_distance_table

    records = [
        {"start_lane": 0, "goal_lane": 1, "success": True, "samples": 10},
        {"start_lane": 3, "goal_lane": 2, "success": True, "samples": 30},
        {"start_lane": 4, "goal_lane": 1, "success": False, "samples": 2000},
        {"start_lane": 0, "goal_lane": 3, "success": True, "samples": 50},
        {"start_lane": 2, "goal_lane": 1, "success": False, "samples": 2000},
    ]
    split = by_lane_distance(records)
    assert list(split) == ["1", "3"]
    assert split["1"] == {"episodes": 3, "successes": 2, "success_rate": 2 / 3, "avg_samples": 20.0}
    assert split["3"] == {"episodes": 2, "successes": 1, "success_rate": 0.5, "avg_samples": 50.0}
    none_solved = by_lane_distance(records[4:])["1"]
    assert none_solved["avg_samples"] is None and none_solved["success_rate"] == 0.0

    table = format_distance_table([{"name": "toy", "by_lane_distance": split},
                                   {"name": "none solved", "by_lane_distance": {"1": none_solved}}])
    assert "| Skills | 1 lane (episodes) | 3 lanes (episodes) |" in table
    assert "| toy | 66.7% / 20.0 (3) | 50.0% / 50.0 (2) |" in table
    assert "| none solved | 0.0% / - (1) | - |" in table


def test_lane_distance_outcomes_add_up_to_the_summary():
    result = run_benchmark([MD10], episodes=60, seed=3)
    summary = result.results[0]
    assert "By lane distance" in format_tables(result.results, result.config)
    jsonschema.validate(result.to_json(), RESULT_SCHEMA)
    older = {"config": result.config, "results": [{k: v for k, v in summary.items() if k != "by_lane_distance"}]}
    jsonschema.validate(older, RESULT_SCHEMA)  # the split is ours, optional in the contract
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**older, "results": [{**summary, "by_lane_distance": {"0": {}}}]}, RESULT_SCHEMA)
    parts = summary["by_lane_distance"].values()
    assert sum(p["episodes"] for p in parts) == 60
    assert sum(p["successes"] for p in parts) == summary["successes"]
    solved_samples = sum(p["avg_samples"] * p["successes"] for p in parts if p["successes"])
    assert solved_samples / summary["successes"] == pytest.approx(summary["avg_samples"])


def test_wilson_interval_known_values():
    low, high = wilson_interval(86, 100)  # by hand: centre 0.8467, half-width 0.0681
    assert low == pytest.approx(0.7786, abs=1e-4) and high == pytest.approx(0.9147, abs=1e-4)
    assert wilson_interval(0, 10)[0] == pytest.approx(0.0) and wilson_interval(10, 10)[1] == pytest.approx(1.0)
    assert wilson_interval(10, 10)[0] == pytest.approx(0.7225, abs=1e-4)  # n / (n + z^2)


@pytest.mark.parametrize("args, message", [
    ((1.5, 3), "successes and trials must be integers, got 1.5, 3"),  # an interval of 1.5 successes before
    ((1, 3.0), "successes and trials must be integers, got 1, 3.0"),
    ((1, 3, float("nan")), "z must be a finite number > 0, got nan"),  # [0.0, 1.0] before, without a word
    ((1, 3, -1.96), "z must be a finite number > 0, got -1.96"),
])
def test_wilson_interval_refuses_counts_that_are_not_integers_and_a_bad_z(args, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        wilson_interval(*args)
    assert wilson_interval(np.int64(1), np.int64(3)) == wilson_interval(1, 3)


def test_wilson_interval_neither_overflows_for_a_large_z_nor_for_many_trials():
    assert wilson_interval(5, 10, z=1e200) == (0.0, 1.0)  # was an OverflowError; the limit of z -> inf
    assert wilson_interval(5, 10**200, z=1e100) == pytest.approx((0.0, 0.5))  # z**2 / trials = 1, a rate near 0
    assert wilson_interval(10**400 // 2, 10**400) == pytest.approx((0.5, 0.5))  # "int too large to convert to float"


@pytest.mark.parametrize("seed", [-1, 1.5, "0"])
def test_mean_interval_refuses_a_bad_seed_by_name(seed):
    for values in ([1.0, 2.0, 3.0], [1.0]):  # with too few values for an interval too
        with pytest.raises(ValueError, match=f"seed must be .*integer seeds >= 0.*, got {re.escape(repr(seed))}"):
            mean_interval(values, seed=seed)


def test_mean_interval_covers_the_mean_and_refuses_bad_values():
    x = np.random.default_rng(3).exponential(40.0, 400)  # heavy-tailed, like samples per episode
    low, high = mean_interval(x)
    assert low < x.mean() < high
    # about the width of a normal interval, and skewed to the right like the data
    half = 1.96 * x.std(ddof=1) / np.sqrt(x.size)
    assert 0.8 * 2 * half < high - low < 1.25 * 2 * half
    assert high - x.mean() > x.mean() - low
    assert mean_interval(x) == [low, high]  # fixed seed: the same table every run
    assert mean_interval([7.0, 7.0, 7.0]) == [7.0, 7.0] and mean_interval([5.0]) is None
    with pytest.raises(ValueError, match="finite"):
        mean_interval([1.0, float("nan"), 3.0])


def test_mean_interval_is_the_bca_interval():
    # BCa by hand (Efron 1987): bias z0 from the bootstrap, acceleration from the jackknife.
    x = np.random.default_rng(2).lognormal(3.0, 1.0, 40)  # small and skewed: BCa and percentile differ
    boot = x[np.random.default_rng(99).integers(0, len(x), (40000, len(x)))].mean(axis=1)
    z0 = scipy.stats.norm.ppf((boot < x.mean()).mean())
    jack = np.array([np.delete(x, i).mean() for i in range(len(x))])
    d = jack.mean() - jack
    accel = (d**3).sum() / (6 * (d**2).sum() ** 1.5)
    z = scipy.stats.norm.ppf([0.025, 0.975])
    bca = np.quantile(boot, scipy.stats.norm.cdf(z0 + (z0 + z) / (1 - accel * (z0 + z))))
    percentile = np.quantile(boot, [0.025, 0.975])
    width = bca[1] - bca[0]
    assert np.abs(np.array(mean_interval(x)) - bca).max() < 0.03 * width
    assert np.abs(percentile - bca).max() > 0.1 * width  # so a percentile interval would fail above


def _records(outcomes: list[tuple[bool, int]]) -> list[dict]:
    return [{"episode": i, "scenario_seed": 100 + i, "success": ok, "samples": n} for i, (ok, n) in enumerate(outcomes)]


def test_paired_comparison_counts_discordant_episodes_and_paired_samples():
    a = _records([(True, 10), (True, 30), (False, 2000), (True, 50), (True, 20), (True, 40)])
    b = _records([(True, 20), (True, 10), (True, 70), (False, 2000), (True, 20), (True, 10)])
    c = paired_comparison(a, b)
    assert (c["episodes"], c["only_a_solved"], c["only_b_solved"], c["both_solved"]) == (6, 1, 1, 4)
    assert c["success_p"] == pytest.approx(1.0)  # one discordant episode each way
    assert c["mean_samples_a"] == pytest.approx(25.0) and c["mean_samples_b"] == pytest.approx(15.0)
    assert c["mean_difference"] == pytest.approx(-10.0)  # b - a over (10, -20, 0, -30)
    assert (c["a_fewer"], c["b_fewer"]) == (1, 2)  # the tie counts for neither
    low, high = c["difference_ci95"]
    assert low < -10.0 < high
    row = format_comparison_table([{"a": "A", "b": "B", **c}]).splitlines()[-1]
    assert row == f"| A | B | 1 / 1 (1) | 4 | 25.0 / 15.0 | -10.0 [{low:+.1f}, {high:+.1f}] | 1 / 2 |"
    # twelve episodes only b solved: exact McNemar p = 2 * 0.5 ** 12
    lopsided = paired_comparison(_records([(False, 2000)] * 12), _records([(True, 5)] * 12))
    assert lopsided["success_p"] == pytest.approx(2 * 0.5**12) and type(lopsided["success_p"]) is float  # plain, as JSON and repr show it
    assert lopsided["both_solved"] == 0 and lopsided["mean_difference"] is None
    with pytest.raises(ValueError, match="not the same episodes"):
        paired_comparison(a, b[1:])


def test_benchmark_compares_every_two_sets_on_paired_episodes():
    result = run_benchmark([MD10, MD50, PrimitiveSpec("min-dispersion", "100")], episodes=40, seed=4)
    assert [(c["a"], c["b"]) for c in result.comparisons] == [
        ("min-dispersion-10", "min-dispersion-50"), ("min-dispersion-10", "min-dispersion-100"),
        ("min-dispersion-50", "min-dispersion-100")]
    first = result.comparisons[0]
    ten, fifty = result.results[0], result.results[1]
    assert ten["successes"] + first["only_b_solved"] - first["only_a_solved"] == fifty["successes"]
    jsonschema.validate(result.to_json(), RESULT_SCHEMA)
    low, high = ten["samples_ci95"]
    assert low < ten["avg_samples"] < high
    tables = format_tables(result.results, result.config, result.comparisons)
    # Table 1 holds only the smallest min-dispersion set, so no pair of these is printed
    assert "Paired comparisons" not in tables
    table1 = tables.split("**Table 2.")[0]
    assert "| min-dispersion-10 |" in table1 and "min-dispersion-50" not in table1 and "-100" not in table1
    assert f"{ten['avg_samples']:.1f} [{low:.1f}, {high:.1f}]" in tables


@pytest.mark.parametrize(
    "args, message",
    [
        (["--skills", "/nonexistent/skills.pt"], "no skill file"),
        (["--skills", "no_such_shipped_name"], "no skill file"),
        (["--skills", "gridworld"], "cannot be planner primitives"),  # a checkpoint for another environment
        (["--skills", "traffic_prior"], "cannot be planner primitives"),
        (["--episodes", "0"], "episodes must be >= 1"),
        (["--episodes", "100001", "--workers", "2"], "episodes must be at most 100000 per run"),
        (["--budget", "-5", "--min-dispersion", "10"], "budget must be an integer >= 1, got -5"),
        (["--min-dispersion", "7"], "no shipped min-dispersion set with n=7"),
        (["--seed", "-1"], "seed must be >= 0"),
        (["--workers", "0"], "workers must be >= 1"),
        (["--epsilon", "2", "--min-dispersion", "10"], "epsilon must be in [0, 1]"),
        (["--lattice", "1,2,3", "--min-dispersion", "10"], "lattice must be () or 4 cell sizes"),
        (["--lattice", "0,1,1,1", "--min-dispersion", "10"], "lattice must be () or 4 cell sizes"),
        (["--lattice", "nan,1,1,1", "--min-dispersion", "10"], "lattice must be a tuple of items that are each a finite number"),
        (["--json", str(Path(__file__).parent)], "is a directory"),  # refused before the run, not after it
        (["--plots", __file__], "is a file; give a directory"),
    ],
)
def test_bad_input_exits_with_one_clear_line(args, message):
    proc = subprocess.run([sys.executable, "-m", "evaluation.cli", "--quiet", *args],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("plan-bench: error:") and message in lines[0]
    assert "Traceback" not in proc.stderr


def test_a_reader_that_stops_reading_costs_neither_a_traceback_nor_the_json(tmp_path):
    """``plan-bench | head`` ended in a BrokenPipeError traceback, after or before writing ``--json``."""
    out = tmp_path / "r.json"
    proc = subprocess.Popen([sys.executable, "-m", "evaluation.cli", "--quiet", "--min-dispersion", "10",
                             "--episodes", "2", "--json", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the tables are printed (the imports alone take longer)
    err = proc.communicate(timeout=120)[1].decode()
    assert proc.returncode == 0 and "Traceback" not in err, err
    assert json.loads(out.read_text())["results"][0]["episodes"] == 2


def test_search_settings_reach_the_planner_and_the_report(tmp_path, capsys):
    out, csv_path, md = tmp_path / "r.json", tmp_path / "episodes.csv", tmp_path / "tables.md"
    assert main(["--min-dispersion", "10", "--episodes", "3", "--expand", "one", "--epsilon", "0.2", "--quiet",
                 "--lattice", "8,1,0.1,2", "--budget", "300", "--horizon", "40", "--json", str(out),
                 "--csv", str(csv_path), "--markdown", str(md)]) == 0
    printed = capsys.readouterr().out
    jsonschema.validate(json.loads(out.read_text()), RESULT_SCHEMA)
    config = json.loads(out.read_text())["config"]
    assert (config["expand"], config["epsilon"], config["lattice"]) == ("one", 0.2, [8.0, 1.0, 0.1, 2.0])
    assert (config["budget"], config["horizon_steps"]) == (300, 40)
    settings = PlanConfig(expand="one", epsilon=0.2, lattice=(8.0, 1.0, 0.1, 2.0), budget=300, horizon=40)
    expected = run_benchmark([MD10], 3, config=settings)
    assert json.loads(out.read_text())["results"][0]["avg_samples"] == expected.results[0]["avg_samples"]
    # The CSV holds one row per episode, as the run recorded it; the markdown is the printed tables.
    with csv_path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["primitive_set"], int(r["episode"]), int(r["samples"]), r["success"]) for r in rows] == [
        ("min-dispersion-10", r["episode"], r["samples"], str(r["success"]))
        for r in expected.episodes["min-dispersion-10"]]
    assert md.read_text() == printed and "| min-dispersion-10 |" in printed


@pytest.mark.parametrize(
    "sets, kwargs, message",
    [
        ([MD10], {"episodes": 2.5}, "episodes must be an integer, got 2.5"),
        ([MD10], {"episodes": 2, "workers": "2"}, "workers must be an integer, got '2'"),
        ([MD10], {"episodes": 10**20, "workers": 2}, "episodes must be at most 100000 per run"),  # grew memory
        (["diayn"], {"episodes": 2}, r"takes PrimitiveSpec entries.*or primitive sets.*got 'diayn'"),
        ([], {"episodes": 2}, "no primitive set"),
        (MD10, {"episodes": 2}, r"takes a list of primitive sets, got one: PrimitiveSpec.*pass it in a list"),
        ("diayn", {"episodes": 2}, "takes a list of primitive sets, got one: 'diayn'"),  # was "got 'd'"
        ([MD10], {"episodes": 2, "config": {"budget": 10}}, r"config must be a planner.search.PlanConfig, got a dict"),
    ],
)
def test_run_benchmark_refuses_bad_arguments_by_name(sets, kwargs, message):
    with pytest.raises(ValueError, match=message):
        run_benchmark(sets, **kwargs)


def test_empty_min_dispersion_list_is_refused_not_taken_for_the_default(capsys):
    assert main(["--min-dispersion", "", "--episodes", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err == "plan-bench: error: --min-dispersion needs at least one size or .npz file, e.g. 10,50,100\n"


def test_corrupt_skill_file_is_refused_in_one_line(tmp_path):
    bad = tmp_path / "broken.pt"
    bad.write_bytes(b"not a checkpoint at all")
    proc = subprocess.run([sys.executable, "-m", "evaluation.cli", "--quiet", "--skills", str(bad)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and len(proc.stderr.strip().splitlines()) == 1
    assert str(bad) in proc.stderr and "Traceback" not in proc.stderr


def test_a_generator_of_sets_is_run_like_a_list():
    from_list = run_benchmark([MD10, MD50], episodes=2)
    from_generator = run_benchmark((spec for spec in (MD10, MD50)), episodes=2)
    assert [r["name"] for r in from_generator.results] == ["min-dispersion-10", "min-dispersion-50"]
    assert [r["avg_samples"] for r in from_generator.results] == [r["avg_samples"] for r in from_list.results]


def test_a_min_dispersion_set_built_elsewhere_is_given_by_its_file(tmp_path):
    from baselines.mindisp import shipped_path

    own = tmp_path / "sets" / "my_set.npz"
    own.parent.mkdir()
    own.write_bytes(shipped_path(10).read_bytes())
    by_file = run_benchmark([PrimitiveSpec("min-dispersion", str(own))], episodes=3).results[0]
    assert by_file["source"] == str(own) and by_file["avg_samples"] == run_benchmark([MD10], episodes=3).results[0]["avg_samples"]
    for bad in ["ten", "-5"]:
        with pytest.raises(ValueError, match="a min-dispersion set is a size .10, 50, 100. or a .npz file, got"):
            PrimitiveSpec("min-dispersion", bad).load()
    # --min-dispersion is repeatable, so a file and sizes can be given apart.
    from evaluation.cli import build_parser, primitive_specs

    specs = primitive_specs(build_parser().parse_args(["--min-dispersion", str(own), "--min-dispersion", "10,50"]))
    assert [s.value for s in specs] == [str(own), "10", "50"]


def test_sets_with_the_same_name_are_kept_apart():
    result = run_benchmark([MD10, MD10], episodes=5, seed=0)
    assert [r["name"] for r in result.results] == ["min-dispersion-10", "min-dispersion-10 (2)"]
    assert len(result.episodes) == 2


def test_default_comparison_is_min_dispersion_10_and_the_shipped_highway_sets(tmp_path, monkeypatch):
    from evaluation.cli import build_parser, primitive_specs

    monkeypatch.chdir(tmp_path)  # a folder and a file named like shipped sets must not stand in for them
    (tmp_path / "diayn").mkdir()
    (tmp_path / "diayn_prior").write_bytes(b"not a skill file")
    specs = primitive_specs(build_parser().parse_args([]))
    assert [(s.kind, Path(s.value).stem, s.shipped_name) for s in specs] == [
        ("min-dispersion", "10", None), ("skills", "diayn", "diayn"), ("skills", "diayn_prior", "diayn_prior"),
        ("skills", "diayn_prior_tied", "diayn_prior_tied")]
    assert [s.load().name for s in specs] == ["min-dispersion-10", "diayn", "diayn_prior", "diayn_prior_tied"]
    result = run_benchmark(specs[1:2], episodes=1)
    assert result.results[0]["source"] == "diayn"  # by name, not by the install path
    assert all(s.load().n_primitives == 10 for s in specs)


def test_a_users_own_primitive_set_is_benchmarked_as_it_is():
    from planner.bench import LANE_CHANGE_STEER, lane_change_primitives

    mine = lane_change_primitives([0.0, LANE_CHANGE_STEER, -LANE_CHANGE_STEER], name="mine")
    one, two = (run_benchmark([mine, MD10], episodes=6, seed=np.int64(2), workers=w) for w in (1, 2))
    assert _without_timings(one.to_json()) == _without_timings(two.to_json())
    record = one.results[0]
    assert (record["name"], record["kind"], record["shipped_name"]) == ("mine", "custom", None)
    assert record["source"] == "planner.primitives.OpenLoopPrimitives"
    assert json.loads(json.dumps(one.to_json()))["config"]["seed"] == 2  # numpy settings serialise
    mine.n_primitives = np.int64(3)  # a set may declare its size as a numpy integer
    assert json.loads(json.dumps(run_benchmark([mine], episodes=1).to_json()))["results"][0]["n_primitives"] == 3
    jsonschema.validate(one.to_json(), RESULT_SCHEMA)
    assert "| mine |" in format_tables(one.results, one.config)

    class Local(type(mine)):  # defined in a function: pickle cannot send it to a worker
        pass

    local = Local("local", mine.controls)
    assert run_benchmark([local], episodes=2).results[0]["kind"] == "custom"
    with pytest.raises(ValueError, match="'local' cannot be sent to worker processes.*define its class at module level.*run it with workers=1"):
        run_benchmark([local], episodes=2, workers=2)


def test_mirrored_skill_set_runs_beside_its_original():
    from evaluation.cli import build_parser, primitive_specs

    specs = primitive_specs(build_parser().parse_args(["--skills", "diayn_prior", "--mirrored-skills", "diayn_prior"]))
    assert [(s.value, s.mirrored) for s in specs] == [("diayn_prior", False), ("diayn_prior", True)]
    assert specs[1].shipped_name is None  # the paper's figures belong to the unmirrored set only
    result = run_benchmark(specs, episodes=4, seed=0)
    assert [(r["name"], r["n_primitives"]) for r in result.results] == [("diayn_prior", 10), ("diayn_prior+mirror", 20)]
    assert [r["mirrored"] for r in result.results] == [False, True]  # the JSON says which ran with mirrors
    rows = format_table(result.results, "T").splitlines()
    assert "| 97.1% |" in rows[-2] and rows[-1].split(" | ")[2] == "-"  # no paper figure for the mirror
    with pytest.raises(ValueError, match="only skill sets"):
        PrimitiveSpec("min-dispersion", "10", mirrored=True)


def test_summary_figure_draws_both_intervals(tmp_path):
    from evaluation.figures import plot_summary, save_figures

    result = run_benchmark([MD10, MD50], episodes=30, seed=6)
    fig = plot_summary(result)
    success_ax, samples_ax = fig.axes
    for ax, key, scale in ((success_ax, "success_ci95", 100.0), (samples_ax, "samples_ci95", 1.0)):
        bars = next(c for c in ax.containers if type(c).__name__ == "BarContainer")
        segments = bars.errorbar.lines[2][0].get_segments()  # one vertical error line per bar
        drawn = [sorted(seg[:, 1]) for seg in segments]
        expected = [[scale * b for b in r[key]] for r in result.results]
        np.testing.assert_allclose(drawn, expected)
    paths = save_figures(result, str(tmp_path / "figs"), [MD10, MD50], PlanConfig())  # a str folder works too
    assert [p.name for p in paths] == ["summary.png", "example_min-dispersion-10.png", "example_min-dispersion-50.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)
    # A set's name need not be a file name: its figure still gets one, in the folder asked for.
    from planner.bench import lane_change_primitives

    odd = lane_change_primitives([0.0, 0.3, -0.3], name="runs/a b")
    result = run_benchmark([odd], episodes=2)
    assert [p.name for p in save_figures(result, tmp_path / "odd", [odd], PlanConfig())] == [
        "summary.png", "example_runs_a_b.png"]


def test_sets_whose_names_clean_up_to_one_file_name_get_a_figure_each(tmp_path):
    """``a b`` and ``a_b`` both wrote example_a_b.png: the second set's figure silently replaced the first's."""
    from evaluation.figures import is_figure_file, save_figures
    from planner.bench import lane_change_primitives

    sets = [lane_change_primitives([0.0, 0.3, -0.3], name=name) for name in ("a b", "a_b", "a/b", "A_B")]
    result = run_benchmark(sets, episodes=1)
    paths = save_figures(result, tmp_path, sets, PlanConfig())
    assert [p.name for p in paths] == ["summary.png", "example_a_b.png", "example_a_b (2).png", "example_a_b (3).png",
                                       "example_A_B (4).png"]  # one file with example_a_b.png on macOS and Windows
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)
    assert all(is_figure_file(p.name) for p in paths)  # check_outputs keeps the other outputs off them


def test_the_figure_files_are_the_names_save_figures_writes():
    from evaluation.figures import is_figure_file

    for name in ["summary.png", "example_min-dispersion-10.png", "example_runs_a_b.png", "example_.png"]:
        assert is_figure_file(name), name
    for name in ["summary.json", "summary", "my_summary.png", "example.png", "examples.png", "example_notes.json",
                 "example_x.png.json", "Summary.png"]:
        assert not is_figure_file(name), name


def test_every_set_is_warmed_up_before_any_episode_is_timed(monkeypatch):
    # A fresh install compiles (or loads) numba code on first use; that must not count as primitive time.
    # All sets warm up first, so that one failing its first plan stops the run before the others run.
    import evaluation.runner as runner

    calls, run_episode = [], runner.run_episode
    monkeypatch.setattr(runner, "warm_up", lambda primitives, config: calls.append(primitives.name))
    monkeypatch.setattr(runner, "run_episode", lambda *args: calls.append("episode") or run_episode(*args))
    runner.run_benchmark([MD10, PrimitiveSpec("min-dispersion", "50")], episodes=2)
    assert calls == ["min-dispersion-10", "min-dispersion-50", "episode", "episode", "episode", "episode"]


class NoRollout:
    """A primitive set but for its rollout method."""

    name, n_primitives, n_steps, adaptive = "no-rollout", 3, 10, False


class Planned:
    """A user's set that notes it was planned with (as one building a cache on its first rollout would)."""

    def __init__(self):
        from planner.bench import LANE_CHANGE_STEER, lane_change_primitives

        self.inner = lane_change_primitives([0.0, LANE_CHANGE_STEER, -LANE_CHANGE_STEER], name="planned")
        self.name, self.n_primitives, self.n_steps, self.adaptive = "planned", 3, self.inner.n_steps, False
        self.rollouts = 0

    def rollout(self, states, indices):
        self.rollouts += 1
        return self.inner.rollout(states, indices)


def test_with_workers_the_users_set_is_sent_as_given_and_wall_time_counts_the_warm_up(monkeypatch):
    import evaluation.runner as runner

    mine = Planned()
    run_benchmark([mine], episodes=2, workers=2)
    assert mine.rollouts == 0  # warmed up on a copy: a spawned worker unpickles the set as it was given
    real = runner.warm_up

    def slow_warm_up(*args):
        time.sleep(0.3)
        real(*args)

    monkeypatch.setattr(runner, "warm_up", slow_warm_up)
    assert run_benchmark([MD10], episodes=1).results[0]["wall_s"] >= 0.3  # "warm-up plans included"


def test_a_set_that_fails_its_first_plan_raises_its_own_error_with_workers():
    # Planned only in worker processes, the error came back as a BrokenProcessPool.
    with pytest.raises(ValueError, match="horizon=5 steps is shorter than one primitive of 'min-dispersion-10'"):
        run_benchmark([MD10], episodes=4, workers=2, config=PlanConfig(horizon=5))
    # An object meant as a set is told what it lacks, not that it is no PrimitiveSpec.
    with pytest.raises(ValueError, match="primitive set 'no-rollout' lacks the PrimitiveSet interface .*: it has no rollout$"):
        run_benchmark([NoRollout()], episodes=2)
    blocked = NoRollout()
    blocked.rollout = None  # a method set to None is no method (typing's Protocol check)
    with pytest.raises(ValueError, match="'no-rollout' lacks the PrimitiveSet interface .*: it has no rollout$"):
        run_benchmark([blocked], episodes=2)
    with pytest.raises(ValueError, match=r"run_benchmark takes PrimitiveSpec entries.*got PosixPath\('skills.pt'\)"):
        run_benchmark([Path("skills.pt")], episodes=2)  # a file, not a set missing members


def test_run_benchmark_refuses_a_search_seed_it_would_ignore():
    with pytest.raises(ValueError, match="config.seed=7 would be ignored"):
        run_benchmark([MD10], episodes=2, seed=0, config=PlanConfig(seed=7))


@pytest.mark.skipif(sys.platform != "linux", reason="/proc refuses new files on Linux, even to root")
@pytest.mark.parametrize("args, message", [
    (["--json", f"{__file__}/out.json"],
     f"--json: cannot create folder {__file__}: {__file__} is a file, not a folder"),
    (["--plots", f"{__file__}/figures"], f"--plots: cannot create folder {__file__}/figures: "),
    (["--json", "x" * 300], f"--json {'x' * 300} cannot be written: File name too long\n"),  # strerror, no [Errno 36]
    (["--skills", ""], "a skills set needs a skill file path or a shipped name, got ''"),
    (["--skills", "  "], "a skills set needs a skill file path or a shipped name, got '  '"),
])
def test_outputs_and_sets_that_cannot_be_used_are_refused_in_one_line(args, message, capsys):
    assert main(["--quiet", "--episodes", "2", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"plan-bench: error: {message}") and err.count("\n") == 1


def test_an_output_that_cannot_be_written_is_refused_before_the_run(capsys):
    assert main(["--min-dispersion", "10", "--episodes", "2", "--quiet", "--json", "/proc/skillplan.json"]) == 2
    captured = capsys.readouterr()
    assert "cannot be written" in captured.err and "Table 1" not in captured.out  # refused before any episode


FULL_DEVICE = Path("/dev/full")  #: every write to it fails with ENOSPC, as on a full disk
needs_full_device = pytest.mark.skipif(not FULL_DEVICE.exists(), reason="needs /dev/full (Linux)")
NO_SPACE = os.strerror(errno.ENOSPC)


@needs_full_device
def test_outputs_that_fail_after_the_run_are_named_and_cost_neither_the_other_outputs_nor_the_tables(
        tmp_path, capsys, monkeypatch):
    """--json /dev/full was an OSError traceback after the run (status 1), and the tables and the outputs after
    it were never written: now each failed output is one error line after the tables, and the status is 1."""
    import evaluation.figures

    def full_disk(*args: object) -> None:
        raise OSError(errno.ENOSPC, NO_SPACE)

    monkeypatch.setattr(evaluation.figures, "save_figures", full_disk)  # a second output that fails, the last
    figures = tmp_path / "figs"
    assert main(["--min-dispersion", "10", "--episodes", "2", "--quiet", "--json", str(FULL_DEVICE),
                 "--csv", str(tmp_path / "e.csv"), "--markdown", str(tmp_path / "t.md"), "--plots", str(figures)]) == 1
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [f"plan-bench: error: --json {FULL_DEVICE} cannot be written: {NO_SPACE}",
                                         f"plan-bench: error: --plots {figures} cannot be written: {NO_SPACE}"]
    assert "Table 1" in captured.out and captured.out == (tmp_path / "t.md").read_text()  # the tables, printed
    assert len((tmp_path / "e.csv").read_text().splitlines()) == 3  # the header and both episodes


@needs_full_device
def test_random_path_study_prints_its_table_and_names_a_json_it_could_not_write(capsys):
    from evaluation import random_paths

    assert random_paths.main(["--draws", "1", "--episodes", "1", "--json", str(FULL_DEVICE)]) == 1  # was a traceback
    captured = capsys.readouterr()
    assert "random sets: success" in captured.out
    assert captured.err == f"python -m evaluation.random_paths: error: --json {FULL_DEVICE} cannot be written: {NO_SPACE}\n"


def test_random_path_study_writes_its_json_before_a_reader_that_stops_reading_can_end_it(tmp_path):
    """The summary was written after the table: a reader gone (``... | head``) ended the study quietly without it."""
    out = tmp_path / "r.json"
    proc = subprocess.Popen([sys.executable, "-m", "evaluation.random_paths", "--draws", "1", "--episodes", "1",
                             "--json", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the table is printed (the imports alone take longer)
    err = proc.communicate(timeout=300)[1].decode()
    assert proc.returncode == 0 and "Traceback" not in err, err
    assert json.loads(out.read_text())["sets"]


def test_a_run_that_fails_before_writing_leaves_no_output_folders_behind(tmp_path, capsys):
    outputs = ["--json", str(tmp_path / "new" / "r.json"), "--plots", str(tmp_path / "figs" / "a"),
               "--csv", str(tmp_path / "new" / "deeper" / "e.csv")]
    assert main(["--skills", str(tmp_path / "missing.pt"), "--episodes", "2", "--quiet", *outputs]) == 2
    assert "missing.pt" in capsys.readouterr().err and list(tmp_path.iterdir()) == []  # the folders checked, then gone
    assert main(["--min-dispersion", "10", "--episodes", "2", "--quiet", *outputs]) == 0
    assert (tmp_path / "new" / "r.json").is_file() and (tmp_path / "new" / "deeper" / "e.csv").is_file()
    assert any((tmp_path / "figs" / "a").iterdir())  # made when the figures are written


def test_the_writability_check_leaves_a_symbolic_link_and_its_target_alone(tmp_path):
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "target.json")  # dangling until the run writes it
    args = build_parser().parse_args(["--json", str(link)])
    check_outputs(args)
    assert link.is_symlink() and not (tmp_path / "target.json").exists()


@pytest.mark.parametrize("option", ["--json", "--plots"])
@pytest.mark.parametrize("under", ["", "/out"])
def test_an_output_through_a_symbolic_link_loop_is_refused_in_one_line(tmp_path, capsys, option, under):
    """Was a RuntimeError traceback (Python 3.11's resolve) once check_outputs compared the outputs' paths."""
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    assert main(["--min-dispersion", "10", "--episodes", "1", "--quiet", option, f"{loop}{under}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("plan-bench: error: ") and err.count("\n") == 1 and option in err


def test_random_path_study_refuses_an_unwritable_json_path_before_its_run(tmp_path, capsys):
    from evaluation import random_paths

    blocker = tmp_path / "file"
    blocker.write_text("")
    for target, message in [(blocker / "r.json", "is a file, not a folder"), (tmp_path, "is a directory")]:
        with pytest.raises(SystemExit):
            random_paths.main(["--draws", "1", "--episodes", "1", "--json", str(target)])
        captured = capsys.readouterr()
        assert message in captured.err and "Traceback" not in captured.err and "random sets" not in captured.out
    out = tmp_path / "new" / "r.json"  # a missing folder is made when the summary is written
    random_paths.main(["--draws", "1", "--episodes", "1", "--json", str(out)])
    assert json.loads(out.read_text())["sets"]


def _summary(name: str, kind: str, n: int, shipped_name: str | None = None) -> dict:
    """A result record as ``summarise`` writes it, with round, hand-picked figures."""
    return {"name": name, "kind": kind, "n_primitives": n, "episodes": 200, "successes": 187,
            "success_rate": 0.935, "success_ci95": [0.891, 0.962], "avg_samples": 73.9,
            "samples_ci95": [65.2, 84.0], "us_per_sample": 6.4, "us_per_sample_total": 25.3, "wall_s": 3.2,
            "shipped_name": shipped_name,
            "by_lane_distance": {"1": {"episodes": 80, "successes": 79, "success_rate": 79 / 80, "avg_samples": 40.0}}}


def test_no_discordant_episode_gives_a_mcnemar_p_of_one():
    same = _records([(True, 10), (False, 2000), (True, 30)])
    c = paired_comparison(same, same)
    assert (c["only_a_solved"], c["only_b_solved"]) == (0, 0)
    assert c["success_p"] == 1.0  # no evidence of any difference


def test_two_values_have_a_mean_interval():
    # None is only for fewer than two values.
    interval = mean_interval([1.0, 3.0])
    assert interval is not None and 1.0 <= interval[0] <= 2.0 <= interval[1] <= 3.0


def test_the_report_records_the_search_horizon_and_budget():
    result = run_benchmark([PrimitiveSpec("min-dispersion", "10")], episodes=1,
                           config=PlanConfig(budget=300, horizon=40))
    assert (result.config["budget"], result.config["horizon_steps"]) == (300, 40)


def test_paper_rows_follow_the_shipped_name_not_the_display_name():
    # A user's own set that happens to be called "diayn" has no paper figure; the second copy of a
    # shipped set, renamed "diayn_prior (2)" by run_benchmark, still has its own.
    assert paper_row(_summary("diayn", "custom", 10)) is None
    assert paper_row(_summary("diayn_prior (2)", "skills", 10, shipped_name="diayn_prior")) == PAPER_ROWS["diayn_prior"]


def test_table_rows_print_the_papers_figures_and_our_interval_in_order():
    # Every cell in its column: ours with its interval (low, high), then the paper's figure beside it.
    row = format_table([_summary("min-dispersion-10", "min-dispersion", 10)], "T").splitlines()[-1]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells == ["min-dispersion-10", "93.5% [89.1, 96.2]", "86.0%", "73.9 [65.2, 84.0]", "140.5", "6.4", "5",
                     "25.3", "3.2"]


def test_table_2_and_its_distance_rows_need_several_min_dispersion_sizes():
    one = format_tables([_summary("min-dispersion-10", "min-dispersion", 10)], {"episodes": 200})
    assert "Table 2." not in one
    both = format_tables([_summary("min-dispersion-50", "min-dispersion", 50),
                          _summary("min-dispersion-10", "min-dispersion", 10)], {"episodes": 200})
    assert "Table 2." in both
    distance = both.split("**By lane distance")[1].split("\n\n")[1]  # the table under its title
    rows = [line.split("|")[1].strip() for line in distance.splitlines() if line.startswith("| min-dispersion")]
    assert rows == ["min-dispersion-10", "min-dispersion-50"]  # Table 1's set first, then Table 2's others


def test_random_path_study_compares_min_dispersion_with_seeded_random_subsets(tmp_path, capsys):
    from evaluation import random_paths

    out = tmp_path / "random.json"
    random_paths.main(["--draws", "2", "--within-lanes", "2", "--episodes", "3", "--json", str(out)])
    result = json.loads(out.read_text())
    assert [row["name"] for row in result["sets"]] == [
        "min-dispersion-10", "random-10-draw0", "random-10-draw1", "min-dispersion-10-within-2-lanes"]
    table1 = json.loads((Path(__file__).parents[1] / "docs/bench/table1.json").read_text())["config"]
    assert result["config"] == {**table1, "episodes": 3}  # Table 1's planner settings and scenario seed
    expected = run_benchmark([MD10], episodes=3).results[0]
    assert (result["sets"][0]["success_rate"], result["sets"][0]["avg_samples"]) == (
        expected["success_rate"], expected["avg_samples"])
    shipped = mindisp.read_path_set(mindisp.shipped_path(10)).dispersion
    assert result["sets"][0]["dispersion_m"] == pytest.approx(shipped)
    assert all(row["dispersion_m"] > shipped for row in result["sets"][1:])  # these two draws cover worse
    assert [c["b"] for c in result["comparisons"] if c["a"] == "min-dispersion-10"] == [
        row["name"] for row in result["sets"][1:]]
    assert "random sets: success" in capsys.readouterr().out
    # Within 2 lanes: the greedy's choice among the candidates whose paths stay that close to the start lane.
    controls = mindisp.candidate_controls(mindisp.CandidateConfig(), mindisp.DEFAULT_SEED)
    for k, drawn in enumerate(random_paths.random_path_sets(10, 2)[0]):  # draw k: seed k, the same candidates
        np.testing.assert_array_equal(drawn.controls, controls[mindisp.random_select(len(controls), 10, seed=k)])
    sets, _ = random_paths.random_path_sets(10, 0, within_lanes=2.0)
    paths = mindisp.reference_paths(sets[0].controls)
    offsets = np.abs(paths[:, :, 1] - mindisp.REFERENCE_STATE[1]).max(axis=1) / ROAD.lane_width
    assert np.all(paths[0, :, 1] == mindisp.REFERENCE_STATE[1]) and offsets.max() <= 2.0 and offsets.max() > 1.5
    for argv, message in [(["--n", "7"], "--n must be a shipped min-dispersion size [10, 50, 100], got 7"),
                          (["--within-lanes", "0"], "--within-lanes must be > 0, got 0.0"),
                          (["--draws", "1001"], "argument --draws: must be an integer in [1, 1000]"),
                          (["--episodes", str(10**20)], "episodes must be at most 100000 per run"),
                          (["--within-lanes", "0.01"], "--within-lanes 0.01: only 5 candidates stay within 0.01 lanes")]:
        with pytest.raises(SystemExit):
            random_paths.main(argv)
        assert message in capsys.readouterr().err


def test_a_set_name_with_a_newline_or_tab_keeps_every_table_row_on_one_line():
    from planner.primitives import OpenLoopPrimitives

    keep_lane = OpenLoopPrimitives("keep\nlane\tx|y", np.zeros((1, 10, 2)))
    result = run_benchmark([MD10, keep_lane], episodes=2, seed=0)
    tables = format_tables(result.results, result.config, result.comparisons)
    tables_rows = [part.splitlines() for part in tables.split("\n\n") if part.startswith("|")]
    assert len(tables_rows) == 3  # Table 1, by lane distance, the paired comparison
    for rows in tables_rows:  # every line a row of the table, with the header's number of cells
        assert all(row.startswith("|") and row.endswith("|") for row in rows)
        assert len({len(re.findall(r"(?<!\\)\|", row)) for row in rows}) == 1, rows
    assert "| keep\\nlane\\tx\\|y |" in tables
