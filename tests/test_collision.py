"""The numpy separating-axis test against shapely, the ground truth."""

import numpy as np
import pytest
import shapely

from planner import collision, vehicle
from planner.traffic import TrafficScene, generate_traffic

CORNERS = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * [collision.HALF_LENGTH, collision.HALF_WIDTH]


def footprints(states: np.ndarray) -> np.ndarray:
    """Shapely polygons of the inflated footprints of ``(..., 4)`` states."""
    c, s = np.cos(states[..., 2]), np.sin(states[..., 2])
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (..., 2, 2)
    corners = np.einsum("...ij,kj->...ki", rot, CORNERS) + states[..., None, :2]
    return shapely.polygons(corners)


def shapely_overlaps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return shapely.intersects(footprints(a), footprints(b))


def random_states(rng, n, spread):
    return np.column_stack([rng.uniform(-spread, spread, (n, 2)), rng.uniform(-np.pi, np.pi, n), np.full(n, 21.0)])


def test_footprint_is_the_body_inflated_by_10_percent():
    assert (2 * collision.HALF_LENGTH, 2 * collision.HALF_WIDTH) == (pytest.approx(4.4), pytest.approx(2.2))
    assert shapely.area(footprints(np.zeros(4))) == pytest.approx(4.4 * 2.2)


@pytest.mark.parametrize("rotated", [False, True])
def test_agrees_with_shapely_on_random_pairs(rotated):
    rng = np.random.default_rng(1 + rotated)
    a, b = random_states(rng, 20_000, 4.0), random_states(rng, 20_000, 4.0)
    if not rotated:
        a[:, 2] = rng.choice([0.0, np.pi / 2, np.pi], len(a))
        b[:, 2] = 0.0
    truth = shapely_overlaps(a, b)
    assert 0.2 < truth.mean() < 0.8  # both outcomes well represented
    np.testing.assert_array_equal(collision.overlaps(a, b), truth)
    np.testing.assert_array_equal(collision.overlaps(b, a), truth)


def test_agrees_with_shapely_on_near_touching_pairs():
    """Find where shapely's answer flips along a random direction, then test 1e-6 either side."""
    rng = np.random.default_rng(3)
    n = 2_000
    a = random_states(rng, n, 0.0)
    b = random_states(rng, n, 0.0)
    direction = rng.normal(size=(n, 2))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    low, high = np.zeros(n), np.full(n, collision.REACH + 0.1)  # overlapping at low, apart at high
    for _ in range(50):
        mid = 0.5 * (low + high)
        b[:, :2] = a[:, :2] + mid[:, None] * direction
        hit = shapely_overlaps(a, b)
        low, high = np.where(hit, mid, low), np.where(hit, high, mid)
    for scale, expected in ((1 - 1e-6, True), (1 + 1e-6, False)):
        b[:, :2] = a[:, :2] + (scale * low)[:, None] * direction
        np.testing.assert_array_equal(shapely_overlaps(a, b), expected)
        np.testing.assert_array_equal(collision.overlaps(a, b), expected)


def test_touching_edges_count_as_overlap():
    a = np.zeros(4)
    b = np.array([4.4, 0.0, 0.0, 0.0])  # bumper to bumper, exactly
    assert collision.overlaps(a, b) and shapely_overlaps(a, b)
    b[0] += 1e-9
    assert not collision.overlaps(a, b)


@pytest.mark.parametrize("offset", [(4.4, 0.0), (0.0, 2.2), (-4.4, 2.2)], ids=["bumper", "side", "corner"])
def test_the_compiled_traffic_test_counts_touching_edges_as_overlap_too(offset):
    # path_collides and egos_collide share the straight-traffic test: at the exact touching distance
    # they answer as overlaps and shapely do (closed rectangles), and 1e-9 m further apart they do not.
    ego = np.zeros(4)
    for gap, expected in ((0.0, True), (1e-9, False)):
        car = np.array([offset[0] + np.sign(offset[0]) * gap, offset[1] + np.sign(offset[1]) * gap, 0.0, 0.0])
        assert collision.overlaps(ego, car) == expected and shapely_overlaps(ego, car) == expected
        assert collision.path_collides(ego[None, None], 0, TrafficScene(car[None]))[0] == expected
        assert collision.egos_collide(ego[None], [0.0], car[None, None], [1])[0] == expected


