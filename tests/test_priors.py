"""The three priors: log-probabilities against scipy, and what their rollouts do."""

import numpy as np
import pytest
from scipy import stats

from planner import vehicle
from planner.road import ROAD
from skills.envs import make_gridworld_vec
from skills.gridworld import GridworldCore
from skills.highway import EGO_LAYOUT, TRAFFIC_LAYOUT, observe_ego
from skills import priors
from skills.diayn import DIAYNConfig
from skills.priors import (
    DiagonalPrior,
    GaussianPrior,
    LaneKeepingPrior,
    PurePursuitConfig,
    RowPrior,
    make_prior,
    register_prior,
)

GRID_LAYOUT = GridworldCore(1).layout
RNG = np.random.default_rng(0)


def grid_obs(n=500):
    return RNG.uniform(-10, 10, (n, 2))


def highway_obs(n=500, layout=EGO_LAYOUT):
    states = np.column_stack([RNG.uniform(0, 200, n), RNG.uniform(0, 18.5, n), RNG.normal(0, 0.1, n), RNG.uniform(15, 27, n)])
    ego = observe_ego(states)
    if layout is EGO_LAYOUT:
        return ego
    return np.concatenate([ego, RNG.normal(0, 10, (n, layout.dim - ego.shape[1]))], axis=1)


def expected_diagonal(obs):
    return 0.5 * np.sign(obs), np.full_like(obs, 0.2)


def expected_row(obs):
    y = obs[:, 1]
    mean_y = np.select([y > 3, y < -3], [-0.5, 0.5], 0.0)
    std_y = np.where(np.abs(y) > 3, 0.1, 1.0)
    return np.column_stack([np.zeros_like(y), mean_y]), np.column_stack([np.ones_like(y), std_y])


def expected_lane_keeping(obs):
    y, heading, speed = obs[:, 0], obs[:, 1], obs[:, 2]
    # Pure pursuit, written out: the goal point is on the lane centre, max(1 s * v, 5 m) ahead.
    lookahead = np.maximum(speed, 5.0)
    lateral = ROAD.lane_center(ROAD.lane_index(y)) - y
    alpha = np.arctan2(lateral, lookahead) - heading
    delta = np.arctan(2 * 4.0 * np.sin(alpha) / np.hypot(lookahead, lateral))
    mean = np.column_stack([np.zeros_like(y), np.clip(delta / 0.0524, -1, 1)])
    return mean, np.tile([1.0, 0.1], (len(y), 1))


CASES = [
    (DiagonalPrior(GRID_LAYOUT), grid_obs, expected_diagonal),
    (RowPrior(GRID_LAYOUT), grid_obs, expected_row),
    (LaneKeepingPrior(EGO_LAYOUT), highway_obs, expected_lane_keeping),
    (LaneKeepingPrior(TRAFFIC_LAYOUT), lambda: highway_obs(layout=TRAFFIC_LAYOUT), expected_lane_keeping),
]

IDS = ["diagonal", "row", "lane_keeping", "lane_keeping_traffic"]


