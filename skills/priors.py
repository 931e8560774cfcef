"""Priors: stochastic policies a user already trusts, over normalised actions.

Each prior is a diagonal Gaussian ``N(mean(obs), std(obs))`` over the action
``u in [-1, 1]^2`` (REFERENCE section 6). ``log_prob`` is evaluated at the action
actually executed, i.e. after the policy's tanh squashing; ``sample`` draws from
the Gaussian and clips to ``[-1, 1]``, as the actuators would. Priors read the
observation by feature name, so the lane-keeping prior works with and without
traffic features.

A prior of your own is a ``GaussianPrior`` subclass with a ``name``, the
``features`` it reads and ``mean_std``; ``register_prior`` makes it known by name
to ``DIAYNConfig(prior=...)``. Only training uses a prior: a skill file keeps its
name as metadata, so it loads, plans and plots where the prior is not registered.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass

import numpy as np

from planner import vehicle
from planner.fields import check_fields, check_finite, check_shape, checked_real_array, random_generator
from planner.pursuit import LOOKAHEAD_TIME, MIN_LOOKAHEAD, steer_unchecked
from planner.road import ROAD
from skills.features import FeatureLayout

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


class GaussianPrior:
    """Base class: subclasses give ``mean_std(obs) -> (mean, std)``, both ``(B, 2)``, finite, std > 0.

    ``obs`` are the environment's observations as it returns them (not the policy's
    normalised inputs), as float64 ``(B, layout.dim)``; ``self._feature(obs, name)`` gives a
    feature's columns ``(B, width)``. The Gaussian is over the normalised action: on the
    highway ``(acceleration, steering)`` (``planner.vehicle``), in the gridworld ``(dx, dy)``.
    Training calls ``log_prob`` once per environment step on the ``num_envs`` rows stepped,
    and builds the prior as ``cls(layout)``.

    ``log_prob`` and ``sample`` check what ``mean_std`` returns, so that a faulty prior
    is refused by name instead of turning the pseudo-reward into NaN.
    """

    name = "gaussian"  #: how configs and skill files refer to the prior (set by every subclass)
    features: tuple[str, ...] = ()  #: observation features the prior reads

    def __init__(self, layout: FeatureLayout) -> None:
        missing = [n for n in self.features if n not in layout.names]
        if missing:
            raise ValueError(f"prior {self.name!r} needs observation feature(s) {', '.join(missing)}, not in {layout!r}")
        self.layout = layout

    def mean_std(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The Gaussian's ``(mean, std)`` at checked observations ``(B, obs_dim)``: both ``(B, 2)``."""
        raise NotImplementedError

    def _checked_mean_std(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``mean_std(obs)`` as float arrays: ``obs`` checked first, the output after.

        One fast test of the output per call (a few microseconds for a training batch); only
        when it fails is it worked out which promise ``mean_std`` broke, for the message.
        """
        obs = checked_real_array(f"observation for prior {self.name!r}", obs, (None, self.layout.dim))
        mean, std = (np.asarray(v, dtype=float) for v in self.mean_std(obs))
        shape = (len(obs), vehicle.ACTION_DIM)
        if not (mean.shape == shape == std.shape and np.isfinite(mean).all() and np.isfinite(std).all()
                and (std > 0).all()):
            self._refuse(mean, std, shape)
        return mean, std

    def _refuse(self, mean: np.ndarray, std: np.ndarray, shape: tuple[int, int]) -> None:
        """Raise the ``ValueError`` naming what is wrong with ``mean_std``'s output (the fast test failed)."""
        for what, value in (("mean", mean), ("std", std)):
            check_shape(f"prior {self.name!r}: mean_std's {what}", value, shape)
            check_finite(f"prior {self.name!r}: mean_std's {what}", value)
        first = np.argwhere(std <= 0)[0]
        raise ValueError(f"prior {self.name!r}: mean_std returned std <= 0 (first {std[tuple(first)]} at "
                         f"index {first.tolist()}); a Gaussian needs std > 0 in every row and column")

    def log_prob(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """``log pi_prior(action | obs)`` for ``(B, obs_dim)``, ``(B, 2)``: shape ``(B,)``."""
        mean, std = self._checked_mean_std(obs)
        action = checked_real_array(f"action for prior {self.name!r}", action, (len(mean), vehicle.ACTION_DIM))
        z = (action - mean) / std
        return np.sum(-0.5 * z**2 - np.log(std) - _LOG_SQRT_2PI, axis=-1)

    def sample(self, obs: np.ndarray, rng: np.random.Generator | np.random.RandomState | int | None) -> np.ndarray:
        """Draw ``(B, 2)`` actions, clipped to ``[-1, 1]``, with ``rng``: a numpy Generator or RandomState,
        an integer seed or None (fresh entropy), as ``SkillSet.act`` takes it."""
        generator = random_generator(rng, f"prior {self.name!r}: rng")
        mean, std = self._checked_mean_std(obs)
        return np.clip(mean + std * generator.standard_normal(mean.shape), -1.0, 1.0)

    def _feature(self, obs: np.ndarray, name: str) -> np.ndarray:
        return obs[:, self.layout.columns(name)]


#: the priors by name; ``register_prior`` adds one
PRIORS: dict[str, type[GaussianPrior]] = {}


def register_prior(cls: type[GaussianPrior]) -> type[GaussianPrior]:
    """Make prior class ``cls`` known by its ``name`` to ``DIAYNConfig(prior=...)`` and ``make_prior``.

    Returns ``cls``, so it also works as a class decorator. Registering the same class
    again does nothing, and a class defined again under the same module and name (a
    notebook cell run twice) replaces it. Refused, with a ``TypeError`` for the first and a
    ``ValueError`` for the rest:

    * a class that is not a ``GaussianPrior`` subclass;
    * one without its own non-empty string ``name``;
    * ``features`` that are not a tuple of feature names;
    * a missing ``mean_std``;
    * an ``__init__`` that needs more than the layout (training builds a prior as ``cls(layout)``);
    * another class of a registered name.
    """
    if not (isinstance(cls, type) and issubclass(cls, GaussianPrior)) or cls is GaussianPrior:
        raise TypeError(f"register_prior takes a subclass of skills.priors.GaussianPrior, got {cls!r}")
    name = vars(cls).get("name")
    if not isinstance(name, str) or not name:
        raise ValueError(f"prior class {cls.__qualname__} must set its own class attribute name, a non-empty string "
                         f"(how configs and skill files refer to it), got {name!r}")
    if not (isinstance(cls.features, tuple) and all(isinstance(f, str) for f in cls.features)):
        raise ValueError(f"prior {name!r}: features must be a tuple of observation feature names, got {cls.features!r}")
    if cls.mean_std is GaussianPrior.mean_std:
        raise ValueError(f"prior {name!r}: {cls.__qualname__} does not define mean_std(obs) -> (mean, std)")
    try:
        inspect.signature(cls).bind(None)  # the layout, as make_prior passes it
    except TypeError as exc:
        raise ValueError(f"prior {name!r}: training builds it as {cls.__qualname__}(layout), which its __init__"
                         f"{inspect.signature(cls)} cannot take ({exc}); give its other parameters defaults") from None
    registered = PRIORS.get(name, cls)
    if (registered.__module__, registered.__qualname__) != (cls.__module__, cls.__qualname__):
        raise ValueError(f"a prior named {name!r} is already registered ({registered.__module__}."
                         f"{registered.__qualname__}): give {cls.__qualname__} another name")
    PRIORS[name] = cls  # new, the same class again, or it defined again (a notebook cell run twice)
    return cls


def prior_class(name: str) -> type[GaussianPrior]:
    """The registered prior class called ``name``; a ``ValueError`` lists the known names and says how to add one."""
    if name not in PRIORS:
        raise ValueError(f"unknown prior {name!r}; known: {', '.join(PRIORS)} (a prior of your own must be "
                         f"registered in this process first: skills.priors.register_prior(YourPrior), a "
                         f"GaussianPrior subclass with name = {name!r})")
    return PRIORS[name]


@register_prior
class DiagonalPrior(GaussianPrior):
    """Algorithm 2: push toward the corner of the current quadrant (mean ``0.5 sign``, std 0.2)."""

    name = "diagonal"
    features = ("x", "y")

    def __init__(self, layout: FeatureLayout, speed: float = 0.5, std: float = 0.2) -> None:
        super().__init__(layout)
        if not (math.isfinite(speed) and math.isfinite(std) and std > 0):
            raise ValueError(f"the diagonal prior needs a finite speed and a finite std > 0, got {speed}, {std}")
        self.speed, self.std = speed, std

    def mean_std(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pos = np.concatenate([self._feature(obs, "x"), self._feature(obs, "y")], axis=1)
        return self.speed * np.sign(pos), np.full_like(pos, self.std)


@register_prior
class RowPrior(GaussianPrior):
    """Algorithm 3: stay within the band ``y in [low, high]``.

    The paper writes sigma on the covariance diagonal; we read it as a standard
    deviation (0.1 outside the band, 1.0 inside; 1.0 along x).
    """

    name = "row"
    features = ("y",)

    def __init__(self, layout: FeatureLayout, band: tuple[float, float] = (-3.0, 3.0)) -> None:
        super().__init__(layout)
        if not band[0] < band[1]:
            raise ValueError(f"band must be (low, high) with low < high, got {band}")
        self.band = band

    def mean_std(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        y = self._feature(obs, "y")[:, 0]
        low, high = self.band
        above, below = y > high, y < low
        mean = np.zeros((len(y), 2))
        mean[:, 1] = np.where(above, -0.5, np.where(below, 0.5, 0.0))
        std = np.ones((len(y), 2))
        std[:, 1] = np.where(above | below, 0.1, 1.0)
        return mean, std


@dataclass(frozen=True)
class PurePursuitConfig:
    """The lane-keeping prior: pure pursuit's lookahead (``planner.pursuit``) and the Gaussian's widths."""

    lookahead_time: float = LOOKAHEAD_TIME  #: s; lookahead distance = lookahead_time * speed ...
    min_lookahead: float = MIN_LOOKAHEAD  #: ... but at least this, m
    steer_std: float = 0.1
    accel_std: float = 1.0

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("lookahead_time", "min_lookahead", "steer_std", "accel_std"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


@register_prior
class LaneKeepingPrior(GaussianPrior):
    """Appendix B.2: steering ``N(pure pursuit, 0.1)``, acceleration ``N(0, 1)``."""

    name = "lane_keeping"
    features = ("y", "heading", "speed")

    def __init__(self, layout: FeatureLayout, config: PurePursuitConfig = PurePursuitConfig()) -> None:
        super().__init__(layout)
        self.config = config

    def mean_std(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        y, heading, speed = (self._feature(obs, n)[:, 0] for n in ("y", "heading", "speed"))
        mean = np.zeros((len(obs), 2))
        mean[:, 1] = steer_unchecked(y, heading, speed, None, self.config.lookahead_time, self.config.min_lookahead,
                                     ROAD)  # the observations are checked
        std = np.empty_like(mean)
        std[:, 0], std[:, 1] = self.config.accel_std, self.config.steer_std
        return mean, std


def make_prior(name: str, layout: FeatureLayout) -> GaussianPrior:
    """Build a registered prior by name (``diagonal``, ``row``, ``lane_keeping``, ...) for an observation layout."""
    return prior_class(name)(layout)
