"""Property-based tests (hypothesis) of the commands' argument handling.

Argument lists are drawn from a grammar of each command's real options, with values that are valid,
on a boundary (0, -1, huge, NaN, inf, empty, unicode) or paths that are folders, files, missing or
under a file, options given twice and several outputs naming one path. Each command runs in process
on a tiny workload in a fresh folder. The property: it succeeds (status 0, and every file it names
exists), or it is refused with status 2, a last stderr line ``PROG: error: ...``, no traceback, and
nothing written. skill-train is only given arguments it refuses before training starts.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from baselines import mindisp
from evaluation import bench_primitives, cli, random_paths, runner
from planner import bench as planner_bench
from skills import demo, plot, train
from skills.presets import PRESETS

CHEAP = settings(max_examples=60)  #: examples that may run a tiny benchmark or draw a figure
REFUSED = settings(max_examples=150)  #: examples refused before any work
HUGE = "1000000000000000"  #: 10**15: more than any address space holds, as rows of floats
SHIPPED_RUN = Path(__file__).parents[1] / "docs" / "runs" / "gridworld.csv"

#: paths relative to each example's fresh folder, which holds ``afile`` (a file) and ``adir`` (a folder)
PATHS = ["out.json", "out.csv", "new/deep/out.md", "afile", "afile/under", "adir", "", "é.txt", "x" * 300]
IMAGES = ["fig.png", "fig", "fig.xyz", "new/fig.png", "afile", "afile/fig.png", "adir", "", "é.png"]
INTEGERS = ["0", "1", "-1", "x", "1.5", "", HUGE, str(2**64)]
FLOATS = ["0", "0.1", "1", "-1", "2", "nan", "inf", "-inf", "", "x"]


def call(main: Callable[[list[str]], object], argv: list[str]) -> tuple[int, str, str]:
    """``main(argv)``'s exit status, stdout and stderr (a status of None, as ``sys.exit()`` gives, is 0)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exit_:
            code = exit_.code
    assert code is None or isinstance(code, int), f"{argv}: exit status {code!r}"
    return code or 0, out.getvalue(), err.getvalue()


@contextlib.contextmanager
def fresh_folder() -> Iterator[Path]:
    """A new current folder holding ``afile`` and ``adir``, removed afterwards."""
    before = os.getcwd()
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "afile").write_text("not a skill file, metrics file or path set\n")
        (root / "adir").mkdir()
        os.chdir(root)
        try:
            yield root
        finally:
            os.chdir(before)


def tree(root: Path) -> set[Path]:
    """Every path under ``root``."""
    return set(root.rglob("*"))


def check(prog: str, main: Callable[[list[str]], object], argv: list[str], root: Path) -> tuple[int, str, str]:
    """Run ``main(argv)`` in ``root``; assert it succeeded or was refused cleanly; its status, stdout and stderr."""
    before = tree(root)
    code, out, err = call(main, argv)
    assert "Traceback" not in err, f"{prog} {argv}:\n{err}"
    if code == 0:
        for written in re.findall(r"^wrote (.+?)(?::|$)", out, re.MULTILINE):
            assert Path(written).is_file(), f"{prog} {argv}: says it wrote {written}, which is missing"
        return code, out, err
    lines = err.strip().splitlines()
    assert code == 2 and lines and lines[-1].startswith(f"{prog}: error: "), f"{prog} {argv}: status {code}\n{err}"
    assert tree(root) == before, f"{prog} {argv}: refused, yet wrote {sorted(map(str, tree(root) - before))}"
    return code, out, err


def option(name: str, values: list[str]) -> st.SearchStrategy[list[str]]:
    """``[name, value]`` for a value drawn from ``values``."""
    return st.sampled_from(values).map(lambda value: [name, value])


def argv_of(*options: st.SearchStrategy[list[str]], most: int = 4) -> st.SearchStrategy[list[str]]:
    """Up to ``most`` of ``options`` (each may come twice: the last counts), in any order, flattened."""
    return st.lists(st.one_of(*options), max_size=most).map(lambda parts: [word for part in parts for word in part])


