"""Gymnasium front ends for the batched environment cores, and their registration.

A *core* (``GridworldCore``, ``HighwayCore``) steps ``num_envs`` environments with
numpy, no Python loop in ``step``. ``BatchVectorEnv`` is a native
``gymnasium.vector.VectorEnv`` over a core with same-step autoreset
(``AutoresetMode.SAME_STEP``): an ended episode restarts within the step, so
``obs`` and ``infos`` describe the new episode, and ``infos["final_obs"]`` /
``infos["final_info"]`` hold what it ended with. ``SingleEnv`` is a
``gymnasium.Env`` over a core of one. Environment ``i`` of a vector env seeded
with ``s`` is the single env seeded with ``s + i``. The environments are
reward-free: the reward is always 0 and learners compute their own. Settings
are keyword arguments of ``make`` / ``make_vec``; ``reset`` takes no options,
and whether there is traffic is fixed by the id.

    env = gymnasium.make("skillplan/Highway-v0", start_lane="random")
    envs = gymnasium.make_vec("skillplan/HighwayTraffic-v0", num_envs=64)
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from planner import vehicle
from planner.fields import checked_real_array, is_int, plain_dict
from skills.gridworld import GridworldConfig, GridworldCore
from skills.highway import HighwayConfig, HighwayCore

Core = GridworldCore | HighwayCore


def _spaces(core: Core) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """The observation and action spaces of one environment of ``core``."""
    obs = gym.spaces.Box(core.obs_low, core.obs_high, dtype=np.float32)
    act = gym.spaces.Box(-1.0, 1.0, shape=(vehicle.ACTION_DIM,), dtype=np.float32)
    return obs, act


def _check_actions(actions: Any, num_envs: int | None) -> np.ndarray:
    """``actions`` as a float64 array ``(num_envs, 2)``, or ``(2,)`` for one environment (``num_envs=None``);
    a ``ValueError`` names a wrong shape or a non-finite value."""
    shape = (vehicle.ACTION_DIM,) if num_envs is None else (num_envs, vehicle.ACTION_DIM)
    return checked_real_array("action", actions, shape)


def _check_options(options: dict | None) -> None:
    """Refuse reset options: these environments define none (their settings are ``make`` arguments)."""
    if options:
        raise ValueError(f"unsupported reset options {', '.join(map(repr, options))}: these environments take "
                         f"none (pass settings such as start_lane to gymnasium.make / make_vec)")


#: what to use instead of ``render()``
_NO_RENDERING = "these environments do not render (draw rollouts with skill-plot or planner.plot instead)"


def _render() -> None:
    """Gymnasium's ``render()`` with ``render_mode=None``, the only mode here: a warning that says what
    to use instead, and no frame."""
    gym.logger.warn(f"render() returns None: {_NO_RENDERING}", stacklevel=3)  # at the caller of render()


def _check_render_mode(render_mode: str | None) -> None:
    """Accept Gymnasium's ``render_mode=None`` (what generic code passes); there is nothing to render."""
    if render_mode is not None:
        raise ValueError(f"render_mode {render_mode!r} is not supported: {_NO_RENDERING}")


def _env_seeds(seed: int | list[int], num_envs: int) -> list[int]:
    """One seed per environment: ``seed + i`` for environment ``i`` of an integer ``seed``, or the list as given."""
    if is_int(seed):
        seeds = [int(seed) + i for i in range(num_envs)]
    elif isinstance(seed, (list, tuple, range, np.ndarray)) and all(is_int(s) for s in seed):
        seeds = [int(s) for s in seed]
    else:
        raise ValueError(f"seed must be an integer or one integer per environment, got {seed!r}")
    if len(seeds) != num_envs:
        raise ValueError(f"got {len(seeds)} seeds for {num_envs} environments")
    return seeds


