"""The heuristic RRT: reaches goals, fails with a reason, never returns a colliding path."""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from shapely import affinity
from shapely.geometry import box

from planner import collision, search, vehicle
from planner.bench import LANE_CHANGE_STEER, lane_change_primitives
from planner.plot import draw_lane_lines, plot_plan
from planner.primitives import OpenLoopPrimitives, checked_rollout
from planner.road import ROAD
from planner.scenario import Scenario
from planner.search import FAILURE_REASONS, PlanConfig, plan


def keep_left_right() -> OpenLoopPrimitives:
    """The smallest lane-change set: keep lane, one lane left, one lane right."""
    return lane_change_primitives([0.0, LANE_CHANGE_STEER, -LANE_CHANGE_STEER], name="keep-left-right")


def start_state(lane: int) -> list[float]:
    return [0.0, float(ROAD.lane_center(lane)), 0.0, 21.0]


def lane_wall(lane: int, speed: float = 21.0, x_range=(-300.0, 600.0)) -> np.ndarray:
    """Bumper-to-bumper vehicles along a whole lane."""
    x = np.arange(*x_range, 5.0)
    return np.stack([x, np.full_like(x, ROAD.lane_center(lane)), np.zeros_like(x), np.full_like(x, speed)], axis=1)


class Counting:
    """Wraps a primitive set and counts the primitives it simulates."""

    def __init__(self, inner):
        self.inner, self.simulated, self.calls = inner, 0, 0
        self.name, self.n_primitives, self.n_steps = inner.name, inner.n_primitives, inner.n_steps
        self.adaptive = inner.adaptive

    def rollout(self, states, indices):
        self.simulated += len(indices)
        self.calls += 1
        return self.inner.rollout(states, indices)


class Faulty(OpenLoopPrimitives):
    """A lane-change set whose output is broken in one chosen way."""

    def __init__(self, fault: str):
        super().__init__(f"faulty-{fault}", keep_left_right().controls)
        self.fault = fault

    def rollout(self, states, indices):
        paths = super().rollout(states, indices)
        if self.fault == "shape":
            return paths[..., :3]
        if self.fault == "nan":
            paths[:, 4, 1] = np.nan
            return paths
        if self.fault == "ragged":
            return [p.tolist() for p in paths[:-1]] + [paths[-1, :5].tolist()]
        if self.fault == "text":
            return paths.astype(str)
        if self.fault == "rows":  # every primitive, whatever indices asked for
            return super().rollout(states[:1].repeat(self.n_primitives, axis=0), np.arange(self.n_primitives))
        return paths[:, :7]  # "duration": 6 steps instead of the declared 10


def shapely_footprint(state: np.ndarray):
    """Independent footprint: the 4 x 2 m body inflated by 10 %, rotated and moved."""
    body = box(-2.2, -1.1, 2.2, 1.1)
    return affinity.translate(affinity.rotate(body, state[2], origin=(0, 0), use_radians=True), state[0], state[1])


@pytest.mark.parametrize("start_lane", range(5))
def test_empty_road_reaches_every_goal_lane(start_lane):
    primitives = keep_left_right()
    for goal_lane in set(range(5)) - {start_lane}:
        scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(start_lane), goal_lane)
        result = plan(scenario, primitives)
        assert result.success and result.reason is None, (start_lane, goal_lane, result.reason)
        assert scenario.is_goal(result.path[-1])
        assert not scenario.is_goal(result.path[:-1]).any()  # cut at the first goal state
        assert len(result.primitives) == abs(goal_lane - start_lane)  # one lane per primitive
        assert (0.0 <= result.path[:, 1]).all() and (result.path[:, 1] <= ROAD.width).all()


def test_walled_goal_lane_fails_with_the_horizon_reason():
    vehicles = np.concatenate([lane_wall(3), lane_wall(4)])
    scenario = Scenario.from_vehicles(vehicles, start_state(1), goal_lane=3)
    result = plan(scenario, keep_left_right())
    assert not result.success and result.reason in FAILURE_REASONS
    assert result.reason == "horizon"  # every branch ran into the horizon or the wall
    assert result.n_samples < PlanConfig().budget
    # The failure path leads to the best node found: as close to lane 3 as the wall allows.
    assert abs(result.path[-1, 1] - ROAD.lane_center(2)) < 0.5


def test_boxed_in_start_exhausts_the_tree():
    slow_ahead = [[12.0, ROAD.lane_center(2), 0.0, 15.0]]
    vehicles = np.concatenate([lane_wall(1), lane_wall(3), slow_ahead])
    scenario = Scenario.from_vehicles(vehicles, start_state(2), goal_lane=4)
    result = plan(scenario, keep_left_right())
    assert (result.success, result.reason, result.n_samples, result.n_nodes) == (False, "tree_exhausted", 3, 1)
    assert result.path.shape == (1, 4) and len(result.primitives) == 0