# --- plan-bench ---------------------------------------------------------------------------------

PLAN_BENCH_OPTIONS = [
    option("--min-dispersion", ["10", "10,10", "", ",", "7", "0", "-1", "ten", "x.npz", "adir", "afile", "٣"]),
    option("--skills", ["diayn", "", "nope", "adir", "afile", "gridworld"]),
    option("--mirrored-skills", ["diayn", "", "gridworld"]),
    st.just(["--lane-change"]),
    option("--episodes", ["1", "2", "0", "-1", "x", "1e3"]),
    option("--seed", ["0", "3", "-1", str(2**64)]),
    option("--workers", ["1", "0", "-1", "x"]),
    option("--budget", ["1", "5", "0", "-3", "x"]),
    option("--horizon", ["50", "10", "3", "0", "-1"]),
    option("--expand", ["all", "one", "x"]),
    option("--epsilon", FLOATS),
    option("--lattice", ["4,0.5,0.05,1", "", "1,2", "a,b,c,d", "0,0,0,0", "nan,1,1,1", "inf,1,1,1", ",,,", "1,1,1,1,"]),
    option("--json", PATHS), option("--csv", PATHS), option("--markdown", PATHS),
    option("--plots", ["plots", "afile", "afile/plots", "out.json", "x" * 300]),
]


@CHEAP
@given(argv=argv_of(*PLAN_BENCH_OPTIONS, most=6))
def test_plan_bench_runs_or_refuses_cleanly(argv):
    """Run with at most 2 episodes of 5 samples (unless the options override them), one process."""
    with fresh_folder() as root:
        code, _, _ = check("plan-bench", cli.main, ["--episodes", "1", "--budget", "5", "--quiet", *argv], root)
        if code == 0:  # the last of an option given twice counts
            outputs = {name: value for name, value in zip(argv, argv[1:]) if name in ("--json", "--csv", "--markdown")}
            assert all((root / value).is_file() for value in outputs.values()), argv


OUTPUT_PATHS = [*PATHS, "./out.json", "adir/../out.json", "plots/summary.png", "plots/r.json", "adir/r.csv"]


def test_plan_bench_writes_its_outputs_or_refuses_cleanly():
    """Only output options, on a run that succeeds: most examples above are refused before their outputs
    are looked at. At least a third of these examples must really run and write what they name."""
    wrote = []

    @settings(max_examples=30)
    @given(argv=argv_of(option("--json", OUTPUT_PATHS), option("--csv", OUTPUT_PATHS),
                        option("--markdown", OUTPUT_PATHS), option("--plots", ["plots", "adir", "afile", "out.json"])))
    def run(argv):
        with fresh_folder() as root:
            code, _, _ = check("plan-bench", cli.main,
                               ["--min-dispersion", "10", "--episodes", "1", "--budget", "5", "--quiet", *argv], root)
            if code == 0:
                outputs = {name: value for name, value in zip(argv, argv[1:])
                           if name in ("--json", "--csv", "--markdown")}
                assert all((root / value).is_file() for value in outputs.values()), argv
                wrote.append(bool(outputs) or "--plots" in argv)

    run()
    assert sum(wrote) >= 10, f"only {sum(wrote)} of the examples wrote an output"


@pytest.mark.parametrize("first, second", [("--json", "--csv"), ("--markdown", "--json"), ("--json", "--plots"),
                                           ("--plots", "--csv")])
def test_plan_bench_refuses_two_outputs_on_one_path(first, second):
    """Was: the second write replaced the first's file, or (``--plots``) a traceback after the whole run."""
    with fresh_folder() as root:
        argv = ["--min-dispersion", "10", "--episodes", "1", "--quiet", first, "out", second, "./out"]
        line = check("plan-bench", cli.main, argv, root)[2]
        assert "both name" in line and first in line and second in line


