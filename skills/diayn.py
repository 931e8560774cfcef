"""DIAYN with an optional prior (paper Algorithm 1) on a native vector environment.

Each environment of the vector env runs one skill per episode, drawn uniformly
from ``n_skills`` when its episode starts. An iteration collects
``steps_per_iteration`` environment steps into the replay buffer, then runs
``updates_per_iteration`` gradient steps. Each gradient step draws one batch,
trains the discriminator on it and gives SAC the pseudo-reward computed with
that same discriminator forward pass (before its step)::

    r = reward_scale * (log D(c | s') - log p(c) + beta * log pi_prior(a | s))

``log pi_prior`` does not change during training, so it is stored with the
transition at collection time (of the executed, squashed action); the
discriminator term is always computed fresh. Networks see observations
normalised with the layout's fixed ``normaliser()``; the discriminator sees the
named subspace ``features`` of the next observation, those named in
``relative_features`` as their change since the episode's first observation.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from planner.fields import check_fields, check_instance, check_widths, is_int, plain_dict
from skills.envs import BatchVectorEnv
from skills.features import parse_names
from skills.mirror import MirroredActor
from skills.priors import GaussianPrior, make_prior, prior_class
from skills.sac import SAC, ReplayBuffer, SACConfig, check_float32_settings, make_adam, mlp


@dataclass(frozen=True)
class DIAYNConfig:
    """DIAYN settings; the schedule fields follow Algorithm 1's loop."""

    n_skills: int = 10
    features: str = "all"  #: discriminator subspace, by feature name ("speed,lane") or "all"
    #: Features among ``features`` that the discriminator sees as their change since the
    #: episode's first observation (``"y"``: how far the car moved sideways, not where it
    #: is), so that skills started anywhere are told apart by what they do. "" for none.
    relative_features: str = ""
    prior: str | None = None  #: None or a registered prior: "diagonal", "row", "lane_keeping" (skills.priors)
    beta: float = 0.05  #: weight of log pi_prior in the pseudo-reward
    #: Environment steps over which the prior's weight ramps linearly from 0 up to ``beta``
    #: (0: the full weight from the start, as in the paper), so that skills can first
    #: spread out as in plain DIAYN and are then shaped by the prior.
    beta_warmup_steps: int = 0
    #: Multiplies the whole pseudo-reward. The authors use 1 / (50 ln 10) ~ 0.0087;
    #: with the automatic temperature the scale mostly rescales alpha, and 1.0 keeps
    #: the logged rewards readable as nats, so 1.0 is the default here.
    reward_scale: float = 1.0
    disc_hidden: tuple[int, ...] = (300, 300)  #: discriminator widths (tanh)
    disc_lr: float = 5e-4
    num_envs: int = 10  #: environments stepped together
    steps_per_iteration: int = 1000  #: environment steps (all envs together) per iteration
    updates_per_iteration: int = 1000  #: gradient steps per iteration
    learning_starts: int = 2000  #: environment steps of uniform random actions before learning
    #: Tie skills ``m .. 2m - 1`` (``m = n_skills / 2``) to the mirror images of skills
    #: ``0 .. m - 1`` through one shared policy (``skills.mirror``); needs an environment
    #: with a mirror (the traffic-free highway) and an even ``n_skills``.
    mirror_skills: bool = False

    def __post_init__(self) -> None:
        prior = self.prior
        if isinstance(prior, GaussianPrior) or (isinstance(prior, type) and issubclass(prior, GaussianPrior)):
            raise ValueError(f"DIAYNConfig.prior takes a registered prior's name (prior={prior.name!r} once "
                             f"register_prior has it), got {prior!r}")
        check_fields(self)
        with _naming("features"):
            object.__setattr__(self, "features", ",".join(parse_names(self.features)))
        if self.relative_features:
            with _naming("relative_features"):
                relative = parse_names(self.relative_features)
            object.__setattr__(self, "relative_features", ",".join(relative))
            absent = [] if self.features == "all" else [n for n in relative if n not in self.features.split(",")]
            if absent:
                raise ValueError(f"relative_features {absent} are not among the features {self.features!r}")
        if self.n_skills < 2:
            raise ValueError(f"n_skills must be >= 2, got {self.n_skills}")
        if self.prior is not None:
            with _naming("prior"):
                prior_class(self.prior)
        check_float32_settings(self, ("beta",), zero=True)
        check_float32_settings(self, ("reward_scale", "disc_lr"))
        for name in ("num_envs", "steps_per_iteration"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.updates_per_iteration < 0 or self.learning_starts < 0 or self.beta_warmup_steps < 0:
            raise ValueError("updates_per_iteration, learning_starts and beta_warmup_steps must be >= 0")
        if self.steps_per_iteration % self.num_envs:
            raise ValueError(
                f"steps_per_iteration ({self.steps_per_iteration}) must be a multiple of num_envs ({self.num_envs})"
            )
        if self.mirror_skills and self.n_skills % 2:
            raise ValueError(f"mirror_skills needs an even n_skills, got {self.n_skills}")
        check_widths("disc_hidden", self.disc_hidden)

    def to_dict(self) -> dict:
        """The fields by name as plain values (tuples as lists): what checkpoints and skill files store."""
        return plain_dict(self)


@contextlib.contextmanager
def _naming(field: str) -> Iterator[None]:
    """Re-raise a ``ValueError`` (an unknown prior or feature name) as one that names ``DIAYNConfig``
    field ``field`` (what ``--set diayn.FIELD=...`` wrote)."""
    try:
        yield
    except ValueError as error:
        raise ValueError(f"DIAYNConfig.{field}: {error}") from None


def pseudo_reward(
    disc_log_probs: torch.Tensor, skills: torch.Tensor, prior_log_prob: torch.Tensor, n_skills: int, beta: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """The two terms of Algorithm 1's reward: ``log D(c|s') - log p(c)`` and ``beta log pi_prior``.

    ``disc_log_probs`` is ``(B, n_skills)`` log-softmax output, ``skills`` ``(B,)``
    integers, ``prior_log_prob`` ``(B,)``; ``p(c)`` is uniform.
    """
    log_d = disc_log_probs.gather(1, skills[:, None]).squeeze(1)
    return log_d + math.log(n_skills), beta * prior_log_prob


class TrainingDiverged(ValueError):
    """Training whose numbers are no longer finite: an iteration's metrics (``DIAYN.iterate``) or the
    learner's state when ``skill-train`` checkpoints it."""


class DIAYN:
    """Skill discovery on ``env`` (a ``skills.envs.BatchVectorEnv``)."""

    def __init__(self, env: BatchVectorEnv, config: DIAYNConfig, sac_config: SACConfig, seed: int = 0) -> None:
        if not isinstance(env, BatchVectorEnv):  # it reads what only these have: layout, mirror, saved state
            raise TypeError(
                f"DIAYN trains on this project's vector environments (skills.envs.BatchVectorEnv), got "
                f"{type(env).__name__}: make one with gymnasium.make_vec('skillplan/Highway-v0', num_envs=N) "
                f"(no vectorization_mode, or 'vector_entry_point'), skills.envs.make_highway_vec(N) or a "
                f"preset's make_env()")
        check_instance("config", config, DIAYNConfig)  # a dict failed later, "'dict' object has no attribute ..."
        check_instance("sac_config", sac_config, SACConfig)
        if not is_int(seed) or seed < 0:  # numpy says "expected non-negative integer", naming no argument
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        if seed >= 2**64:  # torch's says "Overflow when unpacking long long", naming no argument
            raise ValueError(f"seed must be below 2**64 (torch's seed range), got {seed}")
        if env.num_envs != config.num_envs:
            raise ValueError(f"env has {env.num_envs} environments but config.num_envs is {config.num_envs}")
        self.env, self.config, self.seed = env, config, seed
        torch.manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        layout = env.layout
        offset, scale = layout.normaliser()
        self.obs_offset, self.obs_scale = torch.from_numpy(offset), torch.from_numpy(scale)
        with _naming("features"):
            self.disc_columns = torch.from_numpy(layout.select(config.features))
        #: 1.0 on the discriminator columns seen relative to the episode's start, or None
        self.disc_relative = None
        if config.relative_features:
            with _naming("relative_features"):
                relative = torch.from_numpy(layout.select(config.relative_features))
            self.disc_relative = torch.isin(self.disc_columns, relative).float()
        self.prior = make_prior(config.prior, layout) if config.prior else None
        self.obs_dim, self.act_dim = layout.dim, gym.spaces.flatdim(env.single_action_space)
        in_dim = self.obs_dim + config.n_skills
        self.mirror = env.mirror if config.mirror_skills else None
        if config.mirror_skills and self.mirror is None:
            raise ValueError(f"mirror_skills needs an environment with a left-right mirror; {type(env.core).__name__} "
                             f"with observation {layout} has none (the traffic-free highway has one)")
        actor = None
        if self.mirror is not None:
            actor = MirroredActor(self.obs_dim, config.n_skills // 2, self.act_dim, sac_config.hidden,
                                  (sac_config.log_std_min, sac_config.log_std_max), self.mirror.normalised(offset, scale))
        self.sac = SAC(in_dim, self.act_dim, sac_config, actor=actor)
        self.discriminator = mlp([len(self.disc_columns), *config.disc_hidden, config.n_skills])
        self.disc_optimizer = make_adam(list(self.discriminator.parameters()), config.disc_lr, sac_config.fused_adam)
        self.buffer = ReplayBuffer(
            sac_config.buffer_size,
            {"obs": in_dim, "action": self.act_dim, "next_obs": in_dim, "disc": len(self.disc_columns),
             "done": 1, "prior_log_prob": 1, "skill": 1},
        )
        self.total_steps = 0  #: environment steps collected
        self.total_updates = 0
        self.iteration = 0
        self.reset_envs()

    # -- collection ---------------------------------------------------------------------------------
    def reset_envs(self) -> None:
        """Start fresh episodes everywhere (seeded from the seed and the step count) with new skills."""
        self.obs, _ = self.env.reset(seed=self.seed * 1_000_003 + self.total_steps)
        if self.disc_relative is not None:
            self.episode_start = self.disc_features(self.obs)  #: for relative_features
        self.skills = self.rng.integers(self.config.n_skills, size=self.env.num_envs)
        self._returns = np.zeros(self.env.num_envs)
        self._lengths = np.zeros(self.env.num_envs, dtype=np.int64)

    @property
    def beta(self) -> float:
        """The prior's weight now: ``config.beta``, ramped up over ``beta_warmup_steps``."""
        cfg = self.config
        return cfg.beta * min(1.0, self.total_steps / cfg.beta_warmup_steps) if cfg.beta_warmup_steps else cfg.beta

    def normalise(self, obs: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Observations scaled by the run's normaliser, ``(obs - obs_offset) / obs_scale``, as float32."""
        return (torch.as_tensor(obs, dtype=torch.float32) - self.obs_offset) / self.obs_scale

    def policy_input(self, obs: np.ndarray, skills: np.ndarray) -> torch.Tensor:
        """Normalised observation followed by the one-hot skill, ``(B, obs_dim + n_skills)``."""
        one_hot = nn.functional.one_hot(torch.as_tensor(skills), self.config.n_skills).float()
        return torch.cat([self.normalise(obs), one_hot], dim=1)

    def disc_features(self, obs: np.ndarray) -> torch.Tensor:
        """The discriminator's feature columns of the normalised ``obs``."""
        return self.normalise(obs)[:, self.disc_columns]

    def disc_input(self, obs: np.ndarray) -> torch.Tensor:
        """The discriminator's view of ``obs``: its feature columns, relative ones minus the episode's start."""
        x = self.disc_features(obs)
        return x if self.disc_relative is None else x - self.disc_relative * self.episode_start

    def disc_log_probs(self, disc_input: torch.Tensor) -> torch.Tensor:
        """The discriminator's log-probabilities of every skill, ``(B, n_skills)``."""
        return torch.log_softmax(self.discriminator(disc_input), dim=-1)

    @torch.no_grad()
    def collect(self, n_steps: int) -> dict[str, float]:
        """Step the vector env for ``n_steps`` environment steps in all and store the transitions; return the
        number of episodes that ended and their mean pseudo-reward return and length."""
        n_envs, cfg = self.env.num_envs, self.config
        if not is_int(n_steps) or n_steps < 0 or n_steps % n_envs:  # 5 steps of 10 envs collected nothing
            raise ValueError(f"n_steps must be a multiple of num_envs ({n_envs}) >= 0, got {n_steps!r}")
        finished_returns, finished_lengths = [], []
        for _ in range(n_steps // n_envs):
            x = self.policy_input(self.obs, self.skills)
            if self.total_steps < cfg.learning_starts:
                actions = self.rng.uniform(-1.0, 1.0, (n_envs, self.act_dim)).astype(np.float32)
            else:
                actions = self.sac.actor.act(x, deterministic=False).numpy()
            prior_lp = self.prior.log_prob(self.obs, actions) if self.prior else np.zeros(n_envs)
            next_obs, _, terminated, truncated, infos = self.env.step(actions)
            done = terminated | truncated
            # What each step reached: where an episode ended, its last observation (next_obs is the next episode's).
            reached_obs = np.where(done[:, None], infos["final_obs"], next_obs) if done.any() else next_obs
            disc_input = self.disc_input(reached_obs)
            skills_t = torch.as_tensor(self.skills)
            self.buffer.add(
                obs=x, action=torch.as_tensor(actions), next_obs=self.policy_input(reached_obs, self.skills),
                disc=disc_input, done=torch.as_tensor(terminated), prior_log_prob=torch.as_tensor(prior_lp),
                skill=skills_t,
            )  # done is terminated alone: SAC bootstraps through a truncation (the time limit)
            # Episode return of the pseudo-reward, with the discriminator of this moment (for the curves).
            r_disc, r_prior = pseudo_reward(
                self.disc_log_probs(disc_input), skills_t, torch.as_tensor(prior_lp, dtype=torch.float32),
                cfg.n_skills, self.beta,
            )
            self._returns += (cfg.reward_scale * (r_disc + r_prior)).numpy()
            self._lengths += 1
            self.total_steps += n_envs
            if done.any():
                finished_returns.extend(self._returns[done])
                finished_lengths.extend(self._lengths[done])
                self._returns[done], self._lengths[done] = 0.0, 0
                self.skills = np.where(done, self.rng.integers(cfg.n_skills, size=n_envs), self.skills)
                if self.disc_relative is not None:
                    self.episode_start[torch.from_numpy(done)] = self.disc_features(next_obs[done])
            self.obs = next_obs
        out = {"episodes": float(len(finished_returns))}
        if finished_returns:
            out["episode_return"] = float(np.mean(finished_returns))
            out["episode_length"] = float(np.mean(finished_lengths))
        return out

    # -- learning -----------------------------------------------------------------------------------
    def update_losses(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Discriminator loss + SAC loss of one batch, with the pseudo-reward from the same forward pass."""
        cfg = self.config
        skills = batch["skill"].squeeze(1).long()
        log_probs = self.disc_log_probs(batch["disc"])
        disc_loss = nn.functional.nll_loss(log_probs, skills)
        r_disc, r_prior = pseudo_reward(log_probs.detach(), skills, batch["prior_log_prob"].squeeze(1), cfg.n_skills, self.beta)
        reward = cfg.reward_scale * (r_disc + r_prior)
        sac_loss, metrics = self.sac.losses(batch, reward)
        metrics.update(
            disc_loss=disc_loss.detach(),
            disc_accuracy=(log_probs.detach().argmax(1) == skills).float().mean(),
            reward=reward.mean(),
            reward_disc=r_disc.mean(),
            reward_prior=r_prior.mean(),
        )
        return sac_loss + disc_loss, metrics

    def update(self, n_updates: int) -> dict[str, float]:
        """``n_updates`` gradient steps of discriminator and SAC; mean metrics."""
        sums: dict[str, torch.Tensor] = {}
        for _ in range(n_updates):
            loss, metrics = self.update_losses(self.buffer.sample(self.sac.config.batch_size))
            self.disc_optimizer.zero_grad(set_to_none=True)
            self.sac.step(loss)
            self.disc_optimizer.step()
            for k, v in metrics.items():
                sums[k] = sums.get(k, 0.0) + v
        self.total_updates += n_updates
        return {k: float(v) / n_updates for k, v in sums.items()}

    def iterate(self) -> dict[str, float]:
        """One iteration of Algorithm 1: collect, then update (once past ``learning_starts``); its metrics.

        A metric that is NaN or infinite raises ``TrainingDiverged``: the learner's numbers have
        overflowed, and every iteration after this one would train on NaN.
        """
        cfg = self.config
        start, updates_before = time.perf_counter(), self.total_updates
        metrics = self.collect(cfg.steps_per_iteration)
        collected = time.perf_counter()
        if self.total_steps >= cfg.learning_starts and cfg.updates_per_iteration:
            metrics.update(self.update(cfg.updates_per_iteration))
        updated = time.perf_counter()
        self.iteration += 1
        metrics.update(
            iteration=self.iteration,
            beta=self.beta,
            steps=self.total_steps,
            updates=self.total_updates,
            env_steps_per_s=cfg.steps_per_iteration / max(collected - start, 1e-9),
            updates_per_s=(self.total_updates - updates_before) / max(updated - collected, 1e-9),
            wall_s=updated - start,
        )
        diverged = sorted(name for name, value in metrics.items() if not math.isfinite(value))
        if diverged:
            raise TrainingDiverged(f"iteration {self.iteration} (step {self.total_steps}): {', '.join(diverged)} "
                                   "not finite (a learning rate, reward scale or temperature so large that the "
                                   "numbers overflow?)")
        return metrics

    # -- state --------------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to continue training (plain tensors and Python values only).

        The replay buffer is saved whole (its filled rows), and so are the episodes
        in flight (environment state, observations, skills), so a resumed run is
        the run that was not interrupted.
        """
        env = self.env.get_state()
        episodes = {
            "env": {name: torch.from_numpy(value) for name, value in env["core"].items()},
            "env_rngs": env["rngs"],
            "obs": torch.from_numpy(np.array(self.obs)),
            "skills": torch.from_numpy(np.array(self.skills)),
            "returns": torch.from_numpy(self._returns.copy()),
            "lengths": torch.from_numpy(self._lengths.copy()),
            "episode_start": None if self.disc_relative is None else self.episode_start.clone(),
        }
        return {
            "sac": self.sac.state_dict(),
            "sac_optimizer": self.sac.optimizer.state_dict(),
            "discriminator": self.discriminator.state_dict(),
            "disc_optimizer": self.disc_optimizer.state_dict(),
            "buffer": self.buffer.state_dict(),
            "numpy_rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "total_steps": self.total_steps,
            "total_updates": self.total_updates,
            "iteration": self.iteration,
            "episodes": episodes,
        }

    def load_state_dict(self, state: dict) -> None:
        """Continue from ``state_dict()``'s output. Checkpoints written before the episodes in flight
        were saved start fresh episodes instead, seeded from the step count."""
        self.sac.load_state_dict(state["sac"])
        self.sac.optimizer.load_state_dict(state["sac_optimizer"])
        self.discriminator.load_state_dict(state["discriminator"])
        self.disc_optimizer.load_state_dict(state["disc_optimizer"])
        self.buffer.load_state_dict(state["buffer"])
        self.total_steps = int(state["total_steps"])
        self.total_updates = int(state["total_updates"])
        self.iteration = int(state["iteration"])
        self.rng.bit_generator.state = state["numpy_rng"]
        torch.set_rng_state(state["torch_rng"])
        episodes = state.get("episodes")
        if episodes is None:
            self.reset_envs()
            return
        self.env.set_state({"core": {name: value.numpy() for name, value in episodes["env"].items()},
                            "rngs": episodes["env_rngs"]})
        self.obs = episodes["obs"].numpy().copy()
        self.skills = episodes["skills"].numpy().copy()
        self._returns = episodes["returns"].numpy().copy()
        self._lengths = episodes["lengths"].numpy().copy()
        if self.disc_relative is not None:
            self.episode_start = episodes["episode_start"].clone()
