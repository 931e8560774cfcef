"""Named observation features, so that a discriminator subspace is chosen by name.

Each environment describes its observation vector as a ``FeatureLayout``: ordered
named blocks, each with a nominal offset and scale that networks use to bring
inputs to about unit range. ``layout.select("speed,lane")`` returns the column
indices of those features, in layout order.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from planner.fields import WrongTypeError, check_fields


@dataclass(frozen=True)
class Feature:
    """One named block of ``width`` observation columns."""

    name: str
    width: int = 1
    offset: float | tuple[float, ...] = 0.0  #: networks see ``(value - offset) / scale``
    scale: float | tuple[float, ...] = 1.0  #: one value, or one per column

    def __post_init__(self) -> None:
        check_fields(self)
        if self.width < 1:
            raise ValueError(f"feature {self.name!r} needs width >= 1, got {self.width}")
        for what in ("offset", "scale"):
            value = getattr(self, what)
            if isinstance(value, tuple) and len(value) != self.width:
                raise ValueError(f"feature {self.name!r}: {what} needs {self.width} values")
        if np.any(np.asarray(self.scale) <= 0):
            raise ValueError(f"feature {self.name!r}: scale must be > 0")


class FeatureLayout:
    """The ordered named blocks of one environment's observation vector."""

    def __init__(self, features: list[Feature]) -> None:
        names = [f.name for f in features]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate feature names in {names}")
        self.features = tuple(features)
        self._slices: dict[str, slice] = {}
        start = 0
        for f in features:
            self._slices[f.name] = slice(start, start + f.width)
            start += f.width
        self.dim = start

    @property
    def names(self) -> tuple[str, ...]:
        """The feature names, in column order."""
        return tuple(f.name for f in self.features)

    def columns(self, name: str) -> slice:
        """The observation columns of feature ``name``."""
        if name not in self._slices:
            raise ValueError(f"unknown observation feature {name!r}; known: {', '.join(self.names)}")
        return self._slices[name]

    def select(self, spec: str | list[str] | tuple[str, ...]) -> np.ndarray:
        """Column indices of the named features (``"speed,lane"``, ``["speed", "lane"]`` or ``"all"``).

        The columns come in the layout's order, whatever the order of the names: a
        subspace is a set of features, so ``"lane,speed"`` selects what ``"speed,lane"`` does.
        """
        names = parse_names(spec)
        if names == ["all"]:
            return np.arange(self.dim)
        wanted = set(names)
        for name in names:
            self.columns(name)  # raises on an unknown name
        cols = [np.arange(self.dim)[self._slices[n]] for n in self.names if n in wanted]
        return np.concatenate(cols)

    def normaliser(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-column ``(offset, scale)`` arrays for network inputs."""
        offset = np.concatenate([np.broadcast_to(f.offset, f.width) for f in self.features])
        scale = np.concatenate([np.broadcast_to(f.scale, f.width) for f in self.features])
        return offset.astype(np.float32), scale.astype(np.float32)

    def to_dict(self) -> list[dict]:
        """The features as plain dicts, as a skill file stores them (``from_dict`` reads them back)."""
        return [asdict(f) for f in self.features]

    @classmethod
    def from_dict(cls, data: list[dict]) -> "FeatureLayout":
        """The layout ``to_dict`` wrote."""
        return cls([Feature(**d) for d in data])

    def __eq__(self, other: object) -> bool:
        return isinstance(other, FeatureLayout) and self.features == other.features

    def __repr__(self) -> str:
        return f"FeatureLayout({', '.join(f'{f.name}[{f.width}]' for f in self.features)})"


def parse_names(spec: str | list[str] | tuple[str, ...]) -> list[str]:
    """``"speed, lane"`` -> ``["speed", "lane"]``; lists pass through.

    An empty name (``"speed,,lane"``, ``"speed,"``) is refused: most likely a name left
    out, which would otherwise select fewer features without a word.
    """
    if not isinstance(spec, (str, list, tuple)):  # a number would end in "'int' object is not iterable"
        raise WrongTypeError(f"a feature selection must be names, as a string or a list, got a {type(spec).__name__}")
    names = [n.strip() for n in spec.split(",")] if isinstance(spec, str) else [str(n).strip() for n in spec]
    if not any(names):
        raise ValueError("empty observation feature selection")
    if not all(names):
        raise ValueError(f"an empty feature name in {spec!r}: give names separated by single commas, e.g. 'speed,lane'")
    return names
