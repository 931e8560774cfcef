"""Pure-pursuit steering (Coulter 1992): the lane-keeping controller of the paper's appendix B.2.

One controller serves two users: the lane-keeping prior (``skills.priors``), which
tracks the current lane's centre line, and the closed-loop lane-change primitives
(``baselines.lane_change``), which track a chosen lane's centre line. The goal
point lies on the tracked line one lookahead distance ahead; the steering angle
of the arc through it is ``atan(2 L sin(alpha) / l_d)``, normalised by
``vehicle.MAX_STEER`` and clipped to ``[-1, 1]``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from planner import vehicle
from planner.fields import check_finite, check_instance, is_finite_real
from planner.road import ROAD, Road

#: lookahead distance = LOOKAHEAD_TIME * speed (REFERENCE: "proportional to speed"; 1 s brings the ego
#: from 1 m off centre to within 0.2 m in under 5 s in every lane, tests/test_priors.py) ...
LOOKAHEAD_TIME = 1.0
MIN_LOOKAHEAD = 5.0  #: ... but at least this, m (a floor for low speeds)


def pure_pursuit_steer(
    y: ArrayLike, heading: ArrayLike, speed: ArrayLike, target_y: ArrayLike | None = None,
    lookahead_time: float = LOOKAHEAD_TIME, min_lookahead: float = MIN_LOOKAHEAD, road: Road = ROAD,
) -> np.ndarray:
    """Normalised steering toward the line ``y = target_y``; by default the centre line of the current lane.

    ``lookahead_time`` (s) and ``min_lookahead`` (m) must be finite and > 0: a zero lookahead at rest
    divides by zero, a negative one aims at a point behind the car. The arrays broadcast (a scalar or a
    ``(1,)`` target, a ``(B, 1)`` target beside ``(B, T)`` states) only to the shape of one of them: a
    ``(B, 1)`` target beside ``(B,)`` states would silently give ``(B, B)`` steerings, and is refused.
    """
    check_instance("pure pursuit road", road, Road)
    for name, setting in (("lookahead_time", lookahead_time), ("min_lookahead", min_lookahead)):
        if not (is_finite_real(setting) and setting > 0):
            raise ValueError(f"pure pursuit {name} must be finite and > 0, got {setting!r}")
    arrays = {name: np.asarray(value) for name, value in
              (("y", y), ("heading", heading), ("speed", speed), ("target_y", target_y)) if value is not None}
    for name, value in arrays.items():
        check_finite(f"pure pursuit {name}", value)  # NaN would give a NaN steering, silently
    shapes = {name: value.shape for name, value in arrays.items()}
    try:
        broadcast = np.broadcast_shapes(*shapes.values())
    except ValueError:
        broadcast = None
    if broadcast not in shapes.values():
        raise ValueError(f"pure pursuit inputs must broadcast to the shape of one of them, got {shapes}")
    return steer_unchecked(arrays["y"], arrays["heading"], arrays["speed"], arrays.get("target_y"),
                           lookahead_time, min_lookahead, road)


def steer_unchecked(
    y: float | np.ndarray, heading: float | np.ndarray, speed: float | np.ndarray, target_y: float | np.ndarray | None,
    lookahead_time: float, min_lookahead: float, road: Road,
) -> np.ndarray:
    """``pure_pursuit_steer`` of inputs already checked: the prior's observations and the lane-change
    primitives' states are, and their lookaheads are validated settings (it runs every control period)."""
    lookahead = np.maximum(lookahead_time * speed, min_lookahead)
    lateral = -road.lane_offset(y) if target_y is None else target_y - y
    alpha = np.arctan2(lateral, lookahead) - heading
    distance = np.hypot(lookahead, lateral)
    delta = np.arctan(2.0 * vehicle.WHEELBASE * np.sin(alpha) / distance)
    return np.clip(delta / vehicle.MAX_STEER, -1.0, 1.0)
