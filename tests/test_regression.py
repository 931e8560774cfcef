"""Regression tests on the benchmark's success rates (paper Table 1), in the default run.

A fixed seed and the first EPISODES scenarios of it; the shipped skill sets and
min-dispersion n = 10. Thresholds sit 2.5-5 points under the success rates and
at most 13 samples and 22 % above the sample counts measured when the sets
were shipped (see the README), so a change that makes planning or the shipped
skills worse fails here. They are never loosened to make a run pass.
"""

import pytest

from evaluation.primitive_sets import PrimitiveSpec
from evaluation.runner import BenchmarkResult, run_benchmark

EPISODES, SEED = 200, 0
#: name -> (minimum success rate, maximum average samples per solved episode)
#: measured at shipping (plan-bench --skills diayn --skills diayn_prior --min-dispersion 10 --episodes 200):
#: min-dispersion-10 93.5 % / 73.9, diayn 99.5 % / 34.8, diayn_prior 73.0 % / 67.2;
#: and beyond Table 1 (plan-bench --mirrored-skills diayn_prior_warmup --episodes 200): 98.0 % / 72.4,
#: (plan-bench --skills diayn_prior_tied --episodes 200): 99.0 % / 71.9,
#: and the closed-loop controller baseline (plan-bench --lane-change --episodes 200): 100.0 % / 24.6
THRESHOLDS = {
    "min-dispersion-10": (0.90, 85.0),
    "diayn": (0.97, 42.0),  # 45 let 29 % more samples pass
    "diayn_prior": (0.68, 80.0),
    "diayn_prior_warmup+mirror": (0.95, 85.0),
    "diayn_prior_tied": (0.96, 84.5),
    "lane-change-5x2": (0.975, 30.0),  # 35 let 42 % more samples pass
}


@pytest.fixture(scope="module")
def report() -> BenchmarkResult:
    specs = [PrimitiveSpec("min-dispersion", "10"), PrimitiveSpec("skills", "diayn"),
             PrimitiveSpec("skills", "diayn_prior"), PrimitiveSpec("skills", "diayn_prior_warmup", mirrored=True),
             PrimitiveSpec("skills", "diayn_prior_tied"), PrimitiveSpec("lane-change", "default")]
    return run_benchmark(specs, episodes=EPISODES, seed=SEED)


@pytest.fixture(scope="module")
def results(report) -> dict[str, dict]:
    return {r["name"]: r for r in report.results}


@pytest.mark.parametrize("name", list(THRESHOLDS))
def test_success_rate_and_samples_hold(results, name):
    min_rate, max_samples = THRESHOLDS[name]
    record = results[name]
    assert record["episodes"] == EPISODES
    assert record["success_rate"] >= min_rate, record
    assert record["avg_samples"] <= max_samples, record


def test_table1_ordering_holds(report):
    """The parts of Table 1's ordering that this reproduction confirms (README: Table 1), episode by episode.

    DIAYN beats min-dispersion n = 10 on success (measured: it alone solved 12 episodes, min-dispersion
    alone none) and on samples where both solved (-43.4 per episode, 95 % CI [-56.0, -31.1]). The paper's
    DIAYN + prior row (best success, fewest samples) is not reproduced here, so it is not asserted; its
    regression threshold above still guards it.
    """
    (c,) = [c for c in report.comparisons if (c["a"], c["b"]) == ("min-dispersion-10", "diayn")]
    assert c["only_b_solved"] > c["only_a_solved"] and c["success_p"] < 0.05
    assert c["difference_ci95"][1] < 0  # fewer samples, and not by chance


def test_prior_warmup_with_mirrors_beats_both_table1_prior_and_min_dispersion(results):
    """Beyond Table 1 (README): the warm-up prior set with its mirror images plans better than the
    paper-setting prior set and than min-dispersion n = 10."""
    warm = results["diayn_prior_warmup+mirror"]
    assert warm["n_primitives"] == 20
    assert warm["success_rate"] > results["diayn_prior"]["success_rate"]
    assert warm["success_rate"] > results["min-dispersion-10"]["success_rate"]


def test_tied_prior_set_beats_min_dispersion_with_ten_primitives(results):
    """Beyond Table 1 (README): the 10-skill prior set trained with a full-length beta ramp, mirror-tied
    skills and random start lanes beats min-dispersion n = 10 and the paper-setting prior set on success
    (on these 200 episodes its samples, 71.9, and min-dispersion's, 73.9, are too close to order)."""
    tied, md = results["diayn_prior_tied"], results["min-dispersion-10"]
    assert tied["n_primitives"] == 10
    assert tied["success_rate"] > md["success_rate"] and tied["success_rate"] > results["diayn_prior"]["success_rate"]


def test_tied_prior_set_needs_fewer_samples_than_diayn_for_one_lane_changes(results):
    """Beyond Table 1 (README: by lane distance): the tied set needs fewer samples than DIAYN for goals
    in the next lane (on these 200 episodes 14.4 against 20.7, both at 100 %; two lanes away it needs
    more, 38.8 against 30.7): its lane changes end on the lane centre, straight."""
    tied, diayn = (results[name]["by_lane_distance"]["1"] for name in ("diayn_prior_tied", "diayn"))
    assert tied["success_rate"] >= 0.97 and diayn["success_rate"] >= 0.97
    assert tied["avg_samples"] < 0.9 * diayn["avg_samples"]


def test_the_lane_keeping_controller_as_primitives_beats_every_learned_set_on_samples(report):
    """Beyond the paper (README): the prior's own controller, aimed at the lanes around the start
    (``baselines.lane_change``), needs fewer samples than DIAYN on the episodes both solved (measured on
    these 200: 10.5 fewer, 95 % CI [5.3, 21.7], on 199 episodes), and so does every other set of the
    report (the CI's upper end is -5.3 for DIAYN, below -25 for the rest); it fails none that any solves."""
    others = [r["name"] for r in report.results if r["name"] != "lane-change-5x2"]
    compared = {c["a"]: c for c in report.comparisons if c["b"] == "lane-change-5x2"}
    assert sorted(compared) == sorted(others)
    for name in others:
        assert compared[name]["only_a_solved"] == 0 and compared[name]["difference_ci95"][1] < 0, name
