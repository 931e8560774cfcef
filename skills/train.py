"""``skill-train PRESET``: train a skill repertoire, resumably, and export its skill file.

    python -m skills.train highway_prior --out runs/highway_prior
    python -m skills.train highway_prior --out runs/highway_prior --resume   # after a kill
    python -m skills.train highway_prior --set diayn.beta=0.02 --out runs/beta002   # a variant

The run directory ``DIR`` receives ``metrics.csv`` (one row per iteration),
``checkpoint.pt`` (the full training state, rewritten atomically every
``--checkpoint-every`` iterations and at the end) and, when training finishes,
``skills.pt`` (the exported skill file, see ``skills.checkpoint``). ``--resume``
continues from ``checkpoint.pt``: networks, optimisers, replay buffer, random
generators, step count and the CSV rows up to that checkpoint come back; only
the steps since that checkpoint are lost, and the episodes that were in flight
restart.
"""

from __future__ import annotations

import argparse
import csv
import os
from pathlib import Path
from typing import Callable

import torch
from tqdm import tqdm

from skills.checkpoint import TRAIN_FORMAT, VERSION, CheckpointError, SkillSet, load_checked, save_atomic, save_skills, skills_from_training
from skills.diayn import DIAYN
from skills.presets import PRESETS, Preset, get_preset

#: metrics.csv columns, in order (a metric missing from an iteration is left empty)
COLUMNS = (
    "iteration", "steps", "updates", "wall_s", "env_steps_per_s", "updates_per_s", "episodes", "episode_return",
    "episode_length", "disc_accuracy", "disc_loss", "reward", "reward_disc", "reward_prior", "beta", "temperature",
    "entropy", "q_loss", "q_mean", "actor_loss",
)


def _read_rows(path: Path, up_to_iteration: int) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return [row for row in csv.DictReader(f) if int(row["iteration"]) <= up_to_iteration]


def _write_rows(path: Path, rows: list[dict], mode: str) -> None:
    with path.open(mode, newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        if mode == "w":
            writer.writeheader()
        writer.writerows(rows)


def train(
    preset: Preset, out: str | os.PathLike, steps: int | None = None, seed: int = 0, resume: bool = False,
    checkpoint_every: int = 10, progress: bool = True, callback: Callable[[dict], None] | None = None,
) -> SkillSet:
    """Train ``preset`` for ``steps`` environment steps (default: the preset's) into ``out``.

    ``callback(metrics)`` runs after each iteration's CSV row and checkpoint (tests use it
    to interrupt a run). Returns the exported ``SkillSet``.
    """
    steps = preset.steps if steps is None else steps
    if steps < 1 or checkpoint_every < 1:
        raise ValueError(f"steps and checkpoint_every must be >= 1, got {steps}, {checkpoint_every}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path, csv_path = out / "checkpoint.pt", out / "metrics.csv"
    diayn = DIAYN(preset.make_env(), preset.diayn, preset.sac, seed=seed)

    if ckpt_path.exists() and not resume:
        raise FileExistsError(f"{ckpt_path} exists: pass --resume to continue that run, or choose another --out")
    if resume and ckpt_path.exists():
        state = load_checked(ckpt_path, TRAIN_FORMAT)
        if state["preset"] != preset.name or state["seed"] != seed:
            raise CheckpointError(
                f"{ckpt_path}: belongs to preset {state['preset']!r} seed {state['seed']}, "
                f"not {preset.name!r} seed {seed}"
            )
        diayn.load_state_dict(state["diayn"])
        _write_rows(csv_path, _read_rows(csv_path, diayn.iteration), "w")
    else:
        _write_rows(csv_path, [], "w")

    def save_checkpoint() -> None:
        save_atomic({"format": TRAIN_FORMAT, "version": VERSION, "preset": preset.name, "seed": seed,
                     "diayn": diayn.state_dict()}, ckpt_path)

    bar = tqdm(total=steps, initial=min(diayn.total_steps, steps), unit="step", disable=not progress,
               desc=preset.name, dynamic_ncols=True)
    while diayn.total_steps < steps:
        before = diayn.total_steps
        metrics = diayn.iterate()
        _write_rows(csv_path, [metrics], "a")
        if diayn.iteration % checkpoint_every == 0:
            save_checkpoint()
        bar.update(min(diayn.total_steps, steps) - min(before, steps))
        bar.set_postfix(acc=f"{metrics.get('disc_accuracy', float('nan')):.2f}",
                        ret=f"{metrics.get('episode_return', float('nan')):.1f}",
                        upd_s=f"{metrics['updates_per_s']:.0f}", refresh=False)
        if callback is not None:
            callback(metrics)
    bar.close()
    save_checkpoint()
    skills = skills_from_training(diayn, preset, seed)
    save_skills(skills, out / "skills.pt")
    return skills


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("preset", choices=sorted(PRESETS), help="training run to reproduce")
    parser.add_argument("--steps", type=int, default=None, help="environment steps (default: the preset's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="run directory (default: runs/PRESET)")
    parser.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.pt")
    parser.add_argument("--checkpoint-every", type=int, default=10, help="iterations between checkpoints")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                        help="override a preset field, e.g. diayn.beta=0.02 or env.start_lane=random (repeatable)")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    preset = get_preset(args.preset).with_overrides(args.overrides)
    out = args.out or os.path.join("runs", preset.name)
    skills = train(preset, out, steps=args.steps, seed=args.seed, resume=args.resume,
                   checkpoint_every=args.checkpoint_every)
    print(f"wrote {os.path.join(out, 'skills.pt')}: {skills}")


if __name__ == "__main__":
    main()
