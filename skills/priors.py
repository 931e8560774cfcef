"""Priors: stochastic policies a user already trusts, over normalised actions.

Each prior is a diagonal Gaussian ``N(mean(obs), std(obs))`` over the action
``u in [-1, 1]^2`` (REFERENCE section 6). ``log_prob`` is evaluated at the action
actually executed, i.e. after the policy's tanh squashing; ``sample`` draws from
the Gaussian and clips to ``[-1, 1]``, as the actuators would. Priors read the
observation by feature name, so the lane-keeping prior works with and without
traffic features.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner import vehicle
from planner.fields import check_fields, check_finite, check_shape
from planner.road import ROAD, Road
from skills.features import FeatureLayout

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


class GaussianPrior:
    """Base class: subclasses give ``mean_std(obs) -> (mean, std)``, both ``(B, 2)``."""

    name = "gaussian"
    features: tuple[str, ...] = ()  #: observation features the prior reads

    def __init__(self, layout: FeatureLayout) -> None:
        missing = [n for n in self.features if n not in layout.names]
        if missing:
            raise ValueError(f"prior {self.name!r} needs observation feature(s) {', '.join(missing)}, not in {layout!r}")
        self.layout = layout

    def mean_std(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def _check(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)
        check_shape(f"observation for prior {self.name!r}", obs, (None, self.layout.dim))
        check_finite(f"observation for prior {self.name!r}", obs)
        return obs

    def log_prob(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """``log pi_prior(action | obs)`` for ``(B, obs_dim)``, ``(B, 2)``: shape ``(B,)``."""
        mean, std = self.mean_std(self._check(obs))
        action = np.asarray(action, dtype=float)
        check_shape(f"action for prior {self.name!r}", action, (len(mean), vehicle.ACTION_DIM))
        check_finite(f"action for prior {self.name!r}", action)
        z = (action - mean) / std
        return np.sum(-0.5 * z**2 - np.log(std) - _LOG_SQRT_2PI, axis=-1)

    def sample(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw ``(B, 2)`` actions, clipped to ``[-1, 1]``."""
        mean, std = self.mean_std(self._check(obs))
        return np.clip(mean + std * rng.standard_normal(mean.shape), -1.0, 1.0)

    def _feature(self, obs: np.ndarray, name: str) -> np.ndarray:
        return obs[:, self.layout.columns(name)]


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
    """Pure-pursuit lane keeping (appendix B.2) and its Gaussian widths."""

    #: lookahead distance = lookahead_time * speed (REFERENCE: "proportional to speed"; 1 s brings the
    #: ego from 1 m off centre to within 0.2 m in under 5 s in every lane, tests/test_priors.py) ...
    lookahead_time: float = 1.0
    min_lookahead: float = 5.0  #: ... but at least this, m (a floor for low speeds)
    steer_std: float = 0.1
    accel_std: float = 1.0

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("lookahead_time", "min_lookahead", "steer_std", "accel_std"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


def pure_pursuit_steer(
    y: np.ndarray, heading: np.ndarray, speed: np.ndarray, config: PurePursuitConfig = PurePursuitConfig(),
    road: Road = ROAD,
) -> np.ndarray:
    """Normalised steering that tracks the centre line of the current lane (Coulter 1992).

    The goal point lies on the centre line one lookahead distance ahead; the
    steering angle of the arc through it is ``atan(2 L sin(alpha) / l_d)``.
    """
    for name, value in (("y", y), ("heading", heading), ("speed", speed)):
        check_finite(f"pure pursuit {name}", np.asarray(value))  # NaN would give a NaN steering, silently
    return _pure_pursuit_steer(y, heading, speed, config, road)


def _pure_pursuit_steer(
    y: np.ndarray, heading: np.ndarray, speed: np.ndarray, config: PurePursuitConfig, road: Road
) -> np.ndarray:
    """``pure_pursuit_steer`` of inputs already checked (the prior's observations are)."""
    lookahead = np.maximum(config.lookahead_time * speed, config.min_lookahead)
    lateral = -road.lane_offset(y)
    alpha = np.arctan2(lateral, lookahead) - heading
    distance = np.hypot(lookahead, lateral)
    delta = np.arctan(2.0 * vehicle.WHEELBASE * np.sin(alpha) / distance)
    return np.clip(delta / vehicle.MAX_STEER, -1.0, 1.0)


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
        mean[:, 1] = _pure_pursuit_steer(y, heading, speed, self.config, ROAD)
        std = np.empty_like(mean)
        std[:, 0], std[:, 1] = self.config.accel_std, self.config.steer_std
        return mean, std


PRIORS: dict[str, type[GaussianPrior]] = {
    cls.name: cls for cls in (DiagonalPrior, RowPrior, LaneKeepingPrior)
}


def make_prior(name: str, layout: FeatureLayout) -> GaussianPrior:
    """Build a prior by name (``diagonal``, ``row``, ``lane_keeping``) for an observation layout."""
    if name not in PRIORS:
        raise ValueError(f"unknown prior {name!r}; known: {', '.join(PRIORS)}")
    return PRIORS[name](layout)
