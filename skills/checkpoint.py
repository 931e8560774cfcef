"""Skill files and training checkpoints: safe to open, clear when wrong.

Two kinds of file, both written atomically (a temporary file, then
``os.replace``) and both read with ``torch.load(weights_only=True)``, which
refuses any pickled object that is not a tensor or a plain Python value, so
opening a file never runs code from it:

* a **skill file** (``skills.pt``, format ``skillplan-skills``): the policy
  weights and the metadata needed to run them (REFERENCE section 9).
  ``load_skills(path)`` returns a ``SkillSet`` that acts with numpy and rolls
  out batches in its environment.
* a **training checkpoint** (format ``skillplan-train``): the whole DIAYN state,
  for ``skill-train --resume``.

Anything wrong with a file - missing, truncated, corrupted, foreign (an
arbitrary torch file, a Stable-Baselines3 zip), another format or version, code
hidden in a pickle, metadata out of range (a zero normaliser scale, a setting the
environment does not have) - raises ``CheckpointError`` naming the file and the
problem. Corruption is caught by the zip archive's CRC-32 of every member (a
torch file is a zip archive): flipped bytes inside the tensor data would
otherwise load as different weights. A member marked as a directory, which
torch would read as no bytes (uninitialised weights), is refused too
(``check_archive``).
"""

from __future__ import annotations

import collections
import contextlib
import os
import re
import shutil
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from planner.fields import check_finite, is_bool, is_int, path_argument, random_generator, real_array
from planner.vehicle import ACTION_DIM
from skills.envs import ENV_IDS, BatchVectorEnv, plain_env_kwargs
from skills.features import FeatureLayout
from skills.mirror import ObsMirror, split_skills

if TYPE_CHECKING:
    from skills.diayn import DIAYN
    from skills.presets import Preset

SKILLS_FORMAT = "skillplan-skills"
TRAIN_FORMAT = "skillplan-train"
VERSION = 1
#: the files of a ``skill-train`` run folder: exported skills, training checkpoint, metrics log
RUN_SKILLS, RUN_CHECKPOINT, RUN_METRICS = "skills.pt", "checkpoint.pt", "metrics.csv"
#: the file of a run folder that holds each format (named when a folder is given as a file)
_RUN_FILES = {SKILLS_FORMAT: RUN_SKILLS, TRAIN_FORMAT: RUN_CHECKPOINT}

#: metadata fields of a skill file and their types
_SKILL_FIELDS: dict[str, type | tuple[type, ...]] = {
    "env_id": str, "env_kwargs": dict, "layout": list, "features": str, "n_skills": int,
    "prior": (str, type(None)), "beta": float, "steps": int, "seed": int, "preset": str,
    "log_std_bounds": list, "policy": list, "obs_offset": torch.Tensor, "obs_scale": torch.Tensor,
}
#: optional fields (absent in older files) and their defaults
_OPTIONAL_FIELDS: dict[str, tuple[type | tuple[type, ...], Any]] = {
    "mirror": ((dict, type(None)), None),
    #: the run's whole configuration, ``{"diayn": DIAYNConfig.to_dict(), "sac": SACConfig.to_dict()}``
    "training": ((dict, type(None)), None),
}


class CheckpointError(ValueError):
    """A skill file or training checkpoint that cannot be used; the message names the file."""


