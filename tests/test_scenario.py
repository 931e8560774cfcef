"""Scenarios: validation, seeded generation, goal test at its boundaries, heuristic values."""

import numpy as np
import pytest

from planner import collision
from planner.road import ROAD, Road
from planner.scenario import GOAL_HEADING_TOL, GOAL_LATERAL_TOL, Scenario
from planner.traffic import TrafficConfig, TrafficScene

GOAL_Y = ROAD.lane_center(3)  # 12.95 m


def empty(goal_lane: int = 3, start_y: float = ROAD.lane_center(1)) -> Scenario:
    return Scenario(TrafficScene.empty(), np.array([0.0, start_y, 0.0, 21.0]), goal_lane)


@pytest.mark.parametrize(
    "start, goal_lane, message",
    [
        ([0.0, np.nan, 0.0, 21.0], 1, "NaN"),
        ([0.0, 5.0, 0.0], 1, "shape"),
        ([0.0, 5.0, 0.0, 21.0], 5, "goal_lane"),
        ([0.0, 5.0, 0.0, 21.0], -1, "goal_lane"),
        ([0.0, -0.1, 0.0, 21.0], 1, "off the road"),
        ([0.0, 18.6, 0.0, 21.0], 1, "off the road"),
    ],
)
def test_bad_scenarios_are_refused(start, goal_lane, message):
    with pytest.raises(ValueError, match=message):
        Scenario(TrafficScene.empty(), np.array(start), goal_lane)


def test_traffic_on_another_clock_is_refused():
    # The planner steps the ego by vehicle.DT and reads traffic at step * traffic.dt: they must agree.
    with pytest.raises(ValueError, match="time step 0.02 s is not the vehicle model's control period 0.2 s"):
        Scenario(TrafficScene(np.array([[50.0, 1.85, 0.0, 21.0]]), dt=0.02), np.array([0.0, 1.85, 0.0, 21.0]), 1)


def test_states_of_the_wrong_width_are_refused():
    scenario = Scenario(TrafficScene.empty(), np.array([0.0, 1.85, 0.0, 21.0]), 1)
    for test in (scenario.is_goal, scenario.heuristic):
        with pytest.raises(ValueError, match=r"shape \(\.\.\., 4\), got \(3,\)"):
            test(np.zeros(3))


def test_validated_arrays_are_not_shared_with_the_caller():
    start, cars = np.array([0.0, 1.85, 0.0, 21.0]), np.array([[30.0, 5.55, 0.0, 21.0]])
    scenario = Scenario(TrafficScene(cars), start, 2)
    start[0], cars[0, 2] = 5.0, 0.7  # the caller may still write its own arrays ...
    assert scenario.start[0] == 0.0 and scenario.traffic.initial[0, 2] == 0.0  # ... the scenario keeps its checked copy
    with pytest.raises(ValueError, match="read-only"):
        scenario.traffic.initial[0, 1] = np.nan


def _start_error(seed: int, **kwargs) -> str | None:
    """The message ``Scenario.from_seed`` refuses a start in collision with, or None."""
    try:
        Scenario.from_seed(seed, **kwargs)
    except ValueError as error:
        return str(error)
    return None


