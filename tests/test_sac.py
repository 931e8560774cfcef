"""SAC: configuration checks, the squashed log-probability, the update's gradients, learning."""

import math

import numpy as np
import pytest
import torch

from skills.sac import SAC, Actor, ReplayBuffer, SACConfig, mlp


def test_config_names_the_bad_field():
    with pytest.raises(ValueError, match=r"^lr must be > 0 and at most 3.403e\+38 \(float32's largest\), got 0.0$"):
        SACConfig(lr=0.0)
    for name in ("lr", "init_temperature"):  # 1e308: torch's Adam failed on it once the run had started
        with pytest.raises(ValueError, match=rf"^{name} must be > 0 and at most 3.403e\+38"):
            SACConfig(**{name: 1e308})
    with pytest.raises(ValueError, match=r"^gamma must be in \[0, 1\), got 1.0$"):
        SACConfig(gamma=1.0)
    with pytest.raises(ValueError, match=r"^tau must be in \(0, 1\], got 0.0$"):
        SACConfig(tau=0.0)
    with pytest.raises(ValueError, match="batch_size"):
        SACConfig(batch_size=512, buffer_size=100)
    for widths in [(), (300, 0)]:
        with pytest.raises(ValueError, match=r"hidden must be a non-empty tuple of positive widths"):
            SACConfig(hidden=widths)
    assert SACConfig().hidden == (300, 300) and SACConfig().lr == 5e-4 and SACConfig().target_entropy == -2.0


def test_squashed_log_prob_matches_torch_distributions():
    torch.manual_seed(0)
    actor = Actor(3, 2, (16,), (-20.0, 2.0))
    x = torch.randn(64, 3)
    torch.manual_seed(1)
    action, log_prob = actor.sample(x)
    mean, log_std = actor(x)
    dist = torch.distributions.TransformedDistribution(
        torch.distributions.Normal(mean, log_std.exp()), [torch.distributions.TanhTransform()]
    )
    expected = dist.log_prob(action.clamp(-0.999999, 0.999999)).sum(-1)
    ok = action.abs().max(-1).values < 0.999  # atanh is ill-conditioned at the edges
    assert ok.sum() > 50
    torch.testing.assert_close(log_prob[ok], expected[ok], atol=2e-3, rtol=1e-4)


def _batch(n: int, in_dim: int = 4) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    return {"obs": torch.randn(n, in_dim, generator=g), "action": torch.rand(n, 2, generator=g) * 2 - 1,
            "next_obs": torch.randn(n, in_dim, generator=g), "done": torch.zeros(n, 1)}


def test_actor_loss_does_not_move_the_critics():
    """The summed loss gives the critics exactly the gradient of the critic loss alone."""
    torch.manual_seed(0)
    sac = SAC(4, 2, SACConfig(hidden=(32, 32), batch_size=16, buffer_size=100))
    batch, reward = _batch(16), torch.randn(16)
    torch.manual_seed(5)  # the same noise draws for the target in both computations
    loss, _ = sac.losses(batch, reward)
    full = torch.autograd.grad(loss, sac.critic.parameters_list())
    critic_only = torch.autograd.grad(_critic_loss(sac, batch, reward), sac.critic.parameters_list())
    assert any(g.abs().max() > 0 for g in full)
    for a, b in zip(full, critic_only):
        torch.testing.assert_close(a, b)


def _critic_loss(sac: SAC, batch, reward):
    torch.manual_seed(5)
    with torch.no_grad():
        next_action, next_lp = sac.actor.sample(batch["next_obs"])
        next_q = sac.critic_target(torch.cat([batch["next_obs"], next_action], -1)).amin(0).squeeze(-1)
        target = reward + sac.config.gamma * (next_q - sac.alpha * next_lp)
    q = sac.critic(torch.cat([batch["obs"], batch["action"]], -1)).squeeze(-1)
    return 0.5 * (q - target).square().mean(1).sum()


def test_terminal_transitions_do_not_bootstrap():
    """Where ``done`` is 1 the critics' target is the reward alone, whatever the target critics say."""
    torch.manual_seed(0)
    sac = SAC(4, 2, SACConfig(hidden=(32, 32), batch_size=16, buffer_size=100))
    with torch.no_grad():
        for p in sac.critic_target.parameters_list():
            p.add_(torch.randn_like(p) * 10.0)  # targets that would dominate any bootstrapped value
    batch, reward = _batch(16), torch.randn(16)
    batch["done"] = torch.ones(16, 1)
    _, metrics = sac.losses(batch, reward)
    q = sac.critic(torch.cat([batch["obs"], batch["action"]], -1)).squeeze(-1).detach()
    torch.testing.assert_close(metrics["q_loss"], 0.5 * (q - reward).square().mean(1).sum())
    batch["done"] = torch.zeros(16, 1)  # the same batch, bootstrapped: a different loss
    assert not torch.isclose(sac.losses(batch, reward)[1]["q_loss"], metrics["q_loss"])


