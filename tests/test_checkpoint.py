"""Skill files: round trip, safe loading, and one clear error for every bad file."""

import os
import pickle
import shutil
import struct
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from planner.fields import plain_dict
from planner.road import ROAD
from planner.traffic import TrafficConfig
from skills.checkpoint import (SKILLS_FORMAT, CheckpointError, load_skills, save_atomic, save_skills,
                               skills_from_training)
from skills.diayn import DIAYN
from skills.presets import get_preset


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """An (untrained) highway-with-prior policy exported to a skill file."""
    torch.set_num_threads(1)
    preset = get_preset("highway_prior")
    preset = replace(preset, sac=replace(preset.sac, hidden=(32, 32), buffer_size=1000),
                     diayn=replace(preset.diayn, disc_hidden=(32, 32)))
    diayn = DIAYN(preset.make_env(), preset.diayn, preset.sac, seed=3)
    path = tmp_path_factory.mktemp("skills") / "skills.pt"
    save_skills(skills_from_training(diayn, preset, seed=3), path)
    return diayn, path


def test_round_trip_gives_identical_actions(trained):
    diayn, path = trained
    skills = load_skills(path)
    obs = diayn.env.reset(seed=0)[0] + np.random.default_rng(0).normal(0, 0.5, (10, diayn.obs_dim)).astype(np.float32)
    idx = np.arange(10) % skills.n_skills
    in_memory = skills_from_training(diayn, get_preset("highway_prior"), seed=3)
    np.testing.assert_array_equal(skills.act(obs, idx), in_memory.act(obs, idx))
    with torch.no_grad():
        torch_actions = diayn.sac.actor.act(diayn.policy_input(obs, idx), deterministic=True).numpy()
    np.testing.assert_allclose(skills.act(obs, idx), torch_actions, atol=1e-6)
    assert skills.act(obs[0], 3).shape == (2,)
    rng = np.random.default_rng(1)
    assert not np.allclose(skills.act(obs, idx, deterministic=False, rng=rng), skills.act(obs, idx))


def test_metadata_and_plain_torch_load(trained):
    _, path = trained
    data = torch.load(path, weights_only=True)
    assert data["format"] == SKILLS_FORMAT and data["version"] == 1
    skills = load_skills(path)
    assert (skills.env_id, skills.features, skills.prior, skills.beta, skills.n_skills, skills.seed, skills.preset) == (
        "skillplan/Highway-v0", "speed,lane", "lane_keeping", 0.05, 10, 3, "highway_prior")
    assert skills.layout.names[:3] == ("y", "heading", "speed")


def test_training_settings_are_recorded(trained, tmp_path):
    diayn, path = trained
    skills = load_skills(path)
    assert skills.training == {"diayn": diayn.config.to_dict(), "sac": diayn.sac.config.to_dict()}
    assert skills.training["diayn"]["beta_warmup_steps"] == 0 and skills.training["sac"]["hidden"] == [32, 32]
    data = torch.load(path, weights_only=True)
    older = {k: v for k, v in data.items() if k != "training"}  # files written before the field existed
    save_atomic(older, tmp_path / "older.pt")
    assert load_skills(tmp_path / "older.pt").training is None
    save_atomic({**data, "training": "beta=0.05"}, tmp_path / "bad_training.pt")
    _expect_error(tmp_path / "bad_training.pt", "'training'", "str")


def test_rollout_shapes_and_start(trained):
    _, path = trained
    skills = load_skills(path)
    states, lengths = skills.rollout(n_per_skill=2, deterministic=False, seed=0)
    assert states.shape == (10, 2, 51, 4) and lengths.shape == (10, 2)
    np.testing.assert_allclose(states[:, :, 0], np.broadcast_to([0.0, 9.25, 0.0, 21.0], (10, 2, 4)))
    assert np.all((lengths >= 1) & (lengths <= 50))
    # After an episode ends its last state is held.
    for s, n in zip(states.reshape(20, 51, 4), lengths.ravel()):
        np.testing.assert_array_equal(s[n:], np.broadcast_to(s[n], s[n:].shape))


