"""Property-based tests (hypothesis) of the planner's contracts, on inputs drawn at random.

Each property is one a docstring states or a caller relies on, checked over drawn inputs rather
than at hand-picked points: the bicycle model against a fine numerical integration, the collision
tests against exact polygons (outside a band at touching distance), lane geometry against the road's
edges and a body's corners, and plans against independent checks of their paths and trees. Every
test is derandomized: each run draws the same examples (with one hypothesis version; another draws others).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cache
from unittest import mock

import numpy as np
import shapely
from hypothesis import assume, given, settings, strategies as st

from baselines.lane_change import LaneChangePrimitives
from baselines.mindisp import load_min_dispersion
from planner import collision, search, vehicle
from planner.primitives import OpenLoopPrimitives, PrimitiveSet
from planner.pursuit import LOOKAHEAD_TIME, MIN_LOOKAHEAD, pure_pursuit_steer
from planner.road import CRUISE_SPEED, ROAD, Road
from planner.scenario import GOAL_HEADING_TOL, GOAL_LATERAL_TOL, Scenario
from planner.search import EXPANSIONS, FAILURE_REASONS, PlanConfig, PlanResult, plan
from planner.traffic import TrafficConfig, TrafficScene, generate_traffic

PROPERTY = settings()  #: the suite's profile (tests/conftest.py): fixed examples, no deadline
SEARCH = settings(max_examples=150)  #: each example plans up to three times
GEOMETRY = settings(max_examples=300)  #: a separating axis missed shows in a few % of contacts
BAND = 1e-7  #: m: footprints within this of touching may be answered either way (rounding)
TOL = 1e-9  #: absolute tolerance for quantities computed two ways, in m, rad or m/s


def reals(low: float, high: float) -> st.SearchStrategy[float]:
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


#: headings, with the axis-aligned ones (parallel edges, the touching cases) drawn often
headings = st.one_of(st.sampled_from([0.0, math.pi / 2, -math.pi / 2, math.pi, -math.pi]), reals(-math.pi, math.pi))
speeds = reals(vehicle.MIN_SPEED, vehicle.MAX_SPEED)
#: speeds, with ones within a period's speed change of a clamp (reached part-way through a step) drawn often
start_speeds = st.one_of(speeds, reals(vehicle.MIN_SPEED, vehicle.MIN_SPEED + 1.0), reals(vehicle.MAX_SPEED - 1.0, vehicle.MAX_SPEED))
actions = st.tuples(reals(-1.5, 1.5), reals(-1.5, 1.5))  # beyond [-1, 1] the actuators saturate
periods = reals(0.01, 1.0)
roads = st.builds(Road, n_lanes=st.integers(1, 30), lane_width=reals(0.5, 20.0))


HALF = np.array([collision.HALF_LENGTH, collision.HALF_WIDTH])  #: of the inflated footprint, m
CORNERS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])  #: of a rectangle, in units of its half-sides
NORMALS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])  #: outward, of a rectangle's four sides


def rotation(angle: float) -> np.ndarray:
    return np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])


@st.composite
def states(draw: st.DrawFn, x: tuple[float, float] = (-500.0, 500.0), y: tuple[float, float] = (-5.0, 25.0)) -> np.ndarray:
    """One ``(4,)`` vehicle state with a speed the model can hold."""
    return np.array([draw(reals(*x)), draw(reals(*y)), draw(headings), draw(start_speeds)])


def footprints(states: np.ndarray, grow: float = 0.0) -> np.ndarray:
    """Shapely polygons of the inflated footprints of ``(..., 4)`` states, each side moved out by ``grow`` m
    (in, where negative): the exact geometry the collision tests are judged by."""
    c, s = np.cos(states[..., 2]), np.sin(states[..., 2])
    rotations = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    return shapely.polygons(np.einsum("...ij,kj->...ki", rotations, CORNERS * (HALF + grow)) + states[..., None, :2])


def assert_judged(hit: bool, a: np.ndarray, b: np.ndarray) -> None:
    """Assert a collision answer for footprints at states ``a`` and ``b`` wherever exact geometry settles it:
    an overlap where the footprints shrunk by ``BAND`` still intersect, none where those grown by it do not."""
    if shapely.intersects(footprints(a, -BAND), footprints(b, -BAND)):
        assert hit, (a, b)
    elif not shapely.intersects(footprints(a, BAND), footprints(b, BAND)):
        assert not hit, (a, b)


def moved(states: np.ndarray, angle: float, shift: np.ndarray, mirror: bool = False) -> np.ndarray:
    """``(..., 4)`` states under a rigid motion of the plane: a reflection in the x axis (if ``mirror``), then a
    rotation by ``angle`` about the origin and a translation by ``shift``."""
    flip = -1.0 if mirror else 1.0
    c, s = math.cos(angle), math.sin(angle)
    x, y = states[..., 0], flip * states[..., 1]
    out = np.array(states, dtype=float)
    out[..., 0], out[..., 1] = c * x - s * y + shift[0], s * x + c * y + shift[1]
    out[..., 2] = angle + flip * states[..., 2]
    return out


# --- the vehicle model ---------------------------------------------------------------------------------------


def integrated_step(state: np.ndarray, action: tuple[float, float], dt: float, n: int = 4000) -> np.ndarray:
    """One period of the bicycle model by the trapezoidal rule on ``n`` intervals, from its definition: the speed
    ramps at ``MAX_ACCEL * u[0]``, clamped to ``[MIN_SPEED, MAX_SPEED]``, and the heading turns by
    ``tan(MAX_STEER * u[1]) / WHEELBASE`` per metre driven."""
    u = np.clip(action, -1.0, 1.0)
    t = np.linspace(0.0, dt, n + 1)
    v = np.clip(state[3] + vehicle.MAX_ACCEL * u[0] * t, vehicle.MIN_SPEED, vehicle.MAX_SPEED)
    def cumulative(f: np.ndarray) -> np.ndarray:  # the trapezoidal integral of f over t, at each t
        return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])

    theta = state[2] + np.tan(vehicle.MAX_STEER * u[1]) / vehicle.WHEELBASE * cumulative(v)
    return np.array([state[0] + cumulative(v * np.cos(theta))[-1], state[1] + cumulative(v * np.sin(theta))[-1],
                     theta[-1], v[-1]])


@PROPERTY
@given(states(), actions, periods)
def test_a_step_is_the_bicycle_models_motion_integrated_over_the_period(state, action, dt):
    """The module's claim: integration is exact for inputs held over a period, a clamp reached part-way
    included. A numerical integral of the model's equations agrees to its own error (~1e-7 m)."""
    got = vehicle.step(state[None], np.array([action]), dt)[0]
    expected = integrated_step(state, action, dt)
    np.testing.assert_allclose(got[:2] - state[:2], expected[:2] - state[:2], rtol=0, atol=1e-6)
    np.testing.assert_allclose(got[2:], expected[2:], rtol=0, atol=TOL)


