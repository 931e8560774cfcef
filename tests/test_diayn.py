"""DIAYN: the pseudo-reward, the stored prior term, and skills becoming discriminable."""

import copy
import math
import re

import gymnasium as gym
import numpy as np
import pytest
import torch

from skills.diayn import DIAYN, DIAYNConfig, pseudo_reward
from skills.envs import make_gridworld_vec, make_highway_vec
from skills.priors import make_prior
from skills.sac import SACConfig


def test_config_names_the_bad_field():
    with pytest.raises(ValueError, match="n_skills must be >= 2, got 1"):
        DIAYNConfig(n_skills=1)
    with pytest.raises(ValueError, match="DIAYNConfig.prior: unknown prior 'wiggle'"):
        DIAYNConfig(prior="wiggle")
    with pytest.raises(ValueError, match=r"beta must be >= 0 and at most 3.403e\+38 .float32.s largest., got -1.0"):
        DIAYNConfig(beta=-1.0)
    with pytest.raises(ValueError, match="multiple of num_envs"):
        DIAYNConfig(num_envs=3, steps_per_iteration=1000)
    for widths in [(), (0, 300)]:
        with pytest.raises(ValueError, match=r"disc_hidden must be a non-empty tuple of positive widths"):
            DIAYNConfig(disc_hidden=widths)
    assert DIAYNConfig(features=" speed , lane").features == "speed,lane"


@pytest.mark.parametrize("field, spec", [
    ("features", "speed,,lane"), ("features", "speed,"), ("features", ",speed"), ("features", "speed, ,lane"),
    ("relative_features", "y,,speed"),
])
def test_config_refuses_an_empty_feature_name(field, spec):
    """``"speed,,lane"`` is most likely a name left out: refused rather than trained as ``"speed,lane"``."""
    with pytest.raises(ValueError, match=f"DIAYNConfig.{field}: an empty feature name in {spec!r}"):
        DIAYNConfig(**{"features": "speed,y", field: spec})


@pytest.mark.parametrize("field, settings", [("features", {"features": "speed,foo"}),
                                             ("relative_features", {"features": "all", "relative_features": "foo"})])
def test_an_unknown_feature_is_refused_naming_the_config_field(field, settings):
    """The environment's layout knows the names, so the check runs when DIAYN meets it."""
    config = DIAYNConfig(**settings)
    with pytest.raises(ValueError, match=f"DIAYNConfig.{field}: unknown observation feature 'foo'; known: y, heading"):
        DIAYN(make_highway_vec(10), config, SACConfig(hidden=(32, 32), buffer_size=1000))


@pytest.mark.parametrize("make", [
    lambda: gym.make_vec("skillplan/Highway-v0", num_envs=10, vectorization_mode="sync"),
    lambda: gym.make("skillplan/Highway-v0"),
    lambda: "skillplan/Highway-v0",
], ids=["sync-vector-env", "single-env", "env-id"])
def test_diayn_refuses_an_environment_it_cannot_train_on(make):
    with pytest.raises(TypeError, match=r"DIAYN trains on this project's vector environments .*"
                                        r"gymnasium.make_vec\('skillplan/Highway-v0', num_envs=N\)"):
        DIAYN(make(), DIAYNConfig(), SACConfig(hidden=(32, 32), buffer_size=1000))
    sac = SACConfig(hidden=(32, 32), buffer_size=1000)
    assert DIAYN(gym.make_vec("skillplan/Highway-v0", num_envs=10), DIAYNConfig(), sac).env.num_envs == 10  # as advised