def test_critics_bootstrap_from_the_target_critics_and_the_actor_uses_the_smaller_critic():
    torch.manual_seed(0)
    sac = SAC(4, 2, SACConfig(hidden=(32, 32), batch_size=16, buffer_size=100, gamma=0.9))
    with torch.no_grad():
        for p in sac.critic_target.parameters_list():
            p.add_(torch.randn_like(p))  # the targets now differ from the online critics
    batch, reward = _batch(16), torch.randn(16)
    torch.manual_seed(1)
    _, metrics = sac.losses(batch, reward)
    torch.manual_seed(1)  # the same two policy samples, in the same order: next_obs, then obs
    with torch.no_grad():
        alpha = sac.log_alpha.exp()
        next_action, next_log_prob = sac.actor.sample(batch["next_obs"])
        pi, log_prob = sac.actor.sample(batch["obs"])
        next_q = sac.critic_target(torch.cat([batch["next_obs"], next_action], -1)).squeeze(-1)  # (2, B)
        target = reward + 0.9 * (torch.minimum(next_q[0], next_q[1]) - alpha * next_log_prob)
        q = sac.critic(torch.cat([batch["obs"], batch["action"]], -1)).squeeze(-1)
        q_pi = sac.critic(torch.cat([batch["obs"], pi], -1)).squeeze(-1)
    torch.testing.assert_close(metrics["q_loss"], 0.5 * (q - target).square().mean(1).sum())
    torch.testing.assert_close(metrics["actor_loss"], (alpha * log_prob - torch.minimum(q_pi[0], q_pi[1])).mean())


def test_targets_follow_the_critics_by_polyak_averaging():
    torch.manual_seed(0)
    sac = SAC(4, 2, SACConfig(hidden=(32, 32), batch_size=16, buffer_size=100))
    before = [p.clone() for p in sac.critic_target.parameters_list()]
    sac.update(_batch(16), torch.randn(16))
    tau = sac.config.tau
    for old, target, critic in zip(before, sac.critic_target.parameters_list(), sac.critic.parameters_list()):
        torch.testing.assert_close(target, (1 - tau) * old + tau * critic)
        assert not torch.equal(target, old)


@pytest.mark.parametrize("target, direction", [(-8.0, -1), (6.0, +1)])
def test_temperature_moves_toward_target_entropy(target, direction):
    """Entropy above the target lowers alpha; below it raises alpha."""
    torch.manual_seed(0)
    sac = SAC(4, 2, SACConfig(hidden=(32, 32), batch_size=64, buffer_size=100, target_entropy=target, init_temperature=0.5))
    batch = _batch(64)
    for _ in range(100):
        sac.update(batch, torch.zeros(64))
    assert direction * (sac.alpha - 0.5) > 0.02, sac.alpha
    # Adam moves log alpha by about lr per step.
    assert abs(math.log(sac.alpha / 0.5)) == pytest.approx(100 * 5e-4, rel=0.2)


def test_replay_buffer_wraps_and_round_trips():
    buf = ReplayBuffer(5, {"a": 2, "b": 1})
    for i in range(7):
        buf.add(a=torch.full((1, 2), float(i)), b=torch.full((1, 1), -float(i)))
    assert buf.size == 5
    state = buf.state_dict()
    assert state["data"][:, 0].tolist() == [2.0, 3.0, 4.0, 5.0, 6.0]  # oldest first
    other = ReplayBuffer(5, {"a": 2, "b": 1})
    other.load_state_dict(state)
    sample = other.sample(200, torch.Generator().manual_seed(0))
    assert set(sample["a"][:, 0].tolist()) == {2.0, 3.0, 4.0, 5.0, 6.0}
    torch.testing.assert_close(sample["b"][:, 0], -sample["a"][:, 0])
    with pytest.raises(ValueError, match="columns"):
        buf.add(a=torch.zeros(1, 2))