@st.composite
def rollout_inputs(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, float]:
    """``(B, 4)`` start states, ``(B, T, 2)`` controls and a period."""
    n_rows, n_steps = draw(st.integers(1, 4)), draw(st.integers(1, 12))
    starts = np.array([draw(states()) for _ in range(n_rows)])
    controls = np.array(draw(st.lists(actions, min_size=n_rows * n_steps, max_size=n_rows * n_steps)))
    return starts, controls.reshape(n_rows, n_steps, vehicle.ACTION_DIM), draw(periods)


@PROPERTY
@given(rollout_inputs(), st.data())
def test_a_rollout_is_its_steps_composed_and_splits_at_any_step(inputs, data):
    """``rollout`` is ``step`` applied T times up to rounding, whether its rows stay clear of the speed clamps
    (the cumulative-sum path) or some reach them; and rolling out the first k controls, then the rest from
    where they ended, gives the same path (the planner chains primitives so)."""
    starts, controls, dt = inputs
    paths = vehicle.rollout(starts, controls, dt)
    stepped = [starts]
    for t in range(controls.shape[1]):
        stepped.append(vehicle.step(stepped[-1], controls[:, t], dt))
    np.testing.assert_allclose(paths, np.stack(stepped, axis=1), rtol=0, atol=TOL)
    k = data.draw(st.integers(0, controls.shape[1]), label="split")
    head = vehicle.rollout(starts, controls[:, :k], dt)
    tail = vehicle.rollout(head[:, -1], controls[:, k:], dt)
    np.testing.assert_allclose(np.concatenate([head, tail[:, 1:]], axis=1), paths, rtol=0, atol=TOL)