def test_pseudo_reward_on_hand_made_inputs():
    probs = torch.tensor([[0.5, 0.25, 0.25], [0.1, 0.1, 0.8]])
    skills = torch.tensor([0, 2])
    prior = torch.tensor([-2.0, 1.0])
    r_disc, r_prior = pseudo_reward(probs.log(), skills, prior, n_skills=3, beta=0.05)
    # log D(c|s') - log p(c) with p(c) = 1/3, and beta log prior
    torch.testing.assert_close(r_disc, torch.tensor([math.log(0.5) + math.log(3), math.log(0.8) + math.log(3)]))
    torch.testing.assert_close(r_prior, torch.tensor([-0.1, 0.05]))


def _small(env, **overrides) -> DIAYN:
    cfg = DIAYNConfig(num_envs=env.num_envs, steps_per_iteration=10 * env.num_envs, updates_per_iteration=20,
                      learning_starts=0, disc_hidden=(32, 32), **overrides)
    return DIAYN(env, cfg, SACConfig(hidden=(32, 32), batch_size=32, buffer_size=5000), seed=0)


def test_update_reward_uses_current_discriminator_and_stored_prior():
    env = make_highway_vec(4)
    diayn = _small(env, features="speed,lane", prior="lane_keeping", beta=0.05, reward_scale=0.5)
    diayn.collect(40)
    batch = diayn.buffer.sample(32, torch.Generator().manual_seed(0))
    # The stored prior term is log pi_prior of the executed action at the raw observation.
    obs = batch["obs"][:, : diayn.obs_dim] * diayn.obs_scale + diayn.obs_offset
    expected_prior = make_prior("lane_keeping", env.layout).log_prob(obs.double().numpy(), batch["action"].double().numpy())
    np.testing.assert_allclose(batch["prior_log_prob"][:, 0].numpy(), expected_prior, rtol=1e-4, atol=1e-4)
    _, metrics = diayn.update_losses(batch)
    skills = batch["skill"][:, 0].long()
    log_d = torch.log_softmax(diayn.discriminator(batch["disc"]), -1)[torch.arange(32), skills]
    manual = 0.5 * (log_d + math.log(10) + 0.05 * batch["prior_log_prob"][:, 0])
    torch.testing.assert_close(metrics["reward"], manual.mean().detach())
    torch.testing.assert_close(metrics["reward_prior"], (0.05 * batch["prior_log_prob"][:, 0]).mean())
    # The discriminator sees the named subspace of the next observation: speed and the lane one-hot.
    assert diayn.disc_columns.tolist() == env.layout.select("speed,lane").tolist() and len(diayn.disc_columns) == 6


def _recorded_steps(env) -> list[tuple]:
    """What every later ``env.step`` call returns, in order (the env's step is wrapped)."""
    steps, step = [], env.step

    def recording_step(actions):
        steps.append(step(actions))
        return steps[-1]

    env.step = recording_step
    return steps


@pytest.mark.parametrize("make_env", [make_gridworld_vec, make_highway_vec])
def test_only_terminations_are_stored_as_done(make_env):
    # Gridworld episodes only truncate (40 steps); highway ones mostly terminate at x > 200 m.
    env = make_env(4)
    diayn = _small(env)
    steps = _recorded_steps(env)
    episodes = diayn.collect(4 * 60)["episodes"]
    assert episodes >= 4
    stored = diayn.buffer.data[: diayn.buffer.size, diayn.buffer.slices["done"]][:, 0].numpy()
    np.testing.assert_array_equal(stored, np.concatenate([terminated for _, _, terminated, _, _ in steps]))
    assert (stored.sum() == 0) == (make_env is make_gridworld_vec)


def test_an_ended_episode_stores_its_final_observation_not_the_next_episodes_first():
    # Vector envs reset a row as it ends: the transition's s' is info["final_obs"], not the returned obs.
    env = make_highway_vec(2)
    diayn = _small(env)
    steps = _recorded_steps(env)
    diayn.collect(2 * 60)
    done = np.concatenate([terminated | truncated for _, _, terminated, truncated, _ in steps])
    final = np.concatenate([np.where((te | tr)[:, None], info["final_obs"], obs) if (te | tr).any() else obs
                            for obs, _, te, tr, info in steps])
    returned = np.concatenate([obs for obs, *_ in steps])
    assert done.any()
    stored = diayn.buffer.data[: diayn.buffer.size, diayn.buffer.slices["disc"]]
    torch.testing.assert_close(stored, diayn.disc_input(final))
    assert not torch.allclose(stored[done], diayn.disc_input(returned[done]))