class BatchVectorEnv(VectorEnv):
    """A native vector environment over a batched core, with same-step autoreset.

    When rows end, ``step`` returns the observations and info of their new
    episodes, and adds ``final_obs`` (an array) and ``final_info`` (a dict of
    arrays): every row as it was before the autoreset (for rows that did not
    end, the same as ``obs`` and the info), with ``_final_obs`` and
    ``_final_info`` marking the rows that ended.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}
    render_mode = None

    def __init__(self, core: Core) -> None:
        self.core = core
        self._needs_reset = True  # the core holds no episodes until reset (or set_state)
        self.num_envs = core.num_envs
        self.single_observation_space, self.single_action_space = _spaces(core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.layout = core.layout
        self.mirror = core.mirror  #: ``skills.mirror.ObsMirror`` of the observation, or None
        self._rngs = [seeding.np_random()[0] for _ in range(self.num_envs)]

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict]:
        _check_options(options)
        if seed is not None:
            self._rngs = [seeding.np_random(s)[0] for s in _env_seeds(seed, self.num_envs)]
        self.core.reset(np.ones(self.num_envs, dtype=bool), self._rngs)
        self._needs_reset = False
        return self.core.observe(), self.core.info()

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self._needs_reset:
            raise ResetNeeded("Cannot call step() before calling reset(): the environments hold no episodes yet")
        actions = _check_actions(actions, self.num_envs)
        terminated, truncated = self.core.step(actions)
        obs, infos = self.core.observe(), self.core.info()
        done = terminated | truncated
        if done.any():
            final = {"final_obs": obs.copy(), "_final_obs": done, "final_info": infos, "_final_info": done}
            self.core.reset(done, self._rngs)
            obs[done] = self.core.observe(done)
            infos = {**self.core.info(), **final}
        return obs, np.zeros(self.num_envs), terminated, truncated, infos

    def get_state(self) -> dict:
        """Where every episode is: the core's arrays and each environment's random generator state,
        so that a resumed training run continues the same episodes."""
        return {"core": {name: getattr(self.core, name).copy() for name in self.core.STATE},
                "rngs": [rng.bit_generator.state for rng in self._rngs]}

    def set_state(self, state: dict) -> None:
        """Restore what ``get_state`` returned (from an environment with the same settings)."""
        for name in self.core.STATE:
            current, value = getattr(self.core, name), np.asarray(state["core"][name])
            if value.shape != current.shape:
                raise ValueError(f"environment state {name!r} has shape {value.shape}, this environment "
                                 f"{current.shape}: it was saved from other settings")
            setattr(self.core, name, value.astype(current.dtype, copy=True))
        if len(state["rngs"]) != self.num_envs:
            raise ValueError(f"environment state holds {len(state['rngs'])} generators for {self.num_envs} environments")
        self._rngs = [seeding.np_random()[0] for _ in range(self.num_envs)]
        for rng, rng_state in zip(self._rngs, state["rngs"]):
            rng.bit_generator.state = rng_state
        self._needs_reset = False

    def render(self) -> None:
        _render()


class SingleEnv(gym.Env):
    """One environment over a batched core of size one."""

    metadata = {"render_modes": []}

    def __init__(self, core: Core) -> None:
        if core.num_envs != 1:
            raise ValueError("SingleEnv needs a core of one environment")
        self.core = core
        self.observation_space, self.action_space = _spaces(core)
        self.layout = core.layout
        self.mirror = core.mirror

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        _check_options(options)
        if seed is not None and not is_int(seed):
            raise ValueError(f"seed must be an integer, got {seed!r}")
        super().reset(seed=None if seed is None else int(seed))  # gymnasium takes Python ints only
        self.core.reset(np.ones(1, dtype=bool), [self.np_random])
        return self.core.observe()[0], _first_env_info(self.core.info())

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        action = _check_actions(action, None)
        terminated, truncated = self.core.step(action[None])
        return self.core.observe()[0], 0.0, bool(terminated[0]), bool(truncated[0]), _first_env_info(self.core.info())

    def render(self) -> None:
        _render()


def _first_env_info(info: dict[str, np.ndarray]) -> dict[str, Any]:
    """The info of environment 0 from a core's batched info (``SingleEnv``'s one environment)."""
    return {k: v[0] for k, v in info.items()}


#: the settings dataclass of each environment id (what its keyword arguments build)
ENV_CONFIGS = {
    "skillplan/Gridworld-v0": GridworldConfig,
    "skillplan/Highway-v0": HighwayConfig,
    "skillplan/HighwayTraffic-v0": HighwayConfig,
}


#: settings each environment id fixes, so they are not keyword arguments (the id says whether there is traffic)
_FIXED_SETTINGS: dict[str, dict[str, Any]] = {
    "skillplan/Gridworld-v0": {},
    "skillplan/Highway-v0": {"traffic": False},
    "skillplan/HighwayTraffic-v0": {"traffic": True},
}


def env_config_type(env_id: str) -> type:
    """The settings dataclass of environment ``env_id`` (what its keyword arguments build)."""
    return ENV_CONFIGS[env_id]


def _check_setting_names(env_id: str, kwargs: dict) -> None:
    """Refuse a setting that ``env_id`` fixes, naming the ids that offer each value of it, and one it does
    not have, listing those it has (rather than the settings dataclass's TypeError)."""
    for name in kwargs:
        if name in _FIXED_SETTINGS[env_id]:
            ids = " or ".join(f"{i} ({name}={fixed[name]})" for i, fixed in _FIXED_SETTINGS.items() if name in fixed)
            raise ValueError(f"{name!r} is fixed by the environment id, not a setting of {env_id!r}: use {ids} instead")
    config_type = env_config_type(env_id)
    known = [f.name for f in fields(config_type) if f.name not in _FIXED_SETTINGS[env_id]]
    unknown = sorted(repr(k) for k in kwargs if k not in known)
    if unknown:
        raise ValueError(f"unknown environment setting {', '.join(unknown)} for {env_id!r} "
                         f"(the settings of {config_type.__name__} are {', '.join(known)})")


def check_settings_take_effect(env_id: str, kwargs: dict) -> None:
    """Refuse a setting that ``env_id`` would ignore: ``traffic_config`` where there is no traffic.
    (Skill files are not checked: one that stored such a setting still loads and plans.)"""
    if "traffic_config" in kwargs and _FIXED_SETTINGS[env_id].get("traffic") is False:
        raise ValueError(f"traffic_config has no effect in {env_id!r}, which has no traffic: use "
                         f"skillplan/HighwayTraffic-v0 for traffic")


def _build_config(env_id: str, kwargs: dict) -> Any:
    """The settings dataclass of ``env_id`` from settings ``kwargs`` (their names checked) and those the id fixes."""
    return ENV_CONFIGS[env_id](**_FIXED_SETTINGS[env_id], **kwargs)


def plain_env_kwargs(env_id: str, kwargs: dict) -> dict:
    """Settings ``kwargs`` of environment ``env_id`` as its settings dataclass holds them: numpy
    scalars as Python numbers, nested configs as dicts of their fields, so that a skill file can
    store them and load with ``weights_only=True``. A ``ValueError`` names an unknown or bad setting."""
    _check_setting_names(env_id, kwargs)
    try:
        config = _build_config(env_id, kwargs)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"settings {kwargs} rejected by {env_id!r}: {exc}") from None
    values = {name: getattr(config, name) for name in kwargs}
    return {name: plain_dict(value) if is_dataclass(value) else value for name, value in values.items()}