def test_rollout_holds_the_state_each_episode_ended_in(trained):
    """Not the next episode's start, which the vector env autoresets to in the same step."""
    _, path = trained
    skills = load_skills(path)
    states, lengths = skills.rollout(n_per_skill=2, deterministic=False, seed=0)
    k, r = np.indices(lengths.shape)
    last = states[k, r, lengths]
    assert np.all(last[..., 0] > 0.0)  # not back at the start, x = 0
    ended_early = lengths < skills.make_env(1).core.config.max_steps
    assert ended_early.any()
    assert np.all(ROAD.off_road(last[ended_early, 1]) | (last[ended_early, 0] > 200.0))


def test_rollout_of_no_episodes_is_empty(trained):
    _, path = trained
    states, lengths = load_skills(path).rollout(n_per_skill=0)
    assert states.shape == (10, 0, 51, 4) and lengths.shape == (10, 0) and lengths.dtype == np.int64


def _expect_error(path, *words):
    with pytest.raises(CheckpointError) as info:
        load_skills(path)
    message = str(info.value)
    assert str(path) in message
    for word in words:
        assert word in message, message
    return message


def test_missing_truncated_corrupted(trained, tmp_path):
    _, path = trained
    _expect_error(tmp_path / "nope.pt", "no such file")
    _expect_error(tmp_path, "a directory, not a file")
    assert "did you mean" not in _expect_error(tmp_path, "a directory")
    (tmp_path / "skills.pt").write_bytes(path.read_bytes())  # a training run's folder
    _expect_error(tmp_path, "a directory, not a file; did you mean", str(tmp_path / "skills.pt"))
    raw = path.read_bytes()
    (tmp_path / "truncated.pt").write_bytes(raw[: len(raw) // 2])
    _expect_error(tmp_path / "truncated.pt", "not a readable torch file")
    corrupted = bytearray(raw)
    corrupted[100:400] = bytes(300)
    (tmp_path / "corrupted.pt").write_bytes(bytes(corrupted))
    _expect_error(tmp_path / "corrupted.pt")
    (tmp_path / "text.pt").write_text("hello")
    _expect_error(tmp_path / "text.pt", "not a readable torch file")
    (tmp_path / "empty.pt").write_bytes(b"")
    _expect_error(tmp_path / "empty.pt", "empty or cut off: 0 bytes")
    for first in (b"\x80", b"P"):  # the first byte of a pickle or a zip archive, and nothing after it
        (tmp_path / "one_byte.pt").write_bytes(first)
        _expect_error(tmp_path / "one_byte.pt", "empty or cut off: 1 bytes")
    # A text file of any kind (a README, JSON, a metrics CSV) is another format, not "possibly code".
    for name, text in [("notes.md", "# Title\n\nSome text."), ("run.json", '{"a": 1}'), ("metrics.csv", "iteration,steps\n1,400\n")]:
        (tmp_path / name).write_text(text)
        message = _expect_error(tmp_path / name, "not a readable torch file (another format")
        assert "code" not in message and "weights_only" not in message


def test_an_unreadable_file_is_a_checkpoint_error(trained, tmp_path, monkeypatch):
    """A file the user may not read (chmod 0; simulated, as root reads anything) is named, not a raw OSError."""
    import skills.checkpoint as checkpoint

    def refused(path, mode="r", *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(checkpoint, "open", refused, raising=False)
    _expect_error(trained[1], "cannot be read (Permission denied)")


def test_a_long_library_message_is_cut_between_sentences(trained, tmp_path):
    """torch's message for a truncated file runs to four sentences: whole ones are quoted, and the cut is marked."""
    _, path = trained
    (tmp_path / "truncated.pt").write_bytes(path.read_bytes()[:1000])
    message = _expect_error(tmp_path / "truncated.pt", "not a readable torch file", "[RuntimeError: ")
    quoted = message.split("[RuntimeError: ", 1)[1]
    assert quoted.endswith(". ...]") or (quoted.endswith(".]") and len(quoted) <= 302), message
    assert "central directory" in quoted and len(message) < 450


@pytest.mark.parametrize("text, quoted", [
    ("", "OSError"),
    ("short.", "OSError: short."),
    ("One sentence. " * 30, "OSError: " + "One sentence. " * 21 + "..."),
    ("word " * 100, "OSError: " + "word " * 60 + "..."),
    ("one\n  two", "OSError: one two"),
], ids=["empty", "short", "sentences", "no-sentence-end", "lines"])
def test_quoted_errors_keep_whole_sentences_or_words(text, quoted):
    from skills.checkpoint import _quote

    assert _quote(OSError(text)) == quoted


def test_wrong_version_and_foreign_files(trained, tmp_path):
    _, path = trained
    data = torch.load(path, weights_only=True)
    save_atomic({**data, "version": 99}, tmp_path / "v99.pt")
    _expect_error(tmp_path / "v99.pt", "version 99")
    save_atomic({**data, "format": "skillplan-train"}, tmp_path / "train.pt")
    _expect_error(tmp_path / "train.pt", "format")
    torch.save({"weight": torch.zeros(3)}, tmp_path / "foreign.pt")
    _expect_error(tmp_path / "foreign.pt", "not a skillplan file")
    torch.save(torch.zeros(3), tmp_path / "tensor.pt")
    _expect_error(tmp_path / "tensor.pt", "not a skillplan file")
    bad = {**data, "policy": data["policy"][:-1]}  # the output layer lost: a hidden width at the end
    save_atomic(bad, tmp_path / "shapes.pt")
    _expect_error(tmp_path / "shapes.pt", "policy output width")
    missing = {k: v for k, v in data.items() if k != "n_skills"}
    save_atomic(missing, tmp_path / "missing.pt")
    _expect_error(tmp_path / "missing.pt", "n_skills")


def test_stable_baselines3_zip_is_refused(tmp_path):
    """An SB3 model zip (its real layout: a JSON 'data' entry and .pth members)."""
    sb3 = tmp_path / "sac_model.zip"
    with zipfile.ZipFile(sb3, "w") as z:
        z.writestr("data", '{"policy_class": "stable_baselines3.sac.policies.SACPolicy"}')
        z.writestr("pytorch_variables.pth", b"")
        z.writestr("_stable_baselines3_version", "2.9.2")
    _expect_error(sb3, "not a readable torch file")


class _Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))  # creates the marker file when unpickled


class _ShellPayload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))  # torch words its refusal of os.system differently


