"""The kinematic bicycle (Ackermann) model: the single vehicle model of skillplan.

A state is ``(x, y, theta, v)`` in the road frame (REFERENCE section 1); an action
is the normalised ``u in [-1, 1]^2`` a tanh-squashed policy emits:
``a = MAX_ACCEL * u[0]`` and steering ``delta = MAX_STEER * u[1]``.

Integration is exact for inputs held constant over a control period. With the
steering angle fixed, curvature ``k = tan(delta) / L`` is fixed, so the path is a
circular arc (or a line) whatever the speed profile; only the arc length ``s``
depends on the speed, which ramps linearly and is clamped to
``[MIN_SPEED, MAX_SPEED]``. So ``theta' = theta + k s`` and the displacement is the
chord of that arc. The authors' code uses one explicit Euler step instead; the
exact arc removes that step's heading lag at the same cost.
"""

from __future__ import annotations

import math
import numbers

import numba
import numpy as np

from planner.fields import is_bool

DT = 0.2  #: control period, s (5 Hz)
LENGTH = 4.0  #: body length, m
WIDTH = 2.0  #: body width, m
WHEELBASE = 4.0  #: m; the authors' code uses the body length
MAX_ACCEL = 1.0  #: m/s^2 at |u[0]| = 1
MAX_STEER = 0.0524  #: rad at |u[1]| = 1 (about 0.275 rad/s yaw rate at 21 m/s)
MIN_SPEED = 0.0  #: m/s
MAX_SPEED = 40.0  #: m/s
STATE_DIM = 4
ACTION_DIM = 2
_EPS = float(np.finfo(np.float64).eps)


def step(states: np.ndarray, actions: np.ndarray, dt: float = DT) -> np.ndarray:
    """Advance ``(..., 4)`` states by one period under ``(..., 2)`` normalised actions.

    Leading dimensions broadcast. Actions outside ``[-1, 1]`` are clipped, as the
    actuators saturate. Only the shapes are checked here (this is the planner's
    hot path); environments and the primitive interface check the values (NaN,
    and start speeds outside ``[MIN_SPEED, MAX_SPEED]``, which no state of the
    model can reach and for which the clamp would move the car inconsistently)
    at their boundaries.

    The arithmetic runs in one compiled loop (``_step``): for the planner's
    batches of about ten rows, a dozen numpy calls cost twenty times more than
    the work. For float64 states, float32 or float64 actions and a Python-float
    ``dt`` (every caller's case) the loop repeats numpy's array arithmetic
    operation for operation, in the types numpy uses (float32 actions give
    float32 accelerations and curvatures), so it gives the bits the array code
    gave and skill files retrain bit for bit (``tests/test_vehicle.py`` holds
    that code's outputs). ``tan`` is numpy's: on AVX-512 machines its float32
    last bit differs from that of the C library's ``tanf``, which compiled code
    calls (on AVX2 ones they agree, so float32 bits, and bit-for-bit retraining,
    hold only on the kind of CPU that made them). States of other types
    are cast to float64, and so are actions that are neither float32 nor float64.
    """
    _check_dt(dt)
    states = np.asarray(states, dtype=float)
    actions = np.asarray(actions)
    if actions.dtype not in (np.float32, np.float64):
        actions = actions.astype(float)
    if states.shape[-1:] != (STATE_DIM,) or actions.shape[-1:] != (ACTION_DIM,):  # the loop reads unchecked
        raise ValueError(f"vehicle.step needs states (..., 4) and actions (..., 2), got {states.shape} and {actions.shape}")
    lead = states.shape[:-1]
    if actions.shape[:-1] != lead:
        lead = np.broadcast_shapes(lead, actions.shape[:-1])
        states, actions = np.broadcast_to(states, (*lead, STATE_DIM)), np.broadcast_to(actions, (*lead, ACTION_DIM))
    flat_states, flat_actions = states.reshape(-1, STATE_DIM), actions.reshape(-1, ACTION_DIM)
    # The constants in the actions' type, as numpy casts a Python float meeting a float32 array.
    typed = actions.dtype.type
    low, high, max_accel, wheelbase, dt_typed = typed(-1.0), typed(1.0), typed(MAX_ACCEL), typed(WHEELBASE), typed(dt)
    steer = _steer_angles(flat_actions, typed(MAX_STEER), low, high)
    out = np.empty((len(flat_states), STATE_DIM))
    _step(flat_states, flat_actions, np.tan(steer), max_accel, wheelbase, dt_typed, low, high, float(dt), out)
    return out.reshape(*lead, STATE_DIM)


def _check_dt(dt: float) -> None:
    """Refuse a period that is not a finite number > 0 (a zero or negative one would silently freeze or
    reverse the car)."""
    if type(dt) is float and 0.0 < dt < math.inf:  # every caller's case, tested first: this is the hot path
        return
    real = isinstance(dt, numbers.Real) or (isinstance(dt, np.ndarray) and dt.ndim == 0 and dt.dtype.kind in "fiu")
    if is_bool(dt) or not (real and 0.0 < dt < math.inf):
        raise ValueError(f"dt must be a finite number of seconds > 0, got {dt!r}")


@numba.njit(cache=True)
def _clip(u: float, low: float, high: float) -> float:  # np.clip's result, NaN passing through
    return low if u < low else (high if u > high else u)


