"""Mirror images of observations, skills and skill sets (``skills.mirror``)."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from planner.road import ROAD
from skills.adapter import SkillPrimitives
from skills.checkpoint import CheckpointError, load_skills, save_atomic
from skills.diayn import DIAYN, DIAYNConfig
from skills.envs import make_gridworld_vec
from skills.highway import EGO_LAYOUT, EGO_MIRROR, observe_ego
from skills.mirror import ObsMirror
from skills.presets import get_preset

STATE_FLIP = np.array([1.0, -1.0, -1.0, 1.0])
STATE_SHIFT = np.array([0.0, ROAD.width, 0.0, 0.0])


def _states(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, 50, n), rng.uniform(0.5, 18.0, n), rng.uniform(-0.3, 0.3, n),
                            rng.uniform(10, 30, n)])


def test_ego_mirror_is_the_observation_of_the_mirrored_state():
    states = _states(2000)
    mirrored = observe_ego(STATE_SHIFT + STATE_FLIP * states)
    np.testing.assert_allclose(EGO_MIRROR(observe_ego(states)), mirrored, atol=1e-5)
    np.testing.assert_array_equal(EGO_MIRROR(EGO_MIRROR(observe_ego(states)))[:, 1:], observe_ego(states)[:, 1:])
    # The same map on normalised observations.
    offset, scale = EGO_LAYOUT.normaliser()
    normalised = EGO_MIRROR.normalised(offset, scale)
    np.testing.assert_allclose(normalised((observe_ego(states) - offset) / scale), (mirrored - offset) / scale, atol=1e-5)


def test_bad_mirrors_are_refused():
    with pytest.raises(ValueError, match="permutation"):
        ObsMirror((0, 0), (1.0, 1.0), (0.0, 0.0), (1.0,))
    with pytest.raises(ValueError, match="signs"):
        ObsMirror((0, 1), (1.0, 0.5), (0.0, 0.0), (1.0,))
    with pytest.raises(ValueError, match="scale"):
        ObsMirror((1, 0), (1.0, 1.0), (0.0, 0.0), (1.0,)).normalised(np.zeros(2), np.array([1.0, 2.0]))


@pytest.fixture
def tied(small_skill_file):
    """An untrained tied set: ``(diayn, path)`` (``conftest.small_skill_file``)."""
    return small_skill_file("highway_prior", ["diayn.mirror_skills=True"])


def test_mirrored_actor_skill_m_plus_k_is_the_mirror_of_skill_k(tied):
    diayn, _ = tied
    obs = observe_ego(_states(64, seed=1))
    skills = np.arange(64) % 5
    mean, log_std = diayn.sac.actor(diayn.policy_input(obs, skills + 5))
    mean_m, log_std_m = diayn.sac.actor(diayn.policy_input(EGO_MIRROR(obs), skills))
    torch.testing.assert_close(mean, mean_m * torch.tensor([1.0, -1.0]), atol=1e-5, rtol=0)
    torch.testing.assert_close(log_std, log_std_m, atol=1e-5, rtol=0)
    assert mean[:, 1].abs().mean() > 0.1  # the comparison is not between zeros
    assert diayn.sac.actor.net[0].in_features == EGO_LAYOUT.dim + 5  # one network for both halves


def test_tied_skill_file_round_trip_and_acting(tied):
    diayn, path = tied
    skills = load_skills(path)
    assert (skills.n_skills, skills.n_policy_skills, skills.mirror) == (10, 5, EGO_MIRROR)
    obs = observe_ego(_states(50, seed=2))
    idx = np.arange(50) % 10
    with torch.no_grad():
        expected = diayn.sac.actor.act(diayn.policy_input(obs, idx), deterministic=True).numpy()
    np.testing.assert_allclose(skills.act(obs, idx), expected, atol=1e-5)
    np.testing.assert_allclose(skills.act(obs, 7), EGO_MIRROR.actions(skills.act(EGO_MIRROR(obs), 2)), atol=1e-5)
    states, lengths = skills.rollout(n_per_skill=2)
    assert states.shape[:2] == (10, 2) and (lengths > 0).all()


def test_tied_set_as_primitives(tied):
    _, path = tied
    prims = SkillPrimitives(load_skills(path))
    assert prims.n_primitives == 10
    states, idx = _states(5, seed=3), np.arange(5)
    expected = STATE_SHIFT + STATE_FLIP * prims.rollout(STATE_SHIFT + STATE_FLIP * states, idx)
    np.testing.assert_allclose(prims.rollout(states, idx + 5), expected, atol=1e-5)
    assert np.ptp(expected[:, -1, 1] - states[:, 1]) > 0.05
    with pytest.raises(ValueError, match="repeat"):
        SkillPrimitives(load_skills(path), mirrored=True)


def test_mirror_skills_needs_even_skills_and_a_mirrored_env():
    with pytest.raises(ValueError, match="even n_skills"):
        DIAYNConfig(n_skills=5, mirror_skills=True)
    config = DIAYNConfig(num_envs=2, steps_per_iteration=2, mirror_skills=True)
    with pytest.raises(ValueError, match="mirror.*GridworldCore"):
        DIAYN(make_gridworld_vec(2), config, replace(get_preset("gridworld").sac, batch_size=8, buffer_size=100))


def test_bad_mirror_field_names_the_file(tied, tmp_path):
    _, path = tied
    data = torch.load(path, weights_only=True)
    save_atomic({**data, "mirror": [1, 2]}, tmp_path / "bad.pt")
    with pytest.raises(CheckpointError, match="bad.pt.*'mirror'"):
        load_skills(tmp_path / "bad.pt")
    save_atomic({**data, "n_skills": 9}, tmp_path / "odd.pt")
    with pytest.raises(CheckpointError, match="odd.pt.*even n_skills"):
        load_skills(tmp_path / "odd.pt")


def test_the_mirror_matrix_plus_shift_is_the_mirror():
    rng = np.random.default_rng(5)
    states = np.column_stack([rng.uniform(0, 50, 20), rng.uniform(0.5, 18, 20), rng.uniform(-0.2, 0.2, 20),
                              rng.uniform(15, 27, 20)])
    obs = observe_ego(states)
    m = EGO_MIRROR.matrix()
    assert sorted(np.abs(m).sum(0)) == sorted(np.abs(m).sum(1)) == [1.0] * EGO_LAYOUT.dim  # a signed permutation
    by_index = obs[:, list(EGO_MIRROR.perm)] * np.float32(EGO_MIRROR.sign) + np.float32(EGO_MIRROR.shift)
    mirrored = EGO_MIRROR(obs)  # computed with the matrix
    assert mirrored.dtype == np.float32 and np.array_equal(mirrored, by_index)  # bit for bit
    np.testing.assert_array_equal(EGO_MIRROR(obs[3]), mirrored[3])  # one observation too
    for cached in EGO_MIRROR._float32_affine:  # shared by every later call: it must not be written to
        with pytest.raises(ValueError, match="read-only"):
            cached[0] = 1.0
