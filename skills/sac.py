"""Soft Actor-Critic (Haarnoja et al. 2018b) for small state vectors on CPU.

The pieces, top to bottom:

* ``SACConfig``: every hyperparameter (defaults: the paper's Table 3).
* ``ReplayBuffer``: one preallocated float32 tensor, one row per transition, so
  that drawing a batch is a single gather.
* ``Actor``: tanh-squashed diagonal Gaussian policy.
* ``Ensemble``: the twin critics (and their Polyak targets) as one stacked
  network evaluated with batched matrix products, so both critics cost one
  kernel per layer.
* ``SAC``: the update. Critic, actor and temperature losses are computed from
  the same parameters and summed into one backward pass and one Adam step
  (foreach, or fused with ``SACConfig.fused_adam``); the actor sees the critics
  through detached weights, so its loss moves only the actor. This is the
  simultaneous-update form of SAC (the critic used by the actor is the
  pre-update one), which saves a second pass through the networks.

Inputs are whatever vector the caller builds (DIAYN: the normalised observation
followed by the one-hot skill); the reward is supplied per batch by the caller,
so DIAYN can compute it with its current discriminator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from planner.fields import check_fields, check_widths, plain_dict

LOG_2 = math.log(2.0)
#: The largest setting a float32 network can take: torch's Adam fails on a learning rate beyond it
#: ("value cannot be converted to type float without overflow") after the run has started.
FLOAT32_MAX = float(torch.finfo(torch.float32).max)


def check_float32_settings(config: object, names: tuple[str, ...], zero: bool = False) -> None:
    """Refuse fields ``names`` of ``config`` unless each is > 0 (>= 0 with ``zero``) and at most ``FLOAT32_MAX``."""
    for name in names:
        value = getattr(config, name)
        above_least = value >= 0 if zero else value > 0
        if not (above_least and value <= FLOAT32_MAX):
            raise ValueError(f"{name} must be {'>=' if zero else '>'} 0 and at most {FLOAT32_MAX:.4g} "
                             f"(float32's largest), got {value}")


@dataclass(frozen=True)
class SACConfig:
    """SAC hyperparameters (defaults: paper Table 3; ``gamma`` 0.99 is the driving value)."""

    hidden: tuple[int, ...] = (300, 300)  #: hidden layer widths of actor and critics (tanh)
    lr: float = 5e-4  #: Adam learning rate of actor, critics and temperature
    gamma: float = 0.99  #: discount (paper: 0.95 gridworld, 0.99 driving)
    tau: float = 0.005  #: Polyak step of the target critics (Table 3's 0.995 is 1 - tau)
    batch_size: int = 256
    buffer_size: int = 1_000_000  #: replay capacity, transitions
    target_entropy: float = -2.0  #: -dim(A)
    #: initial entropy coefficient alpha (not in the paper, which tunes it automatically from an
    #: unstated start; SB3 starts at 1.0)
    init_temperature: float = 0.1
    log_std_min: float = -20.0
    log_std_max: float = 2.0
    #: Adam as one fused kernel instead of foreach loops: 3-12 % faster updates here
    #: (``python -m evaluation.bench_sac``), same fp32 arithmetic in another rounding order.
    #: Off by default because the shipped skill files were trained without it and a
    #: retrain reproduces them bit for bit only with the same optimiser.
    fused_adam: bool = False

    def __post_init__(self) -> None:
        check_fields(self)
        check_widths("hidden", self.hidden)
        check_float32_settings(self, ("lr", "init_temperature"))
        for name in ("batch_size", "buffer_size"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"gamma must be in [0, 1), got {self.gamma}")
        if not 0.0 < self.tau <= 1.0:
            raise ValueError(f"tau must be in (0, 1], got {self.tau}")
        if self.batch_size > self.buffer_size:
            raise ValueError(f"batch_size ({self.batch_size}) must not exceed buffer_size ({self.buffer_size})")
        if not self.log_std_min < self.log_std_max:
            raise ValueError(f"log_std_min must be < log_std_max, got {self.log_std_min}, {self.log_std_max}")

    def to_dict(self) -> dict:
        """The fields by name as plain values (tuples as lists): what checkpoints and skill files store."""
        return plain_dict(self)


class ReplayBuffer:
    """A ring buffer of transitions stored as named column blocks of one float32 tensor.

    ``ReplayBuffer(capacity, {"obs": 22, "action": 2, ...})`` preallocates
    ``capacity`` rows; ``add(obs=..., action=...)`` writes a batch of rows;
    ``sample(n, generator)`` returns a dict of ``(n, width)`` views of one gather.
    """

    def __init__(self, capacity: int, widths: dict[str, int]) -> None:
        if capacity < 1:
            raise ValueError(f"replay capacity must be >= 1, got {capacity}")
        self.capacity = int(capacity)
        self.widths = dict(widths)
        self.slices: dict[str, slice] = {}
        start = 0
        for name, width in self.widths.items():
            self.slices[name] = slice(start, start + width)
            start += width
        self.data = torch.zeros((self.capacity, start), dtype=torch.float32)
        self.pos = 0  #: next row to write
        self.size = 0  #: rows filled

    def add(self, **columns: torch.Tensor) -> None:
        """Append ``n`` transitions; every column block must be given, each ``(n, width)``."""
        if set(columns) != set(self.widths):
            raise ValueError(f"replay add needs exactly the columns {sorted(self.widths)}, got {sorted(columns)}")
        n = len(next(iter(columns.values())))
        rows = torch.arange(self.pos, self.pos + n) % self.capacity
        block = torch.cat([torch.as_tensor(columns[k], dtype=torch.float32).reshape(n, w) for k, w in self.widths.items()], dim=1)
        if n > self.capacity:  # only the last rows stay; torch leaves the winner of a repeated index unspecified
            rows, block = rows[-self.capacity:], block[-self.capacity:]
        self.data[rows] = block
        self.pos = (self.pos + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample(self, n: int, generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
        """``n`` stored transitions drawn uniformly with replacement, as ``(n, width)`` tensors by name."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        rows = self.data[torch.randint(self.size, (n,), generator=generator)]
        return {name: rows[:, s] for name, s in self.slices.items()}

    def state_dict(self) -> dict:
        """The filled rows in insertion order (oldest first), so a checkpoint holds no padding."""
        order = torch.arange(self.pos - self.size, self.pos) % self.capacity
        return {"data": self.data[order].clone(), "capacity": self.capacity, "widths": dict(self.widths)}

    def load_state_dict(self, state: dict) -> None:
        """Restore what ``state_dict`` saved; ``ValueError`` when its widths or capacity are not this buffer's."""
        if state["widths"] != self.widths or state["capacity"] != self.capacity:
            raise ValueError(
                f"replay buffer layout mismatch: saved {state['widths']} x {state['capacity']}, "
                f"expected {self.widths} x {self.capacity}"
            )
        data = state["data"]
        self.data.zero_()
        self.data[: len(data)] = data
        self.size = len(data)
        self.pos = len(data) % self.capacity


