"""The closed-loop lane-change baseline (baselines.lane_change): what each primitive does, and bad input."""

import numpy as np
import pytest

from baselines.lane_change import LaneChangePrimitives
from evaluation.cli import build_parser, primitive_specs
from evaluation.primitive_sets import PrimitiveSpec
from planner.road import ROAD, CRUISE_SPEED, Road
from planner.scenario import Scenario
from planner.search import check_primitive_set, plan


def start(lane: int, offset: float = 0.0, speed: float = CRUISE_SPEED) -> np.ndarray:
    return np.array([[0.0, ROAD.lane_center(lane) + offset, 0.0, speed]])


def test_default_set_has_ten_adaptive_primitives():
    lc = LaneChangePrimitives()
    check_primitive_set(lc)
    assert (lc.name, lc.n_primitives, lc.n_steps, lc.adaptive) == ("lane-change-5x2", 10, 10, True)
    assert sorted(set(lc.shifts.tolist())) == [-2, -1, 0, 1, 2] and sorted(set(lc.accelerations)) == [-0.5, 0.5]
    states = np.repeat(start(2), 10, axis=0)
    paths = lc.rollout(states, np.arange(10))
    assert paths.shape == (10, 11, 4) and np.array_equal(paths[:, 0], states)


@pytest.mark.parametrize("shift", [-2, -1, 1, 2])
def test_a_shift_ends_on_the_target_lane_centre_and_stays(shift):
    """The target lane is chosen once, at the start: after 8 s the car holds that lane's centre, straight,
    rather than moving on as it would if the shift were applied again in each new lane."""
    lc = LaneChangePrimitives(shifts=(shift,), accelerations=(0.0,), n_steps=40)
    path = lc.rollout(start(2), np.array([0]))[0]
    assert abs(path[-1, 1] - ROAD.lane_center(2 + shift)) < 0.2 and abs(path[-1, 2]) < 0.02
    assert (path[10, 1] - path[0, 1]) * shift > 1.0  # well on its way after one 2 s primitive


def test_one_primitive_ends_a_one_lane_change_near_the_centre_line_as_the_docs_say():
    """docs/experiments.md: after 2 s a one-lane change is 0.10-0.14 m short of the centre line and
    2.0-2.3 degrees off straight, a two-lane change 0.7-0.9 m short and 6-7 degrees off."""
    lc = LaneChangePrimitives()
    for lane in range(ROAD.n_lanes):
        keep = (lane + lc.shifts >= 0) & (lane + lc.shifts < ROAD.n_lanes)
        ends = lc.rollout(np.repeat(start(lane), keep.sum(), axis=0), np.flatnonzero(keep))[:, -1]
        shifts = lc.shifts[keep]
        short = (ROAD.lane_center(lane + shifts) - ends[:, 1]) * np.sign(shifts)
        off = np.degrees(ends[:, 2]) * np.sign(shifts)
        one, two = np.abs(shifts) == 1, np.abs(shifts) == 2
        assert np.all((0.09 < short[one]) & (short[one] < 0.15) & (1.9 < off[one]) & (off[one] < 2.4))
        assert np.all((0.7 < short[two]) & (short[two] < 0.9) & (5.9 < off[two]) & (off[two] < 7.0))


def test_keeping_the_lane_closes_on_its_centre_and_accelerations_set_the_speed():
    lc = LaneChangePrimitives(shifts=(0,), accelerations=(-0.5, 0.5), n_steps=25)
    paths = lc.rollout(np.repeat(start(1, offset=1.0), 2, axis=0), np.array([0, 1]))
    assert np.all(ROAD.lane_index(paths[..., 1]) == 1)  # never leaves the lane
    assert np.all(np.abs(ROAD.lane_offset(paths[:, -1, 1])) < 0.2)
    assert paths[0, -1, 3] < CRUISE_SPEED < paths[1, -1, 3]


def test_a_target_off_the_road_is_not_clipped():
    """From the leftmost lane, one lane further left lies off the road: that primitive leaves it."""
    lc = LaneChangePrimitives(shifts=(0, 1), accelerations=(0.0,), n_steps=20)
    paths = lc.rollout(np.repeat(start(ROAD.n_lanes - 1), 2, axis=0), np.array([0, 1]))
    assert not ROAD.off_road(paths[0, :, 1]).any() and ROAD.off_road(paths[1, :, 1]).any()


