"""skill-plot: what the repertoire and curve figures draw, and its errors."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

from skills.checkpoint import TRAIN_FORMAT, VERSION, load_skills, save_atomic
from skills.plot import draw_curves, draw_repertoire, main


def test_repertoire_draws_every_skill_with_its_rollouts(small_skill_file):
    _, path = small_skill_file("highway_prior")
    skills = load_skills(path)
    fig, ax = plt.subplots()
    draw_repertoire(skills, ax, n_rollouts=3)
    labelled = [line.get_label() for line in ax.lines if line.get_label().startswith("skill")]
    assert labelled == [f"skill {k}" for k in range(10)]
    paths = [line for line in ax.lines if len(line.get_xdata()) > 2]  # lane lines are 2-point lines
    assert len(paths) == 10 * (3 + 1)
    assert "DIAYN on speed,lane, prior lane_keeping (beta 0.05)" in ax.get_title()
    plt.close(fig)


def test_title_names_features_seen_relative_to_the_start(small_skill_file):
    _, path = small_skill_file("highway_prior", ("diayn.features=speed,y", "diayn.relative_features=y"))
    fig, ax = plt.subplots()
    draw_repertoire(load_skills(path), ax, n_rollouts=1)
    assert "DIAYN on speed,y (y relative to the start)" in ax.get_title()
    plt.close(fig)


def test_files_without_training_settings_still_draw():
    from skills.shipped import resolve_skill_file

    skills = load_skills(resolve_skill_file("diayn"))  # shipped before skill files recorded them
    assert skills.training is None
    fig, ax = plt.subplots()
    draw_repertoire(skills, ax, n_rollouts=1)
    assert "DIAYN on speed,lane, 150,000 steps" in ax.get_title()
    plt.close(fig)


def test_cli_writes_both_figures(small_skill_file, tmp_path):
    _, path = small_skill_file("gridworld")
    main([str(path), "--out", str(tmp_path / "rep.png"), "--rollouts", "1"])
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.csv").write_text("steps,episode_return,disc_accuracy\n1000,-3.0,0.12\n2000,,0.4\n")
    main(["--curves", str(tmp_path / "run"), "--out", str(tmp_path / "curves.png")])
    for name in ("rep.png", "curves.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, message", [
    (["--curves", "/nonexistent/run"], "no such metrics file"),
    (["/nonexistent/skills.pt"], "no skill file"),
])
def test_cli_errors_name_the_problem(args, message, tmp_path):
    with pytest.raises(SystemExit) as info:
        main([*args, "--out", str(tmp_path / "x.png")])
    assert message in str(info.value) and not (tmp_path / "x.png").exists()


def test_cli_refuses_a_negative_number_of_rollouts_naming_the_flag(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["diayn", "--rollouts", "-2", "--out", str(tmp_path / "x.png")])
    assert "argument --rollouts: must be an integer >= 0, got '-2'" in capsys.readouterr().err


def test_cli_creates_the_output_directory(small_skill_file, tmp_path):
    _, path = small_skill_file("gridworld")
    out = tmp_path / "new" / "dir" / "rep.png"
    main([str(path), "--out", str(out), "--rollouts", "0"])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_says_when_curves_are_given_a_file_not_a_run(small_skill_file, tmp_path):
    _, path = small_skill_file("gridworld")
    with pytest.raises(SystemExit) as info:
        main(["--curves", str(path), "--out", str(tmp_path / "x.png")])
    assert str(info.value) == f"skill-plot: error: {path} is a file, not a run directory or a .csv metrics file"


def test_cli_names_the_file_it_writes_with_its_extension(tmp_path, capsys):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.csv").write_text("steps,episode_return,disc_accuracy\n1000,-3.0,0.12\n")
    main(["--curves", str(tmp_path / "run"), "--out", str(tmp_path / "curves")])
    written = tmp_path / "curves.png"  # what matplotlib writes for a name without extension
    assert written.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not (tmp_path / "curves").exists()
    assert capsys.readouterr().out.strip() == f"wrote {written}"


@pytest.mark.parametrize("csv_text, words", [
    ("iteration,episode_return,disc_accuracy\n1,-3.0,0.12\n", ("no column 'steps'", "it has iteration")),
    ("steps,episode_return,disc_accuracy\n1000,-3.0,0.12\n2000,n/a,0.4\n",
     ("line 3", "column 'episode_return' holds 'n/a', not a number")),
    ("steps,episode_return,disc_accuracy\n", ("no iterations logged yet",)),
], ids=["no-steps-column", "not-a-number", "no-rows"])
def test_cli_names_the_metrics_file_and_its_problem(tmp_path, csv_text, words):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.csv").write_text(csv_text)
    with pytest.raises(SystemExit) as info:
        main(["--curves", str(tmp_path / "run"), "--out", str(tmp_path / "x.png")])
    message = str(info.value)
    assert message.startswith(f"skill-plot: error: {tmp_path / 'run' / 'metrics.csv'}")
    assert all(word in message for word in words), message
    assert not (tmp_path / "x.png").exists()


def test_chance_line_is_one_over_the_runs_skills(small_skill_file, tmp_path):
    """From the exported skills.pt, else the checkpoint's discriminator; none when the run has neither."""
    diayn, path = small_skill_file("gridworld", ("diayn.n_skills=6",))
    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.csv").write_text("steps,episode_return,disc_accuracy\n1000,-3.0,0.12\n2000,,0.4\n")

    def chance_lines():
        fig, axes = plt.subplots(1, 2)
        draw_curves(run, axes)
        plt.close(fig)
        return [(line.get_ydata()[0], line.get_label()) for line in axes[1].lines if line.get_label().startswith("chance")]

    assert chance_lines() == []  # not known: no line rather than a wrong one
    save_atomic({"format": TRAIN_FORMAT, "version": VERSION, "preset": "gridworld", "seed": 0,
                 "diayn": diayn.state_dict()}, run / "checkpoint.pt")  # what skill-train writes mid-run
    assert chance_lines() == [(pytest.approx(1 / 6), "chance (6 skills)")]
    (run / "checkpoint.pt").unlink()
    (run / "skills.pt").write_bytes(path.read_bytes())  # what skill-train exports at the end
    assert chance_lines() == [(pytest.approx(1 / 6), "chance (6 skills)")]