def test_crafted_pickle_does_not_run(tmp_path):
    marker = tmp_path / "pwned"
    torch.save({"format": SKILLS_FORMAT, "version": 1, "x": _Payload(marker)}, tmp_path / "evil.pt")
    torch.save({"format": SKILLS_FORMAT, "version": 1, "x": _ShellPayload(marker)}, tmp_path / "evil_shell.pt")
    with open(tmp_path / "evil_legacy.pt", "wb") as f:
        pickle.dump({"format": SKILLS_FORMAT, "x": _Payload(marker)}, f, protocol=2)
    for name, wanted in [("evil.pt", "io.open"), ("evil_shell.pt", "system"), ("evil_legacy.pt", "open")]:
        message = _expect_error(tmp_path / name, "refused", "possibly code", "[it asks for ", wanted)
        assert not marker.exists()
        assert "weights_only" not in message  # torch's advice to load the file unsafely is not passed on
    pickle.loads(pickle.dumps(_Payload(marker)))  # the payload does work when unpickled unsafely
    assert marker.exists()


def test_flipped_tensor_bytes_fail_the_crc_check(tmp_path):
    """200 flipped bytes inside the tensor data of a shipped file: torch.load alone takes them as weights."""
    from skills.shipped import resolve_skill_file

    shipped = resolve_skill_file("diayn")
    with zipfile.ZipFile(shipped) as archive:
        member = max(archive.infolist(), key=lambda info: info.file_size)  # the largest weight matrix
    raw = bytearray(shipped.read_bytes())
    name_len, extra_len = struct.unpack("<HH", raw[member.header_offset + 26 : member.header_offset + 30])
    start = member.header_offset + 30 + name_len + extra_len + 1000
    raw[start : start + 200] = bytes(b ^ 0xFF for b in raw[start : start + 200])
    damaged = tmp_path / "diayn.pt"
    damaged.write_bytes(bytes(raw))
    assert torch.load(damaged, weights_only=True)["format"] == SKILLS_FORMAT  # loads, with other weights
    _expect_error(damaged, "corrupted", member.filename, "CRC")
    assert load_skills(shipped).n_skills == 10  # the intact file still loads