def test_broadcasts_candidates_by_steps_by_vehicles():
    rng = np.random.default_rng(4)
    ego = random_states(rng, 3 * 5, 6.0).reshape(3, 5, 4)
    others = random_states(rng, 7, 6.0)
    hit = collision.overlaps(ego[:, :, None, :], others)
    assert hit.shape == (3, 5, 7)
    truth = shapely_overlaps(np.broadcast_to(ego[:, :, None, :], (3, 5, 7, 4)), np.broadcast_to(others, (3, 5, 7, 4)))
    np.testing.assert_array_equal(hit, truth)


def brute_force_path_collides(paths, start_step, scene):
    out = np.zeros(len(paths), dtype=bool)
    steps = np.broadcast_to(start_step, len(paths))
    for c, path in enumerate(paths):
        for j, state in enumerate(path):
            traffic = scene.states_at(steps[c] + j)
            out[c] |= shapely_overlaps(np.broadcast_to(state, traffic.shape), traffic).any()
    return out


@pytest.mark.parametrize("same_speed", [True, False])
def test_path_collides_agrees_with_shapely(same_speed):
    rng = np.random.default_rng(5 + same_speed)
    scene = generate_traffic(rng, 2)
    if not same_speed:
        initial = scene.initial.copy()
        initial[:, 3] = rng.uniform(15, 27, len(initial))
        scene = TrafficScene(initial)
    n = 300
    starts = np.column_stack([rng.uniform(-60, 60, n), rng.uniform(1, 17.5, n), rng.normal(0, 0.1, n), rng.uniform(15, 27, n)])
    paths = vehicle.rollout(starts, rng.uniform(-1, 1, (n, 10, 2)))
    start_step = rng.integers(0, 20, n)
    got = collision.path_collides(paths, start_step, scene)
    truth = brute_force_path_collides(paths, start_step, scene)
    assert 0.1 < truth.mean() < 0.9
    np.testing.assert_array_equal(got, truth)
    # A scalar start step applies to every path.
    np.testing.assert_array_equal(collision.path_collides(paths, 3, scene), brute_force_path_collides(paths, 3, scene))


def test_path_collides_with_no_traffic_or_far_traffic_is_false():
    paths = vehicle.rollout(np.array([[0.0, 9.25, 0.0, 21.0]]), np.zeros((1, 10, 2)))
    assert not collision.path_collides(paths, 0, TrafficScene.empty())[0]
    far = TrafficScene(np.array([[500.0, 9.25, 0.0, 21.0]]))
    assert not collision.path_collides(paths, 0, far)[0]
    # A car 20 m ahead at 10 m/s: the 15.6 m gap closes at 11 m/s, within the 2 s path.
    assert collision.path_collides(paths, 0, TrafficScene(np.array([[20.0, 9.25, 0.0, 10.0]])))[0]
    # 30 m ahead the 25.6 m gap does not close in 2 s.
    assert not collision.path_collides(paths, 0, TrafficScene(np.array([[30.0, 9.25, 0.0, 10.0]])))[0]


def test_traffic_test_matches_general_test_pair_by_pair():
    # path_collides, egos_collide and the scenario check share the straight-traffic specialisation.
    rng = np.random.default_rng(7)
    n = 3000
    b = np.zeros((n, 4))
    b[:, :2] = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(4, 14, n)])
    a = np.column_stack([b[:, 0] + rng.uniform(-6, 6, n), b[:, 1] + rng.uniform(-4, 4, n),
                         rng.uniform(-np.pi, np.pi, n), np.zeros(n)])
    expected = collision.overlaps(a, b)
    assert 0.2 < expected.mean() < 0.8  # both outcomes well represented
    got = [collision.path_collides(a[i, None, None], 0, TrafficScene(b[i, None]))[0] for i in range(n)]
    np.testing.assert_array_equal(got, expected)
    # The environments' form: one ego per padded traffic row, at its own time (speed 0 here).
    padded = np.concatenate([b[:, None], np.full((n, 1, 4), 1e6)], axis=1)  # a far row past the count
    np.testing.assert_array_equal(collision.egos_collide(a, rng.uniform(0, 9, n), padded, np.ones(n, dtype=int)), expected)


