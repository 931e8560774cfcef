"""skill-train: presets, the CSV log, checkpoints, and resuming an interrupted run."""

import csv
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from planner.scenario import Scenario
from planner.search import PlanConfig, plan
from skills import priors
from skills.adapter import SkillPrimitives
from skills.diayn import DIAYN
from skills.checkpoint import TRAIN_FORMAT, CheckpointError, load_checked, load_skills, save_atomic
from skills.presets import PRESETS, canonical_name, get_preset
import skills.train
from skills.plot import main as plot_main
from skills.priors import register_prior
from skills.train import main, set_up, train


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
    expected = {"gridworld", "gridworld_diagonal", "gridworld_diagonal_strong", "gridworld_row", "highway_full",
                "highway_lines", "highway_speed_lane", "highway_prior", "highway_prior_warmup", "highway_prior_tied",
                "traffic_prior", "highway_speed_lane_random", "highway_prior_random"}
    assert set(PRESETS) == expected
    warmup, paper = get_preset("highway_prior_warmup"), get_preset("highway_prior")
    assert warmup.diayn == replace(paper.diayn, beta_warmup_steps=100_000) and warmup.sac == paper.sac
    tied = get_preset("highway_prior_tied")
    assert tied.diayn == replace(paper.diayn, beta_warmup_steps=150_000, mirror_skills=True) and tied.sac == paper.sac
    assert tied.env_kwargs == {"start_lane": "random"} and tied.diayn.beta_warmup_steps == tied.steps  # whole run
    assert get_preset("highway_prior_random").env_kwargs == {"start_lane": "random"}
    assert get_preset("highway_prior").env_kwargs == {}  # the environment's default: the middle lane
    assert get_preset("highway_prior").diayn.prior == "lane_keeping"
    strong, diagonal = get_preset("gridworld_diagonal_strong"), get_preset("gridworld_diagonal")
    assert strong.diayn == replace(diagonal.diayn, beta=0.5) and strong.sac == diagonal.sac
    assert get_preset("highway_lines").diayn.features == "speed,lane,dist_left_line,dist_right_line"
    assert get_preset("gridworld").sac.gamma == 0.95 and get_preset("highway_full").sac.gamma == 0.99
    for preset in PRESETS.values():
        env = preset.make_env(2)
        env.layout.select(preset.diayn.features)  # the subspace exists in the env
    with pytest.raises(ValueError, match="unknown preset"):
        get_preset("nope")


class Interrupted(Exception):
    pass


def kill_at(iteration: int):
    """A training callback that interrupts the run after ``iteration``, as a kill would."""
    def callback(metrics):
        if metrics["iteration"] == iteration:
            raise Interrupted
    return callback


def test_resume_after_interruption_continues_steps_and_metrics(tmp_path):
    preset = _tiny()

    with pytest.raises(Interrupted):
        train(preset, tmp_path, steps=1000, seed=1, checkpoint_every=2, progress=False, callback=kill_at(5))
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


def _same_policy(a, b) -> bool:
    return all(torch.equal(w, w2) and torch.equal(c, c2)
               for (w, c), (w2, c2) in zip(a.meta["policy"], b.meta["policy"], strict=True))


def _snapshots(run_dir) -> dict:
    return {int(p.stem.split("_")[1]): load_skills(p) for p in run_dir.glob("skills_*.pt")}


def test_export_every_writes_the_skills_of_each_length_without_changing_the_run(tmp_path):
    preset = _tiny()
    plain = train(preset, tmp_path / "plain", steps=600, seed=2, progress=False)
    shorter = {n: train(preset, tmp_path / f"short{n}", steps=n, seed=2, progress=False) for n in (200, 400)}
    final = train(preset, tmp_path / "sweep", steps=600, seed=2, progress=False, export_every=200)
    snapshots = _snapshots(tmp_path / "sweep")
    assert sorted(snapshots) == [200, 400, 600] and all(s.steps == k for k, s in snapshots.items())
    assert _same_policy(final, plain)  # exporting leaves the run as it was
    assert all(_same_policy(snapshots[n], shorter[n]) for n in (200, 400)) and _same_policy(snapshots[600], final)
    assert not _same_policy(snapshots[200], snapshots[400])


def test_a_resumed_run_keeps_exporting_with_its_cadence(tmp_path):
    preset = _tiny()
    train(preset, tmp_path / "whole", steps=600, seed=2, progress=False, export_every=200)
    with pytest.raises(Interrupted):  # at iteration 3, one past the checkpoint and export at 200 steps
        train(preset, tmp_path / "cut", steps=600, seed=2, checkpoint_every=2, progress=False, export_every=200,
              callback=kill_at(3))
    train(preset, tmp_path / "cut", steps=600, seed=2, resume=True, progress=False)  # cadence from the checkpoint
    whole, cut = _snapshots(tmp_path / "whole"), _snapshots(tmp_path / "cut")
    assert sorted(cut) == sorted(whole) == [200, 400, 600]
    assert all(_same_policy(whole[n], cut[n]) for n in whole)


def test_a_run_killed_while_exporting_exports_again_on_resume(tmp_path, monkeypatch):
    """The export comes before the checkpoint, so a kill between them cannot skip a snapshot."""
    preset, real_save = _tiny(), skills.train.save_skills

    def killed_at_200(skill_set, path):
        if Path(path).name == "skills_200.pt":
            raise Interrupted
        real_save(skill_set, path)

    monkeypatch.setattr(skills.train, "save_skills", killed_at_200)
    with pytest.raises(Interrupted):
        train(preset, tmp_path, steps=400, seed=2, checkpoint_every=1, progress=False, export_every=200)
    monkeypatch.undo()
    train(preset, tmp_path, steps=400, seed=2, resume=True, progress=False)
    assert sorted(_snapshots(tmp_path)) == [200, 400]


