"""``skill-train PRESET``: train a skill repertoire, resumably, and export its skill file.

    python -m skills.train highway_prior --out runs/highway_prior
    python -m skills.train highway_prior --out runs/highway_prior --resume   # after a kill
    python -m skills.train highway_prior --set diayn.beta=0.02 --out runs/beta002   # a variant
    python -m skills.train highway_prior --steps 900000 --export-every 150000   # skills at 150k, 300k, ...

The run directory ``DIR`` receives ``metrics.csv`` (one row per iteration),
``checkpoint.pt`` (the full training state, written atomically at the run's
start, every ``--checkpoint-every`` iterations and at the end, so that a run
killed at any point after its start has a checkpoint to resume) and, when
training finishes, ``skills.pt`` (the exported skill file, see ``skills.checkpoint``); with
``--export-every N`` also ``skills_<steps>.pt`` every N steps, the run's skills
at that length, for convergence studies (a resumed run keeps the cadence it was
started with unless given another). ``--resume``
continues from ``checkpoint.pt``: networks, optimisers, replay buffer, random
generators, the episodes in flight, step count and the CSV rows up to that
checkpoint come back, so only the steps since that checkpoint are lost and the
finished run is the one that was never interrupted (tested bit for bit). A
checkpoint that is incomplete, another run's (another seed, or other settings:
each differing field is named), of other shapes or holding NaN is
refused (``CheckpointError`` naming the file) before anything is written;
``--resume`` with no checkpoint starts afresh, unless ``DIR`` holds an
earlier run's metrics, which it refuses to overwrite. A folder that holds a
finished run's ``skills.pt`` (or exported ``skills_<steps>.pt``) but no
checkpoint is refused, with or without ``--resume``: its results are never
overwritten.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import textwrap
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import torch
from tqdm import tqdm

from planner.fields import file_in_the_way, is_bool, is_int, path_argument, path_option, thread_count
from skills.checkpoint import (
    RUN_CHECKPOINT, RUN_METRICS, RUN_SKILLS, TRAIN_FORMAT, VERSION, CheckpointError, SkillSet, load_checked,
    replace_durably, save_atomic, save_skills, skills_from_training,
)
from skills.diayn import DIAYN, TrainingDiverged
from skills.presets import PRESETS, Preset, canonical_name, get_preset

#: metrics.csv columns, in order (a metric missing from an iteration is left empty)
COLUMNS = (
    "iteration", "steps", "updates", "wall_s", "env_steps_per_s", "updates_per_s", "episodes", "episode_return",
    "episode_length", "disc_accuracy", "disc_loss", "reward", "reward_disc", "reward_prior", "beta", "temperature",
    "entropy", "q_loss", "q_mean", "actor_loss",
)


def _read_rows(path: Path, up_to_iteration: int) -> list[dict]:
    """The rows of metrics file ``path`` up to ``up_to_iteration`` (a resumed checkpoint's), read by
    ``complete_rows`` (a torn last row dropped, a malformed earlier one refused)."""
    if not path.is_file():
        return []
    try:
        with path.open(newline="") as f:
            reader = csv.DictReader(f)
            if "iteration" not in (reader.fieldnames or []):
                raise CheckpointError(f"{path}: not a metrics CSV file (no 'iteration' column in its header)")
            return [row for row in complete_rows(reader, path, whole_number="iteration")
                    if int(row["iteration"]) <= up_to_iteration]
    except (csv.Error, UnicodeDecodeError) as err:
        raise CheckpointError(f"{path}: not a metrics CSV file ({err})") from None


def complete_rows(reader: csv.DictReader, path: Path, whole_number: str | None = None) -> Iterator[dict[str, str]]:
    """The rows of metrics file ``path`` (read by ``reader``) that hold all the header's fields (and, if
    given, a whole number in column ``whole_number``), each as it is read.

    A last row cut short (a kill while it was written: the run's next row, or a live run's row being
    written now) is dropped; a malformed row before it is refused (``CheckpointError`` naming the file
    and line), for it is not one a run writes.
    """
    torn_line = None
    for row in reader:
        if torn_line is not None:
            wanted = f", or no whole number in {whole_number!r}" if whole_number else ""
            raise CheckpointError(f"{path}, line {torn_line}: malformed metrics row (not the header's "
                                  f"{len(reader.fieldnames or [])} fields{wanted})")
        if None not in row and None not in row.values() and (not whole_number or row[whole_number].isdigit()):
            yield row
        else:
            torn_line = reader.line_num


def _write_rows(path: Path, rows: list[dict], mode: str) -> None:
    """Append ``rows`` to ``path`` (mode "a"), or rewrite it with a header (mode "w"), atomically: a kill
    during a rewrite leaves the old file whole. Either way the rows are on disk before the checkpoint that
    follows them, so that a power cut cannot leave a checkpoint ahead of its log."""
    written = path.with_name(path.name + ".tmp") if mode == "w" else path
    with written.open(mode, newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        if mode == "w":
            writer.writeheader()
        writer.writerows(rows)
        if written == path:  # an append (a rewrite is flushed by replace_durably)
            f.flush()
            os.fsync(f.fileno())
    if written != path:
        replace_durably(written, path)


def _nonfinite(state: object, where: str) -> str | None:
    """Where in ``state`` (nested dicts and lists) a float tensor holds NaN or inf; None if nowhere."""
    if isinstance(state, torch.Tensor):
        return where if state.is_floating_point() and not bool(torch.isfinite(state).all()) else None
    if isinstance(state, dict):
        items: Iterable[tuple[object, object]] = state.items()
    elif isinstance(state, (list, tuple)):
        items = enumerate(state)
    else:
        return None
    for key, value in items:
        if found := _nonfinite(value, f"{where}.{key}"):
            return found
    return None


def _differences(saved: object, current: object, where: str = "") -> list[str]:
    """``"diayn.beta: 0.05 in the checkpoint, 5.0 now"`` for every leaf of nested dicts that differs."""
    if isinstance(saved, dict) and isinstance(current, dict):
        return [line for key in sorted(set(saved) | set(current), key=str)
                for line in _differences(saved.get(key), current.get(key), f"{where}.{key}" if where else str(key))]
    return [] if saved == current else [f"{where}: {saved!r} in the checkpoint, {current!r} now"]


def _resume(diayn: DIAYN, ckpt_path: Path, preset: Preset, seed: int) -> tuple[int, int | None, int | None]:
    """Load ``ckpt_path`` into ``diayn``; return the run's export cadence (0: none), its length and the torch
    threads it ran on (None: not saved).

    Runs before any training step or file write, so a broken checkpoint costs nothing: missing
    entries, another run's checkpoint, NaN or infinite tensors and shape mismatches raise a
    ``CheckpointError`` naming the file and the problem.
    """
    state = load_checked(ckpt_path, TRAIN_FORMAT)
    missing = [k for k in ("preset", "seed", "diayn") if k not in state]
    if not missing:
        if not isinstance(state["diayn"], dict):
            raise CheckpointError(f"{ckpt_path}: entry 'diayn' is a {type(state['diayn']).__name__}, not a dict")
        optional = ("episodes",)  # absent from checkpoints written before it was saved: episodes restart
        missing = [f"diayn.{k}" for k in diayn.state_dict() if k not in state["diayn"] and k not in optional]
    if missing:
        raise CheckpointError(f"{ckpt_path}: not a complete training checkpoint, missing {', '.join(missing)}")
    saved = state.get("settings")  # absent from checkpoints written before settings were saved: names decide
    if state["seed"] != seed or (saved is None and canonical_name(state["preset"]) != preset.name):
        raise CheckpointError(
            f"{ckpt_path}: belongs to preset {state['preset']!r} seed {state['seed']}, "
            f"not {preset.name!r} seed {seed}"
        )
    if saved is not None and (changed := _differences(saved, preset.settings())):
        raise CheckpointError(f"{ckpt_path}: trained with other settings than this run ({'; '.join(changed)}): "
                              f"resume with the run's own preset and --set overrides")
    if where := _nonfinite(state["diayn"], "diayn"):
        raise CheckpointError(f"{ckpt_path}: {where} holds NaN or infinite values")
    try:
        diayn.load_state_dict(state["diayn"])
    except (KeyError, IndexError, TypeError, ValueError, RuntimeError) as exc:  # torch reports shapes as RuntimeError
        problem = " ".join(str(exc).split())
        raise CheckpointError(f"{ckpt_path}: does not fit this run ({type(exc).__name__}: {problem})") from None
    steps = state.get("steps")  # all three absent from checkpoints written before they were saved
    if steps is not None and not (is_int(steps) and steps >= 1):
        raise CheckpointError(f"{ckpt_path}: entry 'steps' (the run's length) is {steps!r}, not a positive integer")
    threads = state.get("threads")
    return int(state.get("export_every", 0)), steps, int(threads) if is_int(threads) else None


def _exports(out: Path) -> list[str]:
    """The skill files (``skills.pt``, ``skills_<steps>.pt``) a run has exported into ``out``."""
    return sorted(p.name for p in out.glob("skills*.pt")) if out.is_dir() else []


def set_up(preset: Preset, out: str | os.PathLike, steps: int | None = None, seed: int = 0, resume: bool = False,
           checkpoint_every: int = 10, export_every: int | None = None) -> tuple[DIAYN, int, int]:
    """The DIAYN of a run into ``out``, fresh or resumed from ``out/checkpoint.pt``, its length and export cadence.

    ``steps=None`` means the resumed run's length (a run started with ``--steps 2000`` goes on to 2000,
    not to the preset's length), or the preset's for a fresh run; ``export_every=None`` means the
    resumed checkpoint's cadence, or 0 (no exports) for a fresh run.

    Everything that can refuse the run (arguments, the preset, the checkpoint, the state of
    ``out``) is checked before ``out`` is created or any file in it is written, so a failed
    start leaves nothing behind.
    """
    _check_arguments(preset, steps, seed, resume, checkpoint_every, export_every)
    resume = bool(resume)
    out = path_argument("out", out)
    _check_run_folder(out, resume)
    ckpt_path, csv_path = out / RUN_CHECKPOINT, out / RUN_METRICS
    try:
        diayn = DIAYN(preset.make_env(), preset.diayn, preset.sac, seed=seed)
    except (MemoryError, RuntimeError, TypeError) as err:
        if not (isinstance(err, MemoryError) or "allocate" in str(err) or "Overflow" in str(err)):
            raise  # not torch's failed allocation or a size beyond int64: a bug (say in a user's prior) to show
        sizes = (f"sac.buffer_size {preset.sac.buffer_size}, sac.hidden {preset.sac.hidden}, diayn.disc_hidden "
                 f"{preset.diayn.disc_hidden}, diayn.n_skills {preset.diayn.n_skills}")
        raise ValueError(f"{preset.name}: its replay buffer and networks cannot be allocated ({sizes}): "
                         f"{str(err).splitlines()[0]}") from None
    if resume and ckpt_path.exists():
        saved_export_every, saved_steps, threads = _resume(diayn, ckpt_path, preset, seed)
        export_every = saved_export_every if export_every is None else export_every
        if steps is None:
            steps = _check_steps(preset.steps if saved_steps is None else saved_steps, preset)
        if diayn.total_steps > steps:
            raise ValueError(f"{ckpt_path} is already at {diayn.total_steps} steps, more than --steps {steps}: "
                             f"pass --steps {diayn.total_steps} or more to continue it")
        if diayn.total_steps == steps:  # a finished run: say why it trains no further
            print(f"skill-train: {ckpt_path} is already at its {steps} steps: exporting its skills again "
                  f"(pass a larger --steps to train on)", file=sys.stderr)
        elif threads is not None and threads != torch.get_num_threads():  # the products' sums split otherwise
            print(f"skill-train: note: {ckpt_path} was written on {threads} torch thread{'s' * (threads > 1)} and "
                  f"the run resumes on {torch.get_num_threads()}: from here its numbers can differ from the "
                  f"uninterrupted run's (skill-train --threads {threads}, or torch.set_num_threads({threads}), "
                  f"matches it)", file=sys.stderr)
        rows = _read_rows(csv_path, diayn.iteration)
        if len(rows) < diayn.iteration:  # the log was deleted or cut: say so, as the rewrite below keeps only these
            print(f"skill-train: {csv_path} holds {len(rows)} of the checkpoint's {diayn.iteration} iterations; "
                  f"the run goes on, and its log lacks the rest", file=sys.stderr)
    else:
        if resume:
            print(f"skill-train: no checkpoint in {out}, starting a fresh run", file=sys.stderr)
        rows = []
        steps = _check_steps(preset.steps, preset) if steps is None else steps
    export_every = export_every or 0
    per_iteration = preset.diayn.steps_per_iteration
    if export_every < 0 or export_every % per_iteration or export_every > steps:
        raise ValueError(f"export_every must be 0 (off) or a positive multiple of {per_iteration} (the steps per "
                         f"iteration of {preset.name}) up to the run's {steps} steps, got {export_every}")
    cfg = preset.diayn
    if steps < cfg.learning_starts or not cfg.updates_per_iteration:  # a smoke test, or a mistake: say which it gives
        print(f"skill-train: note: {preset.name} makes no gradient update in {steps} steps (learning_starts "
              f"{cfg.learning_starts}, updates_per_iteration {cfg.updates_per_iteration}): its skills.pt holds "
              f"the untrained policy", file=sys.stderr)
    out.mkdir(parents=True, exist_ok=True)
    _write_rows(csv_path, rows, "w")
    return diayn, steps, export_every


def _check_arguments(preset: Preset, steps: int | None, seed: int, resume: bool, checkpoint_every: int,
                     export_every: int | None) -> None:
    """Refuse ``set_up``'s arguments of the wrong type or range (``export_every``'s range needs the run's length)."""
    if steps is not None:  # now; a resumed run's own length is checked once read
        _check_steps(steps, preset)
    for name, value in (("seed", seed), ("checkpoint_every", checkpoint_every),
                        ("export_every", 0 if export_every is None else export_every)):
        if not is_int(value):  # 1.5 would fail deep in numpy (a seed) or checkpoint at odd iterations (a cadence)
            raise ValueError(f"{name} must be an integer, got {value!r}")
    if not is_bool(resume):  # the string "no" is truthy: it would resume
        raise ValueError(f"resume must be True or False, got {resume!r}")
    for name, value, least in (("seed", seed, 0), ("checkpoint_every", checkpoint_every, 1)):
        if value < least:  # each by its own name: 'seed -1' blamed checkpoint_every too
            raise ValueError(f"{name} must be >= {least}, got {value}")


