"""skill-train: presets, the CSV log, checkpoints, and resuming an interrupted run."""

import csv
from dataclasses import replace

import pytest
import torch

from skills.diayn import DIAYN
from skills.checkpoint import TRAIN_FORMAT, CheckpointError, load_checked, load_skills
from skills.presets import PRESETS, get_preset
from skills.train import main, train


def _tiny(name="gridworld"):
    preset = get_preset(name)
    return replace(
        preset,
        sac=replace(preset.sac, hidden=(32, 32), batch_size=32, buffer_size=5000),
        diayn=replace(preset.diayn, disc_hidden=(32, 32), num_envs=10, steps_per_iteration=100,
                      updates_per_iteration=10, learning_starts=100),
    )


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_presets_are_complete_and_valid():
    expected = {"gridworld", "gridworld_diagonal", "gridworld_row", "highway_full", "highway_lines",
                "highway_speed_lane", "highway_prior", "highway_prior_warmup", "highway_prior_tied", "traffic_prior",
                "highway_speed_lane_random", "highway_prior_random"}
    assert set(PRESETS) == expected
    warmup, paper = get_preset("highway_prior_warmup"), get_preset("highway_prior")
    assert warmup.diayn == replace(paper.diayn, beta_warmup_steps=100_000) and warmup.sac == paper.sac
    tied = get_preset("highway_prior_tied")
    assert tied.diayn == replace(paper.diayn, beta_warmup_steps=150_000, mirror_skills=True) and tied.sac == paper.sac
    assert tied.env_kwargs == {"start_lane": "random"} and tied.diayn.beta_warmup_steps == tied.steps  # whole run
    assert get_preset("highway_prior_random").env_kwargs == {"start_lane": "random"}
    assert get_preset("highway_prior").env_kwargs == {}  # the environment's default: the middle lane
    assert get_preset("highway_prior").diayn.prior == "lane_keeping"
    assert get_preset("highway_lines").diayn.features == "speed,lane,dist_left_line,dist_right_line"
    assert get_preset("gridworld").sac.gamma == 0.95 and get_preset("highway_full").sac.gamma == 0.99
    for preset in PRESETS.values():
        env = preset.make_env(2)
        env.layout.select(preset.diayn.features)  # the subspace exists in the env
    with pytest.raises(ValueError, match="unknown preset"):
        get_preset("nope")


class Interrupted(Exception):
    pass


def test_resume_after_interruption_continues_steps_and_metrics(tmp_path):
    preset = _tiny()

    def kill_at_5(metrics):
        if metrics["iteration"] == 5:
            raise Interrupted

    with pytest.raises(Interrupted):
        train(preset, tmp_path, steps=1000, seed=1, checkpoint_every=2, progress=False, callback=kill_at_5)
    assert len(_rows(tmp_path / "metrics.csv")) == 5
    saved = load_checked(tmp_path / "checkpoint.pt", TRAIN_FORMAT)
    assert saved["diayn"]["total_steps"] == 400 and saved["diayn"]["iteration"] == 4
    assert not (tmp_path / "skills.pt").exists()

    with pytest.raises(FileExistsError, match="--resume"):
        train(preset, tmp_path, steps=1000, seed=1, progress=False)
    with pytest.raises(CheckpointError, match="seed"):
        train(preset, tmp_path, steps=1000, seed=2, resume=True, progress=False)

    skills = train(preset, tmp_path, steps=1000, seed=1, resume=True, checkpoint_every=2, progress=False)
    rows = _rows(tmp_path / "metrics.csv")
    assert [int(r["iteration"]) for r in rows] == list(range(1, 11))  # row 5 of the killed run was dropped
    assert [int(r["steps"]) for r in rows] == [100 * i for i in range(1, 11)]
    updates = [int(r["updates"]) for r in rows]
    assert updates == [10 * i for i in range(1, 11)]  # learning starts at 100 steps
    assert all(r["disc_accuracy"] != "" and r["q_loss"] != "" for r in rows)
    assert skills.steps == 1000 and load_skills(tmp_path / "skills.pt").steps == 1000
    final = load_checked(tmp_path / "checkpoint.pt", TRAIN_FORMAT)["diayn"]
    assert final["total_steps"] == 1000 and len(final["buffer"]["data"]) == 1000


def test_resume_restores_learning_state(tmp_path):
    """A resumed run holds the same networks, optimiser state and temperature as the saved one."""
    preset = _tiny()
    train(preset, tmp_path, steps=300, seed=0, progress=False)
    state = load_checked(tmp_path / "checkpoint.pt", TRAIN_FORMAT)["diayn"]
    diayn = DIAYN(preset.make_env(), preset.diayn, preset.sac, seed=0)
    diayn.load_state_dict(state)
    for k, v in diayn.sac.state_dict().items():
        torch.testing.assert_close(v, state["sac"][k])
    assert diayn.sac.optimizer.state_dict()["state"][0]["step"] == state["sac_optimizer"]["state"][0]["step"]
    assert diayn.total_updates == 30  # 3 iterations of 10 updates (learning starts after the first 100 steps)


def test_cli(tmp_path, capsys):
    main(["gridworld", "--steps", "400", "--out", str(tmp_path), "--seed", "0"])
    assert "skills.pt" in capsys.readouterr().out
    assert load_skills(tmp_path / "skills.pt").preset == "gridworld"


def test_overrides_replace_fields_and_name_the_variant():
    base = get_preset("highway_prior")
    variant = base.with_overrides(["diayn.beta=0.02", "sac.batch_size=128", "env.start_lane=random"])
    assert (variant.diayn.beta, variant.sac.batch_size, variant.env_kwargs) == (0.02, 128, {"start_lane": "random"})
    assert variant.name == "highway_prior+diayn.beta=0.02+sac.batch_size=128+env.start_lane=random"
    assert (base.diayn.beta, base.env_kwargs) == (0.05, {})  # the preset itself is untouched
    assert variant.make_env(2).num_envs == 2


@pytest.mark.parametrize("override, message", [
    ("beta=0.02", "must look like"),
    ("diayn.bta=0.02", "no field 'bta'"),
    ("diayn.beta=-1", "beta must be >= 0"),
    ("env.start_lane=sideways", "start_lane"),
    ("env.lanes=3", "no setting 'lanes'"),
])
def test_bad_overrides_are_refused_by_name(override, message):
    with pytest.raises(ValueError, match=message):
        get_preset("highway_prior").with_overrides([override])


def test_cli_override_reaches_the_exported_file(tmp_path):
    main(["gridworld", "--steps", "400", "--out", str(tmp_path), "--set", "diayn.beta=0.5"])
    skills = load_skills(tmp_path / "skills.pt")
    assert (skills.beta, skills.preset) == (0.5, "gridworld+diayn.beta=0.5")


def test_resume_refuses_different_overrides(tmp_path):
    main(["gridworld", "--steps", "400", "--out", str(tmp_path), "--set", "diayn.beta=0.5"])
    with pytest.raises(CheckpointError, match=r"gridworld\+diayn.beta=0.5"):
        main(["gridworld", "--steps", "800", "--out", str(tmp_path), "--resume"])
