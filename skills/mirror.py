"""Left-right mirror images of observations, actions and skills.

The highway, the vehicle and the lane-keeping prior are symmetric about the
road's centre line, so the mirror image of a skill (run it on the mirrored
observation and steer the other way) is a valid skill. Two uses:

* ``SkillPrimitives(skills, mirrored=True)`` adds the mirror of every skill of a
  set at planning time;
* ``DIAYNConfig(mirror_skills=True)`` trains a *tied* set: skills ``m .. 2m - 1``
  are the mirrors of skills ``0 .. m - 1`` through one shared policy, so the
  discriminator can tell a skill from its mirror only if the two change lanes
  (``docs/experiments.md``).

An ``ObsMirror`` is the affine map ``obs' = obs[perm] * sign + shift``
(``skills.highway.EGO_MIRROR`` is the ego observation's) plus the per-column
sign of the action, applied with numpy; ``MirroredActor`` holds the same map,
for normalised observations, as torch buffers.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from planner.fields import check_fields
from skills.sac import Actor


@dataclass(frozen=True)
class ObsMirror:
    """``obs' = obs[..., perm] * sign + shift``; actions flip by ``action_sign``."""

    perm: tuple[int, ...]
    sign: tuple[float, ...]
    shift: tuple[float, ...]
    action_sign: tuple[float, ...]

    def __post_init__(self) -> None:
        check_fields(self)  # also makes the items plain Python numbers, so a skill file holding it loads weights_only
        n = len(self.perm)
        if sorted(self.perm) != list(range(n)) or len(self.sign) != n or len(self.shift) != n:
            raise ValueError(f"a mirror needs a permutation of range({n}) and {n} signs and shifts")
        if not all(s in (-1.0, 1.0) for s in self.sign + self.action_sign):
            raise ValueError("mirror signs must be +1 or -1")

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The mirrored observations (numpy, float32), ``(..., dim)``: ``obs[..., perm] * sign + shift``,
        computed as one product with the signed permutation ``matrix()``, which costs a batch of rows no
        indexing (the planner mirrors skills every period). For finite observations (what every caller
        passes) it is exact, each output one input times +-1; a NaN or inf spreads over its row."""
        matrix, shift = self._float32_affine
        return np.asarray(obs, dtype=np.float32) @ matrix + shift

    @cached_property
    def _float32_affine(self) -> tuple[np.ndarray, np.ndarray]:
        matrix, shift = self.matrix().astype(np.float32), np.array(self.shift, dtype=np.float32)
        matrix.setflags(write=False)
        shift.setflags(write=False)
        return matrix, shift

    def matrix(self) -> np.ndarray:
        """The signed permutation ``M`` ``(dim, dim)`` with ``mirror(obs) == obs @ M + shift``."""
        m = np.zeros((len(self.perm), len(self.perm)))
        m[list(self.perm), np.arange(len(self.perm))] = self.sign
        return m

    def actions(self, actions: np.ndarray) -> np.ndarray:
        """The mirrored actions (or pre-squash means), ``(..., act_dim)``."""
        return actions * np.asarray(self.action_sign, dtype=np.float32)

    def normalised(self, offset: np.ndarray, scale: np.ndarray) -> "ObsMirror":
        """The same map on ``(obs - offset) / scale``: ``x' = x[perm] * sign' + shift'``."""
        perm = list(self.perm)
        sign = np.asarray(self.sign) * scale[perm] / scale
        if not np.allclose(np.abs(sign), 1.0):
            raise ValueError("mirrored columns must share their normaliser scale")
        shift = (offset[perm] * np.asarray(self.sign) + np.asarray(self.shift) - offset) / scale
        return ObsMirror(self.perm, tuple(np.sign(sign)), tuple(shift), self.action_sign)

    def to_dict(self) -> dict:
        """The mirror as plain lists, as a skill file stores it (``from_dict`` reads it back)."""
        return {"perm": list(self.perm), "sign": list(self.sign), "shift": list(self.shift),
                "action_sign": list(self.action_sign)}

    @classmethod
    def from_dict(cls, data: dict) -> "ObsMirror":
        """The mirror ``to_dict`` wrote."""
        return cls(data["perm"], data["sign"], data["shift"], data["action_sign"])


def split_skills(indices: np.ndarray, n_base: int) -> tuple[np.ndarray, np.ndarray]:
    """Skill ``k`` of a mirrored set is base skill ``k mod n_base``, mirrored where ``k >= n_base``."""
    flip = indices >= n_base
    return indices - n_base * flip, flip


class MirroredActor(Actor):
    """An ``Actor`` over ``2 m`` skills whose second half mirrors the first through shared weights.

    Its input is ``(normalised obs, one-hot of 2 m skills)`` like a plain actor's;
    the network inside sees ``(obs or its mirror, one-hot of m skills)``, and the
    mean of a mirrored skill is flipped by the action sign. ``mirror`` acts on
    normalised observations (``ObsMirror.normalised``).
    """

    perm: torch.Tensor  # buffers, saved with the weights
    sign: torch.Tensor
    shift: torch.Tensor
    action_sign: torch.Tensor

    def __init__(self, obs_dim: int, n_base: int, act_dim: int, hidden: tuple[int, ...],
                 log_std_bounds: tuple[float, float], mirror: ObsMirror) -> None:
        super().__init__(obs_dim + n_base, act_dim, hidden, log_std_bounds)
        self.obs_dim, self.n_base = obs_dim, n_base
        self.register_buffer("perm", torch.tensor(mirror.perm))
        self.register_buffer("sign", torch.tensor(mirror.sign, dtype=torch.float32))
        self.register_buffer("shift", torch.tensor(mirror.shift, dtype=torch.float32))
        self.register_buffer("action_sign", torch.tensor(mirror.action_sign, dtype=torch.float32))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        obs, one_hot = x[:, : self.obs_dim], x[:, self.obs_dim :]
        flip = one_hot[:, self.n_base :].sum(1, keepdim=True) > 0.5
        obs = torch.where(flip, obs[:, self.perm] * self.sign + self.shift, obs)
        base = one_hot[:, : self.n_base] + one_hot[:, self.n_base :]
        mean, log_std = super().forward(torch.cat([obs, base], dim=1))
        return torch.where(flip, mean * self.action_sign, mean), log_std