def test_budget_failure_spends_exactly_the_budget():
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(0), goal_lane=4)
    for expand in ("all", "one"):
        result = plan(scenario, keep_left_right(), PlanConfig(budget=5, expand=expand))
        assert (result.success, result.reason, result.n_samples) == (False, "budget", 5)


def test_start_at_the_goal_needs_no_sample():
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), [0.0, ROAD.lane_center(2) + 0.3, 0.0, 21.0], 2)
    result = plan(scenario, keep_left_right())
    assert (result.success, result.n_samples, len(result.path)) == (True, 0, 1)


def test_returned_paths_never_collide_nor_leave_the_road():
    """Checked independently with shapely polygons at every time step, over many random scenes."""
    primitives = lane_change_primitives(np.linspace(-1.0, 1.0, 9))
    checked = 0
    for seed in range(40):
        scenario = Scenario.from_seed(seed)
        result = plan(scenario, primitives, PlanConfig(seed=seed))
        path = result.path
        assert result.bounds[-1] == len(path) - 1
        # The path is what its primitives produce, segment after segment.
        for index, a, b in zip(result.primitives, result.bounds[:-1], result.bounds[1:]):
            replay = primitives.rollout(path[a][None], np.array([index]))[0, : b - a + 1]
            np.testing.assert_allclose(path[a : b + 1], replay, atol=1e-9)
        assert ((0.0 <= path[:, 1]) & (path[:, 1] <= ROAD.width)).all()
        for step, state in enumerate(path):
            ego = shapely_footprint(state)
            for other in scenario.traffic.states_at(step):
                assert not ego.intersects(shapely_footprint(other)), (seed, step)
        checked += result.success
    assert checked >= 20  # most of the scenes were solved, so real paths were checked


@pytest.mark.parametrize("expand", ["all", "one"])
def test_sample_count_equals_primitive_simulations(expand):
    for seed in range(10):
        counting = Counting(lane_change_primitives(np.linspace(-1.0, 1.0, 7)))
        result = plan(Scenario.from_seed(seed), counting, PlanConfig(budget=300, expand=expand))
        assert result.n_samples == counting.simulated > 0
        if expand == "one":
            assert counting.calls == counting.simulated
        assert result.n_samples <= 300


def test_same_seed_same_plan():
    primitives = lane_change_primitives(np.linspace(-1.0, 1.0, 9))
    differs = False
    for seed in range(10):
        scenario = Scenario.from_seed(seed)
        config = PlanConfig(epsilon=0.5, expand="one", seed=3)
        a, b = plan(scenario, primitives, config), plan(scenario, primitives, config)
        np.testing.assert_array_equal(a.path, b.path)
        np.testing.assert_array_equal(a.primitives, b.primitives)
        assert (a.success, a.reason, a.n_samples, a.n_nodes) == (b.success, b.reason, b.n_samples, b.n_nodes)
        c = plan(scenario, primitives, PlanConfig(epsilon=0.5, expand="one", seed=4))
        differs |= c.n_samples != a.n_samples
    assert differs  # the seed does drive the search


@pytest.mark.parametrize("fault, message", [("shape", "shape"), ("nan", "NaN"), ("duration", "n_steps=10"),
                                            ("ragged", "not an array"), ("text", "dtype <U32, expected real numbers"),
                                            ("rows", r"one path per \(state, index\) pair it was given, 1 here")])
def test_faulty_primitive_sets_are_refused_by_name(fault, message):
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(0), goal_lane=2)
    config = PlanConfig(expand="one") if fault == "rows" else PlanConfig()  # all at once asks for every primitive
    with pytest.raises(ValueError, match=f"faulty-{fault}.*{message}"):
        plan(scenario, Faulty(fault), config)


