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

import numpy as np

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


def step(states: np.ndarray, actions: np.ndarray, dt: float = DT) -> np.ndarray:
    """Advance ``(B, 4)`` states by one period under ``(B, 2)`` normalised actions.

    Actions outside ``[-1, 1]`` are clipped, as the actuators saturate. Inputs are
    not validated here (this is the planner's hot path); environments and the
    primitive interface validate at their boundaries.
    """
    x, y, theta, v0 = states[..., 0], states[..., 1], states[..., 2], states[..., 3]
    u = np.clip(actions, -1.0, 1.0)
    accel = MAX_ACCEL * u[..., 0]
    curvature = np.tan(MAX_STEER * u[..., 1]) / WHEELBASE

    v_free = v0 + accel * dt
    v1 = np.clip(v_free, MIN_SPEED, MAX_SPEED)
    arc = 0.5 * (v0 + v1) * dt  # exact while the speed ramps freely
    clamped = v1 != v_free
    if clamped.any():
        arc = np.where(clamped, _clamped_arc(v0, v1, accel, dt), arc)

    turn = curvature * arc
    mid_heading = theta + 0.5 * turn
    chord = arc * np.sinc(turn / (2.0 * np.pi))  # 2 sin(turn/2) / k, exact at k = 0
    out = np.empty(np.broadcast_shapes(states.shape, (*u.shape[:-1], STATE_DIM)))
    out[..., 0] = x + chord * np.cos(mid_heading)
    out[..., 1] = y + chord * np.sin(mid_heading)
    out[..., 2] = theta + turn
    out[..., 3] = v1
    return out


def _clamped_arc(v0: np.ndarray, v1: np.ndarray, accel: np.ndarray, dt: float) -> np.ndarray:
    """Distance travelled in one period when the speed reaches a clamp part-way through."""
    # Time spent accelerating before the clamp bites.
    with np.errstate(divide="ignore", invalid="ignore"):
        t_free = np.where(accel != 0.0, (v1 - v0) / accel, dt)
    t_free = np.clip(t_free, 0.0, dt)
    return v0 * t_free + 0.5 * accel * t_free**2 + v1 * (dt - t_free)


def rollout(states: np.ndarray, controls: np.ndarray, dt: float = DT) -> np.ndarray:
    """Simulate ``(B, 4)`` start states under ``(B, T, 2)`` controls; return ``(B, T + 1, 4)``.

    Row 0 of each path is its start state. The result is ``step`` applied ``T``
    times; when the speed never reaches a clamp (the usual case) the same
    arithmetic runs over all time steps at once, with cumulative sums in place
    of the loop, which is several times faster for open-loop primitives.
    """
    states = np.asarray(states, dtype=float)
    controls = np.asarray(controls, dtype=float)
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


def yaw_rate(speed: float, steer_input: float) -> float:
    """Yaw rate (rad/s) at ``speed`` under normalised steering ``steer_input``."""
    return speed * np.tan(MAX_STEER * np.clip(steer_input, -1.0, 1.0)) / WHEELBASE


def check_finite(name: str, array: np.ndarray) -> None:
    """Raise ``ValueError`` naming ``name`` if ``array`` holds NaN or infinite values."""
    if not np.isfinite(array).all():
        bad = np.argwhere(~np.isfinite(np.asarray(array)))[0].tolist()
        raise ValueError(f"{name} contains NaN or infinite values (first at index {bad})")


def check_shape(name: str, array: np.ndarray, shape: tuple[int | None, ...]) -> None:
    """Raise ``ValueError`` unless ``array`` has ``shape`` (``None`` matches any size)."""
    ok = array.ndim == len(shape) and all(
        want is None or got == want for got, want in zip(array.shape, shape)
    )
    if not ok:
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want}, got {tuple(array.shape)}")
