"""Collision test of oriented, inflated vehicle footprints (REFERENCE section 5).

Two rectangles overlap unless one of their four edge normals separates them
(separating-axis theorem). Everything broadcasts, so one call tests candidates x
time steps x vehicles. Shapely is the ground truth this is tested against.
"""

from __future__ import annotations

import numpy as np

from planner import vehicle
from planner.traffic import TrafficScene

INFLATION = 1.1  #: footprints are scaled by 10 %, as in the authors' code
HALF_LENGTH = 0.5 * vehicle.LENGTH * INFLATION
HALF_WIDTH = 0.5 * vehicle.WIDTH * INFLATION
#: centres farther apart than this along x can never touch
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


def overlaps_straight(a: np.ndarray, b_xy: np.ndarray) -> np.ndarray:
    """``overlaps(a, b)`` for footprints ``b`` at heading 0, given only their ``(..., 2)`` centres.

    Traffic always drives straight, so two of the four separating axes are the
    road's axes; this needs half the arithmetic of the general test.
    """
    dx = b_xy[..., 0] - a[..., 0]
    dy = b_xy[..., 1] - a[..., 1]
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    abs_c, abs_s = np.abs(c), np.abs(s)
    reach_x = HALF_LENGTH + HALF_LENGTH * abs_c + HALF_WIDTH * abs_s  # on the road axis, also a's heading axis
    reach_y = HALF_WIDTH + HALF_LENGTH * abs_s + HALF_WIDTH * abs_c
    separated = (np.abs(dx) > reach_x) | (np.abs(dy) > reach_y)
    separated |= np.abs(dx * c + dy * s) > reach_x
    separated |= np.abs(dy * c - dx * s) > reach_y
    return ~separated


def path_collides(paths: np.ndarray, start_step: int | np.ndarray, scene: TrafficScene) -> np.ndarray:
    """True for each ``(C, T + 1, 4)`` path whose any state overlaps traffic at its time.

    State ``j`` of path ``c`` is at time step ``start_step[c] + j``. Vehicles that
    cannot come within reach of any path state are dropped before the exact test.
    """
    n_paths, n_states = paths.shape[:2]
    if scene.n_vehicles == 0 or n_paths == 0:
        return np.zeros(n_paths, dtype=bool)
    times = (np.asarray(start_step).reshape(-1, 1) + np.arange(n_states)) * scene.dt  # (C or 1, T+1)
    initial = scene.initial
    speed = scene.common_speed
    if speed is None:  # vehicles at different speeds: test against each one's centre at each time
        centres = np.empty((n_paths, n_states, len(initial), 2))
        centres[..., 0] = initial[:, 0] + times[..., None] * initial[:, 3]
        centres[..., 1] = initial[:, 1]
        return overlaps_straight(paths[:, :, None, :], centres).any(axis=(1, 2))
    # In the frame moving with traffic every vehicle stands still: move the paths into that frame,
    # and keep only the vehicles within reach of the paths' x-interval there.
    moving = paths.copy()
    moving[..., 0] -= speed * times
    rel_x = moving[..., 0]
    near = (initial[:, 0] > rel_x.min() - REACH) & (initial[:, 0] < rel_x.max() + REACH)
    if not near.any():
        return np.zeros(n_paths, dtype=bool)
    return overlaps_straight(moving[:, :, None, :], initial[near, :2]).any(axis=(1, 2))
