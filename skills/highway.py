"""The highway of paper 5.2.2, with or without the traffic of appendix B.3.

The ego starts at ``x = 0`` on a lane centre, heading 0, at 21 m/s, and is moved by
``planner.vehicle.step``. An episode ends when ``x`` passes ``goal_x``, the ego
leaves the road, collides (traffic only), or after ``max_steps`` periods
(truncation). Observations are the named features of REFERENCE section 4;
``observe_ego`` is also what turns planner states into policy inputs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from planner import collision, vehicle
from planner.fields import check_fields, check_finite
from planner.primitives import check_steps
from planner.road import CRUISE_SPEED, ROAD, Road, center_of, lane_at, line_margin
from planner.traffic import TrafficConfig, drive_straight, generate_traffic
from skills.features import Feature, FeatureLayout
from skills.mirror import ObsMirror

SENSING_RANGE = 50.0  #: neighbours farther than this are not seen
#: neighbour slots: (name, lane delta, front?)
NEIGHBOUR_SLOTS = (
    ("front", 0, True),
    ("rear", 0, False),
    ("left_front", 1, True),
    ("left_rear", 1, False),
    ("right_front", -1, True),
    ("right_rear", -1, False),
)
_SLOT_DELTA = np.array([delta for _, delta, _ in NEIGHBOUR_SLOTS])
_SLOT_FRONT = np.array([front for _, _, front in NEIGHBOUR_SLOTS])

# Network-input normalisation: (value - offset) / scale puts each feature in about [-1, 1] on the
# paper's road; 0.85 m is a line distance in the middle of the lane, (3.7 - 2.0) / 2.
_HALF_LANE = ROAD.lane_width / 2
EGO_FEATURES = [
    Feature("y", offset=ROAD.width / 2, scale=ROAD.width / 2),
    Feature("heading", scale=0.2),
    Feature("speed", offset=CRUISE_SPEED, scale=5.0),
    Feature("lane_offset", scale=_HALF_LANE),
    Feature("dist_left_line", offset=0.85, scale=_HALF_LANE),
    Feature("dist_right_line", offset=0.85, scale=_HALF_LANE),
    Feature("lane", width=ROAD.n_lanes, offset=1 / ROAD.n_lanes, scale=0.4),
]
NEIGHBOUR_FEATURES = [  # dx, dy (up to two lanes), heading, dv
    Feature(name, width=4, scale=(SENSING_RANGE, 2 * ROAD.lane_width, 0.2, 5.0)) for name, _, _ in NEIGHBOUR_SLOTS
]
EGO_LAYOUT = FeatureLayout(EGO_FEATURES)
TRAFFIC_LAYOUT = FeatureLayout(EGO_FEATURES + NEIGHBOUR_FEATURES)
_LANES = EGO_LAYOUT.columns("lane")  # the one-hot lane columns
_FIRST_LANE_COLUMN, _N_LANE_COLUMNS = _LANES.start, _LANES.stop - _LANES.start


def ego_mirror(road: Road = ROAD) -> ObsMirror:
    """The ego observation seen across ``road``'s centre line (``skills.mirror``).

    ``y -> width - y``, heading and lane offset negated, the two line distances
    swapped, lanes numbered from the other side; steering (action column 1)
    flips. Tested against ``observe_ego`` of mirrored states.
    """
    perm, sign, shift = np.arange(EGO_LAYOUT.dim), np.ones(EGO_LAYOUT.dim), np.zeros(EGO_LAYOUT.dim)
    for name in ("y", "heading", "lane_offset"):
        sign[EGO_LAYOUT.columns(name)] = -1.0
    shift[EGO_LAYOUT.columns("y")] = road.width
    left, right = EGO_LAYOUT.columns("dist_left_line"), EGO_LAYOUT.columns("dist_right_line")
    perm[left], perm[right] = perm[right].copy(), perm[left].copy()
    lanes = EGO_LAYOUT.columns("lane")
    perm[lanes] = perm[lanes][::-1].copy()
    return ObsMirror(tuple(perm.tolist()), tuple(sign.tolist()), tuple(shift.tolist()), action_sign=(1.0, -1.0))


EGO_MIRROR = ego_mirror()  #: the mirror of the paper's road


@dataclass(frozen=True)
class HighwayConfig:
    """Highway episode settings (defaults: REFERENCE section 2)."""

    traffic: bool = False
    start_lane: str | int = "middle"  #: "middle", "random", or a lane index
    start_speed: float = CRUISE_SPEED
    goal_x: float = 200.0
    max_steps: int = 50
    traffic_config: TrafficConfig = field(default_factory=TrafficConfig)

    def __post_init__(self) -> None:
        check_fields(self)
        if isinstance(self.traffic_config, dict):  # as skill files store it
            try:
                object.__setattr__(self, "traffic_config", TrafficConfig(**self.traffic_config))
            except TypeError as exc:  # an unknown field name
                raise ValueError(f"traffic_config: {exc}") from None
        elif not isinstance(self.traffic_config, TrafficConfig):
            raise ValueError(f"traffic_config must be a TrafficConfig or a dict of its fields, "
                             f"got {self.traffic_config!r}")
        if isinstance(self.start_lane, str):
            if self.start_lane not in ("middle", "random"):
                raise ValueError(f"start_lane must be 'middle', 'random' or a lane index, got {self.start_lane!r}")
        elif not 0 <= int(self.start_lane) < ROAD.n_lanes:
            raise ValueError(f"start_lane must be in [0, {ROAD.n_lanes - 1}], got {self.start_lane}")
        if not vehicle.MIN_SPEED <= self.start_speed <= vehicle.MAX_SPEED:
            raise ValueError(f"start_speed must be in [0, 40] m/s, got {self.start_speed}")
        check_steps("max_steps", self.max_steps)
        if not self.goal_x > 0:
            raise ValueError(f"goal_x must be > 0, got {self.goal_x}")


def observe_ego(states: np.ndarray, road: Road = ROAD) -> np.ndarray:
    """Ego features (``EGO_LAYOUT``) of ``(..., 4)`` vehicle states, as float32.

    One compiled loop over the rows (the planner calls this every period on
    about ten rows) built from ``planner.road``'s lane formulas.
    """
    states = np.asarray(states, dtype=float)
    if states.shape[-1:] != (vehicle.STATE_DIM,):  # the loop reads unchecked
        raise ValueError(f"vehicle states to observe must have shape (..., 4), got {states.shape}")
    check_finite("vehicle states to observe", states)
    if road.n_lanes != _N_LANE_COLUMNS:
        raise ValueError(f"the ego observation has {_N_LANE_COLUMNS} lane columns, the road {road.n_lanes} lanes")
    obs = np.empty((*states.shape[:-1], EGO_LAYOUT.dim), dtype=np.float32)
    _observe_ego(states.reshape(-1, vehicle.STATE_DIM), road.lane_width, road.n_lanes, obs.reshape(-1, EGO_LAYOUT.dim))
    return obs


@numba.njit(cache=True)
def _observe_ego(states: np.ndarray, lane_width: float, n_lanes: int, out: np.ndarray) -> None:
    """``EGO_FEATURES`` in order: y, heading, speed, lane offset, the two line distances, one-hot lane."""
    for i in range(len(states)):
        y, heading = states[i, 1], states[i, 2]
        lane = lane_at(y, lane_width, n_lanes)
        offset = y - center_of(lane, lane_width)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = y, heading, states[i, 3], offset
        margin = line_margin(heading, lane_width)
        out[i, 4], out[i, 5] = margin - offset, margin + offset  # Road.line_distances
        for k in range(n_lanes):
            out[i, _FIRST_LANE_COLUMN + k] = 1.0 if k == lane else 0.0


def observe_neighbours(
    ego: np.ndarray, others: np.ndarray, valid: np.ndarray, road: Road = ROAD
) -> np.ndarray:
    """The six neighbour slots of appendix B.1 for ``(E, 4)`` egos among ``(E, N, 4)`` vehicles.

    Each slot is ``(dx, dy, heading, dv)`` of the nearest vehicle within
    ``SENSING_RANGE`` in that lane and direction. An empty slot reads as a
    placeholder vehicle at the sensing range in the slot's lane:
    ``(+-50, lane_delta * lane_width, 0, 0)``.
    """
    # All six slots at once as (6, E, N) masks: one argmin instead of one per slot.
    dx = others[..., 0] - ego[:, None, 0]
    lane_delta = road.lane_index(others[..., 1]) - road.lane_index(ego[:, 1])[:, None]
    visible = valid & (np.abs(dx) <= SENSING_RANGE)
    in_slot = visible & ((dx >= 0) == _SLOT_FRONT[:, None, None]) & (lane_delta == _SLOT_DELTA[:, None, None])
    key = np.where(in_slot, np.abs(dx), np.inf)
    nearest = key.argmin(axis=2)  # (6, E)
    found = np.take_along_axis(key, nearest[..., None], axis=2) < np.inf  # (6, E, 1)
    picked = others[np.arange(len(ego)), nearest]  # (6, E, 4)
    relative = picked - ego
    relative[..., 2] = picked[..., 2]  # the neighbour's own heading, not the difference
    placeholder = np.zeros((len(NEIGHBOUR_SLOTS), 1, 4))
    placeholder[:, 0, 0] = np.where(_SLOT_FRONT, SENSING_RANGE, -SENSING_RANGE)
    placeholder[:, 0, 1] = _SLOT_DELTA * road.lane_width
    out = np.where(found, relative, placeholder).astype(np.float32)
    return out.transpose(1, 0, 2).reshape(len(ego), -1)


class HighwayCore:
    """``num_envs`` highway episodes stepped together; no autoreset (see ``skills.envs``)."""

    STATE = ("states", "steps", "collided", "traffic0", "traffic_count")  #: where every episode is

    def __init__(self, num_envs: int, config: HighwayConfig = HighwayConfig(), road: Road = ROAD) -> None:
        self.num_envs = num_envs
        self.config = config
        self.road = road
        self.layout = TRAFFIC_LAYOUT if config.traffic else EGO_LAYOUT
        self.mirror = None if config.traffic else ego_mirror(road)  #: neighbour slots have no mirror defined
        self.obs_low = np.full(self.layout.dim, -np.inf, dtype=np.float32)
        self.obs_high = np.full(self.layout.dim, np.inf, dtype=np.float32)
        self.states = np.zeros((num_envs, vehicle.STATE_DIM))
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.collided = np.zeros(num_envs, dtype=bool)
        # Traffic, padded to the most vehicles a scene can hold: states at step 0 and how many are real.
        capacity = config.traffic_config.max_vehicles(road) if config.traffic else 0
        self.traffic0 = np.zeros((num_envs, capacity, vehicle.STATE_DIM))
        self.traffic_count = np.zeros(num_envs, dtype=np.int64)

    def _start_lane(self, rng: np.random.Generator) -> int:
        """The lane a new episode starts on, as ``config.start_lane`` says (drawn with ``rng`` if "random")."""
        if self.config.start_lane == "middle":
            return self.road.n_lanes // 2
        if self.config.start_lane == "random":
            return int(rng.integers(self.road.n_lanes))
        return int(self.config.start_lane)

    def reset(self, mask: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Start new episodes in the masked environments, drawing from their own generators."""
        for i in np.flatnonzero(mask):
            lane = self._start_lane(rngs[i])
            self.states[i] = (0.0, self.road.lane_center(lane), 0.0, self.config.start_speed)
            if self.config.traffic:
                scene = generate_traffic(rngs[i], lane, config=self.config.traffic_config, road=self.road)
                self.traffic0[i, :scene.n_vehicles] = scene.initial
                self.traffic_count[i] = scene.n_vehicles
        self.steps[mask] = 0
        self.collided[mask] = False

    def traffic_now(self) -> tuple[np.ndarray, np.ndarray]:
        """Traffic states at each environment's current step ``(E, N, 4)`` and which rows are real."""
        valid = np.arange(self.traffic0.shape[1]) < self.traffic_count[:, None]
        return drive_straight(self.traffic0, self.steps * vehicle.DT), valid

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance all environments; return ``(terminated, truncated)``."""
        self.states = vehicle.step(self.states, actions)
        self.steps += 1
        terminated = self.road.off_road(self.states[:, 1]) | (self.states[:, 0] > self.config.goal_x)
        if self.config.traffic:
            self.collided = collision.egos_collide(self.states, self.steps * vehicle.DT, self.traffic0, self.traffic_count)
            terminated |= self.collided
        return terminated, (self.steps >= self.config.max_steps) & ~terminated

    def observe(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Observations of all environments, or of the ``mask``-ed ones only (after a partial reset)."""
        rows = slice(None) if mask is None else mask
        ego = observe_ego(self.states[rows], self.road)
        if not self.config.traffic:
            return ego
        traffic, valid = self.traffic_now()
        neighbours = observe_neighbours(self.states[rows], traffic[rows], valid[rows], self.road)
        return np.concatenate([ego, neighbours], axis=1)

    def info(self) -> dict[str, np.ndarray]:
        """Per-environment arrays: the vehicle state, its lane, whether it is off the road and has collided."""
        return {
            "state": self.states.copy(),
            "lane": self.road.lane_index(self.states[:, 1]),
            "off_road": self.road.off_road(self.states[:, 1]),
            "collision": self.collided.copy(),
        }