@PROPERTY
@given(states(), actions, periods)
def test_a_step_keeps_the_speed_in_bounds_and_moves_at_most_its_speed_times_the_period(state, action, dt):
    """From a speed the model can hold, every output is finite; the speed stays in ``[MIN_SPEED, MAX_SPEED]``
    and moves the way the acceleration points; the car moves at most ``max(v0, v1) * dt`` (so at most
    ``MAX_SPEED * DT`` = 8 m a period, which the collision module's argument for testing only at time steps
    rests on) and turns at most the full-steering curvature times that distance."""
    out = vehicle.step(state[None], np.array([action]), dt)[0]
    assert np.isfinite(out).all()
    v0, v1 = state[3], out[3]
    assert vehicle.MIN_SPEED <= v1 <= vehicle.MAX_SPEED
    accel = float(np.clip(action[0], -1.0, 1.0))
    assert (v1 >= v0) if accel > 0 else (v1 <= v0) if accel < 0 else (v1 == v0)
    reach = max(v0, v1) * dt
    assert math.hypot(out[0] - state[0], out[1] - state[1]) <= reach + TOL
    assert abs(out[2] - state[2]) <= math.tan(vehicle.MAX_STEER) / vehicle.WHEELBASE * reach + TOL


@PROPERTY
@given(states(), actions, periods, reals(-math.pi, math.pi), st.tuples(reals(-100, 100), reals(-100, 100)), st.booleans())
def test_a_step_commutes_with_rigid_motions_of_the_plane(state, action, dt, angle, shift, mirror):
    """The model has no preferred place or direction: moving the start state by a rotation and a translation
    moves the end state the same way, and a reflection does too with the steering flipped (``skills.mirror``
    relies on the mirror image of a manoeuvre being a manoeuvre)."""
    shift = np.array(shift)
    steered = (action[0], -action[1] if mirror else action[1])
    got = vehicle.step(moved(state, angle, shift, mirror)[None], np.array([steered]), dt)[0]
    expected = moved(vehicle.step(state[None], np.array([action]), dt)[0], angle, shift, mirror)
    np.testing.assert_allclose(got, expected, rtol=0, atol=TOL)


# --- the road ------------------------------------------------------------------------------------------------


@PROPERTY
@given(roads, st.lists(st.floats(allow_nan=False), min_size=1, max_size=20))
def test_lane_index_inverts_lane_center_and_is_monotone_and_bounded(road, ys):
    """Each lane's centre line lies in that lane; lane numbers never fall as ``y`` rises and always name a
    lane, however far off the road ``y`` is (+-inf included); NaN reads as lane 0, as documented."""
    lanes = np.arange(road.n_lanes)
    np.testing.assert_array_equal(road.lane_index(road.lane_center(lanes)), lanes)
    index = road.lane_index(np.sort(ys))
    assert (np.diff(index) >= 0).all() and index.min() >= 0 and index.max() < road.n_lanes
    assert road.lane_index(np.nan) == 0


@PROPERTY
@given(roads, st.integers(0, 30), reals(-1.0, 1.0))
def test_a_position_is_on_the_road_exactly_when_its_lane_holds_it(road, line, fraction):
    """The road's edges are its outer lanes' outer lines: ``y`` (here near a lane line or a road edge, or
    beyond one) is on the road exactly when it lies within half a lane width of its lane's centre line;
    off the road, its lane is the edge lane on its side. Within rounding of a line either answer goes."""
    y = (min(line, road.n_lanes) + fraction) * road.lane_width
    lane, offset = road.lane_index(y), abs(road.lane_offset(y))
    assume(abs(offset - 0.5 * road.lane_width) > TOL * (1.0 + abs(y)))
    assert bool(road.off_road(y)) == (offset > 0.5 * road.lane_width)
    if road.off_road(y):
        assert lane == (0 if y < 0 else road.n_lanes - 1)


@PROPERTY
@given(st.builds(Road, n_lanes=st.integers(1, 8), lane_width=reals(2.5, 6.0)), reals(0.0, 1.0), headings)
def test_line_distances_are_the_gaps_from_the_body_corners_to_the_lane_lines(road, fraction, heading):
    """``line_distances`` against the body's corners: the left distance is from the highest corner of the
    4 x 2 m body to its lane's left line, the right one from the lowest corner to the right line."""
    y = fraction * road.width
    body = CORNERS * [0.5 * vehicle.LENGTH, 0.5 * vehicle.WIDTH]  # not inflated
    corner_y = y + body[:, 0] * math.sin(heading) + body[:, 1] * math.cos(heading)
    lane = int(road.lane_index(y))
    left, right = road.line_distances(y, heading)
    assert abs(left - ((lane + 1) * road.lane_width - corner_y.max())) <= TOL
    assert abs(right - (corner_y.min() - lane * road.lane_width)) <= TOL