@pytest.mark.parametrize("change, words", [
    (lambda d: {"obs_scale": torch.zeros_like(d["obs_scale"])}, ("normaliser scale must be > 0",)),
    (lambda d: {"obs_scale": -d["obs_scale"]}, ("normaliser scale must be > 0",)),
    (lambda d: {"obs_scale": torch.full_like(d["obs_scale"], float("inf"))}, ("normaliser", "NaN or infinite")),
    (lambda d: {"obs_offset": torch.full_like(d["obs_offset"], float("nan"))}, ("normaliser", "NaN or infinite")),
    (lambda d: {"log_std_bounds": [float("nan"), 2.0]}, ("log_std_bounds", "finite")),
    (lambda d: {"log_std_bounds": [2.0, -20.0]}, ("log_std_bounds", "min < max")),
    (lambda d: {"policy": [[w * float("nan"), b] for w, b in d["policy"]]}, ("policy weights", "NaN")),
    (lambda d: {"env_kwargs": {"lanes": 3}}, ("unknown environment setting 'lanes'", "start_lane")),
    (lambda d: {"env_kwargs": {"start_lane": "sideways"}}, ("env_kwargs", "start_lane must be")),
    (lambda d: {"env_kwargs": {"traffic": True}}, ("env_kwargs", "'traffic' is fixed", "HighwayTraffic-v0")),
    (lambda d: {"env_id": "skillplan/HighwayTraffic-v0"}, ("observation layout", "is not that of", "HighwayTraffic")),
    (lambda d: {"env_id": "skillplan/Gridworld-v0", "env_kwargs": {}}, ("observation layout", "Gridworld")),
    (lambda d: {"features": "speed,wings"}, ("features 'speed,wings'", "unknown observation feature 'wings'")),
    (lambda d: {"prior": 3}, ("field 'prior' has type int",)),
    (lambda d: {"seed": True}, ("field 'seed' has type bool",)),
    (lambda d: {"training": {"diayn": {"relative_features": 3}}}, ("'training'", "relative_features of type int")),
    (lambda d: {"beta": float("nan")}, ("beta, steps and seed must be finite and >= 0",)),
    (lambda d: {"steps": -5}, ("beta, steps and seed must be finite and >= 0",)),
    (lambda d: {"n_skills": 1}, ("n_skills must be >= 2, got 1",)),
    (lambda d: {"policy": [[torch.zeros(d["policy"][0][0].shape[0], 4), torch.zeros(4)]]},  # planning failed unnamed
     ("policy has 1 layer(s), expected at least 2",)),
], ids=["scale-0", "scale-negative", "scale-inf", "offset-nan", "log-std-nan", "log-std-inverted", "weights-nan",
        "unknown-setting", "bad-setting-value", "fixed-setting", "other-env", "gridworld-env", "unknown-feature",
        "prior-not-a-name", "seed-bool", "relative-features-int", "beta-nan", "steps-negative", "one-skill",
        "one-layer"])
def test_metadata_values_are_checked(trained, tmp_path, change, words):
    _, path = trained
    data = torch.load(path, weights_only=True)
    save_atomic({**data, **change(data)}, tmp_path / "bad.pt")
    _expect_error(tmp_path / "bad.pt", *words)


def test_a_prior_not_registered_here_is_kept_as_its_name(trained, tmp_path):
    """Acting never uses the prior: a file trained with one of the user's own loads anywhere."""
    _, path = trained
    save_atomic({**torch.load(path, weights_only=True), "prior": "wiggle"}, tmp_path / "custom.pt")
    skills = load_skills(tmp_path / "custom.pt")
    assert skills.prior == "wiggle" and "prior='wiggle'" in repr(skills)
    assert skills.rollout(1)[0].shape == (10, 1, 51, 4)


