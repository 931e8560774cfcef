"""Heuristic-guided RRT over motion primitives (paper 6.3, appendix B.5).

The tree holds states with their time step. Each iteration picks an expandable
node - the one of lowest heuristic with probability ``1 - epsilon``, a uniformly
random one otherwise - and forward-simulates untried primitives from it through
the set's ``rollout`` (its output checked by ``planner.primitives.check_paths``):
one at a time, or all its untried ones in one batched call. A child is kept only
if none of its states collides with the traffic at the matching time step or
leaves the road (and, with a lattice, only if no node reached its state cell at
that time step). The search stops as soon as any simulated state passes the goal
test (the segment is cut there), when the sample budget is spent, or when no
node is left to expand.

A sample is one forward simulation of one primitive, so an all-at-once
expansion of ``k`` primitives counts ``k`` samples. A node is expandable while
it has untried primitives and one more primitive still ends within the horizon.

The tree lives in numpy arrays that double when full (at most ``budget + 1`` nodes), with
a heap for the best node and a swap-remove list for the random pick. The
planner's own cost is then mostly the fixed price of a few dozen small numpy
calls per expansion, shared by a node's primitives (``python -m planner.bench``
measures it; the README gives the figures).
"""

from __future__ import annotations

import heapq
import time
from dataclasses import dataclass

import numpy as np

from planner import collision, vehicle
from planner.fields import check_fields, check_instance, is_bool
from planner.primitives import (
    MAX_PRIMITIVES, MAX_STEPS, PRIMITIVE_SET_MEMBERS, PrimitiveSet, check_count, check_name, check_paths,
)
from planner.road import Road
from planner.scenario import Scenario

EXPANSIONS = ("all", "one")
MIN_CELL = 1e-6  #: smallest lattice cell size: smaller cells would overflow the integer cell keys
#: Why a search failed: ``budget``, the samples are spent (checked first, so also when the last expansion
#: the budget allowed left nothing to expand); ``tree_exhausted``, no node is left to expand; ``horizon``,
#: none is left and some were closed only because one more primitive would end past the horizon.
FAILURE_REASONS = ("budget", "tree_exhausted", "horizon")
INITIAL_NODES = 4096  #: the tree's first allocation; it doubles when full (the default budget fits)