def _check_run_folder(out: Path, resume: bool) -> None:
    """Refuse a run folder whose contents this run would overwrite or could not resume from."""
    blocking = file_in_the_way(out)
    if blocking is not None:
        raise FileExistsError(f"run folder {out}: {blocking} is a file, not a folder; choose another --out")
    ckpt_path, csv_path = out / RUN_CHECKPOINT, out / RUN_METRICS
    if ckpt_path.exists() and not resume:
        raise FileExistsError(f"{ckpt_path} exists: pass --resume to continue that run, or choose another --out "
                              f"(or delete {out} to start it again)")
    exported = _exports(out)
    if not ckpt_path.exists() and exported:  # a run's exports, its checkpoint deleted (or an older version's run)
        raise (CheckpointError if resume else FileExistsError)(
            f"{out} holds an earlier run's {exported[0]} and no checkpoint.pt{' to resume from' if resume else ''}: "
            f"choose another --out, or delete it")
    if resume and not ckpt_path.exists() and csv_path.is_file() and len(csv_path.read_bytes().splitlines()) > 1:
        raise CheckpointError(f"{ckpt_path}: no such file to resume from, but {csv_path} holds an earlier run's "
                              f"metrics; run without --resume to overwrite them, or choose another --out")


def _check_steps(steps: object, preset: Preset) -> int:
    """``steps`` unless it is not a positive multiple of ``preset``'s steps per iteration (a run stops only at the
    end of an iteration): then a ``ValueError``."""
    if not is_int(steps):  # 1.5 would end the run at an odd iteration
        raise ValueError(f"steps must be an integer, got {steps!r}")
    per_iteration = preset.diayn.steps_per_iteration
    if steps < 1 or steps % per_iteration:
        raise ValueError(f"steps must be a positive multiple of {per_iteration} (the steps per iteration of "
                         f"{preset.name}), got {steps}")
    return steps