def test_env_kwargs_the_environment_has_still_load(trained, tmp_path):
    _, path = trained
    data = torch.load(path, weights_only=True)
    save_atomic({**data, "env_kwargs": {"start_lane": "random", "max_steps": 30}}, tmp_path / "random.pt")
    assert load_skills(tmp_path / "random.pt").make_env(2).core.config.max_steps == 30


def test_a_run_with_numpy_or_nested_env_settings_exports_a_loadable_file(tmp_path):
    # Settings given as numpy scalars or as a TrafficConfig are stored as plain values, so the file
    # opens with weights_only=True and rebuilds the same environment.
    preset = get_preset("traffic_prior")
    config = TrafficConfig(p_occupied=0.2)
    preset = replace(preset, sac=replace(preset.sac, hidden=(8, 8), batch_size=8, buffer_size=100),
                     diayn=replace(preset.diayn, disc_hidden=(8, 8), num_envs=2),
                     env_kwargs={"start_lane": np.int64(1), "traffic_config": config})
    assert preset.env_kwargs == {"start_lane": 1, "traffic_config": plain_dict(config)}
    diayn = DIAYN(preset.make_env(), preset.diayn, preset.sac, seed=0)
    save_skills(skills_from_training(diayn, preset, seed=0), tmp_path / "skills.pt")
    env = load_skills(tmp_path / "skills.pt").make_env(1)
    assert env.core.config.traffic_config == config and type(env.core.config.start_lane) is int


@pytest.mark.parametrize("kwargs, words", [
    ({"traffic_config": 3}, "traffic_config must be a TrafficConfig or a dict of its fields, got 3"),
    ({"traffic_config": {"density": 0.5}}, "traffic_config: .*density"),
    ({"start_lane": 7}, "start_lane must be in"),
])
def test_presets_refuse_bad_env_settings_when_built(kwargs, words):
    with pytest.raises(ValueError, match=words):
        replace(get_preset("traffic_prior"), env_kwargs=kwargs)


def test_act_takes_a_tensor_that_requires_grad(trained):
    diayn, path = trained
    skills = load_skills(path)
    obs = diayn.env.reset(seed=0)[0]
    np.testing.assert_array_equal(skills.act(torch.tensor(obs, requires_grad=True), 1), skills.act(obs, 1))


@pytest.mark.parametrize("obs, skill, words", [
    (lambda o: np.where(np.arange(len(o)) == 1, np.nan, o), 0, "observations contains NaN or infinite"),
    (lambda o: np.full_like(o, np.inf), 0, "observations contains NaN or infinite"),
    (lambda o: o[None, None], 0, "observations must have shape"),  # 3-D
    (lambda o: o[:-1], 0, "observations must have shape"),  # wrong last dimension
    (lambda o: o, 1.7, "skill indices must be integers, got 1.7"),
    (lambda o: o, "3", "skill indices must be integers, got '3'"),
    (lambda o: o, np.array([1.0, 2.0]), "skill indices must be integers, got an array of float64"),
    (lambda o: o, True, "skill indices must be integers"),
    (lambda o: o, 10, "skill indices must be in [0, 9]"),
    (lambda o: o, -1, "skill indices must be in [0, 9]"),
    (lambda o: o, np.uint64(2**63 + 5), f"skill indices must be in [0, 9], got [{2**63 + 5}]"),  # not cast first
    (lambda o: o, 2**70, f"skill indices must be in [0, 9], got {2**70}"),  # an integer, if not a 64-bit one
    (lambda o: o + 1j, 0, "observations must be an array of real numbers, got dtype complex"),  # not dropped
    (lambda o: o.astype(str).astype(object) + "m", 0, "observations must be an array of real numbers"),
    (lambda o: np.full_like(o, 3e38), 0, "observations too large for the policy: its actions are NaN"),  # were NaN
], ids=["obs-nan", "obs-inf", "obs-3d", "obs-short", "skill-float", "skill-str", "skills-float", "skill-bool",
        "skill-too-big", "skill-negative", "skill-huge-uint64", "skill-beyond-64-bits", "obs-complex", "obs-words",
        "obs-huge"])