def test_objects_without_the_interface_and_short_horizons_are_refused():
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(0), goal_lane=2)
    with pytest.raises(ValueError, match="a object lacks the PrimitiveSet interface .*: it has no name, n_primitives, "
                                         "n_steps, adaptive, rollout$"):
        plan(scenario, object())
    # Arguments swapped: one line naming the types, not the objects' reprs.
    with pytest.raises(TypeError, match="^plan scenario must be a planner.scenario.Scenario, got a OpenLoopPrimitives$"):
        plan(keep_left_right(), scenario)
    with pytest.raises(ValueError, match="^a Scenario lacks the PrimitiveSet interface"):
        plan(scenario, scenario)
    # The class of a set instead of an instance: one declaring its members on the class passes the protocol test,
    # and its rollout then fails on its arguments; one setting them in __init__ seems to lack them.
    class Mine:
        name, n_primitives, n_steps, adaptive = "mine", 3, 10, False

        def rollout(self, states: np.ndarray, indices: np.ndarray) -> np.ndarray:
            return keep_left_right().rollout(states, indices)

    for cls in (Mine, OpenLoopPrimitives):
        with pytest.raises(ValueError, match=rf"^a primitive set must be an instance, got the class {cls.__name__}: "
                                             rf"pass {cls.__name__}\(\.\.\.\)$"):
            plan(scenario, cls)
    with pytest.raises(ValueError, match="horizon=5 .*keep-left-right"):
        plan(scenario, keep_left_right(), PlanConfig(horizon=5))
    with pytest.raises(ValueError, match=r"config must be a planner.search.PlanConfig, got a dict \(build one with PlanConfig"):
        plan(scenario, keep_left_right(), {"budget": 10})
    unnamed = Counting(keep_left_right())
    unnamed.name = 5
    with pytest.raises(ValueError, match="a primitive set's name must be a non-empty string, got 5"):
        plan(scenario, unnamed)


@pytest.mark.parametrize(
    "field, value",
    [
        ("budget", 0),
        ("budget", 1.5),
        ("horizon", 0),
        ("epsilon", -0.1),
        ("epsilon", 1.5),
        ("expand", "some"),
        ("seed", "x"),
    ],
)
def test_bad_config_fields_are_named(field, value):
    with pytest.raises(ValueError, match=field):
        PlanConfig(**{field: value})


def test_time_accounting_is_complete_and_positive():
    result = plan(Scenario.from_seed(1), lane_change_primitives(np.linspace(-1.0, 1.0, 9)))
    assert result.t_primitives > 0 and result.t_collision > 0 and result.t_search > 0


def test_primitive_time_is_the_rollout_calls_alone(monkeypatch):
    # A fake clock that only the primitive set's rollout advances, one second per call: then the
    # primitive time is exactly one second per expansion and nothing else may be charged.
    clock = [0.0]

    class Slow(OpenLoopPrimitives):
        def rollout(self, states, indices):
            clock[0] += 1.0
            return super().rollout(states, indices)

    monkeypatch.setattr("planner.search.time.perf_counter", lambda: clock[0])
    slow = Slow("slow", lane_change_primitives(np.linspace(-1.0, 1.0, 9)).controls)
    result = plan(Scenario.from_seed(1), slow, PlanConfig(budget=45))
    assert result.t_primitives == result.n_samples // 9 >= 1
    assert result.t_collision == 0.0 and result.t_search == 0.0


def test_plot_draws_one_line_per_segment():
    scenario = Scenario.from_seed(3)
    result = plan(scenario, keep_left_right())
    assert result.success
    ax = plot_plan(scenario, result)
    lane_lines = ROAD.n_lanes + 1
    assert len(ax.lines) == lane_lines + len(result.primitives) + 1  # + the start marker
    assert len(ax.patches) > 2 * vehicle.STATE_DIM  # traffic and ego footprints
    assert "reached the goal lane" in ax.get_title()
    assert plot_plan(scenario, result, label="my set: ").get_title().startswith("my set: lane ")
    narrow = plot_plan(scenario, result, window=5.0)
    assert narrow.get_xlim() == (result.path[:, 0].min() - 5.0, result.path[:, 0].max() + 5.0)
    assert len(narrow.patches) < len(ax.patches)  # fewer traffic cars within 5 m than within 30 m


def test_epsilon_makes_node_picks_random():
    primitives = lane_change_primitives(np.linspace(-1.0, 1.0, 9))
    scenario = Scenario.from_seed(4)
    greedy = {plan(scenario, primitives, PlanConfig(seed=s)).n_samples for s in range(6)}
    uniform = {plan(scenario, primitives, PlanConfig(epsilon=1.0, seed=s)).n_samples for s in range(6)}
    assert len(greedy) == 1 and len(uniform) > 1  # under "all", only the epsilon picks use the seed


@pytest.fixture
def trees(monkeypatch) -> list:
    """Every search tree ``plan`` builds during the test, in order."""
    built, init = [], search._Tree.__init__

    def recording_init(self, *args):
        init(self, *args)
        built.append(self)

    monkeypatch.setattr(search._Tree, "__init__", recording_init)
    return built


