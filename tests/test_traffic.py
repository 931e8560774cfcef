"""Traffic scenes of appendix B.3: statistics over many seeds, and their motion."""

import re

import numpy as np
import pytest

from planner import collision
from planner.road import ROAD
from planner.traffic import MAX_SLOTS, TrafficConfig, TrafficScene, generate_traffic

N_SCENES = 1000
SLOTS = np.arange(-200.0, 200.0, 25.0)  # 16 candidate slots per lane


def scenes():
    for seed in range(N_SCENES):
        lane = seed % ROAD.n_lanes
        yield lane, generate_traffic(seed, lane)


def by_lane(scene):
    lanes = ROAD.lane_index(scene.initial[:, 1])
    return [np.sort(scene.initial[lanes == k, 0]) for k in range(ROAD.n_lanes)]


def test_vehicles_sit_on_lane_centres_heading_0_at_21_mps():
    for _, scene in scenes():
        np.testing.assert_allclose(ROAD.lane_offset(scene.initial[:, 1]), 0.0, atol=1e-12)
        assert np.all(scene.initial[:, 2] == 0.0) and np.all(scene.initial[:, 3] == 21.0)


def test_spacing_is_a_multiple_of_25_m_and_offsets_are_in_1_25():
    offsets = []
    for _, scene in scenes():
        for x in by_lane(scene):
            if len(x) == 0:
                continue
            offset = (x - SLOTS[0]) % 25.0  # position within its slot
            np.testing.assert_allclose(offset, offset[0], atol=1e-9)
            gaps = np.diff(x) / 25.0
            np.testing.assert_allclose(gaps, np.round(gaps), atol=1e-9)
            assert np.all(gaps >= 1 - 1e-9)
            offsets.append(offset[0])
    offsets = np.array(offsets)
    assert offsets.min() >= 1.0 - 1e-9 and offsets.max() < 25.0
    # Uniform on [1, 25]: mean 13, and both ends are reached.
    assert offsets.mean() == pytest.approx(13.0, abs=0.3)
    assert offsets.min() < 1.2 and offsets.max() > 24.8


def test_each_lane_draws_its_own_offset():
    distinct = 0
    for seed in range(50):
        scene = generate_traffic(seed, 2)
        lanes = ROAD.lane_index(scene.initial[:, 1])
        offsets = {round(float(scene.initial[lanes == k, 0][0] % 25.0), 9) for k in range(5) if np.any(lanes == k)}
        distinct += len(offsets) > 1
    assert distinct >= 45


def test_fraction_of_occupied_slots_is_0_4():
    """Each slot holds a vehicle with p = 0.4; the ego lane's cleared slots are not counted."""
    occupied = candidates = 0
    for ego_lane, scene in scenes():
        for lane, x in enumerate(by_lane(scene)):
            if len(x) == 0:  # offset unknown; happens with p = 0.6**16 per lane
                continue
            dx = SLOTS + (x[0] - SLOTS[0]) % 25.0
            if lane == ego_lane:
                dx = dx[(dx <= -10.0) | (dx >= 25.0)]
            assert np.all(np.isin(np.round(x, 9), np.round(dx, 9)))
            occupied += len(x)
            candidates += len(dx)
    fraction = occupied / candidates
    assert fraction == pytest.approx(0.4, abs=0.01)  # 6 standard errors over ~80 000 slots


def test_nobody_overlaps_the_ego_at_start():
    for ego_lane, scene in scenes():
        ego = np.array([0.0, ROAD.lane_center(ego_lane), 0.0, 21.0])
        assert not collision.overlaps(ego, scene.initial).any()
        same_lane = ROAD.lane_index(scene.initial[:, 1]) == ego_lane
        dx = scene.initial[same_lane, 0]
        assert not np.any((dx > -10.0) & (dx < 25.0))


def test_ego_x_shifts_the_scene_and_the_seed_fixes_it():
    a, b = generate_traffic(7, 2), generate_traffic(7, 2, ego_x=100.0)
    np.testing.assert_allclose(b.initial[:, 0], a.initial[:, 0] + 100.0)
    np.testing.assert_array_equal(generate_traffic(7, 2).initial, a.initial)
    assert not np.array_equal(generate_traffic(8, 2).initial, a.initial)