def save_atomic(obj: dict, path: str | os.PathLike) -> None:
    """``torch.save`` to a temporary file beside ``path``, flushed to disk, then move it into place.

    A kill or a power cut at any moment leaves either the old file or the new one. A failed
    write (a full disk, a folder made read-only, a file where a folder above ``path`` should be)
    removes the temporary file and raises ``OSError`` naming ``path``; a file already at
    ``path`` is left as it was, and a folder there is refused.
    """
    path = path_argument("path", path)
    if path.is_dir():
        raise IsADirectoryError(f"cannot write {path}: a directory, not a file; give a file path")
    tmp = path.with_name(path.name + ".tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(obj, tmp)
        replace_durably(tmp, path)
    except BaseException as exc:  # Ctrl-C included: no partial file is left behind
        if tmp.exists():  # False, not an error, where a file is in the way of its folder
            tmp.unlink()
        if not isinstance(exc, (OSError, RuntimeError)):  # torch reports a short write as a RuntimeError
            raise
        try:
            space = f" ({shutil.disk_usage(path.parent).free / 2**20:.0f} MiB left on its disk)"
        except OSError:
            space = ""
        raise OSError(f"cannot write {path}{space} [{_quote(exc)}]; "
                      f"{'the file there is unchanged' if path.exists() else 'nothing was written'}") from None


def replace_durably(tmp: Path, path: Path) -> None:
    """Move the finished file ``tmp`` to ``path``, its data flushed to disk before the rename and the rename
    after, so that a power cut leaves the old file or the new one, whole.

    The folder is flushed where its file system allows it (Windows opens no folders; Samba, Ceph and some
    FUSE file systems refuse to flush one): once renamed, the new file is in place either way.
    """
    with open(tmp, "r+b") as f:  # open for writing: Windows flushes (FlushFileBuffers) no read-only handle
        os.fsync(f.fileno())
    os.replace(tmp, path)
    with contextlib.suppress(OSError):
        folder = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(folder)
        finally:
            os.close(folder)


#: the DOS directory bit of a zip member's external attributes
_DOS_DIRECTORY = 0x10


def check_archive(path: Path) -> None:
    """Refuse a zip archive (what ``torch.save`` writes) with a member whose CRC-32 does not match.

    ``torch.load`` does not check the CRCs, so damage inside the tensor data would
    load silently. Nor does it refuse a member marked as a directory (the DOS attribute bit,
    which ``torch.save`` never sets): it reads no bytes of one, so its tensor would hold
    uninitialised memory; such a member is refused too. Folder entries (names ending in ``/``,
    which ``zip -r`` adds to a re-zipped file) hold no data and are left alone. A name that
    appears twice (a member appended again, as ``zipfile``'s append mode does) is refused: torch
    reads one of the copies without a word, so which tensor loaded would be down to the reader.
    Files that are not zip archives are left to ``torch.load``.
    """
    try:
        if not zipfile.is_zipfile(path):  # raises BadZipFile for some damaged end records (a zip64 disk count)
            return
        with zipfile.ZipFile(path) as archive:
            damaged = archive.testzip()
            # a file's member with the bit (a real folder entry's name ends in "/": torch never reads one)
            folders = [info.filename for info in archive.infolist()
                       if info.external_attr & _DOS_DIRECTORY and not info.is_dir()]
            twice = [name for name, count in collections.Counter(archive.namelist()).items() if count > 1]
    except Exception as exc:  # zipfile raises several types for a broken archive
        raise CheckpointError(f"{path}: not a readable torch file (a damaged zip archive) [{_quote(exc)}]") from None
    if damaged is not None:
        raise CheckpointError(f"{path}: corrupted: member {damaged!r} fails its CRC check")
    if folders:
        raise CheckpointError(f"{path}: corrupted: member {folders[0]!r} is marked as a directory")
    if twice:
        raise CheckpointError(f"{path}: corrupted: member {twice[0]!r} appears twice (torch would load one copy "
                              f"without a word)")


def _quote(exc: Exception, limit: int = 300) -> str:
    """``Type: message`` of a library's exception on one line, for a ``CheckpointError``.

    Messages such as torch's run to paragraphs: past ``limit`` characters only the sentences
    that fit whole are kept (the words that fit, if the first is longer), and `` ...`` marks the cut.
    """
    text = " ".join(str(exc).split())
    if len(text) > limit:
        end = text.rfind(". ", 0, limit) + 1 or text.rfind(" ", 0, limit)
        text = text[:end if end > 0 else limit].rstrip(",;:") + " ..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _load_problem(exc: Exception) -> str:
    """What ``torch.load(weights_only=True)``'s failure means for the user.

    When torch's safe unpickler refuses the contents, its message wraps the reason in advice
    to load the file unsafely; only the reason is kept: a global it refused (a function or
    class, so possibly code), or what else it could not read.
    """
    text = str(exc)
    if not text.startswith("Weights only load failed"):
        return f"not a readable torch file (truncated, corrupted or another format) [{_quote(exc)}]"
    refused = re.search(r"GLOBAL ([\w.]+)", text)
    if refused:
        return (f"refused: it holds objects other than tensors and plain values (possibly code), and none of "
                f"them was loaded [it asks for {refused.group(1)}]")
    reason = re.search(r"WeightsUnpickler error:\s*(.+?)(?:\n\n|$)", text, re.S)
    detail = " ".join(reason.group(1).split()) if reason else "refused by the safe unpickler"
    return f"not a readable torch file (truncated, corrupted or another format) [{type(exc).__name__}: {detail}]"


def load_checked(path: str | os.PathLike, expected_format: str) -> dict:
    """Open ``path`` safely and check its integrity, format name and version; return the dict."""
    path = path_argument("path", path)
    if path.is_dir():
        inside = path / _RUN_FILES[expected_format]
        hint = f"; did you mean {inside}?" if inside.is_file() else ""
        raise CheckpointError(f"{path}: a directory, not a file{hint}")
    if not path.is_file():  # a pipe or a device (/dev/zero) exists, but is no file to read a skill set from
        raise CheckpointError(f"{path}: " + ("not a regular file" if path.exists() else "no such file"))
    try:
        with open(path, "rb") as f:
            head = f.read(2)
    except OSError as exc:
        raise CheckpointError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if len(head) < 2:
        raise CheckpointError(f"{path}: not a readable torch file (empty or cut off: {len(head)} bytes)")
    if not (head == b"PK" or head[:1] == b"\x80"):  # a zip archive (torch.save's), or a legacy torch pickle
        raise CheckpointError(f"{path}: not a readable torch file (another format: it starts with neither a zip "
                              f"nor a pickle header)")
    check_archive(path)
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types here; all mean "not a usable file"
        raise CheckpointError(f"{path}: {_load_problem(exc)}") from None
    if not isinstance(data, dict) or "format" not in data:
        raise CheckpointError(f"{path}: not a skillplan file (a torch file without a 'format' entry)")
    if data["format"] != expected_format:
        raise CheckpointError(f"{path}: format is {data['format']!r}, expected {expected_format!r}")
    if data.get("version") != VERSION:
        raise CheckpointError(f"{path}: {expected_format} version {data.get('version')!r}, this code reads version {VERSION}")
    return data


def _relative_features(training: dict | None) -> Any:
    """``relative_features`` of the DIAYN settings in a skill file's ``training`` entry ("" if not recorded)."""
    return (training or {}).get("diayn", {}).get("relative_features", "")


class SkillSet:
    """A learned skill repertoire: a policy over (observation, skill) and its metadata.

    Inference is numpy float32 (the planner calls it with a few rows at a time,
    where numpy beats torch's per-call overhead). A set trained with
    ``mirror_skills`` holds ``mirror``: its policy takes ``n_skills / 2`` skills,
    and skill ``m + k`` is the mirror image of skill ``k`` (``skills.mirror``).
    """

    def __init__(self, meta: dict[str, Any], source: str = "<memory>") -> None:
        self.source = source
        self.meta = meta
        self.env_id: str = meta["env_id"]
        self.env_kwargs: dict = dict(meta["env_kwargs"])
        self.layout = FeatureLayout.from_dict(meta["layout"])
        self.features: str = meta["features"]
        self.n_skills: int = meta["n_skills"]
        self.prior: str | None = meta["prior"]
        self.beta: float = meta["beta"]
        self.steps: int = meta["steps"]
        self.seed: int = meta["seed"]
        self.preset: str = meta["preset"]
        self.mirror = ObsMirror.from_dict(meta["mirror"]) if meta.get("mirror") else None
        #: the training run's DIAYN and SAC settings (None in files written before they were recorded)
        self.training: dict | None = meta.get("training")
        #: features the discriminator saw relative to the episode's start ("" if none or not recorded)
        self.relative_features: str = _relative_features(self.training)
        #: skills the policy network itself is conditioned on (half of n_skills for a mirrored set)
        self.n_policy_skills = self.n_skills // 2 if self.mirror else self.n_skills
        self.log_std_min, self.log_std_max = (float(v) for v in meta["log_std_bounds"])
        self.obs_offset = meta["obs_offset"].numpy().astype(np.float32)
        self.obs_scale = meta["obs_scale"].numpy().astype(np.float32)
        self.layers = [(w.numpy().astype(np.float32).T.copy(), b.numpy().astype(np.float32)) for w, b in meta["policy"]]
        self.act_dim = self.layers[-1][1].shape[0] // 2
        self._check()

    def _check(self) -> None:
        """Refuse metadata that is inconsistent or out of range: a ``CheckpointError`` naming the file and the problem."""

        def bad(problem: str) -> CheckpointError:
            return CheckpointError(f"{self.source}: {problem}")

        if self.env_id not in ENV_IDS:
            raise bad(f"unknown environment {self.env_id!r}")
        if self.n_skills < 2:
            raise bad(f"n_skills must be >= 2, got {self.n_skills}")
        if self.mirror and (self.n_skills % 2 or len(self.mirror.perm) != self.layout.dim):
            raise bad(f"a mirrored set needs an even n_skills (got {self.n_skills}) and a mirror of "
                      f"{self.layout.dim} columns (got {len(self.mirror.perm)})")
        if self.obs_offset.shape != (self.layout.dim,) or self.obs_scale.shape != (self.layout.dim,):
            raise bad(f"normaliser shapes {self.obs_offset.shape}, {self.obs_scale.shape} do not match the layout ({self.layout.dim})")
        if len(self.layers) < 2:  # what SAC writes: hidden layers (SACConfig.hidden is never empty), then the output
            raise bad(f"policy has {len(self.layers)} layer(s), expected at least 2 (a hidden layer and the output)")
        width = self.layout.dim + self.n_policy_skills
        for i, (w, b) in enumerate(self.layers):
            if w.ndim != 2 or w.shape[0] != width or b.shape != (w.shape[1],):
                raise bad(f"policy layer {i} has shape {w.shape} / {b.shape}, expected input width {width}")
            width = w.shape[1]
        if width != 2 * ACTION_DIM:
            raise bad(f"policy output width {width}, expected {2 * ACTION_DIM} (mean and log std of {ACTION_DIM} actions)")
        if not all(np.all(np.isfinite(w)) and np.all(np.isfinite(b)) for w, b in self.layers):
            raise bad("policy weights contain NaN or infinite values")
        if not (np.all(np.isfinite(self.obs_offset)) and np.all(np.isfinite(self.obs_scale))):
            raise bad(f"normaliser holds NaN or infinite values (offset {self.obs_offset}, scale {self.obs_scale})")
        if not np.all(self.obs_scale > 0):
            raise bad(f"normaliser scale must be > 0 in every column, got {self.obs_scale}")
        if not (np.isfinite(self.log_std_min) and np.isfinite(self.log_std_max) and self.log_std_min < self.log_std_max):
            raise bad(f"log_std_bounds must be finite with min < max, got {[self.log_std_min, self.log_std_max]}")
        try:  # settings the environment would reject later, in a rollout or a plot
            plain_env_kwargs(self.env_id, self.env_kwargs)  # an unknown, fixed or bad setting, by name
            env_layout = self.make_env(1).layout  # and what building the environment refuses
        except (TypeError, ValueError) as exc:
            raise bad(f"env_kwargs: {exc}") from None
        if self.layout != env_layout:
            raise bad(f"observation layout {self.layout} is not that of {self.env_id!r} ({env_layout})")
        try:
            self.layout.select(self.features)
        except ValueError as exc:
            raise bad(f"features {self.features!r}: {exc}") from None
        if not (np.isfinite(self.beta) and self.beta >= 0 and self.steps >= 0 and self.seed >= 0):
            raise bad(f"beta, steps and seed must be finite and >= 0, got {self.beta}, {self.steps}, {self.seed}")

    # -- acting -------------------------------------------------------------------------------------
    def policy_input(self, obs: np.ndarray, skills: np.ndarray) -> np.ndarray:
        """Normalised observations and one-hot skills of the policy network (skills < n_policy_skills)."""
        x = np.empty((len(obs), self.layout.dim + self.n_policy_skills), dtype=np.float32)
        x[:, : self.layout.dim] = (obs - self.obs_offset) / self.obs_scale
        x[:, self.layout.dim :] = 0.0
        x[np.arange(len(obs)), self.layout.dim + skills] = 1.0
        return x

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pre-squash mean and log std of the policy for ``(B, in)`` inputs."""
        last = len(self.layers) - 1
        for i, (w, b) in enumerate(self.layers):
            x = x @ w + b
            if i < last:
                np.tanh(x, out=x)
        mean, log_std = x[:, : self.act_dim], x[:, self.act_dim :]
        return mean, np.clip(log_std, self.log_std_min, self.log_std_max)

    def act(
        self, obs: np.ndarray, skill: int | np.ndarray, deterministic: bool = True,
        rng: np.random.Generator | np.random.RandomState | int | None = None,
    ) -> np.ndarray:
        """Normalised actions ``(B, 2)`` for observations ``(B, obs_dim)`` (or one ``(obs_dim,)``).

        ``skill`` is one integer for all rows or ``B`` integers. Bad inputs raise
        ``ValueError`` rather than giving NaN actions or running another skill.
        ``rng`` draws the noise of ``deterministic=False`` (it is unused otherwise): a Generator (or a
        legacy ``RandomState``), an integer seed (a new generator for this call) or None (fresh entropy).
        """
        if not is_bool(deterministic):  # the string "false" is truthy: it would act deterministically
            raise TypeError(f"deterministic must be True or False, got {deterministic!r}")
        generator = None if deterministic else random_generator(rng)
        if isinstance(obs, torch.Tensor):  # a tensor that requires grad cannot become an array by itself
            obs = obs.detach().cpu()
        obs = real_array("observations", obs, np.float32)
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.layout.dim:
            raise ValueError(f"observations must have shape ({self.layout.dim},) or (B, {self.layout.dim}) "
                             f"({self.layout}), got {obs.shape}")
        check_finite("observations", obs)
        single = obs.ndim == 1
        obs = np.atleast_2d(obs)
        skills = self._skill_indices(skill, len(obs))
        mirror = self.mirror
        if mirror is not None:
            skills, flip = split_skills(skills, self.n_policy_skills)
            obs = np.where(flip[:, None], mirror(obs), obs)
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused below, by name
            mean, log_std = self.forward(self.policy_input(obs, skills))
        if mirror is not None:
            mean = np.where(flip[:, None], mirror.actions(mean), mean)
        if generator is not None:  # not deterministic
            mean = mean + np.exp(log_std) * generator.standard_normal(mean.shape).astype(np.float32)
        actions = np.tanh(mean)
        if not np.isfinite(actions).all():  # finite observations whose normalised values overflow float32
            raise ValueError(f"observations too large for the policy: its actions are NaN (largest |observation| "
                             f"{float(np.abs(obs).max()):.3g})")
        return actions[0] if single else actions

    def _skill_indices(self, skill: int | np.ndarray, n_rows: int) -> np.ndarray:
        """``skill`` (one integer or ``n_rows`` of them) as ``(n_rows,)`` int64 indices; ``ValueError`` if it is
        not integers in ``[0, n_skills)``."""
        skills = np.asarray(skill)
        if is_int(skill) and skills.dtype == object:  # beyond 64 bits: an integer, but no skill index
            raise ValueError(f"skill indices must be in [0, {self.n_skills - 1}], got {skill}")
        if not np.issubdtype(skills.dtype, np.integer):
            got = repr(skill) if skills.ndim == 0 else f"an array of {skills.dtype}"
            raise ValueError(f"skill indices must be integers, got {got}")
        if skills.ndim > 1 or (skills.ndim == 1 and skills.shape != (n_rows,)):
            raise ValueError(f"skill indices must be one integer or one per observation ({n_rows}), "
                             f"got shape {skills.shape}")
        if np.any((skills < 0) | (skills >= self.n_skills)):  # before the cast, which wraps a large uint64
            raise ValueError(f"skill indices must be in [0, {self.n_skills - 1}], got {np.unique(skills).tolist()}")
        return np.broadcast_to(skills.astype(np.int64), (n_rows,))

    # -- rolling out --------------------------------------------------------------------------------
    def make_env(self, num_envs: int) -> BatchVectorEnv:
        """A vector environment with the settings the skills were trained in."""
        return ENV_IDS[self.env_id][1](num_envs, **self.env_kwargs)

    def rollout(self, n_per_skill: int = 1, deterministic: bool = True, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Run every skill ``n_per_skill`` times for one episode each, all in one vector env.

        Returns ``states (n_skills, n_per_skill, T + 1, state_dim)``, holding the
        last state after an episode ends, and ``lengths (n_skills, n_per_skill)``.
        """
        if not is_int(n_per_skill) or n_per_skill < 0:
            raise ValueError(f"n_per_skill must be an integer >= 0, got {n_per_skill!r}")
        if not is_int(seed) or seed < 0:  # numpy's own message does not say which argument
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        n = self.n_skills * n_per_skill
        if n == 0:  # no episodes, and a vector env has at least one environment: empty arrays of the same shapes
            core = self.make_env(1).core
            return (np.zeros((self.n_skills, 0, core.config.max_steps + 1, core.states.shape[1])),
                    np.zeros((self.n_skills, 0), dtype=np.int64))
        env = self.make_env(n)
        rng = np.random.default_rng(seed)
        skills = np.repeat(np.arange(self.n_skills), n_per_skill)
        obs, info = env.reset(seed=seed)
        states, alive = [info["state"]], np.ones(n, dtype=bool)
        lengths = np.zeros(n, dtype=np.int64)
        max_steps = env.core.config.max_steps
        for _ in range(max_steps):
            obs, _, terminated, truncated, info = env.step(self.act(obs, skills, deterministic, rng))
            # The states reached: from before the same-step autoreset, which restarts the rows that ended.
            reached = info.get("final_info", info)["state"]
            states.append(np.where(alive[:, None], reached, states[-1]))
            lengths += alive
            alive &= ~(terminated | truncated)
        out = np.stack(states, axis=1)
        return out.reshape(self.n_skills, n_per_skill, *out.shape[1:]), lengths.reshape(self.n_skills, n_per_skill)

    def to_dict(self) -> dict:
        """The skill file's contents: format, version and the metadata (what ``save_skills`` writes)."""
        return {"format": SKILLS_FORMAT, "version": VERSION, **self.meta}

    def __repr__(self) -> str:
        return (f"SkillSet({self.preset!r}, env={self.env_id!r}, n_skills={self.n_skills}, "
                f"features={self.features!r}, prior={self.prior!r}, steps={self.steps})")


def skill_meta(
    policy_state: list[tuple[torch.Tensor, torch.Tensor]], *, env_id: str, env_kwargs: dict, layout: FeatureLayout,
    obs_offset: np.ndarray, obs_scale: np.ndarray, features: str, n_skills: int, prior: str | None, beta: float,
    steps: int, seed: int, preset: str, log_std_bounds: tuple[float, float], mirror: ObsMirror | None = None,
    training: dict | None = None,
) -> dict:
    """The metadata dict of a skill file, built from plain values (see ``_SKILL_FIELDS``)."""
    return {
        "env_id": env_id, "env_kwargs": plain_env_kwargs(env_id, env_kwargs), "layout": layout.to_dict(),
        "features": features,
        "n_skills": int(n_skills), "prior": prior, "beta": float(beta), "steps": int(steps), "seed": int(seed),
        "preset": preset, "log_std_bounds": [float(v) for v in log_std_bounds],
        "policy": [[w.detach().clone().float(), b.detach().clone().float()] for w, b in policy_state],
        "obs_offset": torch.as_tensor(obs_offset, dtype=torch.float32), "obs_scale": torch.as_tensor(obs_scale, dtype=torch.float32),
        "mirror": mirror.to_dict() if mirror else None,
        "training": training,
    }


def save_skills(skills: SkillSet, path: str | os.PathLike) -> None:
    """Write ``skills`` as a skill file at ``path``, atomically (``save_atomic``); ``load_skills`` reads it."""
    save_atomic(skills.to_dict(), path)


def load_skills(path: str | os.PathLike) -> SkillSet:
    """Open a skill file; ``CheckpointError`` names the file and the problem if it is unusable."""
    data = load_checked(path, SKILLS_FORMAT)
    for name, kind in _SKILL_FIELDS.items():
        if name not in data:
            raise CheckpointError(f"{path}: missing field {name!r}")
        if not isinstance(data[name], kind) or (kind in (int, float) and isinstance(data[name], bool)):
            raise CheckpointError(f"{path}: field {name!r} has type {type(data[name]).__name__}")
    try:
        layers = [(w, b) for w, b in data["policy"]]
        if not all(isinstance(t, torch.Tensor) for pair in layers for t in pair):
            raise TypeError("policy layers must be tensors")
        meta = {k: data[k] for k in _SKILL_FIELDS}
        for name, (kind, default) in _OPTIONAL_FIELDS.items():
            meta[name] = data.get(name, default)
            if not isinstance(meta[name], kind):
                raise CheckpointError(f"{path}: field {name!r} has type {type(meta[name]).__name__}")
        meta["policy"] = layers
        relative = _relative_features(meta["training"])
        if not isinstance(relative, str):
            raise CheckpointError(f"{path}: field 'training' holds relative_features of type {type(relative).__name__}")
        return SkillSet(meta, source=str(path))
    except CheckpointError:
        raise
    except Exception as exc:
        raise CheckpointError(f"{path}: malformed skill file ({type(exc).__name__}: {exc})") from None


def skills_from_training(diayn: "DIAYN", preset: "Preset", seed: int) -> SkillSet:
    """The ``SkillSet`` of a DIAYN run's current policy (what ``skill-train`` exports)."""
    actor = diayn.sac.actor
    linears = [m for m in actor.net if isinstance(m, torch.nn.Linear)]
    meta = skill_meta(
        [(m.weight, m.bias) for m in linears], env_id=preset.env_id, env_kwargs=preset.env_kwargs,
        layout=diayn.env.layout, obs_offset=diayn.obs_offset.numpy(), obs_scale=diayn.obs_scale.numpy(),
        features=diayn.config.features, n_skills=diayn.config.n_skills, prior=diayn.config.prior,
        beta=diayn.config.beta, steps=diayn.total_steps, seed=seed, preset=preset.name,
        log_std_bounds=(actor.log_std_min, actor.log_std_max), mirror=diayn.mirror,
        training={"diayn": diayn.config.to_dict(), "sac": diayn.sac.config.to_dict()},
    )
    return SkillSet(meta, source=f"<training run of {preset.name!r}>")