def _how_to_go_on(saved_steps: int | None) -> str:
    """What an interrupted run can do next, given the step of its last checkpoint (None: none)."""
    if saved_steps is not None:
        return f"continue from its checkpoint at step {saved_steps} with --resume"
    return "no checkpoint was written yet: run it again without --resume"


def run(
    diayn: DIAYN, preset: Preset, out: str | os.PathLike, steps: int, seed: int = 0, checkpoint_every: int = 10,
    progress: bool = True, callback: Callable[[dict], None] | None = None, export_every: int = 0,
) -> SkillSet:
    """Train a ``set_up`` run until ``steps`` environment steps, checkpointing into ``out``; export its skills.

    With ``export_every`` the skills are also exported as ``skills_<steps>.pt`` whenever the
    step count reaches a multiple of it (exporting reads the policy and draws no random numbers,
    so it does not change the run).
    """
    out = Path(out)
    ckpt_path, csv_path = out / RUN_CHECKPOINT, out / RUN_METRICS

    def save_checkpoint() -> None:
        state = diayn.state_dict()
        if where := _nonfinite(state, "diayn"):  # finite metrics, yet the last update of the iteration overflowed
            raise TrainingDiverged(f"step {diayn.total_steps}: {where} holds NaN or infinite values")
        save_atomic({"format": TRAIN_FORMAT, "version": VERSION, "preset": preset.name, "seed": seed,
                     "settings": preset.settings(), "steps": steps, "export_every": export_every,
                     "threads": torch.get_num_threads(), "diayn": state},
                    ckpt_path)

    bar = tqdm(total=steps, initial=min(diayn.total_steps, steps), unit="step", disable=not progress,
               desc=preset.name, dynamic_ncols=True)
    saved_steps = diayn.total_steps if ckpt_path.is_file() else None  # where a --resume would continue from
    try:
        if saved_steps is None:  # a fresh run checkpoints its start: killed anywhere after this, it resumes
            save_checkpoint()
            saved_steps = diayn.total_steps
        while diayn.total_steps < steps:
            before = diayn.total_steps
            metrics = diayn.iterate()
            _write_rows(csv_path, [metrics], "a")
            # Export before checkpointing: a run killed between the two resumes before this step and exports it again.
            if export_every and diayn.total_steps % export_every == 0:
                save_skills(skills_from_training(diayn, preset, seed), out / f"skills_{diayn.total_steps}.pt")
            if diayn.iteration % checkpoint_every == 0:
                save_checkpoint()
                saved_steps = diayn.total_steps
            bar.set_postfix(acc=f"{metrics.get('disc_accuracy', float('nan')):.2f}",
                            ret=f"{metrics.get('episode_return', float('nan')):.1f}",
                            upd_s=f"{metrics['updates_per_s']:.0f}", refresh=False)  # drawn by the update below
            bar.update(min(diayn.total_steps, steps) - min(before, steps))
            if callback is not None:
                callback(metrics)
        save_checkpoint()
        saved_steps = diayn.total_steps
        skills = skills_from_training(diayn, preset, seed)
        save_skills(skills, out / RUN_SKILLS)
    except KeyboardInterrupt:  # Ctrl-C: say what is kept and how to go on
        raise KeyboardInterrupt(f"training interrupted after step {diayn.total_steps} of {steps}; "
                                f"{_how_to_go_on(saved_steps)} (checkpoints every {checkpoint_every} "
                                f"iterations, {ckpt_path})") from None
    except OSError as err:  # a full disk or a folder made read-only: what was saved is kept, say how to go on
        raise OSError(f"{err}; training stopped at step {diayn.total_steps} of {steps}: "
                      f"{_how_to_go_on(saved_steps)}") from None
    except TrainingDiverged as err:  # resuming would diverge again: the settings must change
        raise TrainingDiverged(f"training diverged at {err}; {ckpt_path} holds step {saved_steps}, before it; "
                               "train again with other settings") from None
    finally:
        bar.close()  # before any message, which then gets a line of its own
    return skills


