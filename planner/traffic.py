"""Traffic scenes of appendix B.3: vehicles on lane centres at constant speed.

Per lane, candidate slots every ``slot_spacing`` metres over ``window`` around the
ego's start; each slot holds a vehicle with probability ``p_occupied``; each lane
shifts its slots by its own random offset in ``offset_range`` (REFERENCE section 5).
Vehicles in the ego's start lane too close to the ego are removed so that no
episode starts in collision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner import vehicle
from planner.fields import (check_fields, check_finite, check_instance, check_shape, float_array, is_finite_real,
                            seeded_generator)
from planner.road import CRUISE_SPEED, ROAD, Road

#: Most candidate slots per lane. Every collision test scans every vehicle of a scene, and the vector
#: environments pad each episode's traffic to ``n_lanes x`` slots rows: 10 000 (250 km of road at the
#: default 25 m, 625 times the default's 16 slots) keeps 64 episodes of 5 lanes at 100 MB.
MAX_SLOTS = 10_000


@dataclass(frozen=True)
class TrafficConfig:
    """How traffic is populated (defaults: the paper's appendix B.3), at most ``MAX_SLOTS`` slots per lane."""

    slot_spacing: float = 25.0
    window: tuple[float, float] = (-200.0, 200.0)
    p_occupied: float = 0.4
    offset_range: tuple[float, float] = (1.0, 25.0)
    speed: float = CRUISE_SPEED
    clear_behind: float = 10.0  #: start-lane vehicles with dx in (-clear_behind, clear_ahead) are removed
    clear_ahead: float = 25.0

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.slot_spacing > 0:
            raise ValueError(f"slot_spacing must be > 0, got {self.slot_spacing}")
        if not self.window[0] < self.window[1]:
            raise ValueError(f"window must be (low, high) with low < high, got {self.window}")
        if not 0.0 <= self.p_occupied <= 1.0:
            raise ValueError(f"p_occupied must be in [0, 1], got {self.p_occupied}")
        n_slots = (self.window[1] - self.window[0]) / self.slot_spacing  # np.arange's count, before its ceil
        if not n_slots <= MAX_SLOTS:  # inf too: a window wider than a float can hold
            raise ValueError(f"slot_spacing={self.slot_spacing!r} over window={self.window!r} gives {n_slots:.3g} slots "
                             f"per lane, more than MAX_SLOTS = {MAX_SLOTS}: widen slot_spacing or narrow the window")
        if not 0 <= self.offset_range[1] - self.offset_range[0] < math.inf:  # numpy cannot draw from a wider one
            raise ValueError(f"offset_range must be (low, high) with low <= high and a finite width, "
                             f"got {self.offset_range}")
        if not vehicle.MIN_SPEED <= self.speed <= vehicle.MAX_SPEED:
            raise ValueError(f"speed must be in [0, 40] m/s, got {self.speed}")
        if not self.clear_behind >= 0 or not self.clear_ahead >= 0:
            raise ValueError(f"clear_behind and clear_ahead must be >= 0, got {self.clear_behind}, {self.clear_ahead}")

    def slots(self) -> np.ndarray:
        """Candidate slot positions of one lane relative to the ego, before the lane's offset."""
        return np.arange(*self.window, self.slot_spacing)

    def max_vehicles(self, road: Road = ROAD) -> int:
        """The most vehicles a scene can hold: every slot of every lane occupied."""
        return road.n_lanes * len(self.slots())


def drive_straight(initial: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """States of straight-driving vehicles ``(..., N, 4)`` after ``t`` seconds (``t`` broadcasts
    against the leading dimensions, with ``N`` added): ``x`` advances by ``v * t``."""
    x = initial[..., 0] + initial[..., 3] * np.asarray(t, dtype=float)[..., None]
    states = np.broadcast_to(initial, (*x.shape, initial.shape[-1])).copy()
    states[..., 0] = x
    return states


@dataclass(frozen=True)
class TrafficScene:
    """Vehicles driving straight at constant speed; ``initial`` is ``(N, 4)`` at step 0.

    Each row is ``(x, y, theta, v)`` as the ego's: ``x`` m along the road, ``y`` m from its right edge
    (on the road, ``[0, road.width]``), heading ``theta`` 0, speed ``v`` in ``[MIN_SPEED, MAX_SPEED]``
    m/s (forward only). Vehicles are not checked against each other: two may overlap.
    """

    initial: np.ndarray
    dt: float = vehicle.DT
    road: Road = field(default=ROAD)

    def __post_init__(self) -> None:
        check_fields(self)
        check_instance("TrafficScene.road", self.road, Road)
        if not self.dt > 0:
            raise ValueError(f"dt must be > 0 s, got {self.dt}")
        initial = float_array("traffic vehicle states", self.initial)  # a copy, so validation cannot be bypassed
        if initial.size == 0:  # no vehicle, in any empty shape
            initial = initial.reshape(0, vehicle.STATE_DIM)
        check_shape("traffic vehicle states", initial, (None, vehicle.STATE_DIM))
        check_finite("traffic vehicle states", initial)
        turned = np.flatnonzero(initial[:, 2] != 0.0)
        if len(turned):  # a speed here is the likeliest cause: columns in another order
            raise ValueError(f"traffic vehicles must drive straight (heading 0): vehicle {turned[0]} has heading "
                             f"{initial[turned[0], 2]} (column 2 of its state (x, y, theta, v))")
        off = np.flatnonzero(self.road.off_road(initial[:, 1]))
        if len(off):
            raise ValueError(f"traffic vehicle {off[0]} is off the road: y={initial[off[0], 1]} outside [0, {self.road.width}]")
        bad_speed = np.flatnonzero((initial[:, 3] < vehicle.MIN_SPEED) | (initial[:, 3] > vehicle.MAX_SPEED))
        if len(bad_speed):
            raise ValueError(f"traffic vehicle {bad_speed[0]} has speed {initial[bad_speed[0], 3]}, "
                             f"outside [{vehicle.MIN_SPEED}, {vehicle.MAX_SPEED}] m/s")
        initial.setflags(write=False)
        object.__setattr__(self, "initial", initial)

    @classmethod
    def empty(cls) -> "TrafficScene":
        """A road with no other vehicle."""
        return cls(np.zeros((0, vehicle.STATE_DIM)))

    @property
    def n_vehicles(self) -> int:
        """How many vehicles the scene holds."""
        return len(self.initial)

    def states_at(self, steps: np.ndarray | int) -> np.ndarray:
        """Vehicle states at integer time step(s) of ``dt``: shape ``(*steps.shape, N, 4)``.

        Steps of another dtype are refused, as ``collision.path_collides`` refuses them: ``2.0`` meant as
        seconds would silently read step 2 (``drive_straight`` takes seconds).
        """
        steps = np.asarray(steps)
        if steps.dtype.kind not in "iu":
            raise ValueError(f"states_at needs integer time steps (of dt = {self.dt} s), got dtype {steps.dtype}; "
                             "for times in seconds use traffic.drive_straight(scene.initial, t)")
        return drive_straight(self.initial, steps * self.dt)


def generate_traffic(
    rng: np.random.Generator | int,
    ego_lane: int,
    ego_x: float = 0.0,
    config: TrafficConfig = TrafficConfig(),
    road: Road = ROAD,
) -> TrafficScene:
    """Draw a traffic scene around an ego at ``(ego_x, centre of ego_lane)``."""
    check_instance("generate_traffic config", config, TrafficConfig)
    check_instance("generate_traffic road", road, Road)
    if np.ndim(ego_lane) or np.asarray(ego_lane).dtype.kind not in "iu" or not 0 <= ego_lane < road.n_lanes:
        raise ValueError(f"ego_lane must be an integer lane in [0, {road.n_lanes - 1}], got {ego_lane!r}")
    if not is_finite_real(ego_x):  # True would be x = 1 m; NaN was refused as "traffic vehicle states"
        raise ValueError(f"generate_traffic ego_x must be a finite number of metres, got {ego_x!r}")
    rng = seeded_generator(rng, "generate_traffic: rng")
    slots = config.slots()
    vehicles = []
    for lane in range(road.n_lanes):
        offset = rng.uniform(*config.offset_range)
        keep = rng.random(len(slots)) < config.p_occupied
        dx = slots[keep] + offset
        if lane == ego_lane:
            dx = dx[(dx <= -config.clear_behind) | (dx >= config.clear_ahead)]
        lane_states = np.zeros((len(dx), vehicle.STATE_DIM))
        lane_states[:, 0] = ego_x + dx
        lane_states[:, 1] = road.lane_center(lane)
        lane_states[:, 3] = config.speed
        vehicles.append(lane_states)
    return TrafficScene(np.concatenate(vehicles), road=road)