def test_one_at_a_time_tries_each_primitive_of_a_node_once(trees):
    primitives = lane_change_primitives(np.linspace(-1.0, 1.0, 7))
    for seed in range(5):
        plan(Scenario.from_seed(seed), primitives, PlanConfig(expand="one", budget=300, seed=seed))
        tree, children = trees[-1], {}
        for i in range(1, tree.size):
            children.setdefault(int(tree.parent[i]), []).append(int(tree.primitive[i]))
        assert all(len(kids) == len(set(kids)) for kids in children.values())


def test_the_tree_grows_past_its_first_allocation(monkeypatch):
    # Walled off from its goal, the search spends its whole budget; a first allocation of 8 nodes
    # must double as needed and give the same plan as one that fits the whole budget.
    scenario = Scenario.from_vehicles(np.concatenate([lane_wall(3), lane_wall(4)]), start_state(1), goal_lane=3)
    primitives = lane_change_primitives(np.linspace(-1.0, 1.0, 9))
    roomy = plan(scenario, primitives, PlanConfig(budget=600))
    monkeypatch.setattr(search, "INITIAL_NODES", 8)
    grown = plan(scenario, primitives, PlanConfig(budget=600))
    assert grown.n_nodes == roomy.n_nodes > 8 * 4
    np.testing.assert_array_equal(grown.path, roomy.path)
    assert (grown.success, grown.reason, grown.n_samples) == (roomy.success, roomy.reason, roomy.n_samples)


class WrongStart(OpenLoopPrimitives):
    def rollout(self, states, indices):
        paths = super().rollout(states, indices)
        paths[:, 0, 0] += 1.0
        return paths


def test_paths_that_do_not_start_at_the_given_states_are_refused():
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(0), goal_lane=2)
    primitives = WrongStart("wrong-start", lane_change_primitives([0.0, LANE_CHANGE_STEER]).controls)
    with pytest.raises(ValueError, match="'wrong-start' returned paths that do not start at the given states"):
        plan(scenario, primitives)
    # An offset in any state column is refused, heading and speed included.
    for column in range(vehicle.STATE_DIM):
        shifted = OpenLoopPrimitives(f"shifted-{column}", lane_change_primitives([0.0, LANE_CHANGE_STEER]).controls)

        def rollout(states, indices, shifted=shifted, column=column):
            paths = OpenLoopPrimitives.rollout(shifted, states, indices)
            paths[:, 0, column] += 1e-6
            return paths

        shifted.rollout = rollout
        with pytest.raises(ValueError, match=f"'shifted-{column}' returned paths that do not start"):
            plan(scenario, shifted)


class Float32Paths(OpenLoopPrimitives):
    """Paths in float32, as a torch model returns them: row 0 is the start to float32 rounding only."""

    def rollout(self, states, indices):
        return super().rollout(states, indices).astype(np.float32)


def test_float32_paths_are_accepted_within_their_rounding_and_planned_in_float64():
    start = start_state(0)  # y = 1.85 m: 2.4e-8 m off in float32
    assert float(np.float32(start[1])) != start[1]
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start, goal_lane=2)
    primitives = Float32Paths("f32", keep_left_right().controls)
    result = plan(scenario, primitives)
    assert result.success and result.path.dtype == np.float64
    reference = plan(scenario, keep_left_right())
    np.testing.assert_array_equal(result.primitives, reference.primitives)
    np.testing.assert_allclose(result.path, reference.path, atol=1e-4)
    # float32 rounding is allowed, a real offset still is not, and the message says by how much.
    shifted = WrongStart("wrong-start", keep_left_right().controls)
    with pytest.raises(ValueError, match=r"row 0 is up to 1 off; allowed: 1e-09\)"):
        plan(scenario, shifted)

    class Float32Shifted(WrongStart):
        def rollout(self, states, indices):
            return super().rollout(states, indices).astype(np.float32)

    with pytest.raises(ValueError, match=r"row 0 is up to 1 off; allowed: 1e-09 \+ 4.77e-07 x \|state\|, for float32"):
        plan(scenario, Float32Shifted("f32-shifted", keep_left_right().controls))
    # Numbers held as objects (mixed Python and numpy scalars) are numbers too.
    objects = OpenLoopPrimitives("objects", keep_left_right().controls)
    objects.rollout = lambda states, indices: np.array(OpenLoopPrimitives.rollout(objects, states, indices).tolist(), dtype=object)
    assert plan(scenario, objects).success
    zeros = np.zeros((2, 4))
    with pytest.raises(ValueError, match="returned paths of dtype bool, expected real numbers"):
        checked_rollout(type("Flags", (), {"name": "flags", "n_steps": 3, "rollout": lambda self, s, i: np.zeros((2, 4, 4), bool)})(),
                        zeros, np.zeros(2, int))
    for junk in [None, "1.5", True]:  # objects that are not real numbers
        bad = OpenLoopPrimitives("junk", keep_left_right().controls)

        def rollout(states, indices, junk=junk, bad=bad):
            paths = np.array(OpenLoopPrimitives.rollout(bad, states, indices), dtype=object)
            paths[0, 3, 1] = junk
            return paths

        bad.rollout = rollout
        with pytest.raises(ValueError, match="'junk' returned paths that are not an array of numbers"):
            plan(scenario, bad)



