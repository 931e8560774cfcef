"""``plan-bench``: the lane-change benchmark of paper 6.3, printed as Tables 1-2.

    plan-bench --skills diayn_prior.pt --episodes 1000
    plan-bench --skills diayn --skills diayn_prior --min-dispersion 10,50,100 --workers 2 --json out.json

With no primitive option it runs the shipped Table 1 skill sets (``diayn``,
``diayn_prior``) and the 10-skill prior set beyond the paper (``diayn_prior_tied``)
against min-dispersion n = 10.
"""

from __future__ import annotations

import os

# Planning multiplies tiny matrices; a multi-threaded BLAS only spin-waits on them (set before numpy loads).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import csv
import json
import sys
from collections.abc import Callable
from pathlib import Path

from evaluation.primitive_sets import PrimitiveSpec, parse_min_dispersion
from evaluation.runner import BenchmarkResult, check_run_settings, run_benchmark
from evaluation.tables import format_tables
from planner.fields import file_in_the_way, path_option, print_lines
from planner.search import EXPANSIONS, PlanConfig

DEFAULT_SKILLS = ("diayn", "diayn_prior", "diayn_prior_tied")


def cell_sizes(text: str) -> tuple[float, ...]:
    """An ``argparse`` type: ``"4,0.5,0.05,1"`` -> ``(4.0, 0.5, 0.05, 1.0)`` (``PlanConfig`` checks them)."""
    try:
        return tuple(float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated numbers, got {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="plan-bench", description=__doc__.splitlines()[0])
    parser.add_argument("--skills", action="append", default=[], metavar="PATH_OR_NAME",
                        help="skill checkpoint file or shipped name (repeatable)")
    parser.add_argument("--mirrored-skills", action="append", default=[], metavar="PATH_OR_NAME",
                        help="a skill set plus the mirror image of each skill, 2 x n primitives (repeatable)")
    parser.add_argument("--min-dispersion", action="append", metavar="N_OR_FILE[,...]",
                        help="min-dispersion set sizes, e.g. 10,50,100, or .npz files (python -m baselines.mindisp "
                             "build --out DIR); repeatable")
    parser.add_argument("--lane-change", action="store_true",
                        help="add the closed-loop lane-change set (baselines.lane_change: pure pursuit toward the lane "
                             "0, 1 or 2 over, at two accelerations; 10 primitives)")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0, help="run seed; episode i uses a seed derived from (seed, i)")
    parser.add_argument("--workers", type=int, default=1, help="processes (results do not depend on it)")
    parser.add_argument("--budget", type=int, default=PlanConfig.budget, help="search budget in samples")
    parser.add_argument("--horizon", type=int, default=PlanConfig.horizon, help="search horizon in 0.2 s steps")
    parser.add_argument("--expand", choices=EXPANSIONS, default=PlanConfig.expand,
                        help="simulate all untried primitives of a node at once, or one random one per iteration")
    parser.add_argument("--epsilon", type=float, default=PlanConfig.epsilon,
                        help="chance of expanding a uniformly random node instead of the best one")
    parser.add_argument("--lattice", type=cell_sizes, default=(), metavar="X,Y,HEADING,SPEED",
                        help="drop children in a state cell already reached at the same time step (cell sizes "
                             "in m, m, rad, m/s, e.g. 4,0.5,0.05,1); default: no lattice")
    parser.add_argument("--json", type=path_option, metavar="PATH", help="write the results as JSON")
    parser.add_argument("--csv", type=path_option, metavar="PATH", help="write one row per episode and primitive set")
    parser.add_argument("--markdown", type=path_option, metavar="PATH", help="write the tables as markdown")
    parser.add_argument("--plots", type=path_option, metavar="DIR", help="write figures (success/samples bars, example plan)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    return parser


def primitive_specs(args: argparse.Namespace) -> list[PrimitiveSpec]:
    """The primitive sets named on the command line, or the default comparison."""
    specs = [PrimitiveSpec("skills", s) for s in args.skills]
    specs += [PrimitiveSpec("skills", s, mirrored=True) for s in args.mirrored_skills]
    for text in args.min_dispersion or ():  # given empty, it is refused rather than running the default comparison
        specs += parse_min_dispersion(text)
    if args.lane_change:
        specs.append(PrimitiveSpec("lane-change", "default"))
    if not specs:  # the shipped files by path, so that a local file or folder named diayn cannot stand in
        from skills.shipped import SHIPPED_DIR

        specs = [PrimitiveSpec("min-dispersion", "10")] + [PrimitiveSpec("skills", str(SHIPPED_DIR / f"{s}.pt"))
                                                           for s in DEFAULT_SKILLS]
    return specs


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse output paths that cannot be written: now, not after a long run. Folders the check has to
    create are removed again, so a run that fails before writing leaves nothing behind. Two options naming one
    path are refused: the later write would replace the earlier's file, or fail on it after the run."""
    given = (("--json", args.json), ("--csv", args.csv), ("--markdown", args.markdown), ("--plots", args.plots))
    outputs = {option: path for option, path in given if path is not None}
    named: dict[Path, str] = {}
    for option, path in outputs.items():
        other = named.setdefault(_resolved(path), option)
        if other != option:
            raise ValueError(f"{other} and {option} both name {path}; give each output its own path")
    if args.plots is not None:  # nor a file among the figures: save_figures would replace it after the run
        from evaluation.figures import is_figure_file

        plots = _resolved(args.plots)
        for option, path in outputs.items():
            if option != "--plots" and is_figure_file(path.name) and _resolved(path).parent == plots:
                raise ValueError(f"{option} {path} is a figure --plots {args.plots} writes; "
                                 f"give each output its own path")
    for option, path in outputs.items():
        if option != "--plots":
            check_output_file(option, path)
    if args.plots is not None:
        if args.plots.exists() and not args.plots.is_dir():
            raise ValueError(f"--plots {args.plots} is a file; give a directory")
        _remove_folders(_make_folder("--plots", args.plots))


def _resolved(path: Path) -> Path:
    """``path`` resolved; as given (absolute) where it cannot be, a symbolic link loop say, which Python 3.11's
    ``resolve`` raises as ``RuntimeError``: the checks that follow refuse it by option."""
    try:
        return path.resolve()
    except (OSError, RuntimeError):
        return path.absolute()


def check_output_file(option: str, path: Path) -> None:
    """Refuse file ``path`` of command-line ``option`` (``ValueError``) unless it can be written, leaving it
    and its folders as they were (a missing folder is created when the file is written)."""
    try:
        is_folder = path.is_dir()
    except OSError as error:  # e.g. a name too long: an OSError, which python -m evaluation.random_paths let through
        raise ValueError(unwritable(option, path, error)) from None
    if is_folder:
        raise ValueError(f"{option} {path} is a directory; give a file path")
    created = _make_folder(option, path.parent)
    try:
        try:
            target = path.resolve()  # where a symbolic link points: the file that will be written
        except (OSError, RuntimeError) as error:  # a symbolic link loop: RuntimeError in Python 3.11
            raise ValueError(unwritable(option, path, error)) from None
        existed = target.exists()
        try:  # open it for appending, as writing it will, without changing what it holds
            target.open("a").close()
        except OSError as error:
            raise ValueError(unwritable(option, path, error)) from None
        if not existed:
            target.unlink()
    finally:
        _remove_folders(created)


def unwritable(option: str, path: Path, error: Exception) -> str:
    """Why ``path`` of command-line ``option`` cannot be written, in the words of ``error``: one message
    whether the check before the run finds it or the write after it (a full disk)."""
    return f"{option} {path} cannot be written: {getattr(error, 'strerror', None) or error}"


def _make_folder(option: str, folder: Path) -> list[Path]:
    """Create ``folder`` (and the folders above it); return those it created, deepest first."""
    blocking = file_in_the_way(folder)
    if blocking is not None:
        raise ValueError(f"{option}: cannot create folder {folder}: {blocking} is a file, not a folder")
    created = [p for p in (folder, *folder.parents) if not p.exists()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:  # e.g. no permission
        _remove_folders(created)
        raise ValueError(f"{option}: cannot create folder {folder}: {error.strerror or error}") from None
    return created


def _remove_folders(folders: list[Path]) -> None:
    """Remove the (empty) folders ``_make_folder`` created, deepest first."""
    for folder in folders:
        if folder.is_dir():
            folder.rmdir()


def write_output(option: str, path: Path, write: Callable[[Path], object]) -> str | None:
    """``write(path)``, the output of command-line ``option``, once its folder (checked before the run) is
    created; None, or why it could not be written (``unwritable``), so that a full disk costs neither a
    traceback nor the outputs and results still to come."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write(path)
    except OSError as error:
        return unwritable(option, path, error)
    return None


def report_unwritten(prog: str, errors: list[str]) -> int:
    """Print each of ``errors``, the outputs that could not be written, as one ``prog: error:`` line on
    stderr; return the exit status: 1 if there are any (the run itself was fine), else 0."""
    for error in errors:
        print(f"{prog}: error: {error}", file=sys.stderr)
    return 1 if errors else 0


def _write_csv(path: Path, result: BenchmarkResult) -> None:
    """One row per episode and primitive set."""
    with path.open("w", newline="") as f:
        rows = [{"primitive_set": name, **r} for name, records in result.episodes.items() for r in records]
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def write_outputs(result: BenchmarkResult, tables: str, args: argparse.Namespace,
                  specs: list[PrimitiveSpec], config: PlanConfig) -> tuple[list[Path], list[str]]:
    """Write the ``--json``, ``--markdown``, ``--csv`` and ``--plots`` outputs, each whether or not the others
    could be; return the figures written and why each output that could not be written was not."""
    figures: list[Path] = []
    outputs: list[tuple[str, Path | None, Callable[[Path], object]]] = [
        ("--json", args.json, lambda path: path.write_text(json.dumps(result.to_json(), indent=2) + "\n")),
        ("--markdown", args.markdown, lambda path: path.write_text(tables + "\n")),
        ("--csv", args.csv, lambda path: _write_csv(path, result)),
    ]
    if args.plots is not None:  # matplotlib is imported only for figures
        from evaluation.figures import save_figures

        outputs.append(("--plots", args.plots,
                        lambda folder: figures.extend(save_figures(result, folder, specs, config))))
    errors = [write_output(option, path, write) for option, path, write in outputs if path is not None]
    return figures, [error for error in errors if error is not None]


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        check_run_settings(args.episodes, args.seed, args.workers)
        config = PlanConfig(budget=args.budget, horizon=args.horizon, epsilon=args.epsilon, expand=args.expand,
                            lattice=args.lattice)
        specs = primitive_specs(args)
        check_outputs(args)
        result = run_benchmark(specs, args.episodes, args.seed, config, args.workers, progress=not args.quiet)
    except (ValueError, OSError) as err:
        print(f"plan-bench: error: {err}", file=sys.stderr)
        return 2
    tables = format_tables(result.results, result.config, result.comparisons)
    figures, errors = write_outputs(result, tables, args, specs, config)  # first: a closed stdout cannot lose them
    print_lines([tables, *(f"wrote {path}" for path in figures)])  # `plan-bench | head`: no traceback
    return report_unwritten("plan-bench", errors)


if __name__ == "__main__":
    sys.exit(main())
