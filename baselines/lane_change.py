"""Closed-loop lane-change primitives: the lane-keeping controller itself, aimed at chosen lanes.

The classical alternative to learning skills with a lane-keeping prior is to use
the controller directly. Primitive ``(shift, acceleration)`` picks its target
lane once, at its start: the lane it starts in plus ``shift`` (positive to the
left). For ``n_steps`` control periods it then steers by pure pursuit
(``planner.pursuit``) toward that lane's centre line and holds the normalised
acceleration. A target off the road is not clipped: that primitive leaves the
road and the planner refuses its child, as it would any other set's. A shift
that reaches no lane from any start lane (``|shift| >= road.n_lanes``) is refused.

The default set has ten primitives, as Table 1's sets: shifts -2 to 2 lanes at
accelerations -0.5 and 0.5. Adaptive: the controls depend on the state, so the
same primitive closes on a lane centre from wherever the previous one ended.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planner import vehicle
from planner.fields import check_instance, is_finite_real, is_int
from planner.primitives import check_name, check_rollout_inputs, check_steps
from planner.pursuit import LOOKAHEAD_TIME, MIN_LOOKAHEAD, steer_unchecked
from planner.road import ROAD, Road, center_of


class LaneChangePrimitives:
    """Pure pursuit toward the centre of the start lane shifted by each of ``shifts`` lanes, at each of
    ``accelerations`` (normalised, in [-1, 1]): ``len(shifts) * len(accelerations)`` primitives.

    It steers by the lanes of ``road``, which it declares: ``planner.search.plan`` refuses it on a
    scenario of another road (build it with ``road=scenario.road``).
    """

    adaptive = True

    def __init__(
        self, shifts: tuple[int, ...] = (-2, -1, 0, 1, 2), accelerations: tuple[float, ...] = (-0.5, 0.5),
        n_steps: int = 10, road: Road = ROAD, name: str | None = None,
    ) -> None:
        check_instance("road", road, Road)
        shifts, accelerations = _as_tuple("shifts", shifts), _as_tuple("accelerations", accelerations)
        if not shifts or not all(is_int(s) for s in shifts) or len(set(shifts)) < len(shifts):
            raise ValueError(f"shifts must be distinct whole numbers of lanes, got {shifts!r}")
        far = [int(s) for s in shifts if abs(s) >= road.n_lanes]
        if far:  # off the road from every start lane: a primitive that could never be kept
            raise ValueError(f"shifts {far} reach no lane of a {road.n_lanes}-lane road from any lane")
        normalised = all(is_finite_real(a) and -1.0 <= a <= 1.0 for a in accelerations)
        if not accelerations or not normalised or len(set(accelerations)) < len(accelerations):
            raise ValueError(f"accelerations must be distinct normalised values in [-1, 1], got {accelerations!r}")
        check_steps("n_steps", n_steps)
        self.name = f"lane-change-{len(shifts)}x{len(accelerations)}" if name is None else name
        check_name(self.name)
        #: per primitive, in the order of itertools.product(shifts, accelerations)
        self.shifts = np.repeat(np.array(shifts, dtype=np.int64), len(accelerations))
        self.accelerations = np.tile(np.array(accelerations, dtype=float), len(shifts))
        self.n_primitives, self.n_steps, self.road = len(self.shifts), n_steps, road

    def rollout(self, states: np.ndarray, indices: np.ndarray) -> np.ndarray:
        """Simulate primitive ``indices[b]`` from ``states[b]``: ``(B, 4), (B,) -> (B, n_steps + 1, 4)``."""
        states, indices = check_rollout_inputs(self, states, indices)
        lane = self.road.lane_index(states[:, 1]) + self.shifts[indices]
        target_y = center_of(lane.astype(float), self.road.lane_width)  # may lie off the road: not clipped
        controls = np.empty((len(states), vehicle.ACTION_DIM))
        controls[:, 0] = self.accelerations[indices]
        paths = np.empty((len(states), self.n_steps + 1, vehicle.STATE_DIM))
        paths[:, 0] = states
        for t in range(self.n_steps):
            now = paths[:, t]
            controls[:, 1] = steer_unchecked(now[:, 1], now[:, 2], now[:, 3], target_y, LOOKAHEAD_TIME, MIN_LOOKAHEAD,
                                             self.road)  # states checked on entry, finite ever after
            paths[:, t + 1] = vehicle.step(now, controls)
        return paths

    def __repr__(self) -> str:
        return f"LaneChangePrimitives({self.name!r}, n_primitives={self.n_primitives}, n_steps={self.n_steps})"


def _as_tuple(name: str, values: Any) -> tuple:
    """``values`` as a tuple, refused unless it is a sequence (a bare number is a common slip)."""
    try:
        return tuple(values)
    except TypeError:
        raise ValueError(f"{name} must be a sequence, got {values!r}") from None