@dataclass(frozen=True)
class PlanConfig:
    """Search settings; identical for every primitive set in a benchmark.

    ``budget`` is in samples (primitive simulations) and ``horizon`` in time steps
    of ``vehicle.DT``: 50 steps = 10 s = the environment's episode length, five
    2 s primitives deep. ``epsilon`` is the chance of expanding a uniformly random
    expandable node instead of the one of lowest heuristic. ``expand`` is
    ``"all"`` (all untried primitives of a node in one batched rollout) or
    ``"one"`` (one random untried primitive per iteration). ``seed`` drives the
    random node picks and the order of primitives tried one at a time (under
    ``"one"``, and in a last expansion the budget cuts short). ``lattice`` prunes
    the tree by state cells, as Hybrid A* does: a child whose state falls in a
    cell of ``(x, y, heading, speed)`` that a node already reached at the same
    time step is dropped (its sample still counts; the first node keeps the
    cell), so primitives that converge on the same states, as lane-keeping
    skills do, are not expanded twice. Off by default, as in the paper; its
    bookkeeping adds a set lookup per child.

    Defaults were picked by measurement (``python -m planner.bench --controls
    baselines/data/min_dispersion_{10,100}.npz --scenarios 100``, with
    ``--epsilon``, ``--budget``, ``--horizon`` varied): ``"all"`` is 7-22x faster
    in wall time than ``"one"`` (0.10 s against 0.75 s and 0.06 s against 1.3 s
    per 100 scenarios) at similar samples per solved scenario for n = 10 (91
    against 94) and 1.7x more for n = 100 (269 against 158); with ``"all"``,
    greedy ``epsilon = 0`` needs fewer samples than 0.1 (91 / 269 against
    130 / 289) at the same success, since the horizon makes the tree finite and
    exploration only reorders it; with ``"all"`` a budget of 5000 solves no more
    scenarios than 2000, and a horizon of 60 steps instead of 50 one more in 100 (n = 10).
    """

    budget: int = 2000
    horizon: int = 50
    epsilon: float = 0.0
    expand: str = "all"
    seed: int = 0
    lattice: tuple[float, ...] = ()  #: cell sizes (x m, y m, heading rad, speed m/s) or () for none

    def __post_init__(self) -> None:
        check_fields(self)
        if self.budget < 1:
            raise ValueError(f"budget must be an integer >= 1, got {self.budget!r}")
        if self.horizon < 1:
            raise ValueError(f"horizon must be an integer >= 1 (time steps), got {self.horizon!r}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"epsilon must be in [0, 1], got {self.epsilon!r}")
        if self.expand not in EXPANSIONS:
            raise ValueError(f"expand must be one of {EXPANSIONS}, got {self.expand!r}")
        if self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.lattice and (len(self.lattice) != vehicle.STATE_DIM or min(self.lattice) < MIN_CELL):
            raise ValueError(f"lattice must be () or 4 cell sizes >= {MIN_CELL} (x m, y m, heading rad, speed m/s), "
                             f"got {self.lattice!r}")


@dataclass(frozen=True, eq=False)
class PlanResult:
    """The outcome of one search.

    ``path[j]`` is the ego state at time step ``j``; segment ``k`` was driven by
    primitive ``primitives[k]`` and spans ``path[bounds[k] : bounds[k + 1] + 1]``.
    On failure the path leads to the tree node of lowest heuristic. Times are
    seconds (``time.perf_counter``): primitive generation (the set's ``rollout``
    call), collision and road checks, and everything else (search bookkeeping,
    including the check of each rollout's output).
    """

    success: bool
    reason: str | None  #: None on success, else one of FAILURE_REASONS
    path: np.ndarray
    primitives: np.ndarray
    bounds: np.ndarray
    n_samples: int
    n_nodes: int
    t_primitives: float
    t_collision: float
    t_search: float

    def segments(self) -> list[np.ndarray]:
        """The path split into its primitive segments, each ``(T_k + 1, 4)``."""
        return [self.path[a : b + 1] for a, b in zip(self.bounds[:-1], self.bounds[1:])]


def check_primitive_set(primitives: PrimitiveSet) -> None:
    """Refuse an object that does not declare the primitive interface, naming it, and a set's class."""
    if isinstance(primitives, type):  # class attributes pass the protocol test, and rollout lacks its self
        raise ValueError(f"a primitive set must be an instance, got the class {primitives.__name__}: "
                         f"pass {primitives.__name__}(...)")
    if not isinstance(primitives, PrimitiveSet):
        name = getattr(primitives, "name", None)
        what = f"primitive set {name!r}" if isinstance(name, str) else f"a {type(primitives).__name__}"
        missing = [m for m in PRIMITIVE_SET_MEMBERS if getattr(primitives, m, None) is None]  # None blocks a method
        raise ValueError(f"{what} lacks the PrimitiveSet interface ({', '.join(PRIMITIVE_SET_MEMBERS)}): "
                         f"it has no {', '.join(missing)}")
    name = primitives.name
    check_name(name)
    for attr, most in (("n_primitives", MAX_PRIMITIVES), ("n_steps", MAX_STEPS)):
        try:
            check_count(attr, getattr(primitives, attr), most)
        except ValueError as exc:
            raise ValueError(f"primitive set {name!r} declares a count it cannot have: {exc}") from None
    if not is_bool(primitives.adaptive):
        raise ValueError(f"primitive set {name!r} declares adaptive={primitives.adaptive!r}, expected True or False")


def check_plan_config(config: PlanConfig) -> None:
    """Refuse a search config that is not a ``PlanConfig`` (a dict of its fields would fail later, obscurely)."""
    check_instance("config", config, PlanConfig)


def check_horizon(config: PlanConfig, primitives: PrimitiveSet) -> None:
    """Refuse a horizon shorter than one primitive of the set: no path could ever be searched."""
    if config.horizon < primitives.n_steps:
        raise ValueError(f"horizon={config.horizon} steps is shorter than one primitive of {primitives.name!r} "
                         f"({primitives.n_steps} steps)")


def check_road(scenario: Scenario, primitives: PrimitiveSet) -> None:
    """Refuse a set that declares the road whose lanes it steers by (``road``, as
    ``baselines.lane_change.LaneChangePrimitives`` and learned skills do) on a scenario of another road:
    it would aim at centre lines that are not there, and plan worse without a word."""
    road = getattr(primitives, "road", None)
    if isinstance(road, Road) and road != scenario.road:
        raise ValueError(f"primitive set {primitives.name!r} steers by the lanes of {road}, but the scenario's road "
                         f"is {scenario.road}; plan it on scenarios of its road, or build a set for this one "
                         "(LaneChangePrimitives: road=scenario.road; learned skills know only the road they were "
                         "trained on)")


def _claim_new_cells(states: np.ndarray, step: int, cells: np.ndarray, seen: set) -> np.ndarray:
    """True for each state whose ``(step, cell)`` is new; those cells are then marked as reached."""
    keys = np.floor(states / cells).astype(np.int64).tolist()
    fresh = np.zeros(len(states), dtype=bool)
    for i, key in enumerate(keys):
        key = (step, *key)
        if key not in seen:
            seen.add(key)
            fresh[i] = True
    return fresh


def _invalid(paths: np.ndarray, start_step: int, scenario: Scenario) -> np.ndarray:
    """True for each ``(C, T + 1, 4)`` path that collides with traffic or leaves the road."""
    off_road = scenario.road.off_road(paths[:, 1:, 1]).any(axis=1)
    return off_road | collision.path_collides(paths, start_step, scenario.traffic)


class _Tree:
    """The search tree in arrays that double when full (room for ``capacity`` nodes at first) and its open set.

    Node ``i`` is reached at time step ``steps[i]`` in state ``states[i]``, by
    primitive ``primitive[i]`` from node ``parent[i]`` along ``segment[i]``. A node
    is open while it has untried primitives and may still be expanded; the open set
    is a heap by heuristic (greedy picks; closed nodes are dropped lazily) and a
    swap-remove list (uniform picks).
    """

    _PER_NODE = ("states", "steps", "parent", "primitive", "heuristic", "segment", "order", "n_tried", "is_open",
                 "open_pos")

    def __init__(self, capacity: int, n_primitives: int, n_steps: int, start: np.ndarray, h_start: float) -> None:
        self.n_primitives, self.n_steps = n_primitives, n_steps
        self.states = np.empty((capacity, vehicle.STATE_DIM))
        self.steps = np.empty(capacity, dtype=np.int64)
        self.parent = np.empty(capacity, dtype=np.int64)
        self.primitive = np.empty(capacity, dtype=np.int64)
        self.heuristic = np.empty(capacity)
        self.segment = np.empty((capacity, n_steps + 1, vehicle.STATE_DIM))  # the path into each node
        self.order = np.empty((capacity, n_primitives), dtype=np.int64)  # random primitive order, drawn lazily
        self.n_tried = np.zeros(capacity, dtype=np.int64)  # zero-filled (and in _grow): a new node has tried none
        self.is_open = np.zeros(capacity, dtype=bool)
        self.open_pos = np.empty(capacity, dtype=np.int64)
        self.all_indices = np.arange(n_primitives)
        self.states[0], self.steps[0], self.parent[0], self.heuristic[0] = start, 0, -1, h_start
        self.size = 1
        self.heap: list[tuple[float, int]] = [(float(h_start), 0)]
        self.open_nodes = [0]
        self.is_open[0], self.open_pos[0] = True, 0

    def pick(self, rng: np.random.Generator, epsilon: float) -> int:
        """An open node: uniformly random with probability ``epsilon``, else the one of lowest heuristic."""
        if epsilon > 0.0 and rng.random() < epsilon:
            return self.open_nodes[int(rng.integers(len(self.open_nodes)))]
        while not self.is_open[self.heap[0][1]]:
            heapq.heappop(self.heap)
        return self.heap[0][1]

    def take_untried(self, node: int, k: int, rng: np.random.Generator) -> np.ndarray:
        """The next ``k`` untried primitives of ``node`` (in a random order drawn at its first
        expansion, unless all run at once); the node closes when none is left."""
        tried = int(self.n_tried[node])
        if k == self.n_primitives:
            indices = self.all_indices
        else:
            if tried == 0:
                self.order[node] = rng.permutation(self.n_primitives)
            indices = self.order[node, tried : tried + k]
        self.n_tried[node] = tried + k
        if tried + k == self.n_primitives:  # fully tried: swap-remove from the open list
            self.is_open[node] = False
            last = self.open_nodes.pop()
            if last != node:
                self.open_nodes[self.open_pos[node]] = last
                self.open_pos[last] = self.open_pos[node]
        return indices

    def add(self, parent: int, paths: np.ndarray, primitives: np.ndarray, heuristic: np.ndarray, expandable: bool) -> None:
        """Children of ``parent`` at the ends of ``paths``, open when ``expandable``."""
        if self.size + len(paths) > len(self.steps):
            self._grow(self.size + len(paths))
        new = slice(self.size, self.size + len(paths))
        self.segment[new] = paths
        self.states[new] = paths[:, -1]
        self.steps[new] = self.steps[parent] + self.n_steps
        self.parent[new] = parent
        self.primitive[new] = primitives
        self.heuristic[new] = heuristic
        if expandable:
            for child, h_child in zip(range(new.start, new.stop), heuristic.tolist()):
                heapq.heappush(self.heap, (h_child, child))
                self.open_pos[child] = len(self.open_nodes)
                self.open_nodes.append(child)
            self.is_open[new] = True
        self.size = new.stop

    def _grow(self, needed: int) -> None:
        """Room for at least ``needed`` nodes: every per-node array doubles (or more), keeping its rows."""
        capacity = max(needed, 2 * len(self.steps))
        for name in self._PER_NODE:
            old = getattr(self, name)
            grown = (np.zeros if name in ("n_tried", "is_open") else np.empty)((capacity, *old.shape[1:]), old.dtype)
            grown[: len(old)] = old
            setattr(self, name, grown)

    def path_to(self, node: int, tail: tuple[int, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The path from the root to ``node`` (then along a cut ``tail``): states, primitives, bounds."""
        chain = []
        while node > 0:
            chain.append(node)
            node = int(self.parent[node])
        pieces = [(int(self.primitive[n]), self.segment[n]) for n in reversed(chain)]
        if tail is not None:
            pieces.append(tail)
        path = [self.states[0][None]] + [piece[1:] for _, piece in pieces]
        bounds = np.cumsum([0] + [len(piece) - 1 for _, piece in pieces])
        prims = np.array([index for index, _ in pieces], dtype=np.int64)
        return np.concatenate(path), prims, bounds


def _first_valid_goal(
    paths: np.ndarray, goal: np.ndarray, invalid: np.ndarray, start_step: int, scenario: Scenario
) -> tuple[int, np.ndarray] | None:
    """The earliest goal-reaching path, cut at its first goal state, whose cut part is valid.

    A path that collides only after reaching the goal still counts: its cut part
    is checked on its own. Returns ``(row in paths, cut path)`` or None.
    """
    n_states = goal.shape[1]
    first = np.where(goal.any(axis=1), goal.argmax(axis=1), n_states)
    for row in np.argsort(first, kind="stable"):
        if first[row] == n_states:
            break
        cut = paths[row : row + 1, : first[row] + 2]
        if not invalid[row] or not _invalid(cut, start_step, scenario)[0]:
            return int(row), cut[0]
    return None


def plan(scenario: Scenario, primitives: PrimitiveSet, config: PlanConfig = PlanConfig()) -> PlanResult:
    """Search a collision-free path of primitives from ``scenario.start`` to its goal lane."""
    check_instance("plan scenario", scenario, Scenario)  # once: collision.path_collides reads its traffic unchecked
    check_plan_config(config)
    check_primitive_set(primitives)
    check_horizon(config, primitives)
    check_road(scenario, primitives)
    n_prims, n_steps = int(primitives.n_primitives), int(primitives.n_steps)
    t_start = time.perf_counter()
    t_primitives = t_collision = 0.0
    rng = np.random.default_rng(config.seed)
    budget = config.budget
    per_expansion = 1 if config.expand == "one" else n_prims
    # Each expansion adds at most as many nodes as samples; a large budget grows the tree only as it is used.
    tree = _Tree(min(budget, INITIAL_NODES) + 1, n_prims, n_steps, scenario.start, float(scenario.heuristic(scenario.start)))
    hit_horizon = False
    cells = np.asarray(config.lattice)
    seen: set[tuple[int, ...]] = set()  # (time step, cell) of every child kept, when a lattice is used
    n_samples = 0
    goal_node, goal_tail = 0, None  # the node the path ends at, and a cut last segment
    reason: str | None = None if scenario.is_goal(scenario.start) else "budget"  # None once a goal is reached

    while reason is not None and n_samples < budget:
        if not tree.open_nodes:
            reason = "horizon" if hit_horizon else "tree_exhausted"
            break
        node = tree.pick(rng, config.epsilon)
        k = min(per_expansion, n_prims - int(tree.n_tried[node]), budget - n_samples)
        indices = tree.take_untried(node, k, rng)
        step = int(tree.steps[node])

        starts = tree.states[node : node + 1].repeat(k, axis=0)
        t0 = time.perf_counter()
        paths = primitives.rollout(starts, indices)
        t_primitives += time.perf_counter() - t0
        paths = check_paths(primitives, starts, paths)
        t1 = time.perf_counter()
        invalid = _invalid(paths, step, scenario)
        t_collision += time.perf_counter() - t1
        n_samples += k

        goal = scenario.is_goal(paths[:, 1:])
        if goal.any():
            t1 = time.perf_counter()
            found = _first_valid_goal(paths, goal, invalid, step, scenario)
            t_collision += time.perf_counter() - t1
            if found is not None:
                row, cut = found
                goal_node, goal_tail, reason = node, (int(indices[row]), cut), None
                break

        valid = ~invalid
        if config.lattice:
            valid[valid] = _claim_new_cells(paths[valid, -1], step + n_steps, cells, seen)
        n_new = int(np.count_nonzero(valid))
        if n_new:
            children, child_primitives = (paths, indices) if n_new == k else (paths[valid], indices[valid])
            expandable = step + 2 * n_steps <= config.horizon  # one more primitive still ends within the horizon
            tree.add(node, children, child_primitives, scenario.heuristic(children[:, -1]), expandable)
            hit_horizon |= not expandable

    if reason is not None:  # failure: report the way to the node closest to the goal
        goal_node = int(np.argmin(tree.heuristic[: tree.size]))
    path, prims, bounds = tree.path_to(goal_node, goal_tail)
    t_total = time.perf_counter() - t_start
    return PlanResult(
        success=reason is None,
        reason=reason,
        path=path,
        primitives=prims,
        bounds=bounds,
        n_samples=n_samples,
        n_nodes=tree.size,
        t_primitives=t_primitives,
        t_collision=t_collision,
        t_search=t_total - t_primitives - t_collision,
    )