class Unchecked:
    """A user's set that checks nothing: its paths reach the goal lane in one primitive, ``edit``-ed."""

    name, n_primitives, n_steps, adaptive = "unchecked", 1, 10, False

    def __init__(self, edit):
        self.edit = edit

    def rollout(self, states, indices):
        return self.edit(vehicle.rollout(states, keep_left_right().controls[[1]].repeat(len(states), axis=0)))


def _with_speeds(speeds):
    def edit(paths):
        paths[:, 1:, 3] = speeds
        return paths
    return edit


@pytest.mark.parametrize("edit, message", [
    (lambda p: p.astype(np.float16), r"paths of dtype float16, expected float32 or float64 \(float16 resolves x = 200 m only to 0.125 m\)"),
    (lambda p: p.astype(np.int32), r"paths of dtype int32, expected float32 or float64 \(int32 holds only whole metres"),
    (lambda p: np.round(p).astype(np.int64), "paths of dtype int64, expected float32 or float64"),  # was "do not start at"
    (_with_speeds(-1.0), r"speeds \(column 3 of \(x, y, theta, v\)\) outside \[0.0, 40.0\] m/s, .*: -1\.\.21"),
    (_with_speeds(40.5), r"speeds .* outside \[0.0, 40.0\] m/s, .*: 21\.\.40\.5"),
])
def test_paths_of_a_coarse_dtype_or_impossible_speeds_are_refused_by_name(edit, message):
    """float16 and integer paths were planned with (the first reaching the goal lane), and so were speeds
    the vehicle model never reaches: a plan with a negative speed, or a later "start speeds" error that
    blamed the planner's call rather than the set's output."""
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(0), goal_lane=1)
    assert plan(scenario, Unchecked(lambda p: p)).success
    with pytest.raises(ValueError, match=f"^primitive set 'unchecked' returned {message}"):
        plan(scenario, Unchecked(edit))
    # The check is the planner's; checked_rollout (for callers outside it) shares it.
    with pytest.raises(ValueError, match=message):
        checked_rollout(Unchecked(edit), np.array([start_state(0)]), np.zeros(1, int))
    assert plan(scenario, Unchecked(lambda p: p.astype(np.longdouble))).success  # wider floats are fine

def test_torch_paths_are_planned_and_ones_that_need_grad_are_refused_by_name():
    """A torch model's output converts as numpy's arrays do; one still tracking gradients cannot, and the
    planner's message names the set, not only torch's."""
    torch = pytest.importorskip("torch")
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(0), goal_lane=2)
    model = OpenLoopPrimitives("model", keep_left_right().controls)
    model.rollout = lambda states, indices: torch.from_numpy(OpenLoopPrimitives.rollout(model, states, indices)).float()
    assert plan(scenario, model).success
    grad = OpenLoopPrimitives("grad", keep_left_right().controls)
    grad.rollout = lambda states, indices: torch.from_numpy(OpenLoopPrimitives.rollout(grad, states, indices)).requires_grad_()
    with pytest.raises(ValueError, match=r"'grad' returned paths that are not an array of numbers \(.*detach"):
        plan(scenario, grad)


@pytest.mark.parametrize("attr, value", [("n_primitives", True), ("adaptive", "no")])
def test_badly_typed_declarations_are_refused(attr, value):
    primitives = Counting(keep_left_right())
    setattr(primitives, attr, value)
    with pytest.raises(ValueError, match=f"declares .*{attr}"):
        plan(Scenario.from_vehicles(np.zeros((0, 4)), start_state(0), goal_lane=2), primitives)


@pytest.mark.parametrize("attr, value", [("n_primitives", 10**9), ("n_steps", 10**8)])
def test_declared_sizes_beyond_what_a_search_can_hold_are_refused_by_name(attr, value):
    """A set declaring 10**9 primitives ended in numpy's unnamed 'Unable to allocate 82.0 GiB'."""
    primitives = Counting(keep_left_right())
    setattr(primitives, attr, value)
    with pytest.raises(ValueError, match=rf"'{primitives.name}' declares a count it cannot have: {attr} must be an "
                                         rf"integer in \[1, 10000\], "
                                         rf"got {value}$"):
        plan(Scenario.from_vehicles(np.zeros((0, 4)), start_state(0), goal_lane=2), primitives,
             PlanConfig(budget=10, horizon=10**8))


