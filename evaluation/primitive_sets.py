"""Naming and loading the primitive sets a benchmark compares.

A ``PrimitiveSpec`` is a small picklable description (a skill file or a shipped
skill name, a min-dispersion size or file, or the default lane-change set) that
each worker process turns into a primitive set once, so no network weights
travel between processes. A benchmark also takes any object with the planner's
primitive interface (``planner.primitives.PrimitiveSet``) as it is: a user's own
set, reported with kind ``"custom"``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from typing import Union

from planner.fields import check_fields, is_int
from planner.primitives import PrimitiveSet
from planner.search import check_primitive_set

KINDS = ("skills", "min-dispersion", "lane-change")


@dataclass(frozen=True)
class PrimitiveSpec:
    """``kind="skills"`` with a path or shipped name, ``kind="min-dispersion"`` with a size or a
    ``.npz`` file (``baselines.mindisp.load_min_dispersion`` reads either), or ``kind="lane-change"``
    with ``"default"``: ``baselines.lane_change.LaneChangePrimitives()`` (build another one yourself and
    pass it as it is).

    ``mirrored`` (skills only) adds each skill's mirror image (``SkillPrimitives(mirrored=True)``).
    """

    kind: str
    value: str  #: a ``Path`` or an integer size is stored as its string
    mirrored: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.value, os.PathLike) or is_int(self.value):
            object.__setattr__(self, "value", str(self.value))
        check_fields(self)
        if self.kind not in KINDS:
            raise ValueError(f"unknown primitive kind {self.kind!r}; known: {', '.join(KINDS)}")
        if self.kind == "lane-change" and self.value != "default":
            raise ValueError(f"a lane-change set is 'default' (baselines.lane_change.LaneChangePrimitives()), got "
                             f"{self.value!r}; for other shifts or accelerations build LaneChangePrimitives(...) "
                             "and pass it as it is")
        if not self.value.strip():
            needs = "skill file path or a shipped name" if self.kind == "skills" else "size"
            raise ValueError(f"a {self.kind} set needs a {needs}, got {self.value!r}")
        if self.mirrored and self.kind != "skills":
            raise ValueError("only skill sets can be mirrored")

    @property
    def shipped_name(self) -> str | None:
        """The shipped checkpoint's name (``diayn_prior``) when this is one, unmirrored, else None."""
        if self.kind != "skills" or self.mirrored:
            return None
        from skills.shipped import SHIPPED_DIR, resolve_skill_file

        try:
            path = resolve_skill_file(self.value)
        except OSError:
            return None
        return path.stem if path.resolve().parent == SHIPPED_DIR.resolve() else None

    def load(self) -> PrimitiveSet:
        """Build the primitive set (raises ValueError with one clear line on bad input)."""
        if self.kind == "min-dispersion":
            from baselines.mindisp import load_min_dispersion

            return load_min_dispersion(self.value)  # a size, or a file built with `mindisp build --out DIR`
        if self.kind == "lane-change":
            from baselines.lane_change import LaneChangePrimitives

            return LaneChangePrimitives()
        from skills.adapter import SkillPrimitives
        from skills.checkpoint import load_skills
        from skills.shipped import resolve_skill_file, shipped_skill_names

        path = resolve_skill_file(self.value)
        # A training run's exports are RUN_DIR/skills.pt and RUN_DIR/skills_<steps>.pt: name their rows after
        # the run (RUN, RUN@<steps>), but never after a shipped set.
        name = path.stem
        export = re.fullmatch(r"skills(?:_(\d+))?", path.stem)
        if export and path.parent.name:
            run = path.parent.name if path.parent.name not in shipped_skill_names() else f"{path.parent.name}-run"
            name = run + (f"@{export.group(1)}" if export.group(1) else "")
        return SkillPrimitives(load_skills(path), name=name, mirrored=self.mirrored)


#: what a benchmark compares: a spec to load, or a primitive set to use as it is
Entry = Union[PrimitiveSpec, PrimitiveSet]


def load_entry(entry: Entry) -> PrimitiveSet:
    """The primitive set of a benchmark entry: a spec loaded, a set checked and used as it is."""
    if isinstance(entry, PrimitiveSpec):
        return entry.load()
    check_primitive_set(entry)
    return entry


def provenance(entry: Entry) -> dict:
    """Where a benchmark entry came from, as its result record reports it."""
    if isinstance(entry, PrimitiveSpec):
        shipped = entry.shipped_name  # a shipped file is reported by name, wherever it is installed
        return {"kind": entry.kind, "source": shipped or entry.value, "mirrored": entry.mirrored,
                "shipped_name": shipped}
    return {"kind": "custom", "source": f"{type(entry).__module__}.{type(entry).__qualname__}", "mirrored": False,
            "shipped_name": None}


def parse_min_dispersion(text: str) -> list[PrimitiveSpec]:
    """``"10,50,100"`` -> three min-dispersion specs (an item may also be a ``.npz`` file)."""
    sizes = [s.strip() for s in text.split(",") if s.strip()]
    if not sizes:
        raise ValueError("--min-dispersion needs at least one size or .npz file, e.g. 10,50,100")
    return [PrimitiveSpec("min-dispersion", s) for s in sizes]