# --- collision -----------------------------------------------------------------------------------------------


@st.composite
def contacts(draw: st.DrawFn, corner_heading: float, side_heading: float) -> tuple[np.ndarray, np.ndarray]:
    """Footprints with the corner of the first that points into a side of the second (at the origin) ``gap``
    m outside it (inside, where negative), anywhere along it: they overlap where ``gap <= 0``. Near 0 the
    collision tests may round apart, and just above it the corner can be clear of the side while the
    footprints' projections on the axes of the one holding the corner still overlap."""
    side, along, gap = draw(st.integers(0, 3)), draw(reals(-1.0, 1.0)), draw(reals(-0.5, 0.5))
    normal = NORMALS[side]
    on_side = normal * (HALF + gap) + np.array([-normal[1], normal[0]]) * along * HALF  # in the second's frame
    corners = (rotation(corner_heading) @ (CORNERS * HALF).T).T
    into = corners[np.argmin(corners @ (rotation(side_heading) @ normal))]
    centre = rotation(side_heading) @ on_side - into
    return np.array([*centre, corner_heading, 0.0]), np.array([0.0, 0.0, side_heading, 0.0])


@st.composite
def nearby_pairs(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """Two poses in contact (``contacts``) or at most 6 m apart on each axis, moved anywhere."""
    if draw(st.booleans()):
        a, b = draw(contacts(draw(headings), draw(headings)))
    else:
        a = np.array([0.0, 0.0, draw(headings), 0.0])
        b = np.array([draw(reals(-6.0, 6.0)), draw(reals(-6.0, 6.0)), draw(headings), 0.0])
    shift = np.array([draw(reals(-100.0, 100.0)), draw(reals(-100.0, 100.0)), 0.0, 0.0])
    return a + shift, b + shift


@GEOMETRY
@given(nearby_pairs(), reals(-math.pi, math.pi), st.tuples(reals(-100, 100), reals(-100, 100)))
def test_overlaps_agrees_with_exact_polygons_is_symmetric_and_ignores_a_common_rigid_motion(pair, angle, shift):
    """``overlaps`` answers as shapely's intersection of the inflated rectangles does, outside a 1e-7 m band
    at touching distance; exactly the same with the vehicles swapped; and, outside the band, the same for
    the pair moved together (only their relative pose matters)."""
    a, b = pair
    hit = bool(collision.overlaps(a, b))
    assert bool(collision.overlaps(b, a)) == hit
    assert_judged(hit, a, b)
    assert_judged(bool(collision.overlaps(moved(a, angle, np.array(shift)), moved(b, angle, np.array(shift)))), a, b)


@st.composite
def egos_beside_a_vehicle(draw: st.DrawFn) -> np.ndarray:
    """An ego's pose relative to a heading-0 vehicle: in contact (either's corner at the other's side) or
    up to ``REACH`` apart."""
    heading = draw(headings)
    kind = draw(st.sampled_from(["ego corner", "vehicle corner", "apart"]))
    if kind == "ego corner":
        return draw(contacts(heading, 0.0))[0]
    if kind == "vehicle corner":
        vehicle_there, ego = draw(contacts(0.0, heading))
        return ego - vehicle_there
    direction, distance = draw(headings), draw(reals(0.0, collision.REACH))
    return np.array([distance * math.cos(direction), distance * math.sin(direction), heading, 0.0])


@GEOMETRY
@given(egos_beside_a_vehicle(), reals(0.0, ROAD.width), speeds, reals(-200.0, 200.0), st.integers(0, 60))
def test_the_compiled_traffic_test_agrees_with_exact_polygons_at_the_traffics_time(relative, traffic_y, speed, x0, step):
    """``path_collides`` and ``egos_collide`` (the compiled test against straight-driving traffic) answer as
    shapely does for an ego beside where a vehicle is at ``step``, outside the touching band, and as each
    other; rows past an ego's vehicle count are not read."""
    scene = TrafficScene(np.array([[x0, traffic_y, 0.0, speed]]))
    there = scene.states_at(step)[0]
    ego = relative + there * [1.0, 1.0, 0.0, 0.0]
    hit = bool(collision.path_collides(ego[None, None], step, scene)[0])
    assert_judged(hit, ego, there)
    padded = np.stack([scene.initial[0], ego])[None]  # the second row sits on the ego, but is padding
    assert bool(collision.egos_collide(ego[None], [step * scene.dt], padded, [1])[0]) == hit


@st.composite
def batches_of_paths(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, TrafficScene]:
    """``(C, T + 1, 4)`` paths of arbitrary states among generated traffic, a start step per path, the scene."""
    scene = generate_traffic(draw(st.integers(0, 1000)), draw(st.integers(0, 4)))
    n_paths, n_states = draw(st.integers(1, 4)), draw(st.integers(1, 6))
    paths = np.array([draw(states(x=(-60.0, 60.0), y=(0.0, ROAD.width))) for _ in range(n_paths * n_states)])
    start_steps = np.array(draw(st.lists(st.integers(0, 30), min_size=n_paths, max_size=n_paths)))
    return paths.reshape(n_paths, n_states, vehicle.STATE_DIM), start_steps, scene


@PROPERTY
@given(batches_of_paths())
def test_a_path_collides_when_one_of_its_states_does_at_its_own_time_step(batch):
    """``path_collides`` (which stops at a path's first hit) is, path by path, the any() of its states tested
    one at a time at step ``start_step[c] + j``: no other path's states and no other time is read; a scalar
    start step applies to every path."""
    paths, start_steps, scene = batch
    one_by_one = [any(collision.path_collides(state[None, None], int(first + j), scene)[0] for j, state in enumerate(path))
                  for path, first in zip(paths, start_steps)]
    np.testing.assert_array_equal(collision.path_collides(paths, start_steps, scene), one_by_one)
    np.testing.assert_array_equal(collision.path_collides(paths, int(start_steps[0]), scene),
                                  collision.path_collides(paths, np.full(len(paths), start_steps[0]), scene))


@PROPERTY
@given(reals(3.0, 15.0), start_speeds, st.lists(reals(-1.0, 1.0), min_size=1, max_size=20), speeds, reals(-2.1, 2.1),
       st.data())
def test_no_vehicle_passes_through_another_along_the_road_between_time_steps(y, v0, accels, traffic_speed, dy, data):
    """The collision module's argument for testing only at time steps: along the road two vehicles close at
    most 8 m a step, less than the 8.8 m over which aligned footprints overlap. So an ego driving straight
    (any speed profile) collides with a vehicle of its lane (any speed) that it passes between two steps,
    even mid-way between them, where both steps find the two farthest apart."""
    path = vehicle.rollout(np.array([[0.0, y, 0.0, v0]]), np.array([[[a, 0.0] for a in accels]]))
    relative = path[0, :, 0] - traffic_speed * vehicle.DT * np.arange(len(accels) + 1)  # less the vehicle's travel
    j = data.draw(st.integers(0, len(accels) - 1), label="passed after step")
    scene = TrafficScene(np.array([[0.5 * (relative[j] + relative[j + 1]), y + dy, 0.0, traffic_speed]]))
    assert collision.path_collides(path, 0, scene)[0]


# --- traffic, pursuit and the goal ---------------------------------------------------------------------------


@st.composite
def traffic_cases(draw: st.DrawFn) -> tuple[Road, TrafficConfig, int, float, int]:
    """A road, a traffic config, an ego lane, an ego x and a seed."""
    road = draw(st.builds(Road, n_lanes=st.integers(1, 7), lane_width=reals(2.5, 5.0)))
    low = draw(reals(-300.0, 0.0))
    offset = draw(reals(0.0, 30.0))
    config = TrafficConfig(slot_spacing=draw(reals(5.0, 60.0)), window=(low, low + draw(reals(1.0, 600.0))),
                           p_occupied=draw(reals(0.0, 1.0)), offset_range=(offset, offset + draw(reals(0.0, 30.0))),
                           speed=draw(speeds), clear_behind=draw(reals(0.0, 30.0)), clear_ahead=draw(reals(0.0, 40.0)))
    return road, config, draw(st.integers(0, road.n_lanes - 1)), draw(reals(-1e3, 1e3)), draw(st.integers(0, 2**32))


@PROPERTY
@given(traffic_cases())
def test_generated_traffic_keeps_to_lane_centres_its_slots_and_the_cleared_start(case):
    """For any road and config: vehicles sit on lane centres, heading 0 at the config's speed, within the
    window shifted by an offset, at most one per slot of a lane; none of the ego's lane is in the cleared
    interval, so none touches the ego when that interval and the lanes are wider than a footprint; and
    the seed fixes the scene."""
    road, config, ego_lane, ego_x, seed = case
    scene = generate_traffic(seed, ego_lane, ego_x, config, road)
    np.testing.assert_array_equal(generate_traffic(seed, ego_lane, ego_x, config, road).initial, scene.initial)
    x, y = scene.initial[:, 0], scene.initial[:, 1]
    lanes = road.lane_index(y)
    np.testing.assert_array_equal(y, road.lane_center(lanes))
    assert (scene.initial[:, 2] == 0.0).all() and (scene.initial[:, 3] == config.speed).all()
    assert scene.n_vehicles <= config.max_vehicles(road)
    assert np.bincount(lanes, minlength=road.n_lanes).max(initial=0) <= len(config.slots())
    slack = TOL * (1.0 + abs(ego_x))
    dx = x - ego_x
    assert (dx >= config.window[0] + config.offset_range[0] - slack).all()
    assert (dx < config.window[1] + config.offset_range[1] + slack).all()
    ahead = dx[lanes == ego_lane]
    assert not ((ahead > -config.clear_behind + slack) & (ahead < config.clear_ahead - slack)).any()
    wide = road.lane_width > 2 * collision.HALF_WIDTH
    if wide and min(config.clear_behind, config.clear_ahead) > 2 * collision.HALF_LENGTH:
        ego = np.array([ego_x, road.lane_center(ego_lane), 0.0, config.speed])
        assert not collision.overlaps(ego, scene.initial).any()


@PROPERTY
@given(reals(-5.0, 25.0), reals(-math.pi / 2, math.pi / 2), speeds, reals(-5.0, 25.0))
def test_pure_pursuit_steering_is_bounded_and_turns_toward_its_goal_point(y, heading, speed, target):
    """The normalised steering is in [-1, 1] and turns toward the goal point, one lookahead ahead on the
    target line: left when that point is left of the heading, right when right. Mirrored about the target
    line it is mirrored; and the default target is the centre line of the current lane."""
    lookahead, lateral = max(LOOKAHEAD_TIME * speed, MIN_LOOKAHEAD), target - y
    steer = pure_pursuit_steer(np.array([y]), np.array([heading]), np.array([speed]), target_y=np.array([target]))[0]
    assert -1.0 <= steer <= 1.0
    side = math.cos(heading) * lateral - math.sin(heading) * lookahead  # heading x (goal point - car)
    if abs(side) > TOL * math.hypot(lookahead, lateral):
        assert np.sign(steer) == np.sign(side), (steer, side)
    mirrored = pure_pursuit_steer(np.array([lateral, -lateral]), np.array([heading, -heading]), np.full(2, speed),
                                  target_y=0.0)
    assert mirrored[0] == -mirrored[1]
    lane_y = float(ROAD.lane_center(ROAD.lane_index(y)))
    np.testing.assert_array_equal(pure_pursuit_steer(np.array([y]), np.array([heading]), np.array([speed])),
                                  pure_pursuit_steer(np.array([y]), np.array([heading]), np.array([speed]),
                                                     target_y=np.array([lane_y])))


@PROPERTY
@given(st.integers(0, ROAD.n_lanes - 1), reals(-3.0, 3.0), reals(-0.3, 0.3), reals(-500.0, 500.0), speeds)
def test_the_goal_box_lies_between_the_unit_and_root_two_balls_of_the_heuristic(goal_lane, dy, theta, x, speed):
    """Both terms of the heuristic are in tolerances (module docstring), so the goal box of half-sides
    ``GOAL_LATERAL_TOL`` and ``GOAL_HEADING_TOL`` contains the heuristic's unit ball and lies in its ball of
    radius sqrt(2); neither depends on ``x`` or the speed."""
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), [0.0, float(ROAD.lane_center(0)), 0.0, 21.0], goal_lane)
    state = np.array([x, scenario.goal_y + dy, theta, speed])
    h, goal = float(scenario.heuristic(state)), bool(scenario.is_goal(state))
    lateral = state[1] - scenario.goal_y
    assert math.isclose(h, math.hypot(lateral / GOAL_LATERAL_TOL, theta / GOAL_HEADING_TOL), rel_tol=1e-12, abs_tol=TOL)
    if h < 1.0 - TOL:
        assert goal
    if goal:
        assert h <= math.sqrt(2.0) + TOL
    elsewhere = state * [0.0, 1.0, 1.0, 0.0] + [1.0, 0.0, 0.0, 5.0]
    assert (float(scenario.heuristic(elsewhere)), bool(scenario.is_goal(elsewhere))) == (h, goal)


