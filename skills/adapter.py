"""Learned highway skills as planner primitives (``planner.primitives.PrimitiveSet``).

``SkillPrimitives(load_skills("skills.pt"))`` runs skill ``indices[b]`` from
planner state ``states[b]`` for ``n_steps`` control periods: at every period the
deterministic policy acts on ``skills.highway.observe_ego`` of the current
states and ``planner.vehicle.step`` moves them. All ``B`` rows share one forward
pass per period. This is the planner's hot path (about ten rows per call), so
inference is plain numpy with the observation normaliser and the one-hot skill
folded into the first layer: ``x @ W1`` becomes ``obs @ W1' + bias[skill]``. A
mirror image's observation map is one small matrix product for all rows
(``ObsMirror``), so mirrored and plain primitives share every other operation.

``mirrored=True`` adds each skill's mirror image across the road's centre line
(primitive ``n_skills + k`` runs skill ``k`` on the mirrored observation and
steers the other way, ``skills.mirror``): a set whose lane changes all go one
way gains the other direction (``docs/experiments.md``). A set trained with
``mirror_skills`` already holds its mirrors and is run the same way.

Skills trained with traffic observe neighbour vehicles, which the primitive
interface (ego states only) does not provide; they are refused with a
``ValueError`` rather than fed made-up neighbours.

``python -m evaluation.bench_primitives`` times it beside the min-dispersion sets.
"""

from __future__ import annotations

import numpy as np

from planner import vehicle
from planner.fields import is_bool
from planner.primitives import check_name, check_rollout_inputs, check_steps
from planner.road import ROAD
from skills.checkpoint import SkillSet
from skills.highway import EGO_LAYOUT, EGO_MIRROR, observe_ego

HIGHWAY_ENV = "skillplan/Highway-v0"


class SkillPrimitives:
    """A highway ``SkillSet`` as an adaptive primitive set of ``n_skills`` (or ``2 n_skills``) primitives.

    The skills observe states on the road they were trained on, the paper's
    5-lane ``planner.road.ROAD`` (so do their mirror images), whatever road a
    scenario has; the set declares it as ``road``, so ``planner.search.plan``
    refuses it on a scenario of another road.

    A row's actions can differ in their last float32 bits with the batch it runs
    in, since the BLAS blocks its products by batch size, and the closed loop
    carries the difference on: after 10 periods, up to 3.7e-5 m over 14000
    random batches each of the shipped diayn set with its mirrors and of
    diayn_prior_tied, reordered or a row alone (tests/test_properties_skills.py
    allows 1e-4 m). A given batch always gives the same bits.
    """

    adaptive = True
    road = ROAD  #: the road whose lanes the skills observe (``planner.search.check_road``)

    def __init__(self, skills: SkillSet, n_steps: int = 10, name: str | None = None, mirrored: bool = False) -> None:
        if not isinstance(skills, SkillSet):
            raise ValueError(f"SkillPrimitives needs a SkillSet, got a {type(skills).__name__} "
                             "(load one with skills.checkpoint.load_skills(path); shipped sets: "
                             "load_skills(skills.shipped.resolve_skill_file(name)))")
        if skills.env_id != HIGHWAY_ENV:
            raise ValueError(
                f"{skills.source}: skills trained in {skills.env_id!r} (observation {skills.layout}) cannot be "
                f"planner primitives: the planner gives ego states only, so only {HIGHWAY_ENV!r} skills "
                "(ego observation, no traffic) are supported"
            )
        if skills.layout != EGO_LAYOUT:
            raise ValueError(f"{skills.source}: the skills' observation layout {skills.layout} is not this "
                             f"version's ego observation {EGO_LAYOUT}")
        check_steps("n_steps", n_steps)
        if not is_bool(mirrored):  # the string "false" is truthy: it would double the set
            raise ValueError(f"mirrored must be True or False, got {mirrored!r}")
        mirrored = bool(mirrored)
        if mirrored and skills.mirror:
            raise ValueError(f"{skills.source}: this set was trained with its mirror images; mirrored=True would repeat them")
        if name is not None:
            check_name(name)
        self.skills = skills
        self.name = (f"diayn:{skills.preset}" if name is None else name) + ("+mirror" if mirrored else "")
        self.mirrored = mirrored
        self.n_primitives = skills.n_skills * (2 if mirrored else 1)
        self.n_steps = n_steps
        (w1, b1), *middle, (w_out, b_out) = skills.layers
        dim = skills.layout.dim
        # (obs - offset) / scale @ W1[:dim] + W1[dim + k] + b1  ==  obs @ W1' + bias[k]
        w_obs = w1[:dim] / skills.obs_scale[:, None]
        self._w1 = np.ascontiguousarray(w_obs, dtype=np.float32)
        self._bias = (b1 + w1[dim:] - (skills.obs_offset @ w_obs)).astype(np.float32)  # (n_policy_skills, h)
        self._mirror = skills.mirror or (EGO_MIRROR if mirrored else None)
        if self._mirror is not None:
            # Primitive n_policy_skills + k runs skill k on the mirrored observation and flips its action:
            # one bias row and one action sign per primitive, and no per-row indexing.
            self._bias = np.concatenate([self._bias, self._bias])  # (n_primitives, h)
            self._flipped = np.arange(self.n_primitives) >= skills.n_policy_skills
            self._action_sign = np.where(self._flipped[:, None], np.asarray(self._mirror.action_sign, np.float32),
                                         np.float32(1.0))
        self._middle = middle
        act = skills.act_dim
        self._w_out = np.ascontiguousarray(w_out[:, :act])  # the mean half only
        self._b_out = b_out[:act].copy()

    def actions(self, states: np.ndarray, indices: np.ndarray) -> np.ndarray:
        """Deterministic actions ``(B, 2)`` of primitives ``indices`` at planner states ``(B, 4)``
        (checked as ``rollout`` checks them)."""
        return self._actions(*check_rollout_inputs(self, states, indices))

    def _actions(self, states: np.ndarray, indices: np.ndarray) -> np.ndarray:
        """``actions`` of checked inputs: ``rollout`` checks them once, then calls this every period."""
        obs = observe_ego(states)
        if self._mirror is not None:
            obs = np.where(self._flipped[indices][:, None], self._mirror(obs), obs)
        h = obs @ self._w1
        h += self._bias[indices]
        np.tanh(h, out=h)
        for w, b in self._middle:
            h = h @ w
            h += b
            np.tanh(h, out=h)
        actions = np.tanh(h @ self._w_out + self._b_out)
        if self._mirror is not None:
            actions *= self._action_sign[indices]
        return actions

    def rollout(self, states: np.ndarray, indices: np.ndarray) -> np.ndarray:
        """Simulate skill ``indices[b]`` from ``states[b]``: ``(B, 4), (B,) -> (B, n_steps + 1, 4)``."""
        states, indices = check_rollout_inputs(self, states, indices)
        paths = np.empty((len(states), self.n_steps + 1, vehicle.STATE_DIM))
        paths[:, 0] = states
        for t in range(self.n_steps):
            paths[:, t + 1] = vehicle.step(paths[:, t], self._actions(paths[:, t], indices))
        return paths

    def __repr__(self) -> str:
        return f"SkillPrimitives({self.name!r}, n_primitives={self.n_primitives}, n_steps={self.n_steps})"