def train(
    preset: Preset | str, out: str | os.PathLike, steps: int | None = None, seed: int = 0, resume: bool = False,
    checkpoint_every: int = 10, progress: bool = True, callback: Callable[[dict], None] | None = None,
    export_every: int | None = None,
) -> SkillSet:
    """Train ``preset`` (a ``Preset``, or a preset's name as ``skill-train`` takes it) for ``steps``
    environment steps into ``out`` (default: a resumed run's length, else the preset's).

    ``callback(metrics)`` runs after each iteration's CSV row and checkpoint (tests use it
    to interrupt a run). Returns the exported ``SkillSet``.
    """
    if isinstance(preset, str):
        preset = get_preset(preset)
    elif not isinstance(preset, Preset):
        raise TypeError(f"preset must be a skills.presets.Preset or a preset name ({', '.join(PRESETS)}), "
                        f"got {type(preset).__name__}")
    diayn, steps, export_every = set_up(preset, out, steps, seed, resume, checkpoint_every, export_every)
    return run(diayn, preset, out, steps, seed, checkpoint_every, progress, callback, export_every)


def _presets_help() -> str:
    """``skill-train --help``'s list of presets: each one's length and what it reproduces."""
    lines = ["presets:"]
    for name in sorted(PRESETS):
        preset = PRESETS[name]
        lines.append(f"  {name} ({preset.steps:,} steps)")
        lines += textwrap.wrap(preset.note, width=78, initial_indent=" " * 4, subsequent_indent=" " * 4)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """The ``skill-train`` command: train a preset (with ``--set`` overrides) into a run folder."""
    parser = argparse.ArgumentParser(prog="skill-train", description=__doc__.splitlines()[0],
                                     epilog=_presets_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("preset", choices=sorted(PRESETS), metavar="PRESET",
                        help="training run to reproduce (listed below)")
    parser.add_argument("--steps", type=int, default=None,
                        help="environment steps, a multiple of the preset's steps per iteration "
                             "(default: a resumed run's, else the preset's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=path_option, default=None,
                        help="run directory (default: runs/NAME, NAME the preset and its --set overrides, "
                             "e.g. runs/highway_prior+diayn.beta=0.02)")
    parser.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.pt")
    parser.add_argument("--checkpoint-every", type=int, default=10, help="iterations between checkpoints")
    parser.add_argument("--export-every", type=int, default=None, metavar="STEPS",
                        help="also export DIR/skills_<steps>.pt every STEPS environment steps, a multiple of the "
                             "preset's steps per iteration (default: off, or a resumed run's)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                        help="override a preset field, e.g. diayn.beta=0.02 or env.start_lane=random (repeatable)")
    parser.add_argument("--threads", type=thread_count, default=None, help="torch CPU threads (default: torch's)")
    args = parser.parse_args(argv)
    if args.threads is not None:  # the run's other settings are checked by set_up, below
        torch.set_num_threads(args.threads)
    try:
        base = get_preset(args.preset)
        preset = base.with_overrides(args.overrides)
        out = args.out or os.path.join("runs", preset.name)
        if args.resume and args.out is None and not Path(out, RUN_CHECKPOINT).exists():
            former = [os.path.join("runs", name) for name in base.former_names(args.overrides)]
            found = [folder for folder in former if Path(folder, RUN_CHECKPOINT).exists()]
            if found:
                print(f"skill-train: resuming {found[0]} (a run named as earlier versions named it)", file=sys.stderr)
                out = found[0]
        diayn, steps, export_every = set_up(preset, out, args.steps, args.seed, args.resume, args.checkpoint_every,
                                            args.export_every)
    except (ValueError, TypeError, OSError) as err:  # CheckpointError is a ValueError
        parser.error(str(err))
    except KeyboardInterrupt:  # say, loading a big checkpoint: set_up writes only once it has finished
        print("skill-train: interrupted while setting up the run, before training started: run the command again",
              file=sys.stderr)
        sys.exit(130)
    try:
        skills = run(diayn, preset, out, steps, args.seed, args.checkpoint_every, export_every=export_every)
    except KeyboardInterrupt as interrupt:
        print(f"skill-train: {interrupt}", file=sys.stderr)
        sys.exit(130)  # the shell's status for a run ended by Ctrl-C
    except (OSError, TrainingDiverged) as err:  # a full disk or a folder made read-only during the run; NaN
        print(f"skill-train: error: {err}", file=sys.stderr)
        sys.exit(1)
    print(f"wrote {os.path.join(out, RUN_SKILLS)}: {skills}")


if __name__ == "__main__":
    main()
