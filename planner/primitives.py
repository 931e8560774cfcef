"""The primitive plug-in interface: anything that can forward-simulate motion primitives.

Like OMPL's state propagator, a primitive set is small: a name, how many
primitives it has, how many control periods each lasts, whether it reacts to the
state it starts from, and one batched call. Learned skills, minimum-dispersion
path sets and a user's own primitives all implement it; the planner never knows
which it has. ``check_paths`` is the one place where a set's output is
validated, so a faulty set is refused with an error naming it, and
``check_rollout_inputs`` the one place where a set's input is, so that every
set refuses the same bad calls with the same message.
"""

from __future__ import annotations

import math
import numbers
from typing import Protocol, runtime_checkable

import numba
import numpy as np

from planner import vehicle
from planner.fields import check_finite, check_shape, float_array, is_bool, is_int


@runtime_checkable
class PrimitiveSet(Protocol):
    """A set of ``n_primitives`` motion primitives of ``n_steps`` control periods each.

    A set that steers by a road's lanes may also declare that ``planner.road.Road`` as ``road``;
    ``planner.search.plan`` then refuses it on a scenario of another road.
    """

    name: str
    n_primitives: int
    n_steps: int
    adaptive: bool  #: True when a primitive's controls depend on the state it starts from

    def rollout(self, states: np.ndarray, indices: np.ndarray) -> np.ndarray:
        """Simulate primitive ``indices[b]`` from ``states[b]``: ``(B, 4), (B,) -> (B, T + 1, 4)``.

        Row 0 of each path is its start state; rows are ``vehicle.DT`` apart. ``indices`` may
        be any of the primitives, in any order (``plan`` asks for fewer than all under
        ``expand="one"`` and when the budget cuts an expansion short).
        """
        ...


#: what an object needs to be a ``PrimitiveSet``
PRIMITIVE_SET_MEMBERS = ("name", "n_primitives", "n_steps", "adaptive", "rollout")


#: The most control periods of one primitive or one training episode (2000 s at 5 Hz): a rollout holds
#: ``n_steps + 1`` states per path, and 10**20 steps used to fail only there, in numpy's unnamed size error
#: (an episode of 10**9 steps ran for ever).
MAX_STEPS = 10_000


#: The most primitives one set may hold: a node's expansion rolls them all out at once (a set declaring
#: 10**9 ended in numpy's unnamed MemoryError).
MAX_PRIMITIVES = 10_000


def check_count(name: str, value: object, most: int) -> None:
    """Refuse ``value``, a count named ``name``, unless an integer in ``[1, most]``."""
    if not is_int(value) or not 1 <= value <= most:
        raise ValueError(f"{name} must be an integer in [1, {most}], got {value!r}")


def check_steps(name: str, value: object) -> None:
    """Refuse ``value``, a count of control periods named ``name``, unless an integer in ``[1, MAX_STEPS]``."""
    check_count(name, value, MAX_STEPS)


def check_name(name: object) -> None:
    """Refuse a primitive set's name that is not a non-empty string (tables, figures and JSON show it)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"a primitive set's name must be a non-empty string, got {name!r}")


def checked_rollout(primitives: PrimitiveSet, states: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Call ``primitives.rollout`` and refuse output of the wrong shape, start or values (for callers
    outside the planner, which times the call and the check apart)."""
    return check_paths(primitives, states, primitives.rollout(states, indices))