def test_a_folder_of_exported_skills_without_checkpoint_is_never_overwritten(tmp_path):
    preset = _tiny()
    train(preset, tmp_path, steps=200, seed=0, progress=False, export_every=100)
    (tmp_path / "checkpoint.pt").unlink()
    (tmp_path / "skills.pt").unlink()
    before = (tmp_path / "skills_200.pt").read_bytes()
    with pytest.raises(FileExistsError, match="skills_100.pt and no checkpoint"):
        train(preset, tmp_path, steps=200, seed=1, progress=False)
    with pytest.raises(CheckpointError, match="skills_100.pt and no checkpoint"):
        train(preset, tmp_path, steps=200, seed=1, resume=True, progress=False)
    assert (tmp_path / "skills_200.pt").read_bytes() == before


@pytest.mark.parametrize("name", ["gridworld", "traffic_prior", "highway_prior_tied"])
def test_a_resumed_run_is_the_uninterrupted_run(tmp_path, name):
    # Highway iterations (10 steps per env) end mid-episode: the episodes in flight must carry over.
    preset = _tiny(name)
    whole = train(preset, tmp_path / "whole", steps=700, seed=3, progress=False)

    with pytest.raises(Interrupted):
        train(preset, tmp_path / "cut", steps=700, seed=3, checkpoint_every=2, progress=False, callback=kill_at(5))
    resumed = train(preset, tmp_path / "cut", steps=700, seed=3, resume=True, progress=False)
    assert _same_policy(whole, resumed)
    timing = {"env_steps_per_s", "updates_per_s", "wall_s"}
    strip = lambda rows: [{k: v for k, v in r.items() if k not in timing} for r in rows]  # noqa: E731
    assert strip(_rows(tmp_path / "cut" / "metrics.csv")) == strip(_rows(tmp_path / "whole" / "metrics.csv"))


def _same_state(a, b) -> bool:
    """Whether nested dicts and lists ``a`` and ``b`` hold the same values and equal tensors."""
    if isinstance(a, torch.Tensor) or isinstance(b, torch.Tensor):
        return isinstance(a, torch.Tensor) and isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same_state(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same_state(x, y) for x, y in zip(a, b))
    return a == b


@pytest.mark.slow
def test_a_run_killed_by_sigkill_and_resumed_by_the_command_is_the_uninterrupted_run(tmp_path):
    """A real kill -9 once row 6 is logged (as checkpoint 6 is written), then ``--resume`` in a new process:
    the files of the run that was never killed (the in-process test above cannot see a state lost between processes)."""
    tiny = ["sac.hidden=(32,32)", "diayn.disc_hidden=(32,32)", "diayn.steps_per_iteration=100", "sac.batch_size=32",
            "diayn.updates_per_iteration=10", "diayn.learning_starts=100", "sac.buffer_size=5000"]
    command = [sys.executable, "-m", "skills.train", "gridworld", "--steps", "1500", "--threads", "1",
               "--checkpoint-every", "1", "--export-every", "500", *(a for s in tiny for a in ("--set", s))]
    root, whole, cut = Path(__file__).resolve().parents[1], tmp_path / "whole", tmp_path / "cut"
    subprocess.run([*command, "--out", str(whole)], cwd=root, check=True, capture_output=True, timeout=120)
    killed = subprocess.Popen([*command, "--out", str(cut)], cwd=root, stderr=subprocess.DEVNULL)
    log = cut / "metrics.csv"
    while killed.poll() is None and not (log.is_file() and log.read_bytes().count(b"\n") > 6):  # header and 6 rows
        time.sleep(0.001)
    killed.kill()
    assert killed.wait() == -signal.SIGKILL
    subprocess.run([*command, "--out", str(cut), "--resume"], cwd=root, check=True, capture_output=True, timeout=120)
    assert sorted(p.name for p in cut.iterdir()) == sorted(p.name for p in whole.iterdir())  # no *.tmp left
    for export in whole.glob("skills*.pt"):
        assert (cut / export.name).read_bytes() == export.read_bytes()
    checkpoints = [load_checked(run / "checkpoint.pt", TRAIN_FORMAT) for run in (cut, whole)]
    assert _same_state(*checkpoints)  # values, not bytes: the pickle shares equal strings differently
    timing = {"env_steps_per_s", "updates_per_s", "wall_s"}
    strip = lambda rows: [{k: v for k, v in r.items() if k not in timing} for r in rows]  # noqa: E731
    assert strip(_rows(cut / "metrics.csv")) == strip(_rows(whole / "metrics.csv"))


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