def test_states_at_moves_every_vehicle_at_21_mps():
    scene = generate_traffic(3, 1)
    np.testing.assert_array_equal(scene.states_at(0), scene.initial)
    later = scene.states_at(10)  # 2 s
    np.testing.assert_allclose(later[:, 0], scene.initial[:, 0] + 42.0)
    np.testing.assert_array_equal(later[:, 1:], scene.initial[:, 1:])
    steps = np.array([[0, 1], [5, 50]])
    batch = scene.states_at(steps)
    assert batch.shape == (2, 2, scene.n_vehicles, 4)
    np.testing.assert_allclose(batch[1, 1, :, 0], scene.initial[:, 0] + 21.0 * 0.2 * 50)
    # A scene on its own clock steps by its own dt, not the vehicle model's period.
    slow_clock = TrafficScene(np.array([[10.0, ROAD.lane_center(1), 0.0, 20.0]]), dt=0.5)
    assert slow_clock.states_at(4)[0, 0] == pytest.approx(10.0 + 20.0 * 0.5 * 4)


def test_empty_scene():
    scene = TrafficScene.empty()
    assert scene.n_vehicles == 0 and scene.states_at(np.arange(3)).shape == (3, 0, 4)


def test_bad_states_raise_value_error():
    with pytest.raises(ValueError, match="traffic vehicle states.*NaN"):
        TrafficScene(np.array([[0.0, np.nan, 0.0, 21.0]]))
    with pytest.raises(ValueError, match="traffic vehicle states.*NaN or infinite"):
        TrafficScene(np.array([[np.inf, 1.85, 0.0, 21.0]]))
    with pytest.raises(ValueError, match="heading 0"):
        TrafficScene(np.array([[0.0, 1.85, 0.1, 21.0]]))
    with pytest.raises(ValueError, match=r"vehicle 1 has heading 21.0 \(column 2 of its state \(x, y, theta, v\)\)"):
        TrafficScene(np.array([[0.0, 1.85, 0.0, 21.0], [30.0, 1.85, 21.0, 0.0]]))  # speed and heading swapped
    with pytest.raises(ValueError, match=r"vehicle 1 is off the road: y=-30.0 outside \[0, 18.5\]"):
        TrafficScene(np.array([[0.0, 1.85, 0.0, 21.0], [50.0, -30.0, 0.0, 20.0]]))
    with pytest.raises(ValueError, match="vehicle 0 has speed -20.0"):
        TrafficScene(np.array([[0.0, 1.85, 0.0, -20.0]]))
    for lane in (5, -1, 2.5, True, np.array([2])):
        with pytest.raises(ValueError, match="ego_lane must be an integer lane"):
            generate_traffic(0, lane)
    np.testing.assert_array_equal(generate_traffic(0, np.array(2)).initial, generate_traffic(0, np.int64(2)).initial)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"slot_spacing": 0.0}, "slot_spacing"),
        ({"window": (10.0, -10.0)}, "window"),
        ({"p_occupied": 1.5}, "p_occupied"),
        ({"offset_range": (25.0, 1.0)}, "offset_range"),
        ({"offset_range": (-1e308, 1e308)}, "offset_range .* a finite width"),  # was numpy's OverflowError
        ({"speed": 50.0}, "speed"),
    ],
)
def test_bad_traffic_config_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        TrafficConfig(**kwargs)


@pytest.mark.parametrize("kwargs, count", [({"slot_spacing": 1e-9}, "4e+11"), ({"window": (-1e12, 1e12)}, "8e+10"),
                                           ({"window": (-1e308, 1e308)}, "inf")])
def test_too_many_slots_are_refused_at_construction_naming_the_bound(kwargs, count):
    """Was a MemoryError (or numpy's "Maximum allowed size exceeded") at the first scene drawn."""
    with pytest.raises(ValueError, match=rf"slot_spacing=.* over window=.* gives {re.escape(count)} slots per lane, "
                                         rf"more than MAX_SLOTS = {MAX_SLOTS}"):
        TrafficConfig(**kwargs)
    widest = TrafficConfig(slot_spacing=1.0, window=(0.0, float(MAX_SLOTS)))  # the bound itself is allowed
    assert widest.max_vehicles() == ROAD.n_lanes * MAX_SLOTS
    assert len(TrafficConfig(slot_spacing=1e300).slots()) == 1  # a huge spacing is one slot, not an error