@pytest.mark.parametrize("output", ["--json", "--csv", "--markdown"])
@pytest.mark.parametrize("name", ["summary.png", "example_min-dispersion-10.png"])
def test_plan_bench_refuses_an_output_among_the_figures(output, name):
    """Was: the figure written after the run replaced the file (``--plots figs --json figs/summary.png``)."""
    with fresh_folder() as root:
        argv = ["--min-dispersion", "10", "--episodes", "1", "--quiet", "--plots", "figs", output, f"./figs/{name}"]
        line = check("plan-bench", cli.main, argv, root)[2]
        assert "is a figure --plots figs writes" in line and output in line


@pytest.mark.parametrize("second", ["{root}/out", "adir/../out", "link", "{root}/loop"])
def test_plan_bench_refuses_two_outputs_on_one_path_however_it_is_spelled(second):
    """The paths are compared resolved (``./out`` is ``out`` to pathlib already): an absolute path, a ``..`` or
    a symbolic link to the other output name it too; a symbolic link loop, which cannot be resolved, is
    compared as an absolute path."""
    with fresh_folder() as root:
        (root / "link").symlink_to(root / "out")
        (root / "loop").symlink_to(root / "loop")
        first = "loop" if second.endswith("loop") else "out"
        argv = ["--min-dispersion", "10", "--episodes", "1", "--quiet", "--json", first,
                "--csv", second.format(root=root)]
        line = check("plan-bench", cli.main, argv, root)[2]
        assert "--json and --csv both name" in line


@pytest.mark.parametrize("plots, output", [("figs", "{root}/figs/summary.png"),
                                           ("{root}/figs", "figs/example_min-dispersion-10.png"),
                                           ("figs", "adir/../figs/summary.png")])
def test_plan_bench_refuses_an_output_among_the_figures_however_it_is_spelled(plots, output):
    with fresh_folder() as root:
        argv = ["--min-dispersion", "10", "--episodes", "1", "--quiet", "--plots", plots.format(root=root),
                "--json", output.format(root=root)]
        line = check("plan-bench", cli.main, argv, root)[2]
        assert "is a figure --plots" in line and "--json" in line


@pytest.mark.parametrize("name", ["example_notes.json", "examples.png", "example.png", "summary.json"])
def test_plan_bench_writes_an_output_beside_the_figures_that_is_not_one(name):
    """Only the names save_figures writes (summary.png, example_*.png) are refused in the --plots folder."""
    with fresh_folder() as root:
        argv = ["--min-dispersion", "10", "--episodes", "1", "--budget", "5", "--quiet", "--plots", "figs",
                "--json", f"figs/{name}"]
        assert check("plan-bench", cli.main, argv, root)[0] == 0
        assert (root / "figs" / name).is_file() and (root / "figs" / "summary.png").is_file()


def test_a_pool_has_no_more_workers_than_chunks(monkeypatch):
    """``--workers 100000 --episodes 1`` forked 100000 processes (a fork-start pool starts all at once)."""
    sizes = []
    pool_type = runner.ProcessPoolExecutor

    def recording_pool(workers: int, **kwargs: object) -> object:
        sizes.append(workers)
        return pool_type(min(workers, 2), **kwargs)  # what was asked is recorded; a regression forks no more

    monkeypatch.setattr(runner, "ProcessPoolExecutor", recording_pool)
    with fresh_folder() as root:
        check("plan-bench", cli.main, ["--min-dispersion", "10", "--episodes", "2", "--budget", "5", "--quiet",
                                       "--workers", "100000"], root)
    assert sizes == [2]


# --- skill-train --------------------------------------------------------------------------------