def test_train_takes_a_preset_or_its_name(tmp_path):
    skills = train("gridworld", tmp_path / "by_name", steps=400, progress=False)
    assert skills.preset == "gridworld" and load_skills(tmp_path / "by_name" / "skills.pt").steps == 400
    with pytest.raises(ValueError, match="unknown preset 'nope'; known: gridworld, "):
        train("nope", tmp_path / "nope", progress=False)
    for not_a_preset in (3, get_preset("gridworld").diayn, None):
        with pytest.raises(TypeError, match="preset must be a skills.presets.Preset or a preset name"):
            train(not_a_preset, tmp_path / "bad", progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["by_name"]


def test_overrides_replace_fields_and_name_the_variant():
    base = get_preset("highway_prior")
    variant = base.with_overrides(["diayn.beta=0.02", "sac.batch_size=128", "env.start_lane=random"])
    assert (variant.diayn.beta, variant.sac.batch_size, variant.env_kwargs) == (0.02, 128, {"start_lane": "random"})
    assert variant.name == "highway_prior+diayn.beta=0.02+env.start_lane=random+sac.batch_size=128"  # fields sorted
    shuffled = base.with_overrides(["sac.batch_size=64", "env.start_lane=random", "sac.batch_size=128", "diayn.beta=0.02"])
    assert shuffled == variant  # another order, and a field given twice (the last value counts): the same run
    assert (base.diayn.beta, base.env_kwargs) == (0.05, {})  # the preset itself is untouched
    assert variant.make_env(2).num_envs == 2


@pytest.mark.parametrize("spellings, name", [
    (["(256,256)", "[256,256]", "(256, 256)"], "gridworld+sac.hidden=(256,256)"),
    (["(64,)", "[64]"], "gridworld+sac.hidden=(64,)"),
    (["1", "1.0", "1e0"], "gridworld+diayn.beta=1.0"),
    (["100", "1e2", "100.0"], "gridworld+sac.batch_size=100"),
    (["false", "False", "no", "0"], "gridworld+diayn.mirror_skills=False"),
    (["speed,lane", "speed, lane", " speed,lane"], "highway_speed_lane+diayn.features=speed,lane"),
    (["8", "8.0"], "gridworld+env.half_size=8.0"),
    (["2", "2.0"], "highway_speed_lane+env.start_lane=2"),
], ids=["tuple", "one-item-tuple", "float", "int", "bool", "features", "env-float", "env-lane"])
def test_an_override_is_named_by_its_value_not_its_spelling(spellings, name):
    """Equal settings written differently name the same run (and so the same default --out folder)."""
    base = get_preset(name.split("+")[0])
    key = name.split("+")[1].split("=")[0]
    variants = [base.with_overrides([f"{key}={text}"]) for text in spellings]
    assert {v.name for v in variants} == {name}
    assert all(v.settings() == variants[0].settings() for v in variants)
    assert get_preset(base.name).with_overrides([name.split("+", 1)[1]]).name == name  # the name reads back


def test_resuming_with_the_overrides_written_differently_keeps_the_runs_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the default --out, runs/NAME, is the same folder too
    main(["gridworld", "--steps", "400", "--set", "sac.hidden=(32,32)", "--set", "diayn.beta=0.1"])
    main(["gridworld", "--steps", "800", "--set", "diayn.beta=0.1", "--set", "sac.hidden=[32, 32]", "--resume"])
    name = "gridworld+diayn.beta=0.1+sac.hidden=(32,32)"
    skills = load_skills(tmp_path / "runs" / name / "skills.pt")
    assert (skills.steps, skills.preset) == (800, name)
    assert [p.name for p in (tmp_path / "runs").iterdir()] == [name]


def test_skills_of_a_prior_not_registered_here_load_plan_and_plot(tmp_path, straight_prior):
    """Acting never uses the prior, so its name is only metadata; resuming the run needs it registered."""
    StraightPrior = register_prior(straight_prior)
    preset = _tiny("highway_speed_lane")
    preset = replace(preset, name="mine", diayn=replace(preset.diayn, prior="straight", learning_starts=1000))
    run = tmp_path / "run"
    train(preset, run, steps=200, progress=False)
    del priors.PRIORS["straight"]  # as in another process, which did not register it

    skills = load_skills(run / "skills.pt")
    assert (skills.prior, skills.preset) == ("straight", "mine")
    assert plan(Scenario.from_seed(0), SkillPrimitives(skills), PlanConfig(budget=20)).n_samples > 0
    plot_main([str(run / "skills.pt"), "--out", str(tmp_path / "rep.png"), "--rollouts", "1"])
    plot_main(["--curves", str(run), "--out", str(tmp_path / "curves.png")])
    assert all((tmp_path / f).read_bytes()[:4] == b"\x89PNG" for f in ("rep.png", "curves.png"))
    with pytest.raises(ValueError, match=r"unknown prior 'straight'.*register_prior\(YourPrior\)"):
        train(preset, run, steps=400, resume=True, progress=False)
    with pytest.raises(ValueError, match=r"DIAYNConfig.prior: unknown prior 'straight'.*register_prior"):
        replace(preset.diayn, beta=0.1)
    register_prior(StraightPrior)
    assert train(preset, run, steps=400, resume=True, progress=False).steps == 400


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


def test_resume_refuses_different_overrides(tmp_path, capsys):
    main(["gridworld", "--steps", "400", "--out", str(tmp_path), "--set", "diayn.beta=0.5"])
    with pytest.raises(SystemExit) as exit_info:
        main(["gridworld", "--steps", "800", "--out", str(tmp_path), "--resume"])
    assert exit_info.value.code == 2
    assert "trained with other settings than this run (diayn.beta: 0.5 in the checkpoint, 0.05 now)" in \
        capsys.readouterr().err


def test_resume_compares_settings_not_names(tmp_path):
    # Through the API a preset keeps its name whatever it holds: its settings decide, and overrides
    # given in another order on the command line describe the same run.
    preset = _tiny()
    train(preset, tmp_path, steps=200, seed=0, progress=False)
    other = replace(preset, diayn=replace(preset.diayn, prior="row", beta=5.0))
    with pytest.raises(CheckpointError, match="diayn.beta: 0.05 in the checkpoint, 5.0 now; "
                                              "diayn.prior: None in the checkpoint, 'row' now"):
        train(other, tmp_path, steps=400, seed=0, resume=True, progress=False)
    overrides = ["diayn.updates_per_iteration=10", "env.half_size=8.0"]
    main(["gridworld", "--steps", "400", "--out", str(tmp_path / "cli"), "--set", overrides[0], "--set", overrides[1]])
    main(["gridworld", "--steps", "800", "--out", str(tmp_path / "cli"), "--resume",
          "--set", overrides[1], "--set", overrides[0]])
    assert load_skills(tmp_path / "cli" / "skills.pt").steps == 800


def test_a_checkpoint_without_settings_is_matched_by_preset_name(short_run):
    preset, out = short_run  # checkpoints written before settings were saved
    _break_checkpoint(out / "checkpoint.pt", lambda state: state.pop("settings"))
    _assert_refused_untouched(replace(preset, name="other"), out, "belongs to preset 'gridworld'")
    assert train(preset, out, steps=200, seed=0, resume=True, progress=False).steps == 200


@pytest.mark.parametrize("former", ["gridworld+sac.hidden=(32, 32)+diayn.beta=2e-1",  # overrides as written
                                    "gridworld+sac.hidden=(32,32)+diayn.beta=0.2"])  # values as held, in order
def test_a_run_named_as_earlier_versions_named_it_resumes(tmp_path, monkeypatch, capsys, former):
    """Runs were once named with their overrides in the order given: --resume finds such a folder, and a
    checkpoint from before settings were saved matches by its name read the new way."""
    monkeypatch.chdir(tmp_path)
    written = ["--set", "sac.hidden=(32, 32)", "--set", "diayn.beta=2e-1"]
    main(["gridworld", "--steps", "400", *written])
    old_folder = tmp_path / "runs" / former
    (tmp_path / "runs" / "gridworld+diayn.beta=0.2+sac.hidden=(32,32)").rename(old_folder)

    def as_before(state):  # no settings, and the preset's name spelt the old way
        state.pop("settings")
        state["preset"] = old_folder.name

    _break_checkpoint(old_folder / "checkpoint.pt", as_before)
    main(["gridworld", "--steps", "800", "--resume", *written])
    assert f"resuming runs/{former} (a run named as earlier versions named it)" in capsys.readouterr().err
    assert load_skills(old_folder / "skills.pt").steps == 800
    assert [p.name for p in (tmp_path / "runs").iterdir()] == [former]
    assert canonical_name(former) == "gridworld+diayn.beta=0.2+sac.hidden=(32,32)"
    assert canonical_name("gridworld+no.such=1") is None and canonical_name("nope") is None
    assert canonical_name(3) is None


def test_override_values_take_the_field_type():
    tied = get_preset("highway_prior_tied")
    variant = tied.with_overrides(["diayn.mirror_skills=false", "sac.batch_size=1e2", "env.start_lane=0"])
    assert variant.diayn.mirror_skills is False  # not the truthy string "false"
    assert variant.sac.batch_size == 100 and isinstance(variant.sac.batch_size, int)
    assert variant.env_kwargs == {"start_lane": 0}
    assert get_preset("gridworld").with_overrides(["diayn.mirror_skills=True"]).diayn.mirror_skills is True


@pytest.mark.parametrize("override", ["env.goal_x=abc", "env.traffic=True"])  # traffic is fixed by the env id
def test_bad_value_of_a_known_env_setting_is_not_called_unknown(override):
    with pytest.raises(ValueError) as error:
        get_preset("highway_prior").with_overrides([override])
    assert "no setting" not in str(error.value) and override.split("=")[0][4:] in str(error.value)


def test_nested_env_config_cannot_be_set_from_text():
    with pytest.raises(ValueError, match="traffic_config is a nested config"):
        get_preset("traffic_prior").with_overrides(["env.traffic_config=3"])


@pytest.mark.parametrize("kwargs, message", [
    ({"seed": 1.5}, "seed must be an integer, got 1.5"),  # was numpy's SeedSequence TypeError
    ({"checkpoint_every": 1.5}, "checkpoint_every must be an integer"),  # checkpointed at iterations 3, 6, ...
    ({"steps": 400.0}, "steps must be an integer"),
    ({"export_every": True}, "export_every must be an integer"),
    ({"resume": "no"}, "resume must be True or False"),  # truthy: it resumed
    ({"seed": -1}, r"^seed must be >= 0, got -1$"),  # one message named both seed and checkpoint_every
    ({"checkpoint_every": 0}, r"^checkpoint_every must be >= 1, got 0$"),
])
def test_train_refuses_arguments_of_the_wrong_type_or_range_by_name(tmp_path, kwargs, message):
    with pytest.raises(ValueError, match=message):
        train("gridworld", tmp_path / "run", **{"steps": 400, **kwargs}, progress=False)
    assert not (tmp_path / "run").exists()


def test_train_takes_numpy_integers_and_a_numpy_bool_resume(tmp_path):
    """Settings read from numpy arrays are as good as Python ones; resume=np.False_ was refused."""
    diayn, steps, export_every = set_up(get_preset("gridworld"), tmp_path / "run", np.int64(400), seed=np.int64(0),
                                        resume=np.bool_(False), checkpoint_every=np.int64(10), export_every=np.int64(0))
    assert diayn.total_steps == 0 and steps == 400 and export_every == 0
    assert (tmp_path / "run" / "metrics.csv").is_file()


def test_preset_steps_must_be_an_integer():
    with pytest.raises(ValueError, match="steps must be an integer"):
        replace(get_preset("gridworld"), steps=2.5)
    for blank in ("", "  "):  # a skill file's rows would be named "diayn:"
        with pytest.raises(ValueError, match=f"name must be a non-empty string, got {blank!r}"):
            replace(get_preset("gridworld"), name=blank)


@pytest.mark.parametrize("args", [
    ["--set", "diayn.n_skills=abc"], ["--set", "diayn.beta=nan"], ["--set", "env.size=3"], ["--steps", "0"],
    ["--steps", "1"], ["--steps", "600"],  # not a multiple of gridworld's 400 steps per iteration
    ["--seed", "-1"], ["--threads", "-1"], ["--checkpoint-every", "0"],
    ["--threads", "1025"], ["--threads", str(10**20)],  # 100000 crashed torch, 10**20 gave an overflow traceback
    ["--export-every", "-400"], ["--export-every", "200"],  # not a multiple of the steps per iteration
    ["--export-every", "800"],  # more than the run's 400 steps: nothing would be exported
    ["--set", "diayn.features=speed"],  # refused while building the DIAYN, after the preset
])
def test_cli_user_errors_are_one_line_and_leave_no_run_directory(tmp_path, capsys, args):
    out = tmp_path / "run"
    steps = [] if "--steps" in args else ["--steps", "400"]  # one iteration, should a check ever let the run start
    with pytest.raises(SystemExit) as exit_info:
        main(["gridworld", "--out", str(out), *steps, *args])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "skill-train: error: " in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("preset, steps, per_iteration", [("gridworld", "600", 400), ("highway_prior", "1500", 1000)])
def test_cli_steps_must_be_a_multiple_of_the_steps_per_iteration(tmp_path, capsys, preset, steps, per_iteration):
    """A run stops at the end of an iteration: --steps 1500 would train 2000 steps while the bar shows 1500."""
    with pytest.raises(SystemExit):
        main([preset, "--steps", steps, "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert f"skill-train: error: steps must be a positive multiple of {per_iteration}" in err and steps in err


def test_cli_help_gives_the_default_run_directory_with_its_overrides(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "runs/highway_prior+diayn.beta=0.02" in capsys.readouterr().out


def test_cli_unknown_preset_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["nope"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "skill-train: error: argument PRESET: invalid choice: 'nope'" in err


def test_cli_help_lists_every_preset_with_its_length_and_what_it_reproduces(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    listing = "\n" + capsys.readouterr().out.split("\npresets:\n")[1]
    for name, preset in PRESETS.items():
        assert f"\n  {name} ({preset.steps:,} steps)\n" in listing, name
        assert preset.note and " ".join(preset.note.split()[:4]) in " ".join(listing.split()), name
    assert "\n  highway_prior (150,000 steps)\n    Figure 7:" in listing


@pytest.fixture
def short_run(tmp_path):
    """A finished 100-step run of the tiny gridworld preset: its preset and directory."""
    preset = _tiny()
    train(preset, tmp_path, steps=100, seed=0, progress=False)
    return preset, tmp_path


def _break_checkpoint(path, change):
    state = load_checked(path, TRAIN_FORMAT)
    change(state)
    save_atomic(state, path)


def _assert_refused_untouched(preset, out, match):
    """Resuming ``out`` raises ``CheckpointError`` naming the checkpoint, and rewrites nothing."""
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(CheckpointError, match=match) as error:
        train(preset, out, steps=200, seed=0, resume=True, progress=False)
    assert str(out / "checkpoint.pt") in str(error.value)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


@pytest.mark.parametrize("key", ["preset", "diayn"])
def test_resume_refuses_checkpoint_missing_entries(short_run, key):
    preset, out = short_run
    _break_checkpoint(out / "checkpoint.pt", lambda state: state.pop(key))
    _assert_refused_untouched(preset, out, f"missing {key}")


def test_resume_refuses_checkpoint_missing_a_diayn_entry(short_run):
    preset, out = short_run
    _break_checkpoint(out / "checkpoint.pt", lambda state: state["diayn"].pop("sac_optimizer"))
    _assert_refused_untouched(preset, out, "missing diayn.sac_optimizer")


def test_resume_refuses_nan_weights_before_training(short_run):
    preset, out = short_run
    def nan_weights(state):
        state["diayn"]["discriminator"]["0.weight"].fill_(float("nan"))

    _break_checkpoint(out / "checkpoint.pt", nan_weights)
    _assert_refused_untouched(preset, out, r"diayn\.discriminator\.0\.weight holds NaN")


def test_resume_refuses_other_network_shapes(short_run):
    preset, out = short_run
    smaller = replace(preset, sac=replace(preset.sac, hidden=(16, 16)))  # same name, other widths
    _assert_refused_untouched(smaller, out, r"sac.hidden: \[32, 32\] in the checkpoint, \[16, 16\] now")
    _break_checkpoint(out / "checkpoint.pt", lambda state: state.pop("settings"))  # as written before settings
    _assert_refused_untouched(smaller, out, "does not fit this run .*size mismatch")


@pytest.mark.parametrize("resume", [True, False])
def test_a_finished_run_without_checkpoint_is_never_overwritten(short_run, resume):
    preset, out = short_run
    (out / "checkpoint.pt").unlink()  # the big file, deleted to keep only the results
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(CheckpointError if resume else FileExistsError, match="an earlier run's skills.pt and no checkpoint"):
        train(preset, out, steps=200, seed=0, resume=resume, progress=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_resume_without_checkpoint_refuses_to_overwrite_metrics(short_run):
    preset, out = short_run
    (out / "checkpoint.pt").unlink()
    (out / "skills.pt").unlink()
    before = (out / "metrics.csv").read_bytes()
    with pytest.raises(CheckpointError, match="no such file to resume from.*metrics"):
        train(preset, out, steps=200, seed=0, resume=True, progress=False)
    assert (out / "metrics.csv").read_bytes() == before


@pytest.mark.parametrize("export_every", [0, 100])
def test_a_run_killed_before_its_first_periodic_checkpoint_resumes_from_its_start(tmp_path, export_every):
    """A fresh run checkpoints its start, so a kill before the first periodic checkpoint (here at iteration
    10) loses nothing but the steps, even with exports written: ``--resume`` gives the uninterrupted run."""
    preset = _tiny()
    whole = train(preset, tmp_path / "whole", steps=400, seed=0, progress=False, export_every=export_every)
    with pytest.raises(Interrupted):
        train(preset, tmp_path / "cut", steps=400, seed=0, progress=False, export_every=export_every,
              callback=kill_at(2))
    assert load_checked(tmp_path / "cut" / "checkpoint.pt", TRAIN_FORMAT)["diayn"]["total_steps"] == 0
    resumed = train(preset, tmp_path / "cut", seed=0, resume=True, progress=False)  # length and cadence: the run's
    assert resumed.steps == 400 and _same_policy(whole, resumed)
    assert sorted(_snapshots(tmp_path / "cut")) == sorted(_snapshots(tmp_path / "whole"))
    assert len(_rows(tmp_path / "cut" / "metrics.csv")) == 4


def test_a_torn_last_metrics_row_is_dropped_and_a_malformed_earlier_one_refused(tmp_path):
    preset = _tiny()
    with pytest.raises(Interrupted):
        train(preset, tmp_path, steps=1000, seed=0, checkpoint_every=2, progress=False, callback=kill_at(5))
    csv_path = tmp_path / "metrics.csv"
    lines = csv_path.read_text().splitlines(keepends=True)
    csv_path.write_text("".join(lines[:-1]) + lines[-1][:3])  # row 5 cut short by the kill: "5,5"
    train(preset, tmp_path, steps=600, seed=0, resume=True, checkpoint_every=2, progress=False)
    assert [int(r["iteration"]) for r in _rows(csv_path)] == [1, 2, 3, 4, 5, 6]
    lines = csv_path.read_text().splitlines(keepends=True)
    csv_path.write_text("".join(lines[:2]) + "1,2\n" + "".join(lines[2:]))
    before = csv_path.read_bytes()
    with pytest.raises(CheckpointError, match=r"metrics.csv, line 3: malformed metrics row"):
        train(preset, tmp_path, steps=800, seed=0, resume=True, progress=False)
    assert csv_path.read_bytes() == before
    csv_path.write_text("step,loss\n1,0.5\n")  # another program's CSV
    with pytest.raises(CheckpointError, match="metrics.csv: not a metrics CSV file .no 'iteration' column"):
        train(preset, tmp_path, steps=800, seed=0, resume=True, progress=False)


def test_a_checkpoint_without_the_episodes_in_flight_still_resumes(tmp_path):
    # Checkpoints written before the episodes in flight were saved: the episodes restart instead.
    preset = _tiny()
    train(preset, tmp_path, steps=200, seed=0, progress=False)
    state = load_checked(tmp_path / "checkpoint.pt", TRAIN_FORMAT)
    del state["diayn"]["episodes"]
    save_atomic(state, tmp_path / "checkpoint.pt")
    skills = train(preset, tmp_path, steps=400, seed=0, resume=True, progress=False)
    assert skills.steps == 400 and [int(r["iteration"]) for r in _rows(tmp_path / "metrics.csv")] == [1, 2, 3, 4]


def test_resume_refuses_fewer_steps_than_the_checkpoint(tmp_path):
    preset = _tiny()
    train(preset, tmp_path, steps=200, seed=0, progress=False)
    with pytest.raises(ValueError, match="already at 200 steps"):
        train(preset, tmp_path, steps=100, seed=0, resume=True, progress=False)


def test_resume_without_steps_goes_on_to_the_runs_own_length_not_the_presets(tmp_path, capsys):
    preset = _tiny()
    with pytest.raises(Interrupted):
        train(preset, tmp_path, steps=400, seed=0, checkpoint_every=2, progress=False, callback=kill_at(3))
    assert preset.steps > 400  # a resume to the preset's length would train on past the killed run's 400
    assert train(preset, tmp_path, seed=0, resume=True, progress=False).steps == 400
    assert "already at" not in capsys.readouterr().err
    assert train(preset, tmp_path, seed=0, resume=True, progress=False).steps == 400  # finished: said so
    assert "is already at its 400 steps: exporting its skills again" in capsys.readouterr().err
    _break_checkpoint(tmp_path / "checkpoint.pt", lambda state: state.update(steps="400"))
    with pytest.raises(CheckpointError, match="entry 'steps' .* is '400', not a positive integer"):
        train(preset, tmp_path, seed=0, resume=True, progress=False)


def test_resume_into_a_new_directory_starts_fresh_and_says_so(tmp_path, capsys):
    skills = train(_tiny(), tmp_path / "new", steps=100, seed=0, resume=True, progress=False)
    assert skills.steps == 100 and "starting a fresh run" in capsys.readouterr().err


def test_ctrl_c_says_where_the_run_stands_and_resume_continues_it(tmp_path, monkeypatch, capsys):
    def ctrl_c_at(iteration):
        def callback(metrics):
            if metrics["iteration"] == iteration:
                raise KeyboardInterrupt
        return callback

    preset = _tiny()
    with pytest.raises(KeyboardInterrupt, match=r"after step 300 of 1000; continue from its checkpoint at step 0 "):
        train(preset, tmp_path / "early", steps=1000, progress=False, callback=ctrl_c_at(3))
    with pytest.raises(KeyboardInterrupt, match=r"after step 500 of 1000; continue from its checkpoint at step 400 "
                                                r"with --resume \(checkpoints every 2 iterations"):
        train(preset, tmp_path / "run", steps=1000, checkpoint_every=2, progress=False, callback=ctrl_c_at(5))
    assert train(preset, tmp_path / "run", steps=1000, resume=True, checkpoint_every=2, progress=False).steps == 1000
    # Ctrl-C while the finished run exports its skills: its final checkpoint is there to resume from.
    real_save_skills = skills.train.save_skills

    def ctrl_c_on_final_export(skill_set, path):
        if Path(path).name == "skills.pt":
            raise KeyboardInterrupt
        real_save_skills(skill_set, path)

    monkeypatch.setattr(skills.train, "save_skills", ctrl_c_on_final_export)
    with pytest.raises(KeyboardInterrupt, match=r"after step 300 of 300; continue from its checkpoint at step 300"):
        train(preset, tmp_path / "final", steps=300, progress=False)
    monkeypatch.undo()
    # The command line prints that message, without a traceback, and exits as a shell does on Ctrl-C.
    monkeypatch.setattr(DIAYN, "iterate", lambda self: (_ for _ in ()).throw(KeyboardInterrupt))
    with pytest.raises(SystemExit) as stop:
        main(["gridworld", "--steps", "400", "--out", str(tmp_path / "cli")])
    assert stop.value.code == 130
    assert capsys.readouterr().err.splitlines()[-1].endswith("continue from its checkpoint at step 0 with --resume "
                                                    f"(checkpoints every 10 iterations, {tmp_path / 'cli' / 'checkpoint.pt'})")


def test_a_failed_checkpoint_write_keeps_the_last_one_and_says_so(tmp_path, monkeypatch, capsys):
    preset = _tiny()
    train(preset, tmp_path, steps=200, checkpoint_every=1, progress=False)
    before = (tmp_path / "checkpoint.pt").read_bytes()

    def disk_full(obj, f):  # torch's failure on a full disk: part of the file written, then a RuntimeError
        Path(f).write_bytes(b"PK" + bytes(1000))
        raise RuntimeError("[enforce fail at inline_container.cc:672] . unexpected pos 3469824 vs 3469712")

    monkeypatch.setattr(torch, "save", disk_full)
    with pytest.raises(OSError, match=r"cannot write .*checkpoint.pt \(\d+ MiB left on its disk\) \[RuntimeError: "
                                      r".*unexpected pos.*\]; the file there is unchanged"):
        train(preset, tmp_path, steps=400, resume=True, checkpoint_every=1, progress=False)
    assert (tmp_path / "checkpoint.pt").read_bytes() == before and not (tmp_path / "checkpoint.pt.tmp").exists()
    with pytest.raises(OSError, match=r"cannot write .*new.pt .*; nothing was written$"):  # no file there before
        save_atomic({"a": 1}, tmp_path / "new.pt")
    assert not (tmp_path / "new.pt").exists() and not (tmp_path / "new.pt.tmp").exists()
    with pytest.raises(SystemExit) as stop:  # the command line: one line, no traceback
        main(["gridworld", "--steps", "800", "--out", str(tmp_path / "cli"), "--checkpoint-every", "1"])
    last = capsys.readouterr().err.splitlines()[-1]  # it failed on the checkpoint of the run's start
    assert stop.value.code == 1 and last.startswith("skill-train: error: cannot write ")
    assert last.endswith("training stopped at step 0 of 800: no checkpoint was written yet: run it again without "
                         "--resume")
    monkeypatch.undo()
    assert train(preset, tmp_path / "cli", steps=200, progress=False).steps == 200  # as the message says


def test_a_failed_final_export_says_that_resume_finishes_it(tmp_path, monkeypatch, capsys):
    """The checkpoint of the last step is written before skills.pt: a run whose export fails loses nothing."""
    def disk_full(skills, path):
        raise OSError(f"cannot write {path} (0 MiB left on its disk) [OSError: No space left]; nothing was written")

    monkeypatch.setattr(skills.train, "save_skills", disk_full)
    with pytest.raises(SystemExit) as stop:
        main(["gridworld", "--steps", "400", "--out", str(tmp_path)])
    assert stop.value.code == 1
    assert capsys.readouterr().err.splitlines()[-1].endswith(
        "nothing was written; training stopped at step 400 of 400: continue from its checkpoint at step 400 with --resume")
    monkeypatch.undo()
    main(["gridworld", "--steps", "400", "--out", str(tmp_path), "--resume"])  # no step trained again: only the export
    assert load_skills(tmp_path / "skills.pt").steps == 400


def test_a_run_too_short_to_learn_says_that_its_skills_are_untrained(tmp_path, capsys):
    main(["gridworld", "--steps", "400", "--out", str(tmp_path / "short")])  # learning starts at 2000 steps
    assert ("gridworld makes no gradient update in 400 steps (learning_starts 2000, updates_per_iteration 200): its "
            "skills.pt holds the untrained policy") in capsys.readouterr().err
    assert load_skills(tmp_path / "short" / "skills.pt").steps == 400  # written all the same: a smoke test is fine
    main(["gridworld", "--steps", "400", "--out", str(tmp_path / "none"), "--set", "diayn.updates_per_iteration=0"])
    assert "no gradient update" in capsys.readouterr().err
    train(_tiny(), tmp_path / "learns", steps=200, progress=False)  # learning starts after 100 steps
    assert "no gradient update" not in capsys.readouterr().err


def test_the_progress_bar_shows_the_iteration_it_counts(tmp_path, monkeypatch):
    shown = []
    real_update = skills.train.tqdm.update

    def update(bar, n=1):
        shown.append((bar.n + n, bar.postfix))
        return real_update(bar, n)

    monkeypatch.setattr(skills.train.tqdm, "update", update)
    train(_tiny(), tmp_path, steps=600, progress=True)
    rows = _rows(tmp_path / "metrics.csv")
    assert [steps for steps, _ in shown] == [int(r["steps"]) for r in rows]
    for (_, postfix), row in zip(shown, rows):  # episodes end from iteration 4 (40 steps, 10 per iteration each)
        assert f"ret={float(row['episode_return'] or 'nan'):.1f}" in postfix and f"acc={float(row['disc_accuracy']):.2f}" in postfix


def test_an_out_folder_that_is_a_file_is_named(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("not a folder")
    for out in (afile, afile / "sub"):
        with pytest.raises(FileExistsError, match=f"run folder {out}: {afile} is a file, not a folder; choose another --out"):
            train(_tiny(), out, steps=100, progress=False)


def test_skill_train_with_an_empty_out_is_refused_not_run_into_the_default_folder(tmp_path, monkeypatch, capsys):
    """``skill-train gridworld --out ""`` trained into runs/gridworld, as if no --out were given."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        skills.train.main(["gridworld", "--out", "", "--steps", "400"])
    assert exit_info.value.code == 2
    assert "skill-train: error: argument --out: must be a path, got an empty string" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_resuming_without_the_log_says_what_it_lacks(tmp_path, capsys):
    preset = _tiny()
    with pytest.raises(Interrupted):
        train(preset, tmp_path, steps=600, checkpoint_every=2, progress=False, callback=kill_at(4))
    (tmp_path / "metrics.csv").unlink()
    train(preset, tmp_path, steps=600, resume=True, checkpoint_every=2, progress=False)
    assert "metrics.csv holds 0 of the checkpoint's 4 iterations" in capsys.readouterr().err
    assert [int(r["iteration"]) for r in _rows(tmp_path / "metrics.csv")] == [5, 6]


@pytest.mark.parametrize("error, named", [(RuntimeError("DefaultCPUAllocator: can't allocate memory"), True),
                                          (TypeError("argument 'size': Overflow when unpacking long long"), True),
                                          (MemoryError("Unable to allocate 1.00 TiB"), True),
                                          (TypeError("mean_std() takes 1 positional argument"), False)])
def test_only_failed_allocations_become_a_sizes_message(tmp_path, monkeypatch, error, named):
    """set_up names the sizes when torch cannot allocate them; any other error (a bug in a user's
    prior, say) is raised as it is, not passed off as a size problem."""
    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(skills.train, "DIAYN", fail)
    expected = (ValueError, "cannot be allocated") if named else (type(error), "takes 1 positional")
    with pytest.raises(expected[0], match=expected[1]):
        set_up(get_preset("gridworld"), tmp_path / "run", 400)


def test_ctrl_c_while_setting_up_is_one_line_and_the_run_can_be_started_again(tmp_path, monkeypatch, capsys):
    def ctrl_c(*args, **kwargs):  # as while a big checkpoint loads
        raise KeyboardInterrupt

    monkeypatch.setattr(skills.train, "DIAYN", ctrl_c)
    with pytest.raises(SystemExit) as stop:
        main(["gridworld", "--steps", "400", "--out", str(tmp_path / "run")])
    assert stop.value.code == 130
    assert capsys.readouterr().err == ("skill-train: interrupted while setting up the run, before training started: "
                                       "run the command again\n")
    monkeypatch.undo()
    main(["gridworld", "--steps", "400", "--out", str(tmp_path / "run")])
    assert (tmp_path / "run" / "skills.pt").is_file()


def test_resume_next_to_a_metrics_file_that_is_not_text_names_the_file(tmp_path):
    (tmp_path / "metrics.csv").write_bytes(b"iteration\n\xff\xfe\n")
    with pytest.raises(CheckpointError, match=r"checkpoint.pt: no such file to resume from, but .*metrics.csv holds"):
        train(_tiny(), tmp_path, steps=100, seed=0, resume=True, progress=False)


def test_resuming_on_another_number_of_threads_says_that_the_numbers_will_differ(tmp_path, capsys):
    preset, threads = _tiny(), torch.get_num_threads()
    train(preset, tmp_path, steps=200, seed=0, progress=False)
    assert load_checked(tmp_path / "checkpoint.pt", TRAIN_FORMAT)["threads"] == threads
    train(preset, tmp_path, steps=300, seed=0, resume=True, progress=False)
    assert "torch threads" not in capsys.readouterr().err
    torch.set_num_threads(threads + 1)
    try:
        train(preset, tmp_path, steps=400, seed=0, resume=True, progress=False)
    finally:
        torch.set_num_threads(threads)
    assert (f"was written on {threads} torch thread{'s' * (threads > 1)} and the run resumes on {threads + 1}: "
            f"from here its numbers can differ") in capsys.readouterr().err
    torch.set_num_threads(threads + 1)
    try:  # a finished run only exports again: nothing to differ
        train(preset, tmp_path, steps=400, seed=0, resume=True, progress=False)
    finally:
        torch.set_num_threads(threads)
    assert "torch thread" not in capsys.readouterr().err


def test_each_metrics_row_is_on_disk_before_the_checkpoint_that_follows_it(tmp_path, monkeypatch):
    """A power cut cannot leave a checkpoint ahead of its log: the rows are flushed before each checkpoint's
    rename publishes it."""
    events, real_fsync, real_replace = [], os.fsync, os.replace

    def fsync(fd):
        events.append(os.path.basename(os.readlink(f"/proc/self/fd/{fd}")))
        real_fsync(fd)

    def replace(src, dst):
        events.append("-> " + os.path.basename(dst))
        real_replace(src, dst)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    train(_tiny(), tmp_path, steps=200, seed=0, checkpoint_every=1, progress=False)
    published = [e for e in events if e.startswith("-> ")]
    # the log's header; the checkpoints of the start, of the 2 iterations and of the end; the export
    assert published == ["-> metrics.csv"] + ["-> checkpoint.pt"] * 4 + ["-> skills.pt"]
    checkpoints = [i for i, e in enumerate(events) if e == "-> checkpoint.pt"]
    for previous, checkpoint in zip(checkpoints[:2], checkpoints[1:3]):  # each iteration: its row, then checkpoint
        assert "metrics.csv" in events[previous:checkpoint]


def test_a_run_whose_numbers_overflow_stops_at_its_first_nan_iteration_and_keeps_the_last_checkpoint(tmp_path, capsys):
    """``--set sac.lr=1e308`` trained to the end on NaN, then failed to export with a traceback."""
    preset = _tiny()
    preset = replace(preset, sac=replace(preset.sac, lr=1e30))
    with pytest.raises(skills.train.TrainingDiverged,
                       match=r"training diverged at iteration 1 \(step 100\): actor_loss, .*q_loss.* not finite.*"
                             r"checkpoint.pt holds step 0, before it; train again with other settings"):
        train(preset, tmp_path, steps=1000, progress=False)
    assert torch.isfinite(torch.cat([p.flatten() for p in load_checked(tmp_path / "checkpoint.pt", TRAIN_FORMAT)
                                     ["diayn"]["sac"].values() if p.is_floating_point()])).all()
    assert not (tmp_path / "skills.pt").exists()
    with pytest.raises(SystemExit) as exit_info:  # the command: one line, no traceback
        skills.train.main(["gridworld", "--steps", "800", "--out", str(tmp_path / "cli"), "--set", "sac.lr=1e30",
                           "--set", "diayn.learning_starts=400", "--set", "sac.hidden=(8,)"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 1 and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("skill-train: error: training diverged at iteration 1 (step 400)")


def test_a_run_whose_last_update_of_an_iteration_overflows_keeps_its_checkpoint_finite(tmp_path):
    """The metrics of an iteration are its losses before each update, so the last update can leave NaN weights
    behind finite metrics: the checkpoint is checked too, and the one before it is kept."""
    preset = _tiny()
    preset = replace(preset, diayn=replace(preset.diayn, updates_per_iteration=1))
    diayn, steps, export_every = skills.train.set_up(preset, tmp_path, 1000, 0, False, 1, None)

    def poison(metrics):  # the discriminator's next Adam step writes NaN into its weights
        if metrics["iteration"] == 1:
            for state in diayn.disc_optimizer.state.values():
                state["exp_avg"].fill_(float("nan"))

    with pytest.raises(skills.train.TrainingDiverged,
                       match=r"training diverged at step 200: diayn\.discriminator\..* holds NaN or infinite values; "
                             r".*checkpoint.pt holds step 100, before it"):
        skills.train.run(diayn, preset, tmp_path, steps, checkpoint_every=1, progress=False, callback=poison)
    saved = load_checked(tmp_path / "checkpoint.pt", TRAIN_FORMAT)
    assert saved["diayn"]["total_steps"] == 100 and skills.train._nonfinite(saved["diayn"], "diayn") is None
