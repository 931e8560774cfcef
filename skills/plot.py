"""``skill-plot``: draw a skill repertoire (paper Figures 1-8) or a run's curves (Figures 10-13).

    python -m skills.plot runs/highway_prior/skills.pt --out repertoire.png
    python -m skills.plot --curves runs/highway_prior --out curves.png

A repertoire shows every skill in its own colour: several stochastic rollouts
(thin) and the deterministic one (thick), on the highway with its lane lines or
in the gridworld box. Curves show the episode return of the pseudo-reward and
the discriminator accuracy against environment steps, from ``metrics.csv``.
"""

from __future__ import annotations

import argparse
import sys
import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from planner.road import ROAD
from skills.checkpoint import SkillSet, load_skills
from skills.shipped import resolve_skill_file


def draw_repertoire(skills: SkillSet, ax: plt.Axes, n_rollouts: int = 5, seed: int = 0) -> None:
    """Draw ``n_rollouts`` stochastic rollouts and the deterministic rollout of every skill."""
    noisy, noisy_len = skills.rollout(n_rollouts, deterministic=False, seed=seed)
    mean, mean_len = skills.rollout(1, deterministic=True, seed=seed)
    colours = plt.get_cmap("tab10" if skills.n_skills <= 10 else "tab20")
    for k in range(skills.n_skills):
        colour = colours(k % colours.N)
        for r in range(n_rollouts):
            path = noisy[k, r, : noisy_len[k, r] + 1]
            ax.plot(path[:, 0], path[:, 1], color=colour, lw=0.7, alpha=0.5)
        path = mean[k, 0, : mean_len[k, 0] + 1]
        ax.plot(path[:, 0], path[:, 1], color=colour, lw=2.2, label=f"skill {k}")
    if skills.env_id.startswith("skillplan/Highway"):
        for line in range(ROAD.n_lanes + 1):
            edge = line in (0, ROAD.n_lanes)
            ax.axhline(line * ROAD.lane_width, color="k", lw=1.5 if edge else 0.6, ls="-" if edge else "--")
        ax.set(xlabel="x [m]", ylabel="y [m]", ylim=(-2, ROAD.width + 2))
    else:
        h = skills.env_kwargs.get("half_size", 10.0)
        ax.add_patch(plt.Rectangle((-h, -h), 2 * h, 2 * h, fill=False, color="k", lw=1.5))
        ax.set(xlim=(-1.05 * h, 1.05 * h), ylim=(-1.05 * h, 1.05 * h), aspect="equal", xlabel="x", ylabel="y")
    prior = f", prior {skills.prior} (beta {skills.beta:g})" if skills.prior else ""
    relative = skills.relative_features
    features = skills.features + (f" ({relative} relative to the start)" if relative else "")
    ax.set_title(f"{skills.preset}: DIAYN on {features}{prior}, {skills.steps:,} steps", fontsize=10)
    ax.legend(fontsize=7, ncol=2, loc="best")


def read_metrics(run: str | Path) -> dict[str, np.ndarray]:
    """A run's metrics CSV (``RUN_DIR/metrics.csv``, or the CSV file itself) as float columns (empty cells NaN)."""
    path = Path(run) if Path(run).suffix == ".csv" else Path(run) / "metrics.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such metrics file")
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path}: no iterations logged yet")
    return {k: np.array([float(r[k]) if r[k] else np.nan for r in rows]) for k in rows[0]}


def draw_curves(run_dir: str | Path, axes: tuple[plt.Axes, plt.Axes]) -> None:
    m = read_metrics(run_dir)
    steps = m["steps"]
    axes[0].plot(steps, m["episode_return"])
    axes[0].set(xlabel="environment steps", ylabel="episode return (pseudo-reward)", title=f"{Path(run_dir).name}: return")
    axes[1].plot(steps, m["disc_accuracy"])
    axes[1].axhline(1.0 / 10, color="grey", ls=":", label="chance (10 skills)")
    axes[1].set(xlabel="environment steps", ylabel="discriminator accuracy", ylim=(0, 1), title="discriminator accuracy")
    axes[1].legend(fontsize=8)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", nargs="?", help="skill file (.pt) to draw")
    parser.add_argument("--curves", metavar="RUN_DIR",
                        help="draw the return and accuracy curves of a run (its directory or metrics CSV) instead")
    parser.add_argument("--out", required=True, help="PNG file to write")
    parser.add_argument("--rollouts", type=int, default=5, help="stochastic rollouts per skill")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if (args.checkpoint is None) == (args.curves is None):
        parser.error("give either a CHECKPOINT or --curves RUN_DIR")
    try:
        if args.curves:
            fig, axes = plt.subplots(1, 2, figsize=(11, 4))
            draw_curves(args.curves, axes)
        else:
            skills = load_skills(resolve_skill_file(args.checkpoint))
            highway = skills.env_id.startswith("skillplan/Highway")
            fig, ax = plt.subplots(figsize=(12, 4.5) if highway else (6.5, 6.5))
            draw_repertoire(skills, ax, args.rollouts, args.seed)
    except (ValueError, FileNotFoundError) as err:
        sys.exit(f"skill-plot: error: {err}")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