def _factories(env_id: str, core_cls: type) -> tuple[Callable, Callable]:
    """The single and vector constructors of ``env_id`` over ``core_cls``: its Gymnasium entry points."""

    def config(kwargs: dict) -> Any:
        _check_setting_names(env_id, kwargs)
        check_settings_take_effect(env_id, kwargs)
        return _build_config(env_id, kwargs)

    def make_single(render_mode: str | None = None, **kwargs: Any) -> SingleEnv:
        """One environment of this id; ``kwargs`` are its settings (what ``gymnasium.make`` passes)."""
        _check_render_mode(render_mode)
        return SingleEnv(core_cls(1, config(kwargs)))

    def make_vector(num_envs: int = 1, render_mode: str | None = None, **kwargs: Any) -> BatchVectorEnv:
        """``num_envs`` environments of this id stepped as one batch (what ``gymnasium.make_vec`` builds)."""
        _check_render_mode(render_mode)
        if not is_int(num_envs) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        settings = config(kwargs)
        try:
            core = core_cls(num_envs, settings)
        except (MemoryError, ValueError) as err:  # ValueError: numpy's unnamed "Maximum allowed dimension exceeded"
            kind = MemoryError if isinstance(err, MemoryError) else ValueError  # kept: skill-plot names --rollouts
            raise kind(f"num_envs={num_envs}: {env_id} cannot allocate that many environments ({err})") from None
        return BatchVectorEnv(core)

    return make_single, make_vector


make_gridworld, make_gridworld_vec = _factories("skillplan/Gridworld-v0", GridworldCore)
make_highway, make_highway_vec = _factories("skillplan/Highway-v0", HighwayCore)
make_highway_traffic, make_highway_traffic_vec = _factories("skillplan/HighwayTraffic-v0", HighwayCore)

ENV_IDS = {
    "skillplan/Gridworld-v0": (make_gridworld, make_gridworld_vec),
    "skillplan/Highway-v0": (make_highway, make_highway_vec),
    "skillplan/HighwayTraffic-v0": (make_highway_traffic, make_highway_traffic_vec),
}


def check_env_kwargs(env_id: str, kwargs: dict) -> None:
    """Refuse settings environment ``env_id`` does not have, or would reject: a ``ValueError`` now
    rather than a ``TypeError`` in a later rollout. Building one environment checks the values."""
    plain = plain_env_kwargs(env_id, kwargs)
    try:
        ENV_IDS[env_id][1](1, **plain)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"settings {kwargs} rejected by {env_id!r}: {exc}") from None


for _env_id, (_single, _vector) in ENV_IDS.items():
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point=_single, vector_entry_point=_vector, disable_env_checker=True)