@pytest.mark.parametrize("fused_adam", [False, True])
def test_sac_learns_point_reaching(fused_adam):
    """A 1-D point at x in [-1, 1] moves by 0.2 a; reward -|x - 0.5| per step, 20 steps.

    Random actions score about -11 per episode; the optimum (go straight to 0.5 from a
    uniform start) about -1.1. SAC must reach better than -2 within 4000 steps.
    """
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    cfg = SACConfig(hidden=(64, 64), gamma=0.9, batch_size=128, buffer_size=10_000, target_entropy=-1.0, lr=1e-3,
                    fused_adam=fused_adam)
    sac = SAC(1, 1, cfg)
    assert sac.optimizer.defaults["fused"] is (True if fused_adam else None)
    buf = ReplayBuffer(cfg.buffer_size, {"obs": 1, "action": 1, "next_obs": 1, "done": 1, "reward": 1})
    n_envs, horizon = 8, 20

    def reward(x):
        return -np.abs(x - 0.5)

    def episode_returns(deterministic: bool) -> np.ndarray:
        x, total = rng.uniform(-1, 1, 64), np.zeros(64)
        for _ in range(horizon):
            with torch.no_grad():
                a = sac.actor.act(torch.as_tensor(x[:, None], dtype=torch.float32), deterministic).numpy()[:, 0]
            x = np.clip(x + 0.2 * a, -1, 1)
            total += reward(x)
        return total

    x, t = rng.uniform(-1, 1, n_envs), 0
    for step in range(4000 // n_envs):
        obs = torch.as_tensor(x[:, None], dtype=torch.float32)
        if step < 50:
            a = rng.uniform(-1, 1, n_envs)
        else:
            with torch.no_grad():
                a = sac.actor.act(obs, deterministic=False).numpy()[:, 0]
        nx = np.clip(x + 0.2 * a, -1, 1)
        buf.add(obs=obs, action=torch.as_tensor(a[:, None]), next_obs=torch.as_tensor(nx[:, None]),
                done=torch.zeros(n_envs, 1), reward=torch.as_tensor(reward(nx)[:, None]))
        t += 1
        x = nx if t % horizon else rng.uniform(-1, 1, n_envs)
        for _ in range(4 if step >= 50 else 0):  # one update per two environment steps
            batch = buf.sample(cfg.batch_size)
            sac.update(batch, batch["reward"].squeeze(1))
    returns = episode_returns(deterministic=True)
    print(f"point reaching: deterministic return {returns.mean():.2f}")
    assert returns.mean() > -2.0, returns.mean()


def test_actor_log_std_is_clamped_to_its_bounds():
    """The log std the policy samples with stays within (log_std_min, log_std_max)."""
    torch.manual_seed(0)
    actor = Actor(3, 2, (8,), (-5.0, 1.0))
    x = torch.randn(32, 3)
    for bias, bound in ((50.0, 1.0), (-50.0, -5.0)):
        with torch.no_grad():
            actor.net[-1].bias[2:] = bias  # the log-std half of the output layer
        _, log_std = actor(x)
        torch.testing.assert_close(log_std, torch.full_like(log_std, bound))
        _, log_prob = actor.sample(x)
        assert torch.isfinite(log_prob).all()


def test_deterministic_action_is_tanh_of_the_mean_and_the_mean_is_the_first_half():
    """The exported skill files (skills.checkpoint, skills.adapter) read the
    first act_dim outputs of ``actor.net`` as the pre-squash mean and squash it with tanh."""
    torch.manual_seed(0)
    actor = Actor(3, 2, (8,), (-20.0, 2.0))
    with torch.no_grad():
        actor.net[-1].weight.mul_(30.0)  # means well beyond [-1, 1]
    x = torch.randn(64, 3)
    with torch.no_grad():
        raw = actor.net(x)
        mean, log_std = actor(x)
        action = actor.act(x, deterministic=True)
    torch.testing.assert_close(mean, raw[:, :2])
    torch.testing.assert_close(log_std, raw[:, 2:].clamp(-20.0, 2.0))
    assert mean.abs().max() > 1.5
    torch.testing.assert_close(action, torch.tanh(raw[:, :2]))
    assert action.abs().max() <= 1.0


def test_each_loss_moves_only_its_own_parameters():
    """The actor's gradient is that of the actor loss alone (the temperature loss
    uses a detached log-prob), and log alpha's gradient is that of the temperature loss alone
    (the actor loss uses a detached alpha)."""
    torch.manual_seed(0)
    cfg = SACConfig(hidden=(32, 32), batch_size=16, buffer_size=100, init_temperature=0.3)
    sac = SAC(4, 2, cfg)
    batch, reward = _batch(16), torch.randn(16)
    actor_params = list(sac.actor.parameters())
    torch.manual_seed(7)
    loss, _ = sac.losses(batch, reward)
    g_alpha, *g_actor = torch.autograd.grad(loss, [sac.log_alpha, *actor_params])
    torch.manual_seed(7)  # the same draws: next_obs first, then obs
    with torch.no_grad():
        sac.actor.sample(batch["next_obs"])
    pi, log_prob = sac.actor.sample(batch["obs"])
    alpha = sac.log_alpha.detach().exp()
    q_pi = sac.critic(torch.cat([batch["obs"], pi], -1), detach=True).amin(0).squeeze(-1)
    expected_actor = torch.autograd.grad((alpha * log_prob - q_pi).mean(), actor_params)
    for got, want in zip(g_actor, expected_actor):
        torch.testing.assert_close(got, want)
    torch.testing.assert_close(g_alpha, -(log_prob.detach() + cfg.target_entropy).mean())


def test_target_critics_start_as_copies_of_the_critics():
    """The Polyak targets start equal to the online critics."""
    torch.manual_seed(0)
    sac = SAC(4, 2, SACConfig(hidden=(16, 16), batch_size=8, buffer_size=100))
    for target, critic in zip(sac.critic_target.parameters_list(), sac.critic.parameters_list()):
        torch.testing.assert_close(target, critic, rtol=0, atol=0)
        assert not target.requires_grad


def test_replay_buffer_loaded_part_full_appends_after_its_rows():
    """A buffer restored from a part-full state keeps writing after its last row."""
    buf = ReplayBuffer(5, {"a": 1})
    for i in range(3):
        buf.add(a=torch.full((1, 1), float(i)))
    other = ReplayBuffer(5, {"a": 1})
    other.load_state_dict(buf.state_dict())
    other.add(a=torch.full((1, 1), 3.0))
    assert other.state_dict()["data"][:, 0].tolist() == [0.0, 1.0, 2.0, 3.0]
    other.add(a=torch.tensor([[4.0], [5.0]]))  # wraps: the oldest row goes
    assert other.state_dict()["data"][:, 0].tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]