def test_beta_warmup_ramps_the_prior_weight_into_the_reward():
    env = make_highway_vec(4)
    diayn = _small(env, features="speed,lane", prior="lane_keeping", beta=0.05, beta_warmup_steps=80)
    assert diayn.beta == 0.0
    diayn.collect(40)
    assert diayn.beta == pytest.approx(0.025)
    batch = diayn.buffer.sample(32, torch.Generator().manual_seed(0))
    _, metrics = diayn.update_losses(batch)
    torch.testing.assert_close(metrics["reward_prior"], (0.025 * batch["prior_log_prob"][:, 0]).mean())
    diayn.collect(80)
    assert diayn.beta == 0.05  # full weight after the warm-up, and no further
    with pytest.raises(ValueError, match="beta_warmup_steps"):
        DIAYNConfig(beta_warmup_steps=-1)


@pytest.mark.parametrize("n_steps", [2, 5, -4, 4.0])
def test_collect_refuses_steps_that_are_not_whole_rounds_of_the_envs(n_steps):
    diayn = _small(make_highway_vec(4))
    with pytest.raises(ValueError, match=r"n_steps must be a multiple of num_envs \(4\)"):
        diayn.collect(n_steps)  # 2 or 5 steps of 4 envs silently collected nothing, or 4 steps
    assert diayn.total_steps == 0


def test_relative_features_are_seen_as_the_change_since_the_episode_start():
    env = make_highway_vec(4, start_lane="random")
    diayn = _small(env, features="speed,y", relative_features="y")
    y, speed = env.layout.columns("y").start, env.layout.columns("speed").start
    at_y, at_speed = (diayn.disc_columns.tolist().index(c) for c in (y, speed))
    start = diayn.normalise(diayn.obs)[:, y].clone()
    diayn.collect(4)  # one step of each env
    rows = diayn.buffer.data[:4, diayn.buffer.slices["disc"]]
    now = diayn.normalise(diayn.obs)
    torch.testing.assert_close(rows[:, at_y], now[:, y] - start)  # y: moved sideways since the start
    torch.testing.assert_close(rows[:, at_speed], now[:, speed])  # speed: as it is
    assert start.std() > 0.1  # random start lanes, so absolute y would differ a lot between envs
    for _ in range(100):  # step to the end of a first episode
        before = diayn.episode_start.clone()
        diayn.collect(4)
        fresh = torch.from_numpy(diayn._lengths == 0)
        if fresh.any():
            break
    assert fresh.any()
    # The episode's last transition is measured from its own start; the next episode has a new start.
    last = diayn.buffer.data[diayn.buffer.pos - 4: diayn.buffer.pos][fresh]
    final_y = last[:, diayn.buffer.slices["next_obs"]][:, y]  # the normalised final observation
    torch.testing.assert_close(last[:, diayn.buffer.slices["disc"]][:, at_y], final_y - before[fresh][:, at_y])
    torch.testing.assert_close(diayn.episode_start[fresh], diayn.normalise(diayn.obs)[fresh][:, diayn.disc_columns])
    with pytest.raises(ValueError, match="relative_features"):
        DIAYNConfig(features="speed,lane", relative_features="y")


