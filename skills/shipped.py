"""The skill files shipped with the package, found by name.

``resolve_skill_file("diayn_prior")`` (or ``"diayn_prior.pt"``) gives the shipped
file; any existing path is returned as it is.
"""

from __future__ import annotations

from pathlib import Path

SHIPPED_DIR = Path(__file__).parent / "data"


def shipped_skill_names() -> list[str]:
    """Names of the shipped skill files, without ``.pt``."""
    return sorted(p.stem for p in SHIPPED_DIR.glob("*.pt"))


def resolve_skill_file(value: str | Path) -> Path:
    """An existing file path, or the shipped file of that name; ``FileNotFoundError`` otherwise."""
    path = Path(value)
    if path.is_file():
        return path
    shipped = SHIPPED_DIR / (path.name if path.suffix == ".pt" else f"{path.name}.pt")
    if len(path.parts) == 1 and shipped.is_file():
        return shipped
    known = ", ".join(shipped_skill_names()) or "none"
    raise FileNotFoundError(f"no skill file {str(value)!r}: not a file, nor a shipped name (shipped: {known})")