def test_open_loop_controls_beyond_what_a_set_may_hold_are_refused_by_name():
    for shape in ((10_001, 10, 2), (1, 10_001, 2)):
        with pytest.raises(ValueError, match=r"'big' holds .* more than the 10000 primitives of 10000 steps"):
            OpenLoopPrimitives("big", np.zeros(shape))


def test_a_scene_that_is_not_a_traffic_scene_is_refused_once_at_each_entry_as_a_type_error():
    """collision.path_collides reads a scene unchecked (it is the innermost loop): given the traffic array
    in its place it raised AttributeError ("'numpy.ndarray' object has no attribute 'dt'"). The entries
    that take a scene check its type once, as a TypeError that is still the ValueError callers catch."""
    vehicles = np.array([[50.0, 1.85, 0.0, 21.0]])
    scenario = Scenario.from_vehicles(vehicles, start_state(0), goal_lane=2)
    with pytest.raises(AttributeError):  # the hot function itself stays unchecked
        collision.path_collides(np.zeros((1, 2, 4)), 0, vehicles)
    for call, message in [
        (lambda: plan(scenario.traffic, keep_left_right()), "plan scenario must be a planner.scenario.Scenario, got a TrafficScene"),
        (lambda: Scenario(vehicles, start_state(0), 2), "Scenario.traffic must be a planner.traffic.TrafficScene, got a ndarray"),
    ]:
        with pytest.raises(TypeError, match=f"^{message}$") as caught:
            call()
        assert isinstance(caught.value, ValueError)

@pytest.mark.parametrize(
    "name, controls, message",
    [
        ("x", np.zeros((10, 2)), r"controls of 'x' must have shape \(P, T, 2\), got \(10, 2\)"),
        (3, np.zeros((1, 10, 2)), "name must be a non-empty string, got 3"),
        ("", np.zeros((1, 10, 2)), "name must be a non-empty string"),
        ("x", np.zeros((0, 10, 2)), "at least one primitive of at least one step"),
        ("x", np.full((1, 10, 2), 1.5), r"normalised to \[-1, 1\]"),
        ("x", np.full((1, 10, 2), 0.5 + 0.5j), "controls of 'x' must be an array of real numbers, got dtype complex"),
        ("x", [[["left", 0.0]]], "controls of 'x' must be an array of real numbers"),
    ],
)
def test_bad_open_loop_primitives_are_refused(name, controls, message):
    with pytest.raises(ValueError, match=message):
        OpenLoopPrimitives(name, controls)


def test_a_lattice_drops_children_in_a_cell_already_reached():
    # Walled off from its goal, the search expands its whole tree. Duplicated primitives double every
    # branching; with a lattice the copies land in reached cells and are dropped, and so is a
    # left-then-right that ends where keep-keep did.
    scenario = Scenario.from_vehicles(np.concatenate([lane_wall(3), lane_wall(4)]), start_state(1), goal_lane=3)
    single = keep_left_right()
    double = OpenLoopPrimitives("doubled", np.concatenate([single.controls, single.controls]))
    lattice = PlanConfig(lattice=(4.0, 0.5, 0.05, 1.0))
    plain_nodes = plan(scenario, single).n_nodes
    assert plan(scenario, double).n_nodes > 4 * plain_nodes
    assert plan(scenario, double, lattice).n_nodes == plan(scenario, single, lattice).n_nodes < plain_nodes
    assert plan(scenario, single, lattice).reason == "horizon"


def test_only_valid_children_take_lattice_cells():
    # From y = 1.2 the first primitive swerves 1.4 m right and back: it leaves the road, then ends where
    # keep-lane ends. It must not take that cell, or keep-lane would be dropped and the tree left empty.
    swerve, keep = np.zeros((10, 2)), np.zeros((10, 2))
    swerve[:, 1] = [-1.0, -1.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0, -1.0, -1.0]
    primitives = OpenLoopPrimitives("swerve-keep", np.stack([swerve, keep]))
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), [0.0, 1.2, 0.0, 21.0], goal_lane=4)  # never reached
    for config in (PlanConfig(), PlanConfig(lattice=(8.0, 1.0, 0.1, 2.0))):
        result = plan(scenario, primitives, config)
        assert (result.n_nodes, result.reason) == (6, "horizon")  # keep-lane five times