def test_skills_resampled_per_episode_and_uniform():
    env = make_gridworld_vec(8, max_steps=5)
    diayn = _small(env)
    seen = []
    for _ in range(50):
        diayn.collect(8 * 5)  # exactly one episode per env
        seen.append(diayn.skills.copy())
    counts = np.bincount(np.concatenate(seen), minlength=10)
    assert counts.min() > 20 and len(set(map(tuple, seen))) > 40  # uniform-ish, re-drawn per episode
    skill_col = diayn.buffer.data[: diayn.buffer.size, -1].reshape(-1, 8)  # (steps, envs)
    per_episode = skill_col.reshape(-1, 5, 8)  # skill constant within each 5-step episode
    assert torch.all(per_episode == per_episode[:, :1])


def test_gridworld_skills_become_discriminable():
    """A short DIAYN run on the gridworld: discriminator accuracy far above chance (0.1)."""
    env = make_gridworld_vec(10)
    cfg = DIAYNConfig(num_envs=10, steps_per_iteration=400, updates_per_iteration=200, learning_starts=2000,
                      disc_hidden=(128, 128))
    diayn = DIAYN(env, cfg, SACConfig(hidden=(128, 128), gamma=0.95), seed=0)
    history = [diayn.iterate() for _ in range(20)]
    accuracy = np.mean([m["disc_accuracy"] for m in history[-3:]])
    print(f"gridworld DIAYN: disc accuracy {accuracy:.2f} after {diayn.total_steps} steps, {diayn.total_updates} updates")
    assert accuracy > 0.4, accuracy
    assert history[-1]["reward_disc"] > 0.5  # log D - log p > 0 means better than chance


def test_features_not_named_relative_are_not_shifted_by_the_episode_start():
    """Only the relative columns are measured from the episode's start. The lane one-hot
    (normalised -0.5 / 2.0, never 0) must reach the discriminator as it is."""
    env = make_highway_vec(4, start_lane="random")
    diayn = _small(env, features="y,lane", relative_features="y")
    lanes = env.layout.select("lane")
    at_lane = [diayn.disc_columns.tolist().index(c) for c in lanes]
    diayn.collect(4)
    rows = diayn.buffer.data[:4, diayn.buffer.slices["disc"]]
    torch.testing.assert_close(rows[:, at_lane], diayn.normalise(diayn.obs)[:, lanes])


def test_learning_starts_once_learning_starts_steps_are_collected():
    """The iteration that reaches learning_starts steps already updates."""
    env = make_gridworld_vec(2)
    cfg = DIAYNConfig(num_envs=2, steps_per_iteration=20, updates_per_iteration=3, learning_starts=40,
                      disc_hidden=(16, 16))
    diayn = DIAYN(env, cfg, SACConfig(hidden=(16, 16), batch_size=8, buffer_size=500), seed=0)
    assert diayn.iterate()["updates"] == 0  # 20 steps < 40
    assert diayn.iterate()["updates"] == 3  # 40 steps: learning starts
    assert diayn.iterate()["updates"] == 6


def test_logged_episode_return_is_the_scaled_pseudo_reward():
    """``episode_return`` is the sum over the episode of reward_scale * (r_disc + r_prior),
    the reward SAC is trained on."""
    env = make_gridworld_vec(2, max_steps=5)
    diayn = _small(env, prior="diagonal", beta=0.05, reward_scale=0.5)
    out = diayn.collect(10)  # one 5-step episode per env, no updates: the discriminator is fixed
    assert out["episodes"] == 2
    data = diayn.buffer.data[: diayn.buffer.size]
    b = {k: data[:, s] for k, s in diayn.buffer.slices.items()}
    with torch.no_grad():
        r_disc, r_prior = pseudo_reward(diayn.disc_log_probs(b["disc"]), b["skill"][:, 0].long(),
                                        b["prior_log_prob"][:, 0], 10, 0.05)
    per_step = (0.5 * (r_disc + r_prior)).reshape(5, 2)  # (steps, envs)
    assert abs(float(per_step.sum(0).mean()) - out["episode_return"]) < 1e-4
    # The next episodes' returns start from zero: each sums its own five steps, not the ones before.
    later = diayn.collect(20)  # two more episodes per env
    assert (later["episodes"], later["episode_length"]) == (4, 5.0)
    data = diayn.buffer.data[10 : diayn.buffer.size]
    b = {k: data[:, s] for k, s in diayn.buffer.slices.items()}
    with torch.no_grad():
        r_disc, r_prior = pseudo_reward(diayn.disc_log_probs(b["disc"]), b["skill"][:, 0].long(),
                                        b["prior_log_prob"][:, 0], 10, 0.05)
    per_episode = (0.5 * (r_disc + r_prior)).reshape(2, 5, 2).sum(1)  # (episodes, envs)
    assert abs(float(per_episode.mean()) - later["episode_return"]) < 1e-4


