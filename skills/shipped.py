"""The skill files shipped with the package, found by name.

``resolve_skill_file("diayn_prior")`` (or ``"diayn_prior.pt"``) gives the shipped
file; any existing file path is returned as it is. Only a bare name (no folder,
no ``./``) means a shipped file, and a folder is refused, so that ``./diayn``, a
training run's folder, never silently runs the shipped ``diayn.pt``.
"""

from __future__ import annotations

from pathlib import Path

SHIPPED_DIR = Path(__file__).parent / "data"


def shipped_skill_names() -> list[str]:
    """Names of the shipped skill files, without ``.pt``."""
    return sorted(p.stem for p in SHIPPED_DIR.glob("*.pt"))


def resolve_skill_file(value: str | Path) -> Path:
    """An existing file path, or the shipped file of that name; ``FileNotFoundError`` otherwise."""
    path, text = Path(value), str(value)
    if path.is_file():
        return path
    shipped = SHIPPED_DIR / (path.name if path.suffix == ".pt" else f"{path.name}.pt")
    if path.is_dir():
        also = f", or {shipped.name} for the shipped file" if shipped.is_file() else ""
        raise IsADirectoryError(f"skill file {text!r} is a directory: did you mean {path / 'skills.pt'}{also}?")
    if text == path.name and not text.startswith(".") and shipped.is_file():  # a bare name, no folder or drive
        return shipped
    known = ", ".join(shipped_skill_names()) or "none"
    raise FileNotFoundError(f"no skill file {str(value)!r}: not a file, nor a shipped name (shipped: {known})")