SETS = ["diayn.beta=0.02", "diayn.beta=nan", "diayn.beta=", "diayn.beta=é", "diayn.beta=(", "diayn", "diayn.=1",
        ".beta=1", "foo.beta=1", "diayn.nope=1", "sac.hidden=()", "sac.hidden=(0,)", "sac.buffer_size=-1",
        "sac.buffer_size=1.5", "diayn.n_skills=1", "diayn.prior=nope", "env.nope=1", "env.start_lane=99", "x"]


@REFUSED
@given(preset=st.sampled_from([*PRESETS, "nope", ""]), steps=st.sampled_from(["0", "-1", "1", "401", "x", "1e3"]),
       argv=argv_of(option("--set", SETS), option("--seed", INTEGERS), option("--threads", ["1", "0", "-1", "x"]),
                    option("--checkpoint-every", INTEGERS), option("--export-every", INTEGERS),
                    option("--out", ["run", "afile", "afile/run", "adir", "", "x" * 300]), st.just(["--resume"])))
def test_skill_train_refuses_cleanly_before_training(preset, steps, argv):
    """Every drawn ``--steps`` is refused (no preset takes 1 step per iteration), whatever else is given."""
    with fresh_folder() as root:
        assert check("skill-train", train.main, [preset, *argv, "--steps", steps], root)[0] == 2


@pytest.mark.parametrize("argv, message", [
    (["--seed", str(2**64)], "seed must be below 2**64"),  # was torch's "Overflow when unpacking long long"
    (["--set", f"sac.buffer_size={HUGE}"], "cannot be allocated"),  # was a RuntimeError traceback
    (["--set", f"sac.hidden=({HUGE},)"], "cannot be allocated"),  # was a RuntimeError traceback
    (["--set", "sac.buffer_size=1e30"], "cannot be allocated"),  # was torch's message and C++ stack, many lines
])
def test_skill_train_refuses_what_torch_cannot_take_by_name(argv, message):
    with fresh_folder() as root:
        _, _, err = check("skill-train", train.main, ["gridworld", "--steps", "400", "--out", "run", *argv], root)
        assert message in err.strip().splitlines()[-1]


# --- skill-plot and skillplan-demo --------------------------------------------------------------

@CHEAP
@given(source=st.one_of(st.sampled_from(["gridworld", "nope", "", "adir", "afile"]).map(lambda name: [name]),
                        option("--curves", [str(SHIPPED_RUN), "", "adir", "afile", "missing.csv", "afile.csv"])),
       argv=argv_of(option("--out", IMAGES), option("--rollouts", ["0", "1", "-1", "x", HUGE]),
                    option("--seed", ["0", "-1", str(2**64)]), option("--curves", [str(SHIPPED_RUN), "adir"]))
       .map(lambda argv: argv if "--out" in argv else [*argv, "--out", "fig.png"]))
def test_skill_plot_draws_or_refuses_cleanly(source, argv):
    with fresh_folder() as root:
        check("skill-plot", plot.main, ["--rollouts", "1", *source, *argv], root)


@settings(max_examples=15)
@given(argv=argv_of(option("--out", IMAGES), option("--rollouts", ["1", "0", "-1", "x", HUGE]),
                    option("--seed", ["0", "-1", str(2**64)]), most=3)
       .map(lambda argv: argv if "--out" in argv else [*argv, "--out", "fig.png"]))
def test_demo_draws_or_refuses_cleanly(argv):
    with fresh_folder() as root:
        check("skillplan-demo", demo.main, ["--rollouts", "1", *argv], root)


def test_skill_plot_refuses_curves_named_by_an_empty_path_as_it_refuses_an_empty_checkpoint():
    """Was a TypeError traceback (``--curves ''`` taken for no ``--curves``), then the current folder's curves:
    an empty path is an empty shell variable more often than the current folder, which is ``.``."""
    with fresh_folder() as root:
        (root / "metrics.csv").write_text(SHIPPED_RUN.read_text())
        for argv in (["--curves", ""], [""]):
            code, _, err = check("skill-plot", plot.main, [*argv, "--out", "fig.png"], root)
            assert code == 2 and "must be a path, got an empty string" in err, err