def test_act_refuses_bad_observations_and_skills(trained, obs, skill, words):
    diayn, path = trained
    skills = load_skills(path)
    single = diayn.env.reset(seed=0)[0][0]
    with pytest.raises(ValueError) as info:
        skills.act(obs(single), skill)
    assert words in str(info.value)


def test_act_refuses_skill_arrays_of_the_wrong_length(trained):
    diayn, path = trained
    skills = load_skills(path)
    obs = diayn.env.reset(seed=0)[0][:1].repeat(4, axis=0)
    assert skills.act(obs, np.arange(4)).shape == (4, 2)
    for bad in (np.arange(3), np.zeros((4, 1), dtype=int)):
        with pytest.raises(ValueError, match=r"one per observation \(4\), got shape"):
            skills.act(obs, bad)


@pytest.mark.parametrize("n_per_skill", [-1, 1.5, True])
def test_rollout_refuses_a_bad_count(trained, n_per_skill):
    _, path = trained
    with pytest.raises(ValueError, match="n_per_skill must be an integer >= 0"):
        load_skills(path).rollout(n_per_skill)


def test_stochastic_actions_are_tanh_of_a_gaussian_with_the_clamped_std(trained, tmp_path):
    """The noise of act(deterministic=False) has std exp(clip(log_std))."""
    diayn, path = trained
    data = torch.load(path, weights_only=True)
    save_atomic({**data, "log_std_bounds": [-20.0, -3.0]}, tmp_path / "narrow.pt")  # clamps every log std to -3
    skills = load_skills(tmp_path / "narrow.pt")
    obs = np.repeat(diayn.env.reset(seed=0)[0][:1], 4000, axis=0)
    mean, log_std = skills.forward(skills.policy_input(obs[:1], np.array([4])))
    np.testing.assert_array_equal(log_std, [[-3.0, -3.0]])
    actions = skills.act(obs, 4, deterministic=False, rng=np.random.default_rng(0))
    z = (np.arctanh(actions.astype(np.float64)) - mean) / np.exp(-3.0)
    np.testing.assert_allclose(z.mean(0), 0.0, atol=0.1)
    np.testing.assert_allclose(z.std(0), 1.0, rtol=0.05)


def test_stochastic_actions_take_a_generator_or_a_seed(trained):
    diayn, path = trained
    skills = load_skills(path)
    obs = diayn.env.reset(seed=0)[0]
    seeded = skills.act(obs, 2, deterministic=False, rng=7)
    np.testing.assert_array_equal(seeded, skills.act(obs, 2, deterministic=False, rng=np.random.default_rng(7)))
    np.testing.assert_array_equal(seeded, skills.act(obs, 2, deterministic=False, rng=np.int64(7)))
    assert not np.allclose(seeded, skills.act(obs, 2))
    legacy = skills.act(obs, 2, deterministic=False, rng=np.random.RandomState(7))
    np.testing.assert_array_equal(legacy, skills.act(obs, 2, deterministic=False, rng=np.random.RandomState(7)))
    for bad in (0.5, "7", True):
        with pytest.raises(TypeError, match="rng must be a numpy Generator or RandomState, an integer seed or None"):
            skills.act(obs, 2, deterministic=False, rng=bad)


def test_rollout_row_k_runs_skill_k(trained):
    """states[k] are the episodes of skill k, the same as one environment running skill k."""
    _, path = trained
    skills = load_skills(path)
    states, lengths = skills.rollout(n_per_skill=2, deterministic=True, seed=0)
    np.testing.assert_array_equal(states[:, 0], states[:, 1])  # deterministic, same start: same episode
    assert np.ptp(states[:, 0, -1, 1]) > 0.01  # the skills themselves differ
    for k in (0, 7):
        env = skills.make_env(1)
        obs, info = env.reset(seed=0)
        path_k = [info["state"][0]]
        for _ in range(lengths[k, 0]):
            obs, _, _, _, info = env.step(skills.act(obs, np.array([k])))
            path_k.append(info.get("final_info", info)["state"][0])
        np.testing.assert_allclose(states[k, 0, : lengths[k, 0] + 1], np.array(path_k), atol=1e-6)


