"""The lane-change planning task of appendix B.4: traffic, a start state and a goal lane.

A scenario is what ``planner.search.plan`` solves. It holds the goal test and the
search heuristic, both batched over any number of states, so every planner and
metric reads the goal the same way.

Goal (paper B.4): the ego's lateral position is within ``GOAL_LATERAL_TOL`` of
the goal lane's centre line and its heading within ``GOAL_HEADING_TOL`` of the
road direction, boundaries included.

Heuristic (paper B.5, "the L2 norm of heading deviation and lateral distance to
the goal lane"): ``sqrt((dy / GOAL_LATERAL_TOL)^2 + (theta / GOAL_HEADING_TOL)^2)``.
Each term is divided by its goal tolerance, so both are in units of "tolerances
away" and the goal region is the unit box: 0.05 rad of heading weighs as much as
0.5 m of lateral distance. Raw SI units (weights 1, 1) make heading all but
invisible next to metres, so the search picks nodes close to the goal lane but
pointing across it: on 200 benchmark scenarios the min-dispersion sets n = 10 /
100 needed 87 / 487 samples per solved scenario with weights (1, 1) against
74 / 238 with these (same success; a heading-to-lateral ratio of 40 gave 79 / 238).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numba
import numpy as np

from planner import collision, vehicle
from planner.fields import (check_fields, check_finite, check_instance, check_shape, float_array, is_finite_real,
                            seeded_generator)
from planner.road import CRUISE_SPEED, ROAD, Road
from planner.traffic import TrafficConfig, TrafficScene, generate_traffic

GOAL_LATERAL_TOL = 0.5  #: m, |y - goal lane centre| at the goal (paper B.4)
GOAL_HEADING_TOL = 0.05  #: rad, |theta| at the goal (paper B.4)
LATERAL_WEIGHT = 1.0 / GOAL_LATERAL_TOL  #: heuristic weight of lateral distance, 1/m
HEADING_WEIGHT = 1.0 / GOAL_HEADING_TOL  #: heuristic weight of heading deviation, 1/rad


# The goal test and the heuristic as compiled ufuncs: the search calls them on a
# few dozen states per expansion, where one ufunc call beats five numpy calls.
@numba.vectorize(["boolean(float64, float64, float64)"], cache=True)
def _is_goal(y: float, theta: float, goal_y: float) -> bool:
    return abs(y - goal_y) <= GOAL_LATERAL_TOL and abs(theta) <= GOAL_HEADING_TOL


@numba.vectorize(["float64(float64, float64, float64)"], cache=True)
def _heuristic(y: float, theta: float, goal_y: float) -> float:
    return math.hypot(LATERAL_WEIGHT * (y - goal_y), HEADING_WEIGHT * theta)


def _states(states: np.ndarray) -> np.ndarray:
    """``states`` as a float array of ``(..., 4)`` vehicle states (a cheap check: the planner's hot path)."""
    states = np.asarray(states, dtype=float)
    if states.shape[-1:] != (vehicle.STATE_DIM,):
        raise ValueError(f"vehicle states must have shape (..., 4), got {states.shape}")
    return states


class StartCollisionError(ValueError):
    """A scenario whose ego starts overlapping a vehicle."""


@dataclass(frozen=True, eq=False)
class Scenario:
    """Reach ``goal_lane`` from ``start`` (``(x, y, theta, v)`` at time step 0) through ``traffic``."""

    traffic: TrafficScene
    start: np.ndarray
    goal_lane: int
    road: Road = field(default=ROAD)

    def __post_init__(self) -> None:
        check_fields(self)
        check_instance("Scenario.traffic", self.traffic, TrafficScene)
        check_instance("Scenario.road", self.road, Road)
        start = float_array("scenario start", self.start)  # a copy: the caller's array stays theirs
        check_shape("scenario start", start, (vehicle.STATE_DIM,))
        check_finite("scenario start", start)
        if self.traffic.road != self.road:
            raise ValueError(f"the traffic's road {self.traffic.road} is not the scenario's road {self.road}")
        if self.traffic.dt != vehicle.DT:  # the ego's states are vehicle.DT apart, the traffic's are dt apart
            raise ValueError(f"the traffic's time step {self.traffic.dt} s is not the vehicle model's control "
                             f"period {vehicle.DT} s, which the planner steps the ego by")
        if not vehicle.MIN_SPEED <= start[3] <= vehicle.MAX_SPEED:
            raise ValueError(f"scenario start speed must be in [{vehicle.MIN_SPEED}, {vehicle.MAX_SPEED}] m/s, got {start[3]}")
        if not -math.pi <= start[2] <= math.pi:
            raise ValueError(f"scenario start heading must be in [-pi, pi] rad, got {start[2]}")
        if not 0 <= self.goal_lane < self.road.n_lanes:
            raise ValueError(f"goal_lane must be in [0, {self.road.n_lanes - 1}], got {self.goal_lane}")
        if self.road.off_road(start[1]):
            raise ValueError(f"scenario start y={start[1]} is off the road [0, {self.road.width}]")
        if collision.path_collides(start[None, None], 0, self.traffic)[0]:
            others = self.traffic.states_at(0)
            hits = collision.overlaps(np.broadcast_to(start, others.shape), others)
            # At a footprint's edge the compiled test and this one may round apart: then the nearest vehicle.
            hit = others[hits][0] if hits.any() else others[np.argmin(np.hypot(*(others[:, :2] - start[:2]).T))]
            message = (f"scenario start (x={start[0]:g}, y={start[1]:g}) collides at time step 0 with the vehicle "
                       f"at (x={hit[0]:g}, y={hit[1]:g})")
            width = 2 * collision.HALF_WIDTH  # of the inflated footprint
            if self.road.lane_width <= width:
                message += (f"; this road's {self.road.lane_width:g} m lanes are no wider than a footprint "
                            f"({width:g} m inflated), so vehicles in neighbouring lanes overlap")
            raise StartCollisionError(message)
        start.setflags(write=False)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal_lane", int(self.goal_lane))

    @classmethod
    def from_seed(
        cls,
        seed: int | Sequence[int] | np.random.SeedSequence,
        traffic_config: TrafficConfig = TrafficConfig(),
        road: Road = ROAD,
        speed: float = CRUISE_SPEED,
    ) -> "Scenario":
        """A random scenario of paper B.4, every draw from one generator seeded by ``seed`` (an integer >= 0,
        a sequence of them such as ``(run_seed, episode)``, or a ``SeedSequence``).

        The ego starts at ``x = 0`` on the centre of a uniformly random lane, heading
        0, at ``speed``; the goal lane is uniform over the other lanes; traffic is
        drawn around the ego as in REFERENCE section 5.
        """
        check_instance("Scenario.from_seed traffic_config", traffic_config, TrafficConfig)
        check_instance("Scenario.from_seed road", road, Road)
        if not is_finite_real(speed):  # True would start at 1 m/s, "21" would pass as text
            raise ValueError(f"Scenario.from_seed speed must be a finite number of m/s, got {speed!r}")
        if road.n_lanes < 2:
            raise ValueError("a lane-change scenario needs a road of at least 2 lanes")
        rng = seeded_generator(seed, "Scenario.from_seed: seed")
        start_lane = int(rng.integers(road.n_lanes))
        goal_lane = int(rng.choice([lane for lane in range(road.n_lanes) if lane != start_lane]))
        traffic = generate_traffic(rng, start_lane, ego_x=0.0, config=traffic_config, road=road)
        start = np.array([0.0, road.lane_center(start_lane), 0.0, speed])
        try:
            return cls(traffic, start, goal_lane, road)
        except StartCollisionError as error:
            length = 2 * collision.HALF_LENGTH
            if min(traffic_config.clear_behind, traffic_config.clear_ahead) > length:
                raise  # the start lane was cleared enough: the message says what else it is
            raise StartCollisionError(
                f"{error}; the traffic config clears the start lane only for dx in (-{traffic_config.clear_behind:g}, "
                f"{traffic_config.clear_ahead:g}) m, and both bounds must exceed a footprint's inflated length, "
                f"{length:g} m") from None

    @classmethod
    def from_vehicles(
        cls,
        vehicles: np.ndarray | list,
        start: np.ndarray | list,
        goal_lane: int,
        road: Road = ROAD,
    ) -> "Scenario":
        """A scenario from explicit traffic states ``(N, 4)`` and an ego ``start`` ``(4,)``, both ``(x, y, theta, v)``
        at time step 0 (``TrafficScene`` says what vehicles may be; lists and any real dtype are fine).

        The ego must not overlap a vehicle at step 0 (``StartCollisionError``); ``goal_lane`` may be its
        start lane, which a start within the goal tolerance solves with no sample.
        """
        return cls(TrafficScene(vehicles, road=road), start, goal_lane, road)  # type: ignore[arg-type]  # copied as arrays

    @property
    def start_lane(self) -> int:
        """The lane the ego starts in (0 is the rightmost)."""
        return int(self.road.lane_index(self.start[1]))

    @cached_property
    def goal_y(self) -> float:
        """Lateral position of the goal lane's centre line."""
        return float(self.road.lane_center(self.goal_lane))

    def is_goal(self, states: np.ndarray) -> np.ndarray:
        """True where states ``(..., 4)`` satisfy the goal test (boundaries inclusive)."""
        states = _states(states)
        return _is_goal(states[..., 1], states[..., 2], self.goal_y)

    def heuristic(self, states: np.ndarray) -> np.ndarray:
        """Weighted L2 norm of lateral distance to the goal lane's centre and heading deviation."""
        states = _states(states)
        return _heuristic(states[..., 1], states[..., 2], self.goal_y)