def test_it_plans_and_is_a_plan_bench_row():
    result = plan(Scenario.from_seed(3), LaneChangePrimitives())
    assert result.success
    specs = primitive_specs(build_parser().parse_args(["--lane-change", "--min-dispersion", "10"]))
    assert [(s.kind, s.value) for s in specs] == [("min-dispersion", "10"), ("lane-change", "default")]
    assert specs[1].load().name == "lane-change-5x2"
    for bad in ["", "5x2"]:
        with pytest.raises(ValueError, match="a lane-change set is 'default'.*build LaneChangePrimitives"):
            PrimitiveSpec("lane-change", bad)


@pytest.mark.parametrize("kwargs, message", [
    ({"shifts": ()}, "shifts must be distinct whole numbers"),
    ({"shifts": (0, 0.5)}, "shifts must be distinct whole numbers"),
    ({"shifts": (1, 1)}, "shifts must be distinct whole numbers"),
    ({"shifts": (True,)}, "shifts must be distinct whole numbers"),
    ({"shifts": 1}, "shifts must be a sequence"),
    ({"shifts": (5,)}, r"shifts \[5\] reach no lane of a 5-lane road from any lane"),
    ({"shifts": (-1, 10**20)}, r"shifts \[100000000000000000000\] reach no lane"),
    ({"shifts": (2,), "road": Road(n_lanes=2)}, r"shifts \[2\] reach no lane of a 2-lane road"),
    ({"accelerations": ()}, "accelerations must be distinct normalised values"),
    ({"accelerations": (1.5,)}, "accelerations must be distinct normalised values"),
    ({"accelerations": (float("nan"),)}, "accelerations must be distinct normalised values"),
    ({"accelerations": (0.5, 0.5)}, "accelerations must be distinct normalised values"),
    ({"accelerations": (False,)}, "accelerations must be distinct normalised values"),
    ({"accelerations": ([0.5],)}, "accelerations must be distinct normalised values"),
    ({"accelerations": 0.5}, "accelerations must be a sequence"),
    ({"n_steps": 0}, r"n_steps must be an integer in \[1, 10000\]"),
    ({"n_steps": 10**20}, r"n_steps must be an integer in \[1, 10000\]"),  # failed only at rollout
    ({"road": "ROAD"}, "road must be a planner.road.Road"),
    ({"name": ""}, "name must be a non-empty string"),
])
def test_bad_settings_are_refused_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        LaneChangePrimitives(**kwargs)


def test_numpy_settings_are_accepted():
    lc = LaneChangePrimitives(shifts=np.array([-1, 0, 1]), accelerations=np.array([0.0], dtype=np.float32))
    assert lc.n_primitives == 3 and lc.name == "lane-change-3x1"


def test_it_tracks_the_lanes_of_its_own_road_and_is_refused_on_another():
    """On a 4 x 3.2 m road the set built for it keeps a lane on that road's centre lines; the default set
    (the paper's 5 x 3.7 m lanes) is refused there rather than steering toward lines of another road."""
    road = Road(n_lanes=4, lane_width=3.2)
    lc = LaneChangePrimitives(shifts=(0, 1), accelerations=(0.0,), road=road, n_steps=40)
    starts = np.repeat([[0.0, road.lane_center(1) + 0.8, 0.0, CRUISE_SPEED]], 2, axis=0)
    ends = lc.rollout(starts, np.array([0, 1]))[:, -1, 1]
    np.testing.assert_allclose(ends, [road.lane_center(1), road.lane_center(2)], atol=0.2)
    scenario = Scenario.from_seed(3, road=road)
    assert plan(scenario, LaneChangePrimitives(road=road)).success
    with pytest.raises(ValueError, match=r"'lane-change-5x2' steers by the lanes of Road\(n_lanes=5.*scenario's road "
                                         r"is Road\(n_lanes=4.*road=scenario.road"):
        plan(scenario, LaneChangePrimitives())