@pytest.mark.parametrize("prior, make_obs, expected", CASES, ids=IDS)
def test_log_prob_matches_scipy_norm(prior, make_obs, expected):
    obs = make_obs()
    action = RNG.uniform(-1, 1, (len(obs), 2))
    mean, std = expected(obs)
    np.testing.assert_allclose(prior.mean_std(obs)[0], mean, atol=1e-6)
    np.testing.assert_allclose(prior.mean_std(obs)[1], std)
    truth = stats.norm.logpdf(action, loc=mean, scale=std).sum(axis=1)
    np.testing.assert_allclose(prior.log_prob(obs, action), truth, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("prior, make_obs, expected", CASES, ids=IDS)
def test_samples_are_clipped_draws_of_the_gaussian(prior, make_obs, expected):
    obs = np.repeat(make_obs()[:1], 20_000, axis=0)
    samples = prior.sample(obs, np.random.default_rng(1))
    assert samples.shape == (20_000, 2) and np.all(np.abs(samples) <= 1.0)
    mean, std = expected(obs[:1])
    for k in range(2):
        lo, hi = stats.norm.cdf([-1, 1], mean[0, k], std[0, k])  # mass clipped to -1 and 1
        assert np.mean(samples[:, k] == -1.0) == pytest.approx(lo, abs=0.01)
        assert np.mean(samples[:, k] == 1.0) == pytest.approx(1 - hi, abs=0.01)
        inside = samples[:, k][np.abs(samples[:, k]) < 1]
        if len(inside) > 1000 and std[0, k] < 0.5:  # unclipped draws keep mean and std
            assert inside.mean() == pytest.approx(mean[0, k], abs=0.01)
            assert inside.std() == pytest.approx(std[0, k], rel=0.05)


@pytest.mark.parametrize("lane", range(5))
@pytest.mark.parametrize("offset", [1.0, -1.0])
def test_pure_pursuit_rollouts_converge_to_the_lane_centre_within_5_s(lane, offset):
    prior = LaneKeepingPrior(EGO_LAYOUT)
    state = np.array([[0.0, ROAD.lane_center(lane) + offset, 0.0, 21.0]])
    offsets = []
    for _ in range(50):  # 10 s
        state = vehicle.step(state, prior.mean_std(observe_ego(state))[0])
        offsets.append(ROAD.lane_offset(state[0, 1]))
        assert ROAD.lane_index(state[0, 1]) == lane  # never leaves its lane
    offsets = np.abs(offsets)
    assert offsets[24] < 0.2  # after 25 steps = 5 s
    assert np.all(offsets[24:] < 0.2)  # and stays there
    assert offsets[-1] < 0.01


def gridworld_rollouts(prior_cls, starts, seed=0, n_steps=40):
    envs = make_gridworld_vec(len(starts))
    envs.reset(seed=seed)
    core, prior, rng = envs.core, prior_cls(envs.layout), np.random.default_rng(seed)
    core.states[:] = starts
    states = [core.states.copy()]
    for _ in range(n_steps):
        core.step(prior.sample(core.observe(), rng))
        states.append(core.states.copy())
    return np.stack(states, axis=1)  # (N, T + 1, 2)


def test_diagonal_prior_rollouts_end_in_the_matching_corner():
    n = 400
    quadrant = RNG.choice([-1.0, 1.0], (n, 2))
    starts = quadrant * RNG.uniform(0.3, 0.7, (n, 2))  # near the origin, in a known quadrant
    final = gridworld_rollouts(DiagonalPrior, starts)[:, -1]
    np.testing.assert_array_equal(np.sign(final), quadrant)
    assert np.all(np.abs(final) > 9.0)  # within 1 m of the corner in both coordinates


def test_diagonal_prior_rollouts_from_the_origin_reach_all_four_corners():
    final = gridworld_rollouts(DiagonalPrior, np.zeros((400, 2)))[:, -1]
    assert np.all(np.abs(final) > 9.0)
    corners, counts = np.unique(np.sign(final), axis=0, return_counts=True)
    assert len(corners) == 4 and counts.min() > 60  # about 100 each


def test_row_prior_keeps_y_near_the_band():
    """Clipped steps are at most 1, and outside the band the prior pushes back at 0.5 per step, so
    ``|y| <= 4`` always, no excursion outside [-3, 3] lasts more than 5 steps, and most time is inside."""
    y = gridworld_rollouts(RowPrior, np.zeros((400, 2)))[:, :, 1]
    assert np.abs(y).max() <= 4.0
    outside = np.abs(y) > 3.0
    assert outside.mean() < 0.2
    run = np.zeros(len(y), dtype=int)
    for t in range(y.shape[1]):
        run = np.where(outside[:, t], run + 1, 0)
        assert run.max() <= 5
    # x is free: its spread dwarfs y's.
    x = gridworld_rollouts(RowPrior, np.zeros((400, 2)), seed=1)[:, -1, 0]
    assert x.std() > 3.0 and np.abs(x).max() > 8.0


def test_make_prior_by_name():
    assert isinstance(make_prior("lane_keeping", EGO_LAYOUT), LaneKeepingPrior)
    assert isinstance(make_prior("diagonal", GRID_LAYOUT), DiagonalPrior)
    with pytest.raises(ValueError, match="unknown prior 'straight'"):
        make_prior("straight", EGO_LAYOUT)


def test_bad_input_raises_value_error_naming_it():
    prior = DiagonalPrior(GRID_LAYOUT)
    obs, action = np.zeros((3, 2)), np.zeros((3, 2))
    with pytest.raises(ValueError, match="observation for prior 'diagonal'.*NaN"):
        prior.log_prob(np.array([[np.nan, 0.0]]), action[:1])
    with pytest.raises(ValueError, match="observation for prior 'diagonal'.*NaN or infinite"):
        prior.sample(np.array([[np.inf, 0.0]]), RNG)
    with pytest.raises(ValueError, match=r"observation for prior 'diagonal' must have shape \(N, 2\)"):
        prior.sample(np.zeros((3, 5)), RNG)
    for rng in ("1", 1.5, np.random):  # an AttributeError ('str' object has no attribute 'standard_normal') before
        with pytest.raises(TypeError, match="prior 'diagonal': rng must be a numpy Generator or RandomState, an integer"):
            prior.sample(obs, rng)
    with pytest.raises(ValueError, match="prior 'diagonal': rng seed must be >= 0, got -1"):
        prior.sample(obs, -1)
    # Seeds and None are taken as SkillSet.act takes them: a new generator for this call.
    np.testing.assert_array_equal(prior.sample(obs, 3), prior.sample(obs, np.random.default_rng(3)))
    assert prior.sample(obs, None).shape == prior.sample(obs, np.random.RandomState(0)).shape == (3, 2)
    with pytest.raises(ValueError, match="action for prior 'diagonal'.*NaN"):
        prior.log_prob(obs, np.array([[0.0, 0.0], [np.nan, 0.0], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="action for prior 'diagonal' must be an array of real numbers, got dtype complex"):
        prior.log_prob(obs, action + 1j)
    with pytest.raises(ValueError, match="observation for prior 'diagonal' must be an array of real numbers"):
        prior.log_prob([["x", "y"]] * 3, action)
    with pytest.raises(ValueError, match=r"action for prior 'diagonal' must have shape \(3, 2\)"):
        prior.log_prob(obs, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="prior 'lane_keeping' needs observation feature.*heading, speed"):
        LaneKeepingPrior(GRID_LAYOUT)
    with pytest.raises(ValueError, match="prior 'diagonal' needs observation feature.*x"):
        DiagonalPrior(EGO_LAYOUT)
    with pytest.raises(ValueError, match="band"):
        RowPrior(GRID_LAYOUT, band=(3.0, -3.0))
    with pytest.raises(ValueError, match="steer_std"):
        PurePursuitConfig(steer_std=0.0)


def test_row_prior_band_edges_are_inside_the_band():
    """y = -3 and y = 3 are in the band [-3, 3] (mean 0, std 1); just outside they are not."""
    obs = np.array([[0.0, 3.0], [0.0, -3.0], [0.0, 3.001], [0.0, -3.001]])
    mean, std = RowPrior(GRID_LAYOUT).mean_std(obs)
    np.testing.assert_array_equal(mean[:, 1], [0.0, 0.0, -0.5, 0.5])
    np.testing.assert_array_equal(std[:, 1], [1.0, 1.0, 0.1, 0.1])


def test_a_registered_prior_is_known_by_name(straight_prior):
    StraightPrior = straight_prior
    with pytest.raises(ValueError, match=r"unknown prior 'straight'.*register_prior\(YourPrior\)"):
        DIAYNConfig(prior="straight")
    with pytest.raises(ValueError, match=r"unknown prior 'straight'.*register_prior"):
        make_prior("straight", EGO_LAYOUT)
    assert register_prior(StraightPrior) is StraightPrior
    assert register_prior(StraightPrior) is StraightPrior  # again: nothing changes
    assert isinstance(make_prior("straight", EGO_LAYOUT), StraightPrior)
    assert DIAYNConfig(prior="straight").prior == "straight"
    for given in (StraightPrior, StraightPrior(EGO_LAYOUT)):  # the class or an instance: told to pass its name
        with pytest.raises(ValueError, match=r"prior takes a registered prior's name \(prior='straight' once"):
            DIAYNConfig(prior=given)

    def define():  # a notebook cell that defines the prior, run twice
        class Again(GaussianPrior):
            name = "again"
            features = ("heading",)
            mean_std = StraightPrior.mean_std
        return Again

    first, second = define(), define()
    register_prior(first)
    assert register_prior(second) is second and priors.PRIORS["again"] is second


def test_register_prior_refuses_what_would_fail_later(straight_prior):
    StraightPrior = straight_prior

    class Clash(StraightPrior):
        name = "lane_keeping"

    class Unnamed(StraightPrior):
        pass

    class NoMeanStd(GaussianPrior):
        name = "no_mean_std"

    class OneFeature(StraightPrior):
        name = "one_feature"
        features = "heading"

    with pytest.raises(ValueError, match=r"'lane_keeping' is already registered \(skills\.priors\.LaneKeepingPrior\)"):
        register_prior(Clash)
    with pytest.raises(ValueError, match="Unnamed must set its own class attribute name"):
        register_prior(Unnamed)
    with pytest.raises(ValueError, match="NoMeanStd does not define mean_std"):
        register_prior(NoMeanStd)
    with pytest.raises(ValueError, match="features must be a tuple of observation feature names, got 'heading'"):
        register_prior(OneFeature)

    class NeedsWidth(StraightPrior):
        name = "needs_width"

        def __init__(self, layout, width):
            super().__init__(layout)

    with pytest.raises(ValueError, match=r"prior 'needs_width': training builds it as .*NeedsWidth\(layout\).*"
                                         r"missing a required argument: 'width'.*give its other parameters defaults"):
        register_prior(NeedsWidth)
    for not_a_prior in (GaussianPrior, int, "straight", StraightPrior(EGO_LAYOUT)):
        with pytest.raises(TypeError, match="register_prior takes a subclass of skills.priors.GaussianPrior"):
            register_prior(not_a_prior)
    assert priors.PRIORS["lane_keeping"] is LaneKeepingPrior and "no_mean_std" not in priors.PRIORS
    assert "needs_width" not in priors.PRIORS


class BadPrior(GaussianPrior):
    """``mean_std`` returns what it is given, to break each of its promises in turn."""

    name = "bad"

    def __init__(self, layout, mean, std):
        super().__init__(layout)
        self.mean, self.std = mean, std

    def mean_std(self, obs):
        return self.mean, self.std


@pytest.mark.parametrize("mean, std, message", [
    (np.zeros((3, 2)), np.array([[0.3, 0.3], [0.3, 0.0], [0.3, 0.3]]),
     r"prior 'bad': mean_std returned std <= 0 \(first 0.0 at index \[1, 1\]\)"),
    (np.zeros((3, 2)), np.full((3, 2), -0.1), r"prior 'bad': mean_std returned std <= 0"),
    (np.zeros((3, 2)), np.full((3, 2), np.nan), r"prior 'bad': mean_std's std contains NaN or infinite"),
    (np.full((3, 2), np.inf), np.ones((3, 2)), r"prior 'bad': mean_std's mean contains NaN or infinite"),
    (np.zeros((3, 2)), np.ones((3, 2)) * np.inf, r"prior 'bad': mean_std's std contains NaN or infinite"),
    (np.zeros(3), np.ones((3, 2)), r"prior 'bad': mean_std's mean must have shape \(3, 2\), got \(3,\)"),
    (np.zeros((3, 2)), np.ones((1, 2)), r"prior 'bad': mean_std's std must have shape \(3, 2\), got \(1, 2\)"),
], ids=["std-zero", "std-negative", "std-nan", "mean-inf", "std-inf", "mean-1d", "std-one-row"])
def test_a_prior_whose_mean_std_breaks_its_promise_is_refused_by_name(mean, std, message):
    prior, obs = BadPrior(GRID_LAYOUT, mean, std), np.zeros((3, 2))
    with pytest.raises(ValueError, match=message):
        prior.log_prob(obs, np.zeros((3, 2)))
    with pytest.raises(ValueError, match=message):
        prior.sample(obs, RNG)


def test_mean_std_may_return_lists():
    prior = BadPrior(GRID_LAYOUT, [[0.0, 0.0]], [[1.0, 1.0]])
    assert prior.log_prob(np.zeros((1, 2)), np.zeros((1, 2)))[0] == pytest.approx(2 * stats.norm.logpdf(0.0))
