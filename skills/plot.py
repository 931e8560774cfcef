"""``skill-plot``: draw a skill repertoire (paper Figures 1-8) or a run's curves (Figures 10-13).

    python -m skills.plot runs/highway_prior/skills.pt --out repertoire.png
    python -m skills.plot --curves runs/highway_prior --out curves.png

A repertoire shows every skill in its own colour: several stochastic rollouts
(thin) and the deterministic one (thick), on the highway with its lane lines or
in the gridworld box. Curves show the episode return of the pseudo-reward and
the discriminator accuracy against environment steps, from ``metrics.csv``, with
the chance level ``1 / n_skills`` of the run (from its ``skills.pt`` or
``checkpoint.pt``; left out when the run directory holds neither, and with a
warning when that file is unreadable). A short run's points are marked, and a
panel with nothing logged yet says so.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.colors import hsv_to_rgb
import numpy as np

from planner.fields import int_between, non_negative_int, path_option
from planner.plot import draw_lane_lines, save_figure
from planner.road import ROAD
from skills.checkpoint import (
    RUN_CHECKPOINT, RUN_METRICS, RUN_SKILLS, TRAIN_FORMAT, CheckpointError, SkillSet, load_checked, load_skills,
)
from skills.gridworld import GridworldConfig
from skills.shipped import resolve_skill_file
from skills.train import COLUMNS as METRICS_COLUMNS, complete_rows


def skill_colours(n_skills: int) -> list[tuple[float, ...]]:
    """One distinct colour per skill: tab10 up to 10 skills, tab20 up to 20, else evenly spaced hues
    (every other one darker, so that neighbours stand apart)."""
    if n_skills <= 20:
        palette = plt.get_cmap("tab10" if n_skills <= 10 else "tab20")
        return [palette(k) for k in range(n_skills)]
    k = np.arange(n_skills)
    hsv = np.column_stack([k / n_skills, np.full(n_skills, 0.8), np.where(k % 2, 0.6, 0.9)])
    return [tuple(rgb) for rgb in hsv_to_rgb(hsv)]


def draw_repertoire(skills: SkillSet, ax: plt.Axes, n_rollouts: int = 5, seed: int = 0) -> None:
    """Draw ``n_rollouts`` stochastic rollouts and the deterministic rollout of every skill."""
    noisy, noisy_len = skills.rollout(n_rollouts, deterministic=False, seed=seed)
    mean, mean_len = skills.rollout(1, deterministic=True, seed=seed)
    for k, colour in enumerate(skill_colours(skills.n_skills)):
        for r in range(n_rollouts):
            path = noisy[k, r, : noisy_len[k, r] + 1]
            ax.plot(path[:, 0], path[:, 1], color=colour, lw=0.7, alpha=0.5)
        path = mean[k, 0, : mean_len[k, 0] + 1]
        ax.plot(path[:, 0], path[:, 1], color=colour, lw=2.2, label=f"skill {k}")
    if skills.env_id.startswith("skillplan/Highway"):
        draw_lane_lines(ax)
        ax.set(xlabel="x [m]", ylabel="y [m]", ylim=(-2, ROAD.width + 2))
    else:
        h = GridworldConfig(**skills.env_kwargs).half_size
        ax.add_patch(plt.Rectangle((-h, -h), 2 * h, 2 * h, fill=False, color="k", lw=1.5))
        ax.set(xlim=(-1.05 * h, 1.05 * h), ylim=(-1.05 * h, 1.05 * h), aspect="equal", xlabel="x", ylabel="y")
    prior = f", prior {skills.prior} (beta {skills.beta:g})" if skills.prior else ""
    relative = skills.relative_features
    features = skills.features + (f" ({relative} relative to the start)" if relative else "")
    ax.set_title(f"{skills.preset}: DIAYN on {features}{prior}, {skills.steps:,} steps", fontsize=10)
    ax.legend(fontsize=7, ncol=2, loc="best")


#: metrics.csv columns the curves need
CURVE_COLUMNS = ("steps", "episode_return", "disc_accuracy")
#: the largest step count a metrics row may hold: the curves' x axis (1e308 or inf could not be drawn)
MAX_LOGGED_STEPS = 1e15
#: series with at most this many points are drawn with markers (a lone point on a line is invisible)
MARKERS_UP_TO = 20


def metrics_path(run: str | Path) -> Path:
    """``RUN_DIR/metrics.csv``, or ``run`` itself when it names a CSV file."""
    return Path(run) if Path(run).suffix.lower() == ".csv" else Path(run) / RUN_METRICS


def read_metrics(run: str | Path, required: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """A run's metrics CSV (``RUN_DIR/metrics.csv``, or the CSV file itself) as float columns (empty cells NaN,
    but for ``steps``, which skill-train always writes).

    ``ValueError`` names the file and its problem: not a metrics CSV (no skill-train column in its
    first line), no rows, a ``required`` column it lacks, a row of too few or too many cells before
    the last (a last one cut short is a row being written, and left out), the cell that is not a number,
    or a ``steps`` cell that is no step count.
    """
    path = metrics_path(run)
    if path != Path(run) and Path(run).is_file():
        raise NotADirectoryError(f"{run} is a file, not a run directory or a .csv metrics file")
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such metrics file")
    try:
        with path.open(newline="") as f:
            reader = csv.DictReader(f)
            names = list(reader.fieldnames or [])
            if not set(names) & set(METRICS_COLUMNS):
                problem = "no skill-train column in its first line" if names else "an empty file"
                raise ValueError(f"{path}: not a metrics CSV file ({problem})")
            columns: dict[str, list[float]] = {name: [] for name in names}
            for row in complete_rows(reader, path):  # a live run's row being written now is left out
                for name in names:
                    cell = row[name]
                    try:
                        value = float(cell) if cell else np.nan
                    except ValueError:
                        raise ValueError(f"{path}, line {reader.line_num}: column {name!r} holds {cell!r}, "
                                         f"not a number") from None
                    if name == "steps" and not 0 <= value <= MAX_LOGGED_STEPS:  # the x axis: inf cannot be drawn
                        raise ValueError(f"{path}, line {reader.line_num}: column 'steps' holds {cell!r}, not a step "
                                         f"count in [0, {MAX_LOGGED_STEPS:.0e}]")
                    columns[name].append(value)
    except (csv.Error, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not a metrics CSV file ({err})") from None
    if not any(columns.values()):
        raise ValueError(f"{path}: no iterations logged yet")
    missing = [name for name in required if name not in columns]
    if missing:
        raise ValueError(f"{path}: no column {', '.join(map(repr, missing))} (it has {', '.join(names)})")
    return {name: np.array(values) for name, values in columns.items()}


def run_n_skills(run_dir: str | Path) -> int | None:
    """How many skills a run trains; None if ``run_dir`` holds neither ``skills.pt`` nor ``checkpoint.pt``.

    From the exported skill file, else from the checkpoint's discriminator (one output per
    skill), so that a run still training gets its chance line too.
    """
    run_dir = Path(run_dir)
    skills_file, checkpoint = run_dir / RUN_SKILLS, run_dir / RUN_CHECKPOINT
    if skills_file.is_file():
        return load_skills(skills_file).n_skills
    if not checkpoint.is_file():
        return None
    state = load_checked(checkpoint, TRAIN_FORMAT)
    try:
        return int(list(state["diayn"]["discriminator"].values())[-1].shape[0])
    except (KeyError, TypeError, AttributeError, IndexError):
        raise CheckpointError(f"{checkpoint}: no discriminator to count the skills from") from None


def draw_series(ax: plt.Axes, steps: np.ndarray, values: np.ndarray, empty_note: str) -> None:
    """``values`` against ``steps``, marked when short; ``empty_note`` instead when none is a number.

    A panel with fewer than two logged points (where autoscaling would zoom on one step)
    spans 0 to just past the last step.
    """
    drawn = np.isfinite(steps) & np.isfinite(values)
    if drawn.any():
        ax.plot(steps, values, marker="o" if drawn.sum() <= MARKERS_UP_TO else None, ms=4)
    else:
        ax.text(0.5, 0.5, empty_note, transform=ax.transAxes, ha="center", va="center", color="grey")
    last = np.nanmax(steps, initial=0)
    if drawn.sum() < 2 and last > 0:
        ax.set_xlim(0, 1.1 * last)


def draw_curves(run: str | Path, axes: tuple[plt.Axes, plt.Axes]) -> None:
    """Episode return and discriminator accuracy against steps, with the run's chance accuracy if it is known.

    An unreadable ``skills.pt`` or ``checkpoint.pt`` only loses the chance line, with a warning on stderr.
    """
    m = read_metrics(run, CURVE_COLUMNS)
    path = metrics_path(run).resolve()
    run_dir = path.parent
    # a run folder's metrics.csv is named after its folder; a CSV of another name (docs/runs/PRESET.csv) after itself
    name = run_dir.name if path.name == RUN_METRICS else path.stem
    steps = m["steps"]
    draw_series(axes[0], steps, m["episode_return"], "no episode finished yet")
    axes[0].set(xlabel="environment steps", ylabel="episode return (pseudo-reward)", title=f"{name}: return")
    draw_series(axes[1], steps, m["disc_accuracy"], "no discriminator accuracy yet (before learning_starts)")
    axes[1].set(xlabel="environment steps", ylabel="discriminator accuracy", ylim=(0, 1), title="discriminator accuracy")
    try:
        n_skills = run_n_skills(run_dir)
    except CheckpointError as err:
        print(f"skill-plot: warning: curves drawn without the chance line: {err}", file=sys.stderr)
        n_skills = None
    if n_skills is not None:
        axes[1].axhline(1.0 / n_skills, color="grey", ls=":", label=f"chance ({n_skills} skills)")
        axes[1].legend(fontsize=8)


#: most stochastic rollouts per skill (skill-plot) or per prior (skillplan-demo): more lines do not draw a readable figure
MAX_ROLLOUTS = 1000


def write_figure(parser: argparse.ArgumentParser, draw: Callable[[], plt.Figure], out: str, culprit: str) -> None:
    """Draw a command's figure with ``draw()``, save it to ``out`` and say where.

    Bad input or a failed write (``ValueError``, ``OSError``) is one line and status 2, as
    for bad arguments (no usage); so is a ``MemoryError``, which numpy's message leaves
    unnamed, blamed on ``culprit`` (the option that sized the work). Every figure opened
    meanwhile is closed: called as a function (tests, notebooks), figures would pile up.
    """
    opened_before = set(plt.get_fignums())
    try:
        fig = draw()
        fig.tight_layout()
        written = save_figure(fig, out)
    except (ValueError, OSError) as err:
        parser.exit(2, f"{parser.prog}: error: {err}\n")
    except MemoryError as err:
        parser.exit(2, f"{parser.prog}: error: {culprit}: not enough memory ({err})\n")
    finally:
        for number in set(plt.get_fignums()) - opened_before:
            plt.close(number)
    print(f"wrote {written}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="skill-plot", description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", nargs="?", help="skill file (.pt) to draw")
    parser.add_argument("--curves", type=path_option, metavar="RUN_DIR",
                        help="draw the return and accuracy curves of a run (its directory or metrics CSV) instead")
    parser.add_argument("--out", type=path_option, required=True, help="image file to write (.png added when it has no extension)")
    parser.add_argument("--rollouts", type=int_between(0, MAX_ROLLOUTS), default=5,
                        help="stochastic rollouts per skill, besides the deterministic one")
    parser.add_argument("--seed", type=non_negative_int, default=0)
    args = parser.parse_args(argv)
    if (args.checkpoint is None) == (args.curves is None):
        parser.error("give either a CHECKPOINT or --curves RUN_DIR")

    def draw() -> plt.Figure:
        if args.curves is not None:
            fig, axes = plt.subplots(1, 2, figsize=(11, 4))
            draw_curves(args.curves, axes)
        else:
            skills = load_skills(resolve_skill_file(args.checkpoint))
            highway = skills.env_id.startswith("skillplan/Highway")
            fig, ax = plt.subplots(figsize=(12, 4.5) if highway else (6.5, 6.5))
            draw_repertoire(skills, ax, args.rollouts, args.seed)
        return fig

    # --curves draws no rollouts
    write_figure(parser, draw, args.out, f"--curves {args.curves}" if args.curves is not None
                 else f"--rollouts {args.rollouts}")


if __name__ == "__main__":
    main()
