"""Collision test of oriented, inflated vehicle footprints (REFERENCE section 5).

Two rectangles overlap unless one of their four edge normals separates them
(separating-axis theorem). Everything broadcasts, so one call tests candidates x
time steps x vehicles. Shapely is the ground truth this is tested against.

``overlaps`` is the general test. Traffic always drives straight, so the planner
(``path_collides``), the environments (``egos_collide``) and the scenario check
share one specialisation of it (two of the four separating axes are the road's),
compiled with numba: for the planner's batches of about ten short paths the fixed
cost of dozens of small numpy calls was most of its time (``python -m planner.bench``).

Paths are tested at their time steps (``vehicle.DT`` apart), not between them: along the road two
vehicles close at most ``MAX_SPEED * DT`` = 8 m a step, less than the 8.8 m over which aligned
footprints overlap, so none passes through another unseen that way. Sideways no such bound is
enforced: a steep lane change at high speed moves several metres a step.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from planner import vehicle
from planner.fields import check_finite, check_shape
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
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape[-1:] != (vehicle.STATE_DIM,) or b.shape[-1:] != (vehicle.STATE_DIM,):
        raise ValueError(f"overlaps needs vehicle states (..., 4), got {a.shape} and {b.shape}")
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


@numba.njit(cache=True)
def _hits_traffic(ax: float, ay: float, theta: float, t: float, traffic: np.ndarray, n: int) -> bool:
    """Whether a footprint at ``(ax, ay, theta)`` overlaps one of the first ``n`` straight-driving
    vehicles of ``traffic`` (states at time 0) at time ``t``; vehicles farther than ``REACH`` on
    either axis are skipped before the exact test. A non-finite state or time counts as a hit:
    no answer about it can be trusted (the general ``overlaps`` also answers True for NaN)."""
    if not (math.isfinite(ax) and math.isfinite(ay) and math.isfinite(theta) and math.isfinite(t)):
        return True
    c, s = math.cos(theta), math.sin(theta)
    for k in range(n):
        bx, by = traffic[k, 0] + traffic[k, 3] * t, traffic[k, 1]
        if abs(bx - ax) <= REACH and abs(by - ay) <= REACH and _overlap_straight(ax, ay, c, s, bx, by):
            return True
    return False


@numba.njit(cache=True)
def _paths_collide(paths: np.ndarray, start_steps: np.ndarray, dt: float, traffic: np.ndarray) -> np.ndarray:
    hit = np.zeros(paths.shape[0], dtype=np.bool_)
    for p in range(paths.shape[0]):
        step = start_steps[p if len(start_steps) > 1 else 0]
        for j in range(paths.shape[1]):
            if _hits_traffic(paths[p, j, 0], paths[p, j, 1], paths[p, j, 2], (step + j) * dt, traffic, len(traffic)):
                hit[p] = True
                break
    return hit


def path_collides(paths: np.ndarray, start_step: int | np.ndarray, scene: TrafficScene) -> np.ndarray:
    """True for each ``(C, T + 1, 4)`` path whose any state overlaps traffic at its time.

    State ``j`` of path ``c`` is at time step ``start_step[c] + j`` (or ``start_step + j``).
    This is the planner's innermost loop: compiled, it stops at a path's first hit. ``scene`` is not
    checked here: ``Scenario`` and ``plan`` check theirs once (a ``TypeError`` naming it).
    """
    paths = np.ascontiguousarray(paths, dtype=float)
    if paths.ndim != 3 or paths.shape[2] != vehicle.STATE_DIM:  # not check_shape: this runs per expansion
        raise ValueError(f"paths must have shape (C, T + 1, 4), got {paths.shape}")
    start_steps = np.atleast_1d(np.asarray(start_step))
    if start_steps.size and start_steps.dtype.kind not in "iu":  # 0.9 would silently become step 0
        raise ValueError(f"start_step must be integer time steps, got dtype {start_steps.dtype}")
    start_steps = start_steps.astype(np.int64)
    if start_steps.ndim != 1 or len(start_steps) not in (1, len(paths)):
        raise ValueError(f"start_step must be a scalar or one per path ({len(paths)}), got shape {start_steps.shape}")
    return _paths_collide(paths, start_steps, float(scene.dt), scene.initial)


@numba.njit(cache=True)
def _egos_collide(egos: np.ndarray, times: np.ndarray, traffic: np.ndarray, counts: np.ndarray) -> np.ndarray:
    hit = np.zeros(len(egos), dtype=np.bool_)
    for e in range(len(egos)):
        hit[e] = _hits_traffic(egos[e, 0], egos[e, 1], egos[e, 2], times[e], traffic[e], counts[e])
    return hit


def egos_collide(egos: np.ndarray, times: np.ndarray, traffic: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """True for each of ``E`` egos ``(E, 4)`` that overlaps its own traffic at its time ``times[e]``.

    ``traffic[e, :counts[e]]`` are ego ``e``'s straight-driving vehicles at time 0
    (``(E, N, 4)``, padded): the vector environments' collision test, the same
    compiled test as ``path_collides``.
    """
    egos, traffic = np.ascontiguousarray(egos, dtype=float), np.ascontiguousarray(traffic, dtype=float)
    check_shape("egos", egos, ("E", vehicle.STATE_DIM))
    check_shape("traffic", traffic, ("E", "N", vehicle.STATE_DIM))
    check_finite("egos", egos)  # the traffic rows are the caller's own (finite) arrays: not checked per step
    times, counts = np.asarray(times, dtype=float), np.asarray(counts)
    check_finite("ego times", times)
    if counts.size and counts.dtype.kind not in "iu":  # 0.9 would silently become 0 vehicles
        raise ValueError(f"vehicle counts must be integers, got dtype {counts.dtype}")
    counts = counts.astype(np.int64)
    if not len(egos) == len(times) == len(traffic) == len(counts):
        raise ValueError(f"need one time, traffic row and count per ego ({len(egos)}), got "
                         f"{times.shape}, {traffic.shape}, {counts.shape}")
    if np.any(counts > traffic.shape[1]) or np.any(counts < 0):
        raise ValueError(f"vehicle counts must be in [0, {traffic.shape[1]}], got {counts}")
    return _egos_collide(egos, times, traffic, counts)