@pytest.mark.parametrize("ego_x", [True, "5", np.nan, -np.inf])
def test_an_ego_x_that_is_not_a_finite_number_is_refused_by_name(ego_x):
    """True was x = 1 m; "5" a numpy UFuncTypeError; NaN and inf were refused as "traffic vehicle states"."""
    with pytest.raises(ValueError, match=f"^generate_traffic ego_x must be a finite number of metres, got {re.escape(repr(ego_x))}$"):
        generate_traffic(0, 2, ego_x=ego_x)
    assert generate_traffic(0, 2, ego_x=np.float32(5.0)).n_vehicles == generate_traffic(0, 2, ego_x=5).n_vehicles


def _lane_dx(scene, lane):
    return np.sort(scene.initial[ROAD.lane_index(scene.initial[:, 1]) == lane, 0])


@pytest.mark.parametrize("offset, removed", [(0.0, [0.0]), (15.0, [15.0])])
def test_start_lane_clearing_removes_the_open_interval_minus_10_to_25(offset, removed):
    # The start lane is cleared on the open interval (-10, 25) m (REFERENCE section 5). With every slot
    # occupied and one fixed offset, slots land exactly on -10 (offset 15) and 25 (offset 0) and stay.
    config = TrafficConfig(p_occupied=1.0, offset_range=(offset, offset))
    scene = generate_traffic(0, 2, config=config)
    slots = np.arange(-200.0, 200.0, 25.0) + offset
    for lane in range(ROAD.n_lanes):
        expected = np.setdiff1d(slots, removed) if lane == 2 else slots
        np.testing.assert_array_equal(_lane_dx(scene, lane), expected)


def test_max_vehicles_is_every_slot_of_every_lane():
    assert TrafficConfig().max_vehicles() == 5 * 16
    full = TrafficConfig(p_occupied=1.0, clear_behind=0.0, clear_ahead=0.0)
    assert generate_traffic(0, 2, config=full).n_vehicles == full.max_vehicles() == 80


def test_traffic_drives_at_the_configured_speed():
    scene = generate_traffic(0, 2, config=TrafficConfig(speed=15.0))
    assert scene.n_vehicles > 0 and np.all(scene.initial[:, 3] == 15.0)


def test_negative_headings_are_refused_too():
    with pytest.raises(ValueError, match="heading 0"):
        TrafficScene(np.array([[0.0, 1.85, -0.1, 21.0]]))


def test_a_road_or_config_of_the_wrong_type_is_refused_by_name():
    with pytest.raises(ValueError, match="generate_traffic config must be a planner.traffic.TrafficConfig, got a dict"):
        generate_traffic(0, 1, config={"p_occupied": 0.1})
    with pytest.raises(ValueError, match="generate_traffic road must be a planner.road.Road, got a int"):
        generate_traffic(0, 1, road=3)


@pytest.mark.parametrize("initial, message", [
    ([["a", 1.85, 0.0, 21.0]], "could not convert string to float"),
    (np.array([[0.0, 1.85, 0.0, 21.0 + 1.0j]]), "got dtype complex128"),  # the imaginary part was dropped, silently
    ([[0.0, 1.85, 0.0, 21.0], [5.0, 1.85]], "inhomogeneous"),
])
def test_vehicle_states_that_are_not_real_numbers_are_refused_by_name(initial, message):
    with pytest.raises(ValueError, match=f"traffic vehicle states must be an array of real numbers.*{message}"):
        TrafficScene(initial)
    assert TrafficScene([["10", "1.85", "0", "21"]]).initial[0, 3] == 21.0  # numbers as text, as a CSV gives them


@pytest.mark.parametrize("rng", ["x", -1, 2.5])
def test_a_bad_rng_is_refused_by_name(rng):
    with pytest.raises(ValueError, match="generate_traffic: rng must be a numpy Generator, integer seeds >= 0 or a SeedSequence"):
        generate_traffic(rng, 1)


@pytest.mark.parametrize("steps", [2.0, 0.5, np.array([0.0, 1.0]), True, np.nan])
def test_states_at_refuses_steps_that_are_not_integers(steps):
    with pytest.raises(ValueError, match=r"states_at needs integer time steps \(of dt = 0.2 s\), got dtype"):
        TrafficScene(np.array([[0.0, 1.85, 0.0, 21.0]])).states_at(steps)
