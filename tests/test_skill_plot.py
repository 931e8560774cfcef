"""skill-plot: what the repertoire and curve figures draw, and its errors."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

from skills.checkpoint import TRAIN_FORMAT, VERSION, load_skills, save_atomic
from skills.plot import draw_curves, draw_repertoire, main, skill_colours


def curves(run):
    """``draw_curves(run)`` on a fresh figure: its (return, accuracy) axes."""
    fig, axes = plt.subplots(1, 2)
    draw_curves(run, axes)
    plt.close(fig)
    return axes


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
    open_before = plt.get_fignums()
    main([str(path), "--out", str(tmp_path / "rep.png"), "--rollouts", "1"])
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.csv").write_text("steps,episode_return,disc_accuracy\n1000,-3.0,0.12\n2000,,0.4\n")
    main(["--curves", str(tmp_path / "run"), "--out", str(tmp_path / "curves.png")])
    for name in ("rep.png", "curves.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plt.get_fignums() == open_before  # each call closes its figure


def cli_error(args, capsys) -> str:
    """The one error line of ``skill-plot ARGS``, which must exit with status 2."""
    with pytest.raises(SystemExit) as info:
        main(args)
    assert info.value.code == 2
    errors = [line for line in capsys.readouterr().err.splitlines() if "error:" in line]
    assert len(errors) == 1 and errors[0].startswith("skill-plot: error: "), errors
    return errors[0]


@pytest.mark.parametrize("args, message", [
    (["--curves", "/nonexistent/run"], "no such metrics file"),
    (["/nonexistent/skills.pt"], "no skill file"),
])
def test_cli_errors_name_the_problem(args, message, tmp_path, capsys):
    assert message in cli_error([*args, "--out", str(tmp_path / "x.png")], capsys)
    assert not (tmp_path / "x.png").exists()


def test_cli_refuses_an_output_that_is_a_folder_or_under_a_file(tmp_path, capsys):
    """--out DIR wrote DIR.png beside the folder; --out FILE/x.png said only "[Errno 17] File exists"."""
    (tmp_path / "figs").mkdir()
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.csv").write_text("steps,episode_return,disc_accuracy\n1000,-3.0,0.12\n")
    error = cli_error(["--curves", str(tmp_path / "run"), "--out", str(tmp_path / "figs")], capsys)
    assert f"{str(tmp_path / 'figs')!r} is a directory; give an image file path" in error
    assert not (tmp_path / "figs.png").exists()
    # an empty --out is refused as such (it read "error:  is a directory", then "'' is a directory")
    error = cli_error(["--curves", str(tmp_path / "run"), "--out", ""], capsys)
    assert "argument --out: must be a path, got an empty string (which would mean the current folder)" in error
    (tmp_path / "a_file").write_text("")
    error = cli_error(["--curves", str(tmp_path / "run"), "--out", str(tmp_path / "a_file" / "x.png")], capsys)
    assert f"{tmp_path / 'a_file'} is a file, not a folder" in error


@pytest.mark.parametrize("rollouts", ["-2", "1001"])
def test_cli_refuses_rollouts_outside_0_to_1000_naming_the_flag(tmp_path, capsys, rollouts):
    with pytest.raises(SystemExit):
        main(["diayn", "--rollouts", rollouts, "--out", str(tmp_path / "x.png")])
    assert f"argument --rollouts: must be an integer in [0, 1000], got '{rollouts}'" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_cli_creates_the_output_directory(small_skill_file, tmp_path):
    _, path = small_skill_file("gridworld")
    out = tmp_path / "new" / "dir" / "rep.png"
    main([str(path), "--out", str(out), "--rollouts", "0"])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_says_when_curves_are_given_a_file_not_a_run(small_skill_file, tmp_path, capsys):
    _, path = small_skill_file("gridworld")
    error = cli_error(["--curves", str(path), "--out", str(tmp_path / "x.png")], capsys)
    assert error == f"skill-plot: error: {path} is a file, not a run directory or a .csv metrics file"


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
    ("steps,episode_return,disc_accuracy\n1000,-3.0\n2000,-2.0,0.4\n",  # was drawn, its accuracy as NaN
     ("line 2: malformed metrics row", "not the header's 3 fields")),
    ("steps,episode_return,disc_accuracy\n1000,-3.0,0.1,7\n2000,-2.0,0.4\n", ("line 2: malformed metrics row",)),
    ("steps,episode_return,disc_accuracy\n1000,-3.0,0.1\ninf,-2.0,0.4\n",  # was "Axis limits cannot be NaN or Inf"
     ("line 3: column 'steps' holds 'inf', not a step count in [0, 1e+15]",)),
    ("steps,episode_return,disc_accuracy\n1e308,-2.0,0.4\n", ("line 2: column 'steps' holds '1e308'",)),
], ids=["no-steps-column", "not-a-number", "no-rows", "short-row", "long-row", "steps-inf", "steps-huge"])
def test_cli_names_the_metrics_file_and_its_problem(tmp_path, csv_text, words, capsys):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.csv").write_text(csv_text)
    message = cli_error(["--curves", str(tmp_path / "run"), "--out", str(tmp_path / "x.png")], capsys)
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
        return [(line.get_ydata()[0], line.get_label()) for line in curves(run)[1].lines
                if line.get_label().startswith("chance")]

    assert chance_lines() == []  # not known: no line rather than a wrong one
    save_atomic({"format": TRAIN_FORMAT, "version": VERSION, "preset": "gridworld", "seed": 0,
                 "diayn": diayn.state_dict()}, run / "checkpoint.pt")  # what skill-train writes mid-run
    assert chance_lines() == [(pytest.approx(1 / 6), "chance (6 skills)")]
    (run / "checkpoint.pt").unlink()
    (run / "skills.pt").write_bytes(path.read_bytes())  # what skill-train exports at the end
    assert chance_lines() == [(pytest.approx(1 / 6), "chance (6 skills)")]


def test_a_one_row_run_shows_its_point_and_says_why_accuracy_is_empty(tmp_path):
    """What ``skill-train gridworld --steps 400`` logs: one row, no accuracy before learning_starts."""
    (tmp_path / "metrics.csv").write_text("iteration,steps,episode_return,disc_accuracy\n1,400,1.4,\n")
    returns, accuracy = curves(tmp_path)
    assert returns.lines[0].get_marker() not in ("None", "", None)  # a lone point drawn as a line is invisible
    notes = [text.get_text() for text in accuracy.texts]
    assert notes == ["no discriminator accuracy yet (before learning_starts)"]
    for ax in (returns, accuracy):
        low, high = ax.get_xlim()
        assert low <= 0 and 400 < high < 1000, (ax.get_title(), low, high)


def test_a_row_being_written_is_left_out_of_a_live_runs_curves(tmp_path):
    """The last row of a run still training may be half written: it is not drawn, as the earlier ones are."""
    (tmp_path / "metrics.csv").write_text("steps,episode_return,disc_accuracy\n1000,-3.0,0.12\n2000,-2.0,0.4\n3000,-1")
    for ax in curves(tmp_path):
        assert list(ax.lines[0].get_xdata()) == [1000.0, 2000.0]


def test_a_metrics_file_named_in_capitals_is_read_as_a_csv(tmp_path):
    """``--curves run/M.CSV`` said it was 'a file, not a run directory or a .csv metrics file'."""
    (tmp_path / "M.CSV").write_text("steps,episode_return,disc_accuracy\n1000,-3.0,0.12\n")
    assert curves(tmp_path / "M.CSV")[0].get_title() == "M: return"


def test_a_long_run_draws_plain_lines(tmp_path):
    rows = "".join(f"{400 * i},{i},{i / 100}\n" for i in range(1, 101))
    (tmp_path / "metrics.csv").write_text("steps,episode_return,disc_accuracy\n" + rows)
    for ax in curves(tmp_path):
        assert ax.lines[0].get_marker() == "None" and not ax.texts  # as the committed figures


def test_curve_title_names_the_run_folder_when_given_as_dot_or_a_bare_csv(tmp_path, monkeypatch):
    run = tmp_path / "my_run"
    run.mkdir()
    (run / "metrics.csv").write_text("steps,episode_return,disc_accuracy\n1000,-3.0,0.12\n")
    monkeypatch.chdir(run)
    for given in (".", "metrics.csv"):
        assert curves(given)[0].get_title() == "my_run: return"


def test_curve_title_names_a_csv_of_another_name_after_itself(tmp_path):
    """``skill-plot --curves docs/runs/highway_prior.csv``: 'highway_prior', not the folder 'runs' holding it."""
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "highway_prior.csv").write_text("steps,episode_return,disc_accuracy\n1000,-3.0,0.12\n")
    assert curves(tmp_path / "runs" / "highway_prior.csv")[0].get_title() == "highway_prior: return"


@pytest.mark.parametrize("data", [b"\x00\x01\x02garbage\x00", b"hello world\n", b"", b"\x89PNG\r\n\x1a\n\x00"],
                         ids=["binary", "text", "empty", "png"])
def test_cli_says_a_file_that_is_no_metrics_csv_is_not_one(tmp_path, data, capsys):
    path = tmp_path / "metrics.csv"
    path.write_bytes(data)
    error = cli_error(["--curves", str(path), "--out", str(tmp_path / "x.png")], capsys)
    assert error.startswith(f"skill-plot: error: {path}: not a metrics CSV file"), error


def test_a_broken_skill_file_only_loses_the_chance_line(tmp_path, capsys):
    (tmp_path / "metrics.csv").write_text("steps,episode_return,disc_accuracy\n1000,-3.0,0.12\n2000,,0.4\n")
    (tmp_path / "skills.pt").write_bytes(b"not a torch file")
    main(["--curves", str(tmp_path), "--out", str(tmp_path / "curves.png")])
    assert (tmp_path / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(tmp_path / "skills.pt") in err and "without the chance line" in err, err


def test_more_than_20_skills_get_distinct_colours(small_skill_file):
    """tab10 up to 10 skills and tab20 up to 20 (the committed figures' colours), distinct beyond."""
    def colours(n_skills):
        _, path = small_skill_file("gridworld", (f"diayn.n_skills={n_skills}",))
        fig, ax = plt.subplots()
        draw_repertoire(load_skills(path), ax, n_rollouts=0)
        plt.close(fig)
        return [matplotlib.colors.to_rgba(line.get_color()) for line in ax.lines if line.get_label().startswith("skill")]

    assert colours(10) == [plt.get_cmap("tab10")(k) for k in range(10)]
    assert colours(20) == [plt.get_cmap("tab20")(k) for k in range(20)]
    assert len(set(colours(25))) == 25
    values = [max(rgb[:3]) for rgb in skill_colours(24)]  # HSV value: every other hue darker, so neighbours differ
    assert all(values[k] < values[k - 1] for k in range(1, 24, 2))
