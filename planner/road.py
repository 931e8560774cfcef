"""The straight multi-lane highway and its lane geometry, batched over any shape.

``y = 0`` is the right road edge and lanes are numbered from the right, 0 to
``n_lanes - 1`` (REFERENCE section 2). The vehicle is off the road when its centre
leaves ``[0, width]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike

from planner import vehicle
from planner.fields import check_fields, is_int


# The lane formulas, compiled so that compiled loops (``skills.highway.observe_ego``)
# share them with ``Road``'s methods; ``center_of`` and ``line_margin`` take
# scalars or arrays of any shape.


@numba.njit(cache=True)
def lane_at(y: float, lane_width: float, n_lanes: int) -> int:
    """The lane containing ``y``, lanes numbered from the right; off the road (however far, +-inf
    included), the edge lane; NaN, lane 0."""
    lane = np.floor(y / lane_width)  # clamped as a float: int() of one beyond int64 (1e20, inf) is undefined
    if not lane > 0.0:  # NaN too
        return 0
    return n_lanes - 1 if lane >= n_lanes - 1 else int(lane)


@numba.njit(cache=True)
def _lanes_at(y: np.ndarray, lane_width: float, n_lanes: int) -> np.ndarray:
    out = np.empty(len(y), dtype=np.int64)
    for i in range(len(y)):
        out[i] = lane_at(y[i], lane_width, n_lanes)
    return out


@numba.njit(cache=True)
def center_of(lane: float | np.ndarray, lane_width: float) -> float | np.ndarray:
    """Lateral position of the centre line of ``lane``."""
    return (lane + 0.5) * lane_width


@numba.njit(cache=True)
def line_margin(heading: float | np.ndarray, lane_width: float) -> float | np.ndarray:
    """Distance from the body's edges to its lane's lines when centred in the lane.

    The body's lateral half-extent grows with heading, ``(L/2)|sin| + (W/2)|cos|``,
    so a car turned across its lane reads closer to the lines.
    """
    half = 0.5 * vehicle.LENGTH * np.abs(np.sin(heading)) + 0.5 * vehicle.WIDTH * np.abs(np.cos(heading))
    return 0.5 * lane_width - half


#: The most lanes a road may have: traffic fills every lane (10**6 lanes took 38 s and 1 GB for one scenario,
#: 10**7 grew without end).
MAX_LANES = 1000


@dataclass(frozen=True)
class Road:
    """A straight road of ``n_lanes`` lanes of ``lane_width`` metres each."""

    n_lanes: int = 5
    lane_width: float = 3.7

    def __post_init__(self) -> None:
        check_fields(self)
        if not 1 <= self.n_lanes <= MAX_LANES:
            raise ValueError(f"n_lanes must be in [1, {MAX_LANES}], got {self.n_lanes}")
        if not self.lane_width > 0:
            raise ValueError(f"lane_width must be > 0, got {self.lane_width}")
        if not math.isfinite(self.width):  # off_road would then take +inf for a place on the road
            raise ValueError(f"n_lanes x lane_width must be a finite width, got {self.n_lanes} x {self.lane_width}")

    @property
    def width(self) -> float:
        """Total road width, m."""
        return self.n_lanes * self.lane_width

    def lane_index(self, y: ArrayLike) -> np.ndarray:
        """Lane containing lateral position ``y``; positions off the road map to the edge lane."""
        y = np.asarray(y, dtype=float)
        return _lanes_at(y.ravel(), self.lane_width, self.n_lanes).reshape(y.shape)[()]

    def lane_center(self, lane: ArrayLike) -> np.ndarray:
        """Lateral position of the centre line of ``lane`` (integer lane numbers in ``[0, n_lanes)``)."""
        if is_int(lane) and 0 <= lane < self.n_lanes:  # one lane number: the common case, checked cheaply
            return self._center(lane)
        lane = np.asarray(lane)
        if lane.size and (lane.dtype.kind not in "iu" or not 0 <= lane.min() <= lane.max() < self.n_lanes):
            raise ValueError(f"lane must be integer lane numbers in [0, {self.n_lanes - 1}], got {lane!r}")
        return self._center(lane)

    def _center(self, lane: ArrayLike) -> np.ndarray:
        """``lane_center`` of lanes known to be valid: a numpy scalar for a scalar lane."""
        return np.asarray(center_of(np.asarray(lane), self.lane_width))[()]

    def lane_offset(self, y: ArrayLike) -> np.ndarray:
        """Signed offset of ``y`` from its lane's centre line (positive to the left)."""
        return np.asarray(y) - self._center(self.lane_index(y))

    def line_distances(self, y: ArrayLike, heading: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Distances from the body's left and right edges to its lane's left and right lines.

        Negative means the body already crosses that line (``line_margin``).
        """
        offset = self.lane_offset(y)
        margin = line_margin(np.asarray(heading, dtype=float), self.lane_width)
        return margin - offset, margin + offset

    def off_road(self, y: ArrayLike) -> np.ndarray:
        """True where the vehicle centre is outside ``[0, width]``, or not a number."""
        y = np.asarray(y)
        return ~((y >= 0.0) & (y <= self.width))


ROAD = Road()  #: the paper's 5 x 3.7 m highway
CRUISE_SPEED = 21.0  #: m/s: the ego's start speed and the traffic's speed (REFERENCE sections 2 and 5)
