"""``skillplan-demo``: roll out each prior in its environment and save a PNG.

A first look for a newcomer: the lane-keeping prior holds its lane from a
perturbed start, the diagonal prior heads for the corners, the row prior keeps
to its band.
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from planner.fields import int_between, non_negative_int, path_option
from planner.plot import draw_lane_lines
from skills.envs import BatchVectorEnv, make_gridworld_vec, make_highway_vec
from skills.plot import MAX_ROLLOUTS, write_figure
from skills.priors import DiagonalPrior, GaussianPrior, LaneKeepingPrior, RowPrior


def prior_rollout(
    env: BatchVectorEnv, prior: GaussianPrior, rng: np.random.Generator, n_steps: int, start_noise: float,
) -> np.ndarray:
    """States visited by ``prior`` in the vector ``env``: ``(n_steps + 1, num_envs, state_dim)``."""
    env.reset(seed=int(rng.integers(2**31)))
    core = env.core
    core.states[:, :2] += rng.uniform(-start_noise, start_noise, core.states[:, :2].shape)
    obs, states = core.observe(), [core.states.copy()]
    for _ in range(n_steps):
        core.step(prior.sample(obs, rng))
        obs = core.observe()
        states.append(core.states.copy())
    return np.stack(states)


def draw_priors(n_rollouts: int, rng: np.random.Generator) -> plt.Figure:
    """A figure of ``n_rollouts`` rollouts of each prior: lane keeping on the highway, diagonal and row in the gridworld."""
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), gridspec_kw={"width_ratios": [2.2, 1, 1]})
    highway = make_highway_vec(n_rollouts, start_lane="random")
    paths = prior_rollout(highway, LaneKeepingPrior(highway.layout), rng, 48, start_noise=1.2)
    ax = axes[0]
    draw_lane_lines(ax)
    ax.plot(paths[:, :, 0], paths[:, :, 1])
    ax.set(title="lane-keeping prior (pure pursuit), highway", xlabel="x [m]", ylabel="y [m]")
    for ax, prior_cls, title in ((axes[1], DiagonalPrior, "diagonal prior"), (axes[2], RowPrior, "row prior")):
        grid = make_gridworld_vec(n_rollouts)
        paths = prior_rollout(grid, prior_cls(grid.layout), rng, 40, start_noise=4.0)
        ax.plot(paths[:, :, 0], paths[:, :, 1])
        ax.plot(paths[0, :, 0], paths[0, :, 1], "ko", ms=3)
        ax.set(title=f"{title}, gridworld", xlim=(-10.5, 10.5), ylim=(-10.5, 10.5), aspect="equal")
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="skillplan-demo", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=path_option, default="priors.png", help="image file to write (.png added when it has no extension)")
    parser.add_argument("--rollouts", type=int_between(1, MAX_ROLLOUTS), default=8, help="rollouts per prior")
    parser.add_argument("--seed", type=non_negative_int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    write_figure(parser, lambda: draw_priors(args.rollouts, rng), args.out, f"--rollouts {args.rollouts}")


if __name__ == "__main__":
    main()
