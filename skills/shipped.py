"""The skill files shipped with the package, found by name.

``resolve_skill_file("diayn_prior")`` (or ``"diayn_prior.pt"``) gives the shipped
file; any existing path is returned as it is, a folder too (loading it is then
refused, with a hint at the run's ``skills.pt``). Only a bare name (no folder,
no ``./``) that is not an existing path means a shipped file, so that
``./diayn``, a training run's folder, never silently runs the shipped ``diayn.pt``.
"""

from __future__ import annotations

from pathlib import Path

from planner.fields import path_argument

SHIPPED_DIR = Path(__file__).parent / "data"


def shipped_skill_names() -> list[str]:
    """Names of the shipped skill files, without ``.pt``."""
    return sorted(p.stem for p in SHIPPED_DIR.glob("*.pt"))


def resolve_skill_file(value: str | Path) -> Path:
    """An existing path, or the shipped file of that name; ``FileNotFoundError`` otherwise (``ValueError`` for an
    empty path, ``WrongTypeError`` for one that is not a ``str`` or ``os.PathLike``)."""
    path, text = path_argument("skill file", value), str(value)
    if path.exists():
        return path
    shipped = SHIPPED_DIR / (path.name if path.suffix == ".pt" else f"{path.name}.pt")
    if text == path.name and not text.startswith(".") and shipped.is_file():  # a bare name, no folder or drive
        return shipped
    known = ", ".join(shipped_skill_names()) or "none"
    raise FileNotFoundError(f"no skill file {str(value)!r}: not a file, nor a shipped name (shipped: {known})")