@numba.njit(cache=True)
def _steer_angles(actions: np.ndarray, max_steer: float, low: float, high: float) -> np.ndarray:
    """``max_steer * clip(u[:, 1], low, high)`` in the actions' type."""
    out = np.empty(len(actions), dtype=actions.dtype)
    for i in range(len(actions)):
        out[i] = max_steer * _clip(actions[i, 1], low, high)
    return out


@numba.njit(cache=True)
def _step(states: np.ndarray, actions: np.ndarray, tan_steer: np.ndarray, max_accel: float, wheelbase: float,
          dt_typed: float, low: float, high: float, dt: float, out: np.ndarray) -> None:
    """One period for every row. ``max_accel``, ``wheelbase``, ``dt_typed``, ``low`` and ``high`` are in
    the actions' type (so are the acceleration and the curvature, as in numpy); ``dt`` is a float64."""
    for i in range(len(states)):
        x, y, theta, v0 = states[i, 0], states[i, 1], states[i, 2], states[i, 3]
        accel = max_accel * _clip(actions[i, 0], low, high)
        curvature = tan_steer[i] / wheelbase  # tan(MAX_STEER * u[1]) / WHEELBASE
        v_free = v0 + accel * dt_typed
        v1 = _clip(v_free, MIN_SPEED, MAX_SPEED)
        if v1 != v_free:  # the speed reaches a clamp part-way through the period
            t_free = (v1 - v0) / accel if accel != 0.0 else dt  # time spent accelerating
            t_free = _clip(t_free, 0.0, dt)
            arc = v0 * t_free + 0.5 * accel * t_free**2 + v1 * (dt - t_free)  # 0.5 * accel: exact in either type
        else:
            arc = 0.5 * (v0 + v1) * dt  # exact while the speed ramps freely
        turn = curvature * arc
        mid_heading = theta + 0.5 * turn
        # chord = arc * sinc(turn / 2 pi) = 2 sin(turn / 2) / k, exact at k = 0, in np.sinc's steps.
        z = _nonzero(np.pi * (turn / (2.0 * np.pi)))
        chord = arc * (math.sin(z) / z)
        out[i, 0] = x + chord * math.cos(mid_heading)
        out[i, 1] = y + chord * math.sin(mid_heading)
        out[i, 2] = theta + turn
        out[i, 3] = v1


@numba.njit(cache=True)
def _nonzero(z: float) -> float:  # np.sinc's guard: pi x is replaced by machine epsilon where it is 0
    return z if z != 0.0 else _EPS


def rollout(states: np.ndarray, controls: np.ndarray, dt: float = DT) -> np.ndarray:
    """Simulate ``(B, 4)`` start states under ``(B, T, 2)`` controls; return ``(B, T + 1, 4)``.

    Row 0 of each path is its start state. The result is ``step`` applied ``T``
    times, up to rounding: when the speed never reaches a clamp (the usual case)
    the same arithmetic runs over all time steps at once, with cumulative sums in
    place of the loop, which is several times faster for open-loop primitives.
    Controls are computed in float64 (``step`` keeps float32 actions float32).
    """
    _check_dt(dt)
    states = np.asarray(states, dtype=float)
    controls = np.asarray(controls, dtype=float)
    if states.shape[-1:] != (STATE_DIM,) or controls.shape[-1:] != (ACTION_DIM,) or states.shape[:-1] != controls.shape[:-2]:
        raise ValueError(f"vehicle.rollout needs states (B, 4) and controls (B, T, 2), got {states.shape} and {controls.shape}")
    u = np.clip(controls, -1.0, 1.0)
    v0 = states[..., 3:4]
    speeds = v0 + np.cumsum(MAX_ACCEL * u[..., 0] * dt, axis=-1)  # end of each period
    inside = (speeds > MIN_SPEED) & (speeds < MAX_SPEED)
    if not (np.all(inside) and np.all((v0 >= MIN_SPEED) & (v0 <= MAX_SPEED))):
        return _rollout_stepwise(states, controls, dt)
    start_speeds = np.concatenate([v0, speeds[..., :-1]], axis=-1)
    arc = 0.5 * (start_speeds + speeds) * dt
    turn = np.tan(MAX_STEER * u[..., 1]) / WHEELBASE * arc
    heading = states[..., 2:3] + np.cumsum(turn, axis=-1)
    mid_heading = heading - 0.5 * turn
    chord = arc * np.sinc(turn / (2.0 * np.pi))
    paths = np.empty((*controls.shape[:-2], controls.shape[-2] + 1, STATE_DIM))
    paths[..., 0, :] = states
    paths[..., 1:, 0] = states[..., 0:1] + np.cumsum(chord * np.cos(mid_heading), axis=-1)
    paths[..., 1:, 1] = states[..., 1:2] + np.cumsum(chord * np.sin(mid_heading), axis=-1)
    paths[..., 1:, 2] = heading
    paths[..., 1:, 3] = speeds
    return paths


def _rollout_stepwise(states: np.ndarray, controls: np.ndarray, dt: float) -> np.ndarray:
    n_steps = controls.shape[-2]
    paths = np.empty((*controls.shape[:-2], n_steps + 1, STATE_DIM))
    paths[..., 0, :] = states
    for t in range(n_steps):
        paths[..., t + 1, :] = step(paths[..., t, :], controls[..., t, :], dt)
    return paths
