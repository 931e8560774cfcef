"""The gridworld point mass of paper 5.2.1: ``s' = s + a`` in the box ``[-10, 10]^2``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.fields import check_fields
from planner.primitives import check_steps
from skills.features import Feature, FeatureLayout


#: The largest box: observations are float32 and normalised by ``half_size`` (1e39 overflowed float32 to
#: inf, 1e308 made the normaliser inf, and training ran to its end on NaN).
MAX_HALF_SIZE = 1e6


@dataclass(frozen=True)
class GridworldConfig:
    """Gridworld settings (defaults: the paper's)."""

    half_size: float = 10.0  #: state box is ``[-half_size, half_size]^2``
    max_steps: int = 40

    def __post_init__(self) -> None:
        check_fields(self)
        if not 0 < self.half_size <= MAX_HALF_SIZE:
            raise ValueError(f"half_size must be in (0, {MAX_HALF_SIZE:g}], got {self.half_size}")
        check_steps("max_steps", self.max_steps)


class GridworldCore:
    """``num_envs`` point masses stepped together; no autoreset (see ``skills.envs``)."""

    STATE = ("states", "steps")  #: the arrays that say where every episode is

    def __init__(self, num_envs: int, config: GridworldConfig = GridworldConfig()) -> None:
        self.num_envs = num_envs
        self.config = config
        scale = config.half_size
        self.layout = FeatureLayout([Feature("x", scale=scale), Feature("y", scale=scale)])
        self.mirror = None  #: no mirror is defined here (``skills.mirror``)
        self.obs_low = np.full(2, -scale, dtype=np.float32)
        self.obs_high = np.full(2, scale, dtype=np.float32)
        self.states = np.zeros((num_envs, 2))
        self.steps = np.zeros(num_envs, dtype=np.int64)

    def reset(self, mask: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Put the masked environments back at the origin (the start is deterministic)."""
        self.states[mask] = 0.0
        self.steps[mask] = 0

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance all environments; return ``(terminated, truncated)``."""
        h = self.config.half_size
        self.states = np.clip(self.states + np.clip(actions, -1.0, 1.0), -h, h)
        self.steps += 1
        return np.zeros(self.num_envs, dtype=bool), self.steps >= self.config.max_steps

    def observe(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Observations of all environments, or of the ``mask``-ed ones only (after a partial reset)."""
        states = self.states if mask is None else self.states[mask]
        return states.astype(np.float32)

    def info(self) -> dict[str, np.ndarray]:
        return {"state": self.states.copy()}