def test_start_in_collision_is_refused_naming_the_vehicle_and_the_likely_cause():
    with pytest.raises(ValueError, match=r"start \(x=0, y=1.85\) collides at time step 0 with the vehicle at "
                                         r"\(x=3, y=1.85\)$"):  # hand-placed traffic: no hint about generation
        Scenario.from_vehicles([[3.0, 1.85, 0.0, 21.0], [40.0, 1.85, 0.0, 21.0]], [0.0, 1.85, 0.0, 21.0], goal_lane=2)
    # The vehicle named is the one hit, not merely the nearest centre (2.35 m to the side, clear of it).
    with pytest.raises(ValueError, match=r"with the vehicle at \(x=4, y=5.55\)"):
        Scenario.from_vehicles([[4.0, 5.55, 0.0, 20.0], [0.0, 7.9, 0.0, 20.0]], [0.0, 5.55, 0.0, 20.0], 2)
    # At the edge of a footprint the compiled test and the plain one may round apart: still this message.
    with pytest.raises(ValueError, match=r"collides at time step 0 with the vehicle at \(x=-4.65967, y=5\)"):
        Scenario.from_vehicles([[-4.65966760570222, 5.0, 0.0, 20.0]], [0.0, 5.0, 0.4660620807840702, 20.0], 2)
    with pytest.raises(ValueError, match=r"this road's 2 m lanes are no wider than a footprint \(2.2 m inflated\)"):
        Scenario.from_vehicles([[0.0, 3.0, 0.0, 21.0]], [0.0, 1.0, 0.0, 21.0], goal_lane=2, road=Road(5, 2.0))
    exact = 2 * collision.HALF_WIDTH  # lanes exactly as wide as a footprint: neighbours still touch
    with pytest.raises(ValueError, match="lanes are no wider than a footprint"):
        Scenario.from_vehicles([[0.0, 1.5 * exact, 0.0, 21.0]], [0.0, 0.5 * exact, 0.0, 21.0], goal_lane=2,
                               road=Road(5, exact))
    one_sided = TrafficConfig(clear_behind=0.0, clear_ahead=25.0, p_occupied=1.0)  # too short behind only
    errors = [error for seed in range(100) if (error := _start_error(seed, traffic_config=one_sided))]
    assert errors and all("clears the start lane only for dx in (-0, 25) m" in error for error in errors)
    narrow = next(error for seed in range(50) if (error := _start_error(seed, road=Road(5, 2.0))))
    assert "lanes are no wider than a footprint" in narrow and "clears the start lane" not in narrow  # default clearing
    dense = TrafficConfig(clear_behind=0.0, clear_ahead=0.0, p_occupied=1.0)  # a vehicle on top of the start
    with pytest.raises(ValueError, match=r"clears the start lane only for dx in \(-0, 0\) m, and both bounds must "
                                         r"exceed a footprint's inflated length, 4.4 m"):
        Scenario.from_seed(0, traffic_config=dense)


def test_from_seed_is_deterministic_and_follows_the_task():
    lanes = []
    for seed in range(200):
        a, b = Scenario.from_seed(seed), Scenario.from_seed(seed)
        np.testing.assert_array_equal(a.traffic.initial, b.traffic.initial)
        assert (a.start_lane, a.goal_lane) == (b.start_lane, b.goal_lane)
        assert a.goal_lane != a.start_lane
        np.testing.assert_array_equal(a.start, [0.0, ROAD.lane_center(a.start_lane), 0.0, 21.0])
        lanes.append((a.start_lane, a.goal_lane))
    starts, goals = np.array(lanes).T
    # Every start lane and every goal lane turns up (200 draws of 5 lanes).
    assert set(starts) == set(goals) == set(range(5))
    assert not np.array_equal(Scenario.from_seed(0).traffic.initial, Scenario.from_seed(1).traffic.initial)


def test_from_seed_accepts_a_seed_sequence_like_tuple():
    a, b = Scenario.from_seed((7, 3)), Scenario.from_seed((7, 4))
    assert not np.array_equal(a.traffic.initial, b.traffic.initial)
    np.testing.assert_array_equal(a.traffic.initial, Scenario.from_seed((7, 3)).traffic.initial)


@pytest.mark.parametrize("seed", [-1, 1.5, "3", (7, -3)])
def test_from_seed_names_a_bad_seed(seed):
    with pytest.raises(ValueError, match=r"Scenario.from_seed: seed must be a numpy Generator, integer seeds >= 0 or a SeedSequence, got"):
        Scenario.from_seed(seed)


def test_goal_test_at_its_boundaries():
    scenario = empty(goal_lane=3)
    eps = 1e-9
    states = np.array(
        [
            [0.0, GOAL_Y, 0.0, 21.0],  # centre
            [0.0, GOAL_Y + GOAL_LATERAL_TOL, GOAL_HEADING_TOL, 21.0],  # both at the boundary: inclusive
            [0.0, GOAL_Y - GOAL_LATERAL_TOL, -GOAL_HEADING_TOL, 21.0],
            [0.0, GOAL_Y + GOAL_LATERAL_TOL + eps, 0.0, 21.0],  # just outside laterally
            [0.0, GOAL_Y - GOAL_LATERAL_TOL - eps, 0.0, 21.0],
            [0.0, GOAL_Y, GOAL_HEADING_TOL + eps, 21.0],  # just outside in heading
            [0.0, GOAL_Y, -GOAL_HEADING_TOL - eps, 21.0],
        ]
    )
    np.testing.assert_array_equal(scenario.is_goal(states), [True, True, True, False, False, False, False])
    # Batched over any leading shape.
    assert scenario.is_goal(states.reshape(7, 1, 4)).shape == (7, 1)