@pytest.mark.parametrize("main, prog, argv, most", [
    (plot.main, "skill-plot", ["gridworld", "--out", "fig.png", "--rollouts"], 1000),
    (demo.main, "skillplan-demo", ["--out", "fig.png", "--rollouts"], 1000),
])
@pytest.mark.parametrize("rollouts", ["1001", HUGE, str(10**20)])
def test_too_many_rollouts_are_refused_by_name(main, prog, argv, most, rollouts):
    """Were numpy's MemoryError traceback (10**15) and its unnamed 'Maximum allowed dimension exceeded' (10**20)."""
    with fresh_folder() as root:
        line = check(prog, main, [*argv, rollouts], root)[2]
        assert "argument --rollouts: must be an integer in [" in line and f", {most}], got '{rollouts}'" in line


@pytest.mark.parametrize("main, prog, module, drawing", [
    (plot.main, "skill-plot", plot, "draw_repertoire"),
    (demo.main, "skillplan-demo", demo, "prior_rollout"),
])
def test_running_out_of_memory_while_drawing_names_rollouts_and_closes_the_figure(monkeypatch, main, prog, module,
                                                                                  drawing):
    import matplotlib.pyplot as plt

    def too_big(*args, **kwargs):
        raise MemoryError("Unable to allocate 1.00 TiB")

    monkeypatch.setattr(module, drawing, too_big)
    before = plt.get_fignums()
    with fresh_folder() as root:
        line = check(prog, main, ["gridworld"] * (main is plot.main) + ["--rollouts", "7", "--out", "fig.png"], root)[2]
    assert "--rollouts 7: not enough memory (Unable to allocate 1.00 TiB)" in line
    assert plt.get_fignums() == before  # the figure was open when the drawing failed


def test_curves_that_do_not_fit_in_memory_do_not_blame_rollouts(monkeypatch):
    """Was ``--rollouts 5: not enough memory``: an option the curves do not use."""
    def too_big(*args, **kwargs):
        raise MemoryError("Unable to allocate 1.00 TiB")

    monkeypatch.setattr(plot, "read_metrics", too_big)
    with fresh_folder() as root:
        line = check("skill-plot", plot.main, ["--curves", str(SHIPPED_RUN), "--out", "fig.png"], root)[2]
        assert f"--curves {SHIPPED_RUN}: not enough memory" in line and "--rollouts" not in line


@pytest.mark.parametrize("main, prog, argv", [
    (demo.main, "skillplan-demo", ["--rollouts", "1", "--out", "fig.png"]),
    (demo.main, "skillplan-demo", ["--rollouts", "1", "--out", "fig.xyz"]),
    (mindisp.main, "mindisp plot", ["plot", "--n", "10", "--out", "fig.png"]),
    (mindisp.main, "mindisp plot", ["plot", "--n", "10", "--out", "afile/fig.png"]),
    (plot.main, "skill-plot", ["gridworld", "--rollouts", "1", "--out", "fig.png"]),
    (plot.main, "skill-plot", ["gridworld", "--rollouts", "1", "--out", "fig.xyz"]),
])
def test_commands_close_their_figures(main, prog, argv):
    """Called as functions (tests, notebooks), skillplan-demo and a refused mindisp plot left theirs open."""
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    with fresh_folder() as root:
        check(prog, main, argv, root)
    assert plt.get_fignums() == before


# --- mindisp, mindisp-build ---------------------------------------------------------------------

BUILD_OPTIONS = [option("--n", ["1", "3", "1,3,3", "0", "", ",", "1,", "4406", "x", "1e1"]),
                 option("--seed", ["0", "5", "-1"]), st.just(["--force"])]
BUILD_OUTS = ["sets", "new/deep", "afile", "afile/sets", "adir", "", "x" * 300]