# --- search --------------------------------------------------------------------------------------------------


@cache
def min_dispersion_10() -> PrimitiveSet:
    """The shipped min-dispersion set of 10 primitives, read once."""
    return load_min_dispersion(10)


def swerves(n_steps: int, seed: int) -> OpenLoopPrimitives:
    """Keep-lane and six primitives that steer fully one way, back twice as long, then the first way again
    (a quarter of a random part of the period each), at a random acceleration: a sideways excursion that
    can leave the road or meet traffic part-way and return."""
    rng = np.random.default_rng(seed)
    controls = np.zeros((7, n_steps, vehicle.ACTION_DIM))
    for p in range(1, 7):
        quarter, side = int(rng.integers(1, n_steps // 4 + 1)), rng.choice([-1.0, 1.0])
        controls[p, :, 0] = rng.uniform(-1.0, 1.0)
        controls[p, : 4 * quarter, 1] = np.repeat([side, -side, -side, side], quarter)
    return OpenLoopPrimitives("swerves", controls)


@dataclass(frozen=True)
class Case:
    """A seeded scenario on a road of its own, a primitive set for it and a search config."""

    seed: int
    n_lanes: int
    lane_width: float
    p_occupied: float
    speed: float  #: the ego's start speed
    primitive_set: str  #: "min-dispersion-10", "lane-change" or "swerves"
    n_steps: int  #: of the lane-change and swerve sets (the min-dispersion set's are 10)
    config: PlanConfig

    @property
    def road(self) -> Road:
        return Road(self.n_lanes, self.lane_width)

    def scenario(self) -> Scenario:
        return Scenario.from_seed(self.seed, TrafficConfig(p_occupied=self.p_occupied), self.road, self.speed)

    def primitives(self) -> PrimitiveSet:
        if self.primitive_set == "min-dispersion-10":
            return min_dispersion_10()
        if self.primitive_set == "swerves":
            return swerves(self.n_steps, self.seed)
        shifts = tuple(s for s in (-2, -1, 0, 1, 2) if abs(s) < self.n_lanes)
        return LaneChangePrimitives(shifts, n_steps=self.n_steps, road=self.road)


@st.composite
def plan_cases(draw: st.DrawFn) -> Case:
    """Scenarios of 2-6 lanes of 3-4.5 m, up to dense traffic and any start speed (the cruise speed in half
    the cases); any of the three kinds of set; any config (a lattice in half the cases)."""
    primitive_set = draw(st.sampled_from(["min-dispersion-10", "lane-change", "swerves"]))
    n_steps = 10 if primitive_set == "min-dispersion-10" else draw(st.sampled_from([5, 10, 15]))
    lattice = draw(st.one_of(st.just(()), st.tuples(reals(0.5, 20.0), reals(0.1, 4.0), reals(0.01, 0.5), reals(0.1, 5.0))))
    config = PlanConfig(budget=draw(st.integers(1, 400)), horizon=draw(st.integers(n_steps, 60)),
                        epsilon=draw(st.sampled_from([0.0, 0.3, 1.0])), expand=draw(st.sampled_from(EXPANSIONS)),
                        seed=draw(st.integers(0, 2**16)), lattice=lattice)
    return Case(draw(st.integers(0, 10**6)), draw(st.integers(2, 6)), draw(reals(3.0, 4.5)), draw(reals(0.0, 0.8)),
                draw(st.one_of(st.just(CRUISE_SPEED), speeds)), primitive_set, n_steps, config)


def assert_same_plan(a: PlanResult, b: PlanResult) -> None:
    """The two searches returned the same path, made the same way, at the same cost."""
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.primitives, b.primitives)
    np.testing.assert_array_equal(a.bounds, b.bounds)
    assert (a.success, a.n_samples, a.n_nodes) == (b.success, b.n_samples, b.n_nodes)


@SEARCH
@given(plan_cases())
def test_a_plan_is_driven_by_its_primitives_stays_clear_and_on_the_road_and_ends_as_its_reason_says(case):
    """Checked without the planner's own collision and road tests: the path replays its primitives from each segment's
    start, stays within the horizon, on the road and clear of traffic at every time step (exact polygons,
    outside the touching band); a success ends at its first goal state; a failure ends no farther from the
    goal than the start, and its reason matches the samples spent; the same inputs give the same plan."""
    scenario, primitives, config = case.scenario(), case.primitives(), case.config
    result = plan(scenario, primitives, config)
    path, bounds = result.path, result.bounds
    assert result.n_samples <= config.budget and result.n_nodes <= result.n_samples + 1
    np.testing.assert_array_equal(path[0], scenario.start)
    assert bounds[0] == 0 and bounds[-1] == len(path) - 1 <= config.horizon and len(bounds) == len(result.primitives) + 1
    for k, (index, a, b) in enumerate(zip(result.primitives, bounds[:-1], bounds[1:])):
        last = k == len(result.primitives) - 1
        assert b - a == primitives.n_steps or (last and result.success and 0 < b - a < primitives.n_steps)
        replay = primitives.rollout(path[a][None], np.array([index]))[0, : b - a + 1]
        np.testing.assert_allclose(path[a : b + 1], replay, rtol=0, atol=TOL)
    assert not scenario.road.off_road(path[:, 1]).any()
    if scenario.traffic.n_vehicles:
        traffic = scenario.traffic.states_at(np.arange(len(path)))  # (steps, vehicles, 4)
        ego = np.broadcast_to(path[:, None], traffic.shape)
        assert not shapely.intersects(footprints(ego, -BAND), footprints(traffic, -BAND)).any()
    if result.success:
        assert result.reason is None and scenario.is_goal(path[-1]) and not scenario.is_goal(path[:-1]).any()
    else:
        assert result.reason in FAILURE_REASONS
        assert (result.reason == "budget") == (result.n_samples == config.budget)
        assert scenario.heuristic(path[-1]) <= scenario.heuristic(scenario.start)
    assert_same_plan(plan(scenario, primitives, config), result)


@SEARCH
@given(plan_cases())
def test_the_tree_holds_only_valid_children_and_under_a_lattice_one_node_per_cell_and_step(case):
    """Every node of the search tree was reached along a segment from its parent's state, ``n_steps`` later,
    within the horizon, that stays on the road and clear of traffic at its own time steps; with a lattice,
    no two nodes share a cell at the same time step; a failure ends at the node of lowest heuristic."""
    scenario, primitives, config = case.scenario(), case.primitives(), case.config
    trees: list[search._Tree] = []
    init = search._Tree.__init__

    def recording_init(self: search._Tree, *args: object) -> None:
        init(self, *args)
        trees.append(self)

    with mock.patch.object(search._Tree, "__init__", recording_init):
        result = plan(scenario, primitives, config)
    (tree,) = trees
    nodes = np.arange(1, tree.size)
    assert tree.size == result.n_nodes
    segments, parents, steps = tree.segment[nodes], tree.parent[nodes], tree.steps[nodes]
    np.testing.assert_array_equal(segments[:, 0], tree.states[parents])
    np.testing.assert_array_equal(segments[:, -1], tree.states[nodes])
    np.testing.assert_array_equal(steps, tree.steps[parents] + primitives.n_steps)
    assert (steps <= config.horizon).all()
    assert not scenario.road.off_road(segments[..., 1]).any()
    assert not collision.path_collides(segments, steps - primitives.n_steps, scenario.traffic).any()
    if config.lattice:
        cells = np.floor(tree.states[nodes] / np.asarray(config.lattice)).astype(np.int64)
        keys = {(int(step), *cell) for step, cell in zip(steps, cells.tolist())}
        assert len(keys) == len(nodes)
    if not result.success:
        assert scenario.heuristic(result.path[-1]) == tree.heuristic[: tree.size].min()


@SEARCH
@given(plan_cases(), st.integers(0, 200), st.data())
def test_the_budget_only_cuts_the_search_short(case, extra, data):
    """The budget is checked between expansions and changes nothing else: a search that did not fail for
    "budget" gives the same plan under the budget it used (failing for "budget" then, if it failed, as that
    reason is checked first) and, if it spent less than its budget, under a larger one; one that failed for
    "budget" does so under any smaller budget, having spent exactly that and grown no more nodes."""
    scenario, primitives, config = case.scenario(), case.primitives(), case.config
    first = plan(scenario, primitives, config)
    if first.reason != "budget":
        larger = [config.budget + extra] if first.n_samples < config.budget else []  # else its last expansion may have been cut
        for budget in [first.n_samples, *larger]:
            again = plan(scenario, primitives, replace(config, budget=budget))
            assert_same_plan(again, first)
            assert again.reason == ("budget" if budget == first.n_samples and not first.success else first.reason)
    else:
        budget = data.draw(st.integers(1, config.budget), label="smaller budget")
        again = plan(scenario, primitives, replace(config, budget=budget))
        assert (again.success, again.reason, again.n_samples) == (False, "budget", budget)
        assert again.n_nodes <= first.n_nodes
