"""The primitive plug-in interface: anything that can forward-simulate motion primitives.

Like OMPL's state propagator, a primitive set is small: a name, how many
primitives it has, how many control periods each lasts, whether it reacts to the
state it starts from, and one batched call. Learned skills, minimum-dispersion
path sets and a user's own primitives all implement it; the planner never knows
which it has. ``checked_rollout`` is the one place where a set's output is
validated, so a faulty set is refused with an error naming it.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from planner import vehicle


@runtime_checkable
class PrimitiveSet(Protocol):
    """A set of ``n_primitives`` motion primitives of ``n_steps`` control periods each."""

    name: str
    n_primitives: int
    n_steps: int
    adaptive: bool  #: True when a primitive's controls depend on the state it starts from

    def rollout(self, states: np.ndarray, indices: np.ndarray) -> np.ndarray:
        """Simulate primitive ``indices[b]`` from ``states[b]``: ``(B, 4), (B,) -> (B, T + 1, 4)``.

        Row 0 of each path is its start state; rows are ``vehicle.DT`` apart.
        """
        ...


def checked_rollout(primitives: PrimitiveSet, states: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Call ``primitives.rollout`` and refuse output of the wrong shape, start or values."""
    paths = np.asarray(primitives.rollout(states, indices))
    expected = (len(states), primitives.n_steps + 1, vehicle.STATE_DIM)
    if paths.shape != expected:
        raise ValueError(
            f"primitive set {primitives.name!r} returned paths of shape {paths.shape}, "
            f"expected {expected} (B, n_steps + 1, 4) for its declared n_steps={primitives.n_steps}"
        )
    if not np.all(np.isfinite(paths)):
        raise ValueError(f"primitive set {primitives.name!r} returned NaN or infinite states")
    if not np.abs(paths[:, 0] - states).max(initial=0.0) <= 1e-9:
        raise ValueError(f"primitive set {primitives.name!r} returned paths that do not start at the given states")
    return paths


class OpenLoopPrimitives:
    """Primitives that replay fixed control sequences ``(P, T, 2)`` from any start state.

    Not adaptive: the same controls run whatever the state. Hand-made sets and the
    minimum-dispersion baseline are of this kind.
    """

    adaptive = False

    def __init__(self, name: str, controls: np.ndarray) -> None:
        controls = np.asarray(controls, dtype=float)
        vehicle.check_shape(f"controls of {name!r}", controls, (None, None, vehicle.ACTION_DIM))
        vehicle.check_finite(f"controls of {name!r}", controls)
        if len(controls) == 0 or controls.shape[1] == 0:
            raise ValueError(f"primitive set {name!r} needs at least one primitive of at least one step")
        if np.any(np.abs(controls) > 1.0):
            raise ValueError(f"controls of {name!r} must be normalised to [-1, 1]")
        self.name = name
        self.controls = controls
        self.n_primitives, self.n_steps = controls.shape[:2]

    def rollout(self, states: np.ndarray, indices: np.ndarray) -> np.ndarray:
        return vehicle.rollout(states, self.controls[indices])

    def __repr__(self) -> str:
        return f"OpenLoopPrimitives({self.name!r}, n_primitives={self.n_primitives}, n_steps={self.n_steps})"