def make_adam(params: list[torch.Tensor], lr: float, fused: bool) -> torch.optim.Adam:
    """Adam over ``params``: one fused kernel, or the foreach implementation."""
    return torch.optim.Adam(params, lr=lr, fused=True) if fused else torch.optim.Adam(params, lr=lr, foreach=True)


def mlp(sizes: list[int]) -> nn.Sequential:
    """Linear layers with tanh between them (none after the last)."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.Tanh())
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Tanh-squashed Gaussian policy: ``a = tanh(mu + sigma * eps)``."""

    def __init__(self, in_dim: int, act_dim: int, hidden: tuple[int, ...], log_std_bounds: tuple[float, float]) -> None:
        super().__init__()
        self.net = mlp([in_dim, *hidden, 2 * act_dim])
        self.act_dim = act_dim
        self.log_std_min, self.log_std_max = log_std_bounds

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and log standard deviation of the pre-squash Gaussian."""
        mean, log_std = self.net(x).split(self.act_dim, dim=-1)
        return mean, log_std.clamp(self.log_std_min, self.log_std_max)

    def sample(self, x: torch.Tensor, generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised squashed sample and its log-probability ``(B, act_dim), (B,)``."""
        mean, log_std = self(x)
        std = log_std.exp()
        eps = torch.randn(mean.shape, generator=generator)
        u = mean + std * eps
        # log N(u) minus log|d tanh(u)/du|, the latter in the stable form 2 (log 2 - u - softplus(-2u)).
        log_prob = (-0.5 * eps.square() - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        log_prob = log_prob - (2.0 * (LOG_2 - u - nn.functional.softplus(-2.0 * u))).sum(-1)
        return torch.tanh(u), log_prob

    def act(self, x: torch.Tensor, deterministic: bool, generator: torch.Generator | None = None) -> torch.Tensor:
        """Squashed actions ``(B, act_dim)``: ``tanh`` of the mean, or of a sample when not ``deterministic``."""
        if deterministic:
            return torch.tanh(self(x)[0])
        return self.sample(x, generator)[0]


class Ensemble(nn.Module):
    """``n`` same-shaped MLPs (tanh) stored as stacked weights and run with ``baddbmm``.

    ``forward(x)`` takes ``(B, in)`` (shared by all members) or ``(n, B, in)`` (one
    batch per member) and returns ``(n, B, out)``; ``detach=True`` runs it on
    detached weights, so that the actor's loss cannot move the critics.
    """

    def __init__(self, n: int, sizes: list[int]) -> None:
        super().__init__()
        self.n = n
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
            bound = 1.0 / math.sqrt(fan_in)  # nn.Linear's default initialisation
            self.weights.append(nn.Parameter(torch.empty(n, fan_in, fan_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(n, 1, fan_out).uniform_(-bound, bound)))

    def parameters_list(self) -> list[torch.Tensor]:
        """Every weight and bias of the ensemble, weights first."""
        return [*self.weights, *self.biases]

    def forward(self, x: torch.Tensor, detach: bool = False) -> torch.Tensor:
        if x.dim() == 2:
            x = x.expand(self.n, *x.shape)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            if detach:
                w, b = w.detach(), b.detach()
            x = torch.baddbmm(b, x, w)
            if i < last:
                x = torch.tanh(x)
        return x


class SAC(nn.Module):
    """Actor, twin critics with targets, temperature, one Adam, and ``update(batch, reward)``."""

    def __init__(self, in_dim: int, act_dim: int, config: SACConfig = SACConfig(), actor: Actor | None = None) -> None:
        """``actor`` replaces the default ``Actor(in_dim, act_dim, ...)``, e.g. a ``MirroredActor``."""
        super().__init__()
        self.config = config
        self.in_dim, self.act_dim = in_dim, act_dim
        self.actor = actor or Actor(in_dim, act_dim, config.hidden, (config.log_std_min, config.log_std_max))
        sizes = [in_dim + act_dim, *config.hidden, 1]
        self.critic = Ensemble(2, sizes)
        self.critic_target = Ensemble(2, sizes)
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.critic_target.requires_grad_(False)
        self.log_alpha = nn.Parameter(torch.tensor(math.log(config.init_temperature)))
        self.optimizer = make_adam(self.trainable(), config.lr, config.fused_adam)

    def trainable(self) -> list[torch.Tensor]:
        """The tensors the optimiser updates: actor, critics and the log temperature."""
        return [*self.actor.parameters(), *self.critic.parameters_list(), self.log_alpha]

    @property
    def alpha(self) -> float:
        """The entropy temperature, ``exp(log_alpha)``."""
        return float(self.log_alpha.detach().exp())

    def losses(self, batch: dict[str, torch.Tensor], reward: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """The summed critic + actor + temperature loss of one batch, and detached metrics.

        ``batch`` holds ``obs (B, in)``, ``action (B, act)``, ``next_obs (B, in)``
        and ``done (B, 1)`` (1 where the episode terminated, not truncated);
        ``reward`` is ``(B,)``.
        """
        cfg = self.config
        obs, action, next_obs = batch["obs"], batch["action"], batch["next_obs"]
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            next_action, next_log_prob = self.actor.sample(next_obs)
            next_q = self.critic_target(torch.cat([next_obs, next_action], -1)).amin(0).squeeze(-1)
            target = reward + cfg.gamma * (1.0 - batch["done"].squeeze(-1)) * (next_q - alpha * next_log_prob)
        q = self.critic(torch.cat([obs, action], -1)).squeeze(-1)  # (2, B)
        critic_loss = 0.5 * (q - target).square().mean(1).sum()

        pi, log_prob = self.actor.sample(obs)
        q_pi = self.critic(torch.cat([obs, pi], -1), detach=True).amin(0).squeeze(-1)
        actor_loss = (alpha * log_prob - q_pi).mean()
        alpha_loss = -(self.log_alpha * (log_prob.detach() + cfg.target_entropy)).mean()
        metrics = {
            "q_loss": critic_loss.detach(),
            "actor_loss": actor_loss.detach(),
            "entropy": -log_prob.detach().mean(),
            "temperature": alpha,
            "q_mean": q.detach().mean(),
        }
        return critic_loss + actor_loss + alpha_loss, metrics

    def step(self, loss: torch.Tensor) -> None:
        """Backpropagate ``loss`` (which may include other modules' losses), step Adam, move the targets."""
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        with torch.no_grad():
            torch._foreach_lerp_(self.critic_target.parameters_list(), self.critic.parameters_list(), self.config.tau)

    def update(self, batch: dict[str, torch.Tensor], reward: torch.Tensor) -> dict[str, float]:
        """One gradient step of SAC on ``batch`` with ``reward``; returns float metrics."""
        loss, metrics = self.losses(batch, reward)
        self.step(loss)
        return {k: float(v) for k, v in metrics.items()}