@REFUSED
@given(command=st.sampled_from([[], ["build"]]), argv=argv_of(*BUILD_OPTIONS), out=st.sampled_from(BUILD_OUTS))
def test_mindisp_build_writes_or_refuses_cleanly(command, argv, out):
    """Always with ``--out`` into the fresh folder: the default is the shipped sets' own."""
    main, prog = (mindisp.main, "mindisp build") if command else (mindisp.build_main, "mindisp-build")
    with fresh_folder() as root:
        check(prog, main, [*command, "--n", "3", *argv, "--out", out], root)


@CHEAP
@given(argv=st.one_of(
    st.tuples(st.just("show"), st.sampled_from(["10", "7", "0", "-1", "", "afile", "adir", "x.npz", "ten"])).map(list),
    st.tuples(st.just("plot"), option("--n", ["10", "7", "", "0"]), option("--out", IMAGES))
    .map(lambda parts: [parts[0], *parts[1], *parts[2]]),
    st.sampled_from([[], ["nope"], ["show"]])))
def test_mindisp_shows_plots_or_refuses_cleanly(argv):
    prog = f"mindisp {argv[0]}" if argv and argv[0] in ("show", "plot") else "mindisp"
    with fresh_folder() as root:
        check(prog, mindisp.main, argv, root)


# --- the speed benchmarks -----------------------------------------------------------------------

@CHEAP
@given(argv=argv_of(option("--primitives", ["1", "2,3", "", ",", "0", "x"]),
                    option("--controls", ["", ",", "afile", "adir", "x.npz", "é.npz"]),
                    option("--epsilon", FLOATS), option("--horizon", ["50", "3", "0"]), option("--seed", ["0", "-1"]),
                    option("--budget", ["5", "0"]), option("--scenarios", ["1", "0"]), option("--repeats", ["1", "-1"])))
def test_planner_bench_times_or_refuses_cleanly(argv):
    with fresh_folder() as root:
        check("skillplan-planner-bench", planner_bench.main,
              ["--scenarios", "1", "--repeats", "1", "--budget", "5", "--primitives", "2", *argv], root)


@CHEAP
@given(sets=st.lists(st.sampled_from(["min-dispersion:10", "lane-change:default", "skills:diayn", "min-dispersion:7",
                                      "skills:", ":10", "", "lattice:3", "skills:afile", "skills:gridworld"]),
                     min_size=1, max_size=2).map(",".join),
       argv=argv_of(option("--calls", ["1", "0"]), option("--repeats", ["1", "x"])))
def test_bench_primitives_times_or_refuses_cleanly(sets, argv):
    with fresh_folder() as root:
        check("skillplan-bench-primitives", bench_primitives.main,
              ["--calls", "1", "--repeats", "1", "--sets", sets, *argv], root)


@settings(max_examples=20)
@given(argv=argv_of(option("--n", ["10", "7", "0"]), option("--within-lanes", ["2", "0", "-1", "nan", "0.01"]),
                    option("--json", PATHS), option("--draws", ["1", "0"]), option("--workers", ["1", "0"]), most=3))
def test_random_paths_runs_or_refuses_cleanly(argv):
    with fresh_folder() as root:
        check("python -m evaluation.random_paths", random_paths.main, ["--episodes", "1", "--draws", "1", *argv], root)


@pytest.mark.parametrize("main, prog, argv", [
    (mindisp.build_main, "mindisp-build", ["--n", "3", "--out", "afile/sets"]),  # was NotADirectoryError
    (mindisp.build_main, "mindisp-build", ["--n", "3", "--out", "x" * 300]),  # was OSError: name too long
    (mindisp.main, "mindisp build", ["build", "--n", "3", "--out", "afile/sets"]),
    (random_paths.main, "python -m evaluation.random_paths", ["--json", "x" * 300]),  # was OSError: name too long
])
def test_outputs_that_cannot_be_made_are_refused_in_one_line(main, prog, argv):
    with fresh_folder() as root:
        assert check(prog, main, argv, root)[0] == 2