def test_heuristic_at_hand_computed_points():
    scenario = empty(goal_lane=3)
    states = np.array(
        [
            [0.0, GOAL_Y, 0.0, 21.0],
            [0.0, GOAL_Y - 1.5, 0.0, 21.0],  # 1.5 m / 0.5 m = 3
            [0.0, GOAL_Y, -0.2, 21.0],  # 0.2 rad / 0.05 rad = 4
            [5.0, GOAL_Y + 1.5, 0.2, 30.0],  # hypot(3, 4) = 5, x and speed ignored
            [0.0, GOAL_Y + 0.5, 0.05, 21.0],  # the goal boundary corner: sqrt(2)
        ]
    )
    np.testing.assert_allclose(scenario.heuristic(states), [0.0, 3.0, 4.0, 5.0, np.sqrt(2.0)])

def test_from_seed_starts_at_the_given_speed():
    scenario = Scenario.from_seed(0, speed=15.0)
    assert scenario.start[3] == 15.0
    assert Scenario.from_seed(0).start[3] == 21.0
    for bad in (True, "21", float("nan")):  # True started at 1 m/s, "21" passed as text, NaN was "scenario start"
        with pytest.raises(ValueError, match=f"^Scenario.from_seed speed must be a finite number of m/s, got {bad!r}$"):
            Scenario.from_seed(0, speed=bad)


@pytest.mark.parametrize("build, message", [
    (lambda: Scenario(np.zeros((0, 4)), np.array([0.0, 1.85, 0.0, 21.0]), 1), "Scenario.traffic must be a planner.traffic.TrafficScene, got a ndarray"),
    (lambda: Scenario.from_vehicles(np.zeros((0, 4)), [0.0, 1.85, 0.0, 21.0], 1, road=5), "TrafficScene.road must be a planner.road.Road, got a int"),
    (lambda: Scenario(TrafficScene.empty(), np.array([0.0, 1.85, 0.0, 21.0]), 1, road="wide"), "Scenario.road must be a planner.road.Road"),
    (lambda: Scenario.from_seed(0, {"p_occupied": 0.1}), r"traffic_config must be a planner.traffic.TrafficConfig, got a dict \(build one with TrafficConfig\(\*\*settings\)\)"),
    (lambda: Scenario.from_seed(0, road=(3, 3.5)), "from_seed road must be a planner.road.Road, got a tuple"),
])
def test_objects_of_the_wrong_type_are_refused_by_name(build, message):
    # Not an AttributeError from deep inside the validation ('int' object has no attribute 'off_road').
    with pytest.raises(ValueError, match=message):
        build()


def test_a_start_or_vehicles_that_are_not_real_numbers_are_refused_by_name():
    with pytest.raises(ValueError, match="scenario start must be an array of real numbers, got dtype complex128"):
        Scenario.from_vehicles(np.zeros((0, 4)), np.array([0.0, 1.85, 0.0, 21.0 + 2.0j]), 1)
    with pytest.raises(ValueError, match="scenario start must be an array of real numbers.*'fast'"):
        Scenario.from_vehicles(np.zeros((0, 4)), [0.0, 1.85, 0.0, "fast"], 1)
    with pytest.raises(ValueError, match="traffic vehicle states must be an array of real numbers"):
        Scenario.from_vehicles([[10.0, "lane 0", 0.0, 21.0]], [0.0, 1.85, 0.0, 21.0], 1)
    assert Scenario.from_vehicles([[30, 1.85, 0, 21]], [0, 1.85, 0, 21], 1).traffic.initial.dtype == np.float64


def test_a_batch_of_one_start_is_refused_with_the_shape_written_as_python_writes_it():
    with pytest.raises(ValueError, match=r"scenario start must have shape \(4,\), got \(1, 4\)"):
        Scenario.from_vehicles(np.zeros((0, 4)), [[0.0, 1.85, 0.0, 21.0]], 1)