def check_paths(primitives: PrimitiveSet, states: np.ndarray, paths: np.ndarray) -> np.ndarray:
    """``paths`` returned by ``primitives`` from ``states`` as float64, refused unless floats (float32 or wider;
    real numbers held as objects are cast) of shape ``(B, n_steps + 1, 4)``, finite, with speeds in
    ``[MIN_SPEED, MAX_SPEED]`` and starting at ``states``: within 1e-9, or within the rounding of float32
    (paths from a torch model round the float64 start). The message names the set and the problem."""
    try:
        paths = np.asarray(paths)
        if paths.dtype.kind == "O":  # numbers of mixed Python / numpy types (not None, strings or bools)
            if not all(isinstance(v, numbers.Real) and not is_bool(v) for v in paths.flat):
                raise TypeError("it holds objects that are not real numbers")
            paths = paths.astype(float)
    except (TypeError, ValueError, RuntimeError) as exc:  # ragged lists, non-numbers, a torch tensor needing grad
        raise ValueError(f"primitive set {primitives.name!r} returned paths that are not an array of numbers "
                         f"({exc})") from None
    dtype = paths.dtype
    if dtype.kind not in "fiu":
        raise ValueError(f"primitive set {primitives.name!r} returned paths of dtype {dtype}, expected real numbers")
    if dtype.kind != "f" or dtype.itemsize < 4:  # integers, float16: states too coarse to plan with
        coarse = ("holds only whole metres, radians and m/s" if dtype.kind != "f"
                  else f"resolves x = 200 m only to {float(np.spacing(dtype.type(200.0))):g} m")
        raise ValueError(f"primitive set {primitives.name!r} returned paths of dtype {dtype}, expected float32 or "
                         f"float64 ({dtype} {coarse})")
    expected = (len(states), primitives.n_steps + 1, vehicle.STATE_DIM)
    if paths.shape != expected:
        rows = (f": one path per (state, index) pair it was given, {len(states)} here, not one per primitive"
                if paths.ndim == 3 and paths.shape[0] != len(states) else "")
        raise ValueError(
            f"primitive set {primitives.name!r} returned paths of shape {paths.shape}, "
            f"expected {expected} (B, n_steps + 1, 4) for its declared n_steps={primitives.n_steps}{rows}"
        )
    narrow = dtype.itemsize < 8
    relative = 4.0 * float(np.finfo(dtype).eps) if narrow else 0.0  # a few units of the type's rounding
    paths, states = np.ascontiguousarray(paths, dtype=float), np.ascontiguousarray(states, dtype=float)
    problem = _path_problem(paths, states, 1e-9, relative)
    if problem == _NOT_FINITE:
        raise ValueError(f"primitive set {primitives.name!r} returned NaN or infinite states")
    if problem == _OTHER_START:
        worst = float(np.nanmax(np.abs(paths[:, 0] - states)))  # NaN may start a later path
        allowed = "1e-09" + (f" + {relative:.3g} x |state|, for {dtype.name} rounding" if narrow else "")
        raise ValueError(f"primitive set {primitives.name!r} returned paths that do not start at the given states "
                         f"(row 0 is up to {worst:.3g} off; allowed: {allowed})")
    if problem == _BAD_SPEED:
        speeds = paths[..., 3]
        raise ValueError(f"primitive set {primitives.name!r} returned speeds (column 3 of (x, y, theta, v)) outside "
                         f"[{vehicle.MIN_SPEED}, {vehicle.MAX_SPEED}] m/s, which the vehicle model never leaves: "
                         f"{speeds.min():g}..{speeds.max():g}")
    return paths


_NOT_FINITE, _OTHER_START, _BAD_SPEED = 1, 2, 3  #: what the compiled checks below find (0: nothing)


@numba.njit(cache=True)
def _all_finite(values: np.ndarray) -> bool:
    """Whether every entry of ``values`` is a finite number (a compiled scan, shared by the checks below)."""
    for value in values.ravel():
        if not math.isfinite(value):
            return False
    return True


@numba.njit(cache=True)
def _path_problem(paths: np.ndarray, states: np.ndarray, absolute: float, relative: float) -> int:
    """0 for finite paths that start at ``states`` (within ``absolute + relative x |state|``) with speeds in
    ``[MIN_SPEED, MAX_SPEED]``, else ``_NOT_FINITE``, ``_OTHER_START`` or ``_BAD_SPEED``, in that order: one
    compiled, branch-free pass over the states, as this runs on every expansion (numpy's version of the
    first two tests cost 8 us per call of ten paths)."""
    rows = paths.reshape(-1, paths.shape[2])
    plausible = True  # every entry finite (z - z is NaN for NaN and +-inf), every speed in range
    for i in range(len(rows)):
        x, y, theta, v = rows[i, 0], rows[i, 1], rows[i, 2], rows[i, 3]
        plausible &= ((x - x == 0.0) & (y - y == 0.0) & (theta - theta == 0.0)
                      & (v >= vehicle.MIN_SPEED) & (v <= vehicle.MAX_SPEED))
    if not plausible and not _all_finite(paths):
        return _NOT_FINITE
    for b in range(paths.shape[0]):
        for d in range(paths.shape[2]):
            if not abs(paths[b, 0, d] - states[b, d]) <= absolute + relative * abs(states[b, d]):
                return _OTHER_START
    return 0 if plausible else _BAD_SPEED