def test_egos_collide_moves_traffic_and_refuses_bad_counts():
    ego = np.array([[30.0, 9.25, 0.0, 21.0]])
    car = np.array([[[20.0, 9.25, 0.0, 5.0]]])  # 10 m behind at 5 m/s: level with the ego after 2 s
    assert not collision.egos_collide(ego, [0.0], car, [1])[0]
    assert collision.egos_collide(ego, [2.0], car, [1])[0]
    assert not collision.egos_collide(ego, [2.0], car, [0])[0]  # not counted: padding
    with pytest.raises(ValueError, match=r"vehicle counts must be in \[0, 1\], got \[2\]"):
        collision.egos_collide(ego, [2.0], car, [2])
    with pytest.raises(ValueError, match="one time, traffic row and count per ego"):
        collision.egos_collide(ego, [2.0, 1.0], car, [1])


def test_non_finite_states_count_as_hits_and_fractional_steps_are_refused():
    scene = TrafficScene(np.array([[20.0, 9.25, 0.0, 21.0]]))
    paths = vehicle.rollout(np.zeros((2, 4)) + [0.0, 1.85, 0.0, 21.0], np.zeros((2, 10, 2)))
    assert not collision.path_collides(paths, 0, scene).any()  # lane 0, the car is in lane 2
    paths[1, 4, 1] = np.nan
    np.testing.assert_array_equal(collision.path_collides(paths, 0, scene), [False, True])
    assert collision.overlaps(paths[1, 4], scene.initial[0])  # as the general test answers
    with pytest.raises(ValueError, match="start_step must be integer"):
        collision.path_collides(paths, 0.9, scene)
    ego, car = np.array([[30.0, 9.25, 0.0, 21.0]]), np.array([[[30.0, 9.25, 0.0, 21.0]]])
    with pytest.raises(ValueError, match="ego times.*NaN"):
        collision.egos_collide(ego, [np.nan], car, [1])
    with pytest.raises(ValueError, match="vehicle counts must be integers"):
        collision.egos_collide(ego, [0.0], car, [0.9])
    # Empty batches given as lists are still batches
    assert collision.path_collides(np.zeros((0, 11, 4)), [], scene).shape == (0,)
    assert collision.egos_collide(np.zeros((0, 4)), [], np.zeros((0, 1, 4)), []).shape == (0,)


def test_path_collides_refuses_a_start_step_per_wrong_number_of_paths():
    paths = vehicle.rollout(np.zeros((3, 4)) + [0.0, 9.25, 0.0, 21.0], np.zeros((3, 10, 2)))
    with pytest.raises(ValueError, match="one per path"):
        collision.path_collides(paths, np.array([0, 1]), TrafficScene(np.array([[20.0, 9.25, 0.0, 21.0]])))


def test_bad_shapes_are_refused_by_name():
    scene = TrafficScene(np.array([[20.0, 9.25, 0.0, 21.0]]))
    with pytest.raises(ValueError, match=r"paths must have shape \(C, T \+ 1, 4\), got \(5, 4\)"):
        collision.path_collides(np.zeros((5, 4)), 0, scene)
    with pytest.raises(ValueError, match="overlaps needs vehicle states"):
        collision.overlaps(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match=r"traffic must have shape \(E, N, 4\)"):
        collision.egos_collide(np.zeros((2, 4)), [0.0, 0.0], np.zeros((2, 4)), [1, 1])