def test_lattice_cells_tell_states_apart_by_speed():
    # Keep lane or accelerate, five times: 63 nodes as a tree; a lattice that sees only speed (x cells
    # of 1 km) keeps one node per speed reached at each step, 1 + 2 + ... + 6 = 21.
    keep, accelerate = np.zeros((10, 2)), np.tile([1.0, 0.0], (10, 1))
    primitives = OpenLoopPrimitives("keep-accelerate", np.stack([keep, accelerate]))
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(2), goal_lane=4)
    assert plan(scenario, primitives).n_nodes == 63
    assert plan(scenario, primitives, PlanConfig(lattice=(1000.0, 1.0, 0.1, 1.0))).n_nodes == 21


@pytest.mark.parametrize("lattice", [(4.0, 0.5), (4.0, 0.5, 0.0, 1.0), (4.0, -0.5, 0.05, 1.0), (1e-12, 1.0, 0.1, 1.0)])
def test_bad_lattice_cells_are_refused(lattice):
    with pytest.raises(ValueError, match="lattice must be"):
        PlanConfig(lattice=lattice)


def test_lane_change_steer_moves_one_lane_and_ends_straight():
    end = lane_change_primitives([LANE_CHANGE_STEER]).rollout(np.array([start_state(2)]), np.array([0]))[0, -1]
    assert end[1] - start_state(2)[1] == pytest.approx(ROAD.lane_width, abs=0.01)
    assert abs(end[2]) < 1e-9


class OffRoadAt(OpenLoopPrimitives):
    """The one-lane change, with its state ``step`` moved off the road (none: left as it is)."""

    def __init__(self, step: int | None):
        super().__init__(f"off-road-at-{step}", lane_change_primitives([LANE_CHANGE_STEER]).controls)
        self.step = step

    def rollout(self, states, indices):
        paths = super().rollout(states, indices)
        if self.step is not None:
            paths[:, self.step, 1] = -0.5
        return paths


def test_a_path_off_the_road_at_any_of_its_states_is_refused():
    # Two lanes away, a child must take the one-lane change whole: each of its states is checked.
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(0), goal_lane=2)
    assert plan(scenario, OffRoadAt(None)).success  # on the road, two lane changes solve it
    for step in range(1, OffRoadAt(None).n_steps + 1):  # the first simulated state and the last included
        result = plan(scenario, OffRoadAt(step))
        assert (result.success, result.reason, result.n_nodes) == (False, "tree_exhausted", 1), step


def test_a_path_that_collides_only_after_its_goal_state_still_solves():
    # One primitive: the 2 s lane change, then 0.8 s straight on into a parked car in the goal lane.
    controls = np.concatenate([lane_change_primitives([LANE_CHANGE_STEER]).controls, np.zeros((1, 4, 2))], axis=1)
    primitives = OpenLoopPrimitives("change-then-park", controls)
    end = primitives.rollout(np.array([start_state(2)]), np.array([0]))[0, -1]
    parked = np.array([[end[0], float(ROAD.lane_center(3)), 0.0, 0.0]])
    scenario = Scenario.from_vehicles(parked, start_state(2), goal_lane=3)
    assert collision.path_collides(primitives.rollout(scenario.start[None], np.array([0])), 0, scenario.traffic)[0]
    result = plan(scenario, primitives)
    assert result.success and result.n_samples == 1
    assert len(result.path) <= 11  # cut at the goal, before the car
    assert not collision.path_collides(result.path[None], 0, scenario.traffic)[0]

def test_horizon_reason_holds_when_a_late_expansion_stays_inside_the_horizon():
    # Horizon 30 = three primitives. Parked cars fill lanes 0 and 1 from x = 90 m, where the ego is
    # during steps 20-30. Greedy order: left, left, then two children at the horizon (step 30) - the
    # horizon is reached - then the root's keep-lane child is expanded last and adds children at step
    # 20 that are still expandable; all their children hit the parked cars. The tree is used up
    # *after* a branch was cut by the horizon, so the reason must stay "horizon".
    x = np.arange(90.0, 131.0, 5.0)
    parked = np.array([[xi, ROAD.lane_center(lane), 0.0, 0.0] for lane in (0, 1) for xi in x])
    scenario = Scenario.from_vehicles(parked, start_state(0), goal_lane=4)
    result = plan(scenario, lane_change_primitives([0.0, LANE_CHANGE_STEER]), PlanConfig(horizon=30))
    assert (result.success, result.reason) == (False, "horizon")