def check_rollout_inputs(primitives: PrimitiveSet, states: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``rollout``'s arguments as float64 ``(B, 4)`` finite states (real numbers: not bools or complex numbers)
    with speeds in ``[MIN_SPEED, MAX_SPEED]`` and integer ``(B,)`` indices in ``[0, n_primitives)``;
    a ``ValueError`` naming the set otherwise (a negative index would otherwise silently run the last
    primitive)."""
    states = np.asarray(states)
    if states.dtype != np.float64:  # the planner's own calls are float64: the rest are checked as a user's
        states = float_array(f"start states given to {primitives.name!r}", states)
    indices = np.asarray(indices)
    if states.ndim != 2 or states.shape[1] != vehicle.STATE_DIM or indices.shape != (len(states),):
        raise ValueError(f"primitive set {primitives.name!r}: rollout needs states (B, 4) and indices (B,), "
                         f"got {states.shape} and {indices.shape}")
    if not len(indices):
        return states, indices.astype(np.int64)
    if indices.dtype.kind not in "iu":  # signed or unsigned integers (a cheap test: this runs per expansion)
        raise ValueError(f"primitive set {primitives.name!r}: indices must be integers, got dtype {indices.dtype}")
    if indices.min() < 0 or indices.max() >= primitives.n_primitives:
        raise ValueError(f"primitive set {primitives.name!r}: indices must be in [0, {primitives.n_primitives - 1}], "
                         f"got {indices.min()}..{indices.max()}")
    problem = _start_problem(np.ascontiguousarray(states))
    if problem == _NOT_FINITE:
        check_finite(f"start states given to {primitives.name!r}", states)  # raises, naming the first bad entry
    if problem == _BAD_SPEED:
        speed = states[:, 3]
        raise ValueError(f"primitive set {primitives.name!r}: start speeds must be in [{vehicle.MIN_SPEED}, "
                         f"{vehicle.MAX_SPEED}] m/s, got {speed.min()}..{speed.max()}")
    return states, indices


@numba.njit(cache=True)
def _start_problem(states: np.ndarray) -> int:
    """0 for finite ``(B, 4)`` states with speeds the vehicle model can hold, else ``_NOT_FINITE`` or
    ``_BAD_SPEED``: one compiled pass (numpy's checks cost 6.8 us per call of ten states)."""
    if not _all_finite(states):
        return _NOT_FINITE
    for b in range(states.shape[0]):
        if not vehicle.MIN_SPEED <= states[b, 3] <= vehicle.MAX_SPEED:
            return _BAD_SPEED
    return 0


class OpenLoopPrimitives:
    """Primitives that replay fixed control sequences ``(P, T, 2)`` from any start state.

    Not adaptive: the same controls run whatever the state. Hand-made sets and the
    minimum-dispersion baseline are of this kind.
    """

    adaptive = False

    def __init__(self, name: str, controls: np.ndarray) -> None:
        check_name(name)
        controls = float_array(f"controls of {name!r}", controls)
        check_shape(f"controls of {name!r}", controls, ("P", "T", vehicle.ACTION_DIM))
        check_finite(f"controls of {name!r}", controls)
        if len(controls) == 0 or controls.shape[1] == 0:
            raise ValueError(f"primitive set {name!r} needs at least one primitive of at least one step")
        if len(controls) > MAX_PRIMITIVES or controls.shape[1] > MAX_STEPS:
            raise ValueError(f"primitive set {name!r} holds {len(controls)} primitives of {controls.shape[1]} steps, "
                             f"more than the {MAX_PRIMITIVES} primitives of {MAX_STEPS} steps a set may have")
        if np.any(np.abs(controls) > 1.0):
            raise ValueError(f"controls of {name!r} must be normalised to [-1, 1]")
        self.name = name
        self.controls = controls
        self.n_primitives, self.n_steps = controls.shape[:2]

    def rollout(self, states: np.ndarray, indices: np.ndarray) -> np.ndarray:
        """Replay the controls of primitive ``indices[b]`` from ``states[b]``: ``(B, 4), (B,) -> (B, T + 1, 4)``."""
        states, indices = check_rollout_inputs(self, states, indices)
        return vehicle.rollout(states, self.controls[indices])

    def __repr__(self) -> str:
        return f"OpenLoopPrimitives({self.name!r}, n_primitives={self.n_primitives}, n_steps={self.n_steps})"
