"""Collision test of oriented, inflated vehicle footprints (REFERENCE section 5).

Two rectangles overlap unless one of their four edge normals separates them
(separating-axis theorem). Everything broadcasts, so one call tests candidates x
time steps x vehicles. Shapely is the ground truth this is tested against.

The test against traffic, which always drives straight, is compiled with numba:
for the planner's batches of about ten short paths the fixed cost of dozens of
small numpy calls was most of its time (``python -m planner.bench``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from planner import vehicle
from planner.traffic import TrafficScene

INFLATION = 1.1  #: footprints are scaled by 10 %, as in the authors' code
HALF_LENGTH = 0.5 * vehicle.LENGTH * INFLATION
HALF_WIDTH = 0.5 * vehicle.WIDTH * INFLATION
#: centres farther apart than this on any axis can never touch
REACH = 2.0 * np.hypot(HALF_LENGTH, HALF_WIDTH)


def overlaps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """True where footprints at states ``a`` and ``b`` (broadcastable ``(..., 4)``) overlap.

    Touching edges count as overlap (closed rectangles), as in shapely's ``intersects``.
    """
    dx = b[..., 0] - a[..., 0]
    dy = b[..., 1] - a[..., 1]
    ca, sa = np.cos(a[..., 2]), np.sin(a[..., 2])
    cb, sb = np.cos(b[..., 2]), np.sin(b[..., 2])
    cos_rel = np.abs(ca * cb + sa * sb)  # |cos(theta_a - theta_b)|
    sin_rel = np.abs(sa * cb - ca * sb)
    separated = np.zeros(np.broadcast(dx, cos_rel).shape, dtype=bool)
    for c, s in ((ca, sa), (cb, sb)):
        # The two axes of one box: along its heading (c, s) and across it (-s, c).
        along = np.abs(dx * c + dy * s)
        across = np.abs(-dx * s + dy * c)
        # Radius of the *other* box on each axis.
        r_along = HALF_LENGTH * cos_rel + HALF_WIDTH * sin_rel
        r_across = HALF_LENGTH * sin_rel + HALF_WIDTH * cos_rel
        separated |= along > HALF_LENGTH + r_along
        separated |= across > HALF_WIDTH + r_across
    return ~separated


@numba.njit(cache=True)
def _overlap_straight(ax: float, ay: float, c: float, s: float, bx: float, by: float) -> bool:
    """The separating-axis test of a footprint at ``(ax, ay)`` heading ``(c, s) = (cos, sin)``
    against one at ``(bx, by)`` heading 0: two of the four axes are the road's."""
    dx, dy = bx - ax, by - ay
    reach_x = HALF_LENGTH + HALF_LENGTH * abs(c) + HALF_WIDTH * abs(s)  # on the road axis, also a's heading axis
    reach_y = HALF_WIDTH + HALF_LENGTH * abs(s) + HALF_WIDTH * abs(c)
    return (abs(dx) <= reach_x and abs(dy) <= reach_y
            and abs(dx * c + dy * s) <= reach_x and abs(dy * c - dx * s) <= reach_y)


@numba.vectorize(["boolean(float64, float64, float64, float64, float64)"], cache=True)
def _overlaps_straight(ax: float, ay: float, theta: float, bx: float, by: float) -> bool:
    return _overlap_straight(ax, ay, math.cos(theta), math.sin(theta), bx, by)


def overlaps_straight(a: np.ndarray, b_xy: np.ndarray) -> np.ndarray:
    """``overlaps(a, b)`` for footprints ``b`` at heading 0, given only their ``(..., 2)`` centres.

    Traffic always drives straight, so two of the four separating axes are the
    road's axes; this needs half the arithmetic of the general test.
    """
    a, b_xy = np.asarray(a, dtype=float), np.asarray(b_xy, dtype=float)
    return _overlaps_straight(a[..., 0], a[..., 1], a[..., 2], b_xy[..., 0], b_xy[..., 1])


@numba.njit(cache=True)
def _paths_collide(paths: np.ndarray, start_steps: np.ndarray, dt: float, traffic: np.ndarray) -> np.ndarray:
    n_paths, n_states = paths.shape[0], paths.shape[1]
    hit = np.zeros(n_paths, dtype=np.bool_)
    for p in range(n_paths):
        step = start_steps[p if len(start_steps) > 1 else 0]
        for j in range(n_states):
            t = (step + j) * dt
            ax, ay, theta = paths[p, j, 0], paths[p, j, 1], paths[p, j, 2]
            c, s = math.cos(theta), math.sin(theta)
            for k in range(len(traffic)):
                bx, by = traffic[k, 0] + traffic[k, 3] * t, traffic[k, 1]
                if abs(bx - ax) <= REACH and abs(by - ay) <= REACH and _overlap_straight(ax, ay, c, s, bx, by):
                    hit[p] = True
                    break
            if hit[p]:
                break
    return hit


def path_collides(paths: np.ndarray, start_step: int | np.ndarray, scene: TrafficScene) -> np.ndarray:
    """True for each ``(C, T + 1, 4)`` path whose any state overlaps traffic at its time.

    State ``j`` of path ``c`` is at time step ``start_step[c] + j`` (or ``start_step + j``).
    This is the planner's innermost loop: compiled, it stops at a path's first hit
    and skips, before the exact test, every vehicle farther than ``REACH`` on either axis.
    """
    paths = np.ascontiguousarray(paths, dtype=float)
    start_steps = np.atleast_1d(np.asarray(start_step, dtype=np.int64))
    if start_steps.ndim != 1 or len(start_steps) not in (1, len(paths)):
        raise ValueError(f"start_step must be a scalar or one per path ({len(paths)}), got shape {start_steps.shape}")
    return _paths_collide(paths, start_steps, float(scene.dt), scene.initial)