def test_rollout_seed_seeds_the_environments(trained):
    """With random start lanes, rollout(seed=s) starts where make_env(n).reset(seed=s) does."""
    _, path = trained
    skills = load_skills(path)
    skills.env_kwargs = {"start_lane": "random"}
    starts = {}
    for seed in (0, 5):
        states, _ = skills.rollout(n_per_skill=2, seed=seed)
        expected = skills.make_env(20).reset(seed=seed)[1]["state"]
        np.testing.assert_array_equal(states[:, :, 0].reshape(20, 4), expected)
        starts[seed] = states[:, :, 0, 1]
    assert not np.array_equal(starts[0], starts[5])


@pytest.mark.parametrize("deterministic", ["false", "no", 0, None])
def test_act_and_rollout_refuse_a_deterministic_flag_that_is_not_a_bool(trained, deterministic):
    """The string "false" is truthy: it ran the deterministic policy without a word."""
    diayn, path = trained
    skills = load_skills(path)
    obs = diayn.env.reset(seed=0)[0]
    with pytest.raises(TypeError, match="deterministic must be True or False"):
        skills.act(obs, 2, deterministic=deterministic)
    with pytest.raises(TypeError, match="deterministic must be True or False"):
        skills.rollout(1, deterministic=deterministic)
    assert skills.act(obs, 2, deterministic=np.bool_(True)).shape == (len(obs), 2)


@pytest.mark.parametrize("seed", [-1, 1.5, "0", None])
def test_rollout_refuses_a_bad_seed_by_name(trained, seed):
    """numpy's 'expected non-negative integer' / SeedSequence TypeError did not say which argument."""
    _, path = trained
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        load_skills(path).rollout(1, seed=seed)


def test_save_refuses_a_folder_and_names_a_file_in_the_way(trained, tmp_path):
    """A file above the path gave a bare "[Errno 17] File exists: ..."; a folder at it was written as
    FOLDER.tmp first."""
    _, path = trained
    skills = load_skills(path)
    (tmp_path / "folder").mkdir()
    with pytest.raises(OSError, match="cannot write .*folder: a directory, not a file"):
        save_skills(skills, tmp_path / "folder")
    assert not (tmp_path / "folder.tmp").exists()
    (tmp_path / "a_file").write_text("kept")
    with pytest.raises(OSError, match=r"cannot write .*a_file/skills.pt .*File exists.*; nothing was written"):
        save_skills(skills, tmp_path / "a_file" / "skills.pt")
    assert (tmp_path / "a_file").read_text() == "kept"


def test_folder_entries_of_a_rezipped_file_are_not_taken_for_damage(tmp_path):
    """A file re-zipped with its folders (``zip -r`` writes an entry per folder, DOS directory bit set, name
    ending in "/") loads as torch.load reads it; only a file's member with that bit is refused."""
    from skills.shipped import resolve_skill_file

    shipped = resolve_skill_file("diayn")
    rezipped = tmp_path / "diayn.pt"
    with zipfile.ZipFile(shipped) as source, zipfile.ZipFile(rezipped, "w") as out:
        for folder in sorted({name.rsplit("/", 1)[0] + "/" for name in source.namelist()}):
            entry = zipfile.ZipInfo(folder)
            entry.external_attr = (0o40755 << 16) | 0x10
            out.writestr(entry, b"")
        for info in source.infolist():
            out.writestr(info, source.read(info))
    assert torch.load(rezipped, weights_only=True)["format"] == SKILLS_FORMAT
    np.testing.assert_array_equal(load_skills(rezipped).layers[0][0], load_skills(shipped).layers[0][0])
    marked = tmp_path / "marked.pt"
    with zipfile.ZipFile(shipped) as source, zipfile.ZipFile(marked, "w") as out:
        for info in source.infolist():
            if info.filename.endswith("data.pkl"):
                info.external_attr |= 0x10
            out.writestr(info, source.read(info))
    _expect_error(marked, "corrupted", "data.pkl", "marked as a directory")