def test_update_metrics_are_detached():
    """The reward metrics carry no autograd graph, so
    ``DIAYN.update`` does not keep every batch's discriminator graph alive while it sums them."""
    env = make_highway_vec(4)
    diayn = _small(env, features="speed,lane")
    diayn.collect(40)
    _, metrics = diayn.update_losses(diayn.buffer.sample(32, torch.Generator().manual_seed(0)))
    assert not any(v.requires_grad for v in metrics.values())


def test_each_update_steps_the_discriminator_on_its_own_batch_gradient():
    # The discriminator's gradient is that of this batch's loss alone: zeroed before, not after, the step.
    env = make_highway_vec(4)
    diayn = _small(env, features="speed,lane")
    diayn.collect(80)
    batch = diayn.buffer.sample(32, torch.Generator().manual_seed(0))
    diayn.buffer.sample = lambda *args, **kwargs: batch
    diayn.update(1)
    before = copy.deepcopy(diayn.discriminator)
    diayn.update(1)
    log_probs = torch.log_softmax(before(batch["disc"]), dim=-1)
    loss = torch.nn.functional.nll_loss(log_probs, batch["skill"].squeeze(1).long())
    expected = torch.autograd.grad(loss, list(before.parameters()))
    for param, grad in zip(diayn.discriminator.parameters(), expected):
        torch.testing.assert_close(param.grad, grad)
    assert any(not torch.equal(a, b) for a, b in zip(diayn.discriminator.parameters(), before.parameters()))



@pytest.mark.parametrize("config, sac_config, seed, message", [
    ({"n_skills": 4}, SACConfig(), 0, "config must be a skills.diayn.DIAYNConfig, got a dict"),
    (DIAYNConfig(), None, 0, "sac_config must be a skills.sac.SACConfig, got a NoneType"),
    (DIAYNConfig(), SACConfig(), -1, "seed must be an integer >= 0, got -1"),
    (DIAYNConfig(), SACConfig(), 1.5, "seed must be an integer >= 0, got 1.5"),
], ids=["config-dict", "sac-none", "seed-negative", "seed-float"])
def test_diayn_refuses_bad_configs_and_seeds_by_name(config, sac_config, seed, message):
    """Before: AttributeErrors ("'dict' object has no attribute 'num_envs'") and numpy's seed messages."""
    with pytest.raises(ValueError, match=re.escape(message)):
        DIAYN(make_highway_vec(10), config, sac_config, seed=seed)


def test_diayn_takes_every_seed_torch_takes_and_refuses_the_first_beyond():
    """torch's seed range ends at 2**64 - 1; numpy's has no end, so only torch's bounds the seed."""
    sac = SACConfig(hidden=(16, 16), batch_size=8, buffer_size=500)
    for seed in (2**63, 2**64 - 1):
        diayn = DIAYN(make_gridworld_vec(10), DIAYNConfig(), sac, seed=seed)
        assert diayn.seed == seed and torch.initial_seed() == seed
    with pytest.raises(ValueError, match=re.escape(f"seed must be below 2**64 (torch's seed range), got {2**64}")):
        DIAYN(make_gridworld_vec(10), DIAYNConfig(), sac, seed=2**64)