def test_a_part_full_buffer_samples_only_its_filled_rows():
    """The empty rows (zeros) of a buffer not yet full are never drawn."""
    buf = ReplayBuffer(100, {"a": 1})
    buf.add(a=torch.arange(1.0, 4.0)[:, None])  # 3 of 100 rows
    drawn = buf.sample(500, torch.Generator().manual_seed(0))["a"][:, 0]
    assert set(drawn.tolist()) == {1.0, 2.0, 3.0}


def test_networks_end_in_a_linear_layer():
    # Critics estimate returns of any size and the actor's head is a mean and a log std: no tanh at the end.
    assert [type(m).__name__ for m in mlp([3, 8, 8, 2])] == ["Linear", "Tanh", "Linear", "Tanh", "Linear"]
    torch.manual_seed(0)
    sac = SAC(4, 2, SACConfig(hidden=(8, 8), batch_size=8, buffer_size=100))
    with torch.no_grad():
        sac.critic.biases[-1].fill_(50.0)
    q = sac.critic(torch.randn(5, 6))
    torch.testing.assert_close(q, torch.full_like(q, 50.0), atol=10.0, rtol=0)  # far outside (-1, 1)


def test_an_add_beyond_capacity_writes_each_row_once():
    """An add of more rows than the buffer holds keeps its last ``capacity`` rows, each written once: torch
    leaves the winner of a repeated index in one assignment unspecified (with two threads, a large add kept
    rows from its middle)."""

    class Recording:  # the buffer's storage, noting the row indices each assignment writes
        def __init__(self, data: torch.Tensor) -> None:
            self.data, self.writes = data, []

        def __setitem__(self, rows: torch.Tensor, block: torch.Tensor) -> None:
            self.writes.append(rows.tolist())
            self.data[rows] = block

    capacity, n = 5, 23
    for start in range(capacity):  # the write position starts anywhere
        buf = ReplayBuffer(capacity, {"a": 1, "b": 2})
        for _ in range(start):
            buf.add(a=torch.full((1, 1), -1.0), b=torch.full((1, 2), -1.0))
        storage = buf.data = Recording(buf.data)
        buf.add(a=torch.arange(n, dtype=torch.float32)[:, None], b=torch.zeros(n, 2))
        buf.data = storage.data
        assert [sorted(rows) for rows in storage.writes] == [list(range(capacity))]
        assert buf.size == capacity and buf.pos == (start + n) % capacity
        assert buf.state_dict()["data"][:, 0].tolist() == [float(i) for i in range(n - capacity, n)]  # oldest first