def test_a_member_appended_twice_is_refused_by_name(tmp_path):
    """Loaded silently: torch read the second copy of a tensor (zeros here) in place of the first."""
    from skills.shipped import resolve_skill_file

    shipped = resolve_skill_file("diayn")
    twice = tmp_path / "twice.pt"
    shutil.copy(shipped, twice)
    with zipfile.ZipFile(shipped) as source:
        member = next(name for name in source.namelist() if name.endswith("/data/0"))
        zeros = bytes(len(source.read(member)))
    with pytest.warns(UserWarning, match="Duplicate name"), zipfile.ZipFile(twice, "a") as out:
        out.writestr(member, zeros)
    _expect_error(twice, "corrupted", member, "appears twice")


def test_save_atomic_flushes_the_file_before_the_rename_and_the_folder_after(tmp_path, monkeypatch):
    """So that a power cut leaves the old file or the new one: what ``os.replace`` publishes is on disk."""
    events, real_fsync, real_replace = [], os.fsync, os.replace

    def fsync(fd):
        events.append(("fsync", os.path.basename(os.readlink(f"/proc/self/fd/{fd}"))))
        real_fsync(fd)

    def replace(src, dst):
        events.append(("replace", os.path.basename(src)))
        real_replace(src, dst)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    save_atomic({"a": torch.zeros(3)}, tmp_path / "f.pt")
    assert events == [("fsync", "f.pt.tmp"), ("replace", "f.pt.tmp"), ("fsync", tmp_path.name)]
    assert torch.load(tmp_path / "f.pt", weights_only=True)["a"].shape == (3,)


@pytest.mark.parametrize("errno_name", ["EINVAL", "EOPNOTSUPP"])
def test_save_atomic_writes_on_a_file_system_that_cannot_fsync_a_folder(tmp_path, monkeypatch, errno_name):
    """A Samba share, Ceph or a FUSE file system refuses fsync of a folder (EINVAL, ENOTSUP): the file is
    published all the same, with no error (it said "cannot write", and the file there was the new one)."""
    import errno
    import stat

    real_fsync = os.fsync

    def fsync(fd):
        if stat.S_ISDIR(os.fstat(fd).st_mode):
            raise OSError(getattr(errno, errno_name), os.strerror(getattr(errno, errno_name)))
        real_fsync(fd)

    save_atomic({"a": torch.zeros(2)}, tmp_path / "f.pt")
    monkeypatch.setattr(os, "fsync", fsync)
    save_atomic({"a": torch.zeros(3)}, tmp_path / "f.pt")
    assert torch.load(tmp_path / "f.pt", weights_only=True)["a"].shape == (3,)
    from skills.train import _write_rows  # skill-train's log, rewritten as a run starts: it refused to start

    _write_rows(tmp_path / "metrics.csv", [{"iteration": 1}], "w")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.pt", "metrics.csv"]


def test_save_atomic_flushes_its_file_through_a_handle_open_for_writing(tmp_path, monkeypatch):
    """Windows flushes a file (FlushFileBuffers, behind os.fsync) only through a handle open for writing: a
    read-only one fails with EBADF, which made every checkpoint and export fail there."""
    fcntl = pytest.importorskip("fcntl")
    import errno
    import stat

    real_fsync = os.fsync

    def fsync(fd):  # as Windows does, for files
        read_only = fcntl.fcntl(fd, fcntl.F_GETFL) & os.O_ACCMODE == os.O_RDONLY
        if read_only and not stat.S_ISDIR(os.fstat(fd).st_mode):
            raise OSError(errno.EBADF, os.strerror(errno.EBADF))
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    save_atomic({"a": torch.zeros(3)}, tmp_path / "f.pt")
    assert torch.load(tmp_path / "f.pt", weights_only=True)["a"].shape == (3,)


def test_a_pipe_or_a_device_is_not_a_regular_file_rather_than_missing(tmp_path):
    """``plan-bench --skills /dev/zero`` (or a named pipe) said 'no such file' of a path that exists."""
    from baselines.mindisp import load_min_dispersion

    fifo = tmp_path / "skills.pt"
    os.mkfifo(fifo)
    for path in (fifo, Path("/dev/zero")):
        with pytest.raises(CheckpointError, match=f"^{path}: not a regular file$"):
            load_skills(path)
        with pytest.raises(ValueError, match=f"^min-dispersion file '{path}' is not a regular file$"):
            load_min_dispersion(path)