def test_segments_split_the_path_at_its_bounds():
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(0), goal_lane=3)
    result = plan(scenario, lane_change_primitives([0.0, LANE_CHANGE_STEER, -LANE_CHANGE_STEER]))
    assert result.success
    segments = result.segments()
    assert len(segments) == len(result.primitives) == 3
    for segment, a, b in zip(segments, result.bounds[:-1], result.bounds[1:]):
        assert len(segment) == b - a + 1  # both end states included
        np.testing.assert_array_equal(segment[0], result.path[a])
        np.testing.assert_array_equal(segment[-1], result.path[b])
    for before, after in zip(segments[:-1], segments[1:]):
        np.testing.assert_array_equal(before[-1], after[0])  # consecutive segments share their joint
    np.testing.assert_array_equal(np.concatenate([segments[0]] + [s[1:] for s in segments[1:]]), result.path)


def test_a_horizon_of_exactly_one_primitive_is_accepted():
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(2), goal_lane=3)
    result = plan(scenario, lane_change_primitives([0.0, LANE_CHANGE_STEER, -LANE_CHANGE_STEER]),
                  PlanConfig(horizon=10))
    assert result.success and len(result.primitives) == 1


def test_lattice_never_keeps_an_invalid_child(trees):
    # A child that collides or leaves the road never enters the tree, even when its lattice cell is new.
    # The swerve (primitive 0) leaves the road and ends in keep-lane's cell (as in
    # test_only_valid_children_take_lattice_cells); every node of the tree must be keep-lane.
    swerve, keep = np.zeros((10, 2)), np.zeros((10, 2))
    swerve[:, 1] = [-1.0, -1.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0, -1.0, -1.0]
    primitives = OpenLoopPrimitives("swerve-keep", np.stack([swerve, keep]))
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), [0.0, 1.2, 0.0, 21.0], goal_lane=4)
    plan(scenario, primitives, PlanConfig(lattice=(8.0, 1.0, 0.1, 2.0)))
    tree = trees[-1]
    assert tree.size == 6
    np.testing.assert_array_equal(tree.primitive[1 : tree.size], 1)  # keep-lane only
    assert not ROAD.off_road(tree.segment[1 : tree.size, :, 1]).any()


def test_a_failed_search_may_end_at_the_start():
    # Right-only lane changes from lane 2 with goal lane 4: every child is farther from the goal than
    # the start, so the best node is the root and the failure path is the start alone.
    scenario = Scenario.from_vehicles(np.zeros((0, 4)), start_state(2), goal_lane=4)
    result = plan(scenario, lane_change_primitives([-LANE_CHANGE_STEER]))
    assert (result.success, result.reason) == (False, "tree_exhausted")
    assert result.n_nodes == 3  # lanes 1 and 0; the next change leaves the road
    assert result.path.shape == (1, 4) and len(result.primitives) == 0
    np.testing.assert_array_equal(result.path[0], scenario.start)


def test_plot_refuses_a_result_of_another_scenario_and_bad_settings():
    scenario = Scenario.from_seed(3)
    result = plan(scenario, keep_left_right())
    other = Scenario.from_vehicles(np.zeros((0, 4)), start_state(1), 3)  # another start: another scenario's plan
    with pytest.raises(ValueError, match="starts at .* not at the scenario's start .*planned on another scenario"):
        plot_plan(other, result)
    with pytest.raises(ValueError, match="plot_plan result must be a planner.search.PlanResult, got a NoneType"):
        plot_plan(scenario, None)
    with pytest.raises(ValueError, match="plot_plan ax must be a matplotlib.axes._axes.Axes, got a str"):
        plot_plan(scenario, result, "plan.png")  # a file name where the axes go
    for bad in (-1, 2.0, 10**10):  # 10**10 asked numpy for 74.5 GiB
        with pytest.raises(ValueError, match=r"n_snapshots must be an integer in \[0, 2000\]"):
            plot_plan(scenario, result, n_snapshots=bad)
    for bad in (-5.0, 0.0, float("nan"), float("inf")):  # -5 drew an inverted x axis and no traffic
        with pytest.raises(ValueError, match="window must be a finite number of metres > 0"):
            plot_plan(scenario, result, window=bad)
    # Not an AttributeError ('int' object has no attribute 'n_lanes'), nor a title "5lane 0 -> 1".
    with pytest.raises(TypeError, match="draw_lane_lines road must be a planner.road.Road, got a int"):
        draw_lane_lines(plt.gca(), 5)
    with pytest.raises(ValueError, match="plot_plan label must be a string"):
        plot_plan(scenario, result, label=5)
    assert plot_plan(scenario, result, n_snapshots=0).get_title()  # the path alone
