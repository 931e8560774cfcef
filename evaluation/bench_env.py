"""Environment steps per second: our vectorised traffic highway against highway-env.

Both run side by side in one process on comparable settings: 5 lanes, 20 other
vehicles (ours: the appendix B.3 traffic, about 31 vehicles in the 400 m window),
5 Hz control, continuous actions, random actions, no rendering. highway-env is
a benchmark-only extra (``pip install -e '.[bench]'``) and is imported here
only. Each measurement is repeated and the median is reported.

    python -m evaluation.bench_env --num-envs 64 --repeats 5
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import time

import gymnasium as gym
import numpy as np

import skills  # noqa: F401  (registers the skillplan environments)
from planner.fields import int_between, non_negative_int, positive_int, reader_may_stop

#: highway-env's highways, the peers ``HIGHWAY_ENV_CONFIG`` configures (its other ids, and ids not its own,
#: take other configs or none: CartPole-v1 was a TypeError traceback, skillplan/Highway-v0 a ValueError)
PEERS = ("highway-fast-v0", "highway-v0")
#: The most environments in our vector env: 100000 take about 1.6 GB (10**8 was a MemoryError traceback).
MAX_NUM_ENVS = 100_000
#: Actions drawn at a time, ahead of the steps they are timed for: their memory does not grow with the steps
#: (drawn for all 10**10 steps of 64 environments at once, they would have taken 9.3 TiB).
ACTION_CHUNK = 1 << 20

HIGHWAY_ENV_CONFIG = {
    "lanes_count": 5,
    "vehicles_count": 20,
    "policy_frequency": 5,
    # highway-env integrates its vehicles at this rate; 5 Hz (one sub-step per
    # action) is the lowest it allows and the fastest it runs.
    "simulation_frequency": 5,
    "action": {"type": "ContinuousAction"},
    # highway-env's default episode is 40 s; ours is 10 s (50 steps). Keeping the
    # peer's longer episodes means fewer of its costly resets: the conservative choice.
    "duration": 40,
    "offscreen_rendering": True,
}


def require_bench_extra(parser: argparse.ArgumentParser, module: str) -> None:
    """Refuse the run in one usage line, before any timing, unless the benchmark-only ``module`` imports."""
    try:
        importlib.import_module(module)
    except ImportError:
        parser.error(f"this benchmark needs {module}, a benchmark-only extra: pip install -e '.[bench]'")


def ours_steps_per_second(num_envs: int, n_steps: int, seed: int) -> float:
    """Environment steps per second of ``make_vec("skillplan/HighwayTraffic-v0")`` under random actions."""
    envs = gym.make_vec("skillplan/HighwayTraffic-v0", num_envs=num_envs)
    envs.reset(seed=seed)
    rng = np.random.default_rng(seed)
    chunk_steps = max(1, ACTION_CHUNK // num_envs)
    elapsed = 0.0
    for first in range(0, n_steps, chunk_steps):
        actions = rng.uniform(-1.0, 1.0, (min(chunk_steps, n_steps - first), num_envs, 2)).astype(np.float32)
        start = time.perf_counter()  # the steps alone are timed, not the drawing
        for step_actions in actions:
            envs.step(step_actions)
        elapsed += time.perf_counter() - start
    envs.close()
    return n_steps * num_envs / elapsed


def highway_env_steps_per_second(env_id: str, n_steps: int, seed: int) -> float:
    """Environment steps per second of highway-env under random actions (resets included)."""
    import highway_env  # noqa: F401  (bench-only extra, checked by main; registers highway-v0 etc.)

    env = gym.make(env_id, config=HIGHWAY_ENV_CONFIG, render_mode=None)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    start = time.perf_counter()
    for _ in range(n_steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return n_steps / elapsed


@reader_may_stop()
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="skillplan-bench-env", description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int_between(1, MAX_NUM_ENVS), default=64,
                        help=f"environments in our vector env (at most {MAX_NUM_ENVS})")
    parser.add_argument("--steps", type=positive_int, default=500, help="vector steps per repeat (ours)")
    parser.add_argument("--peer-steps", type=positive_int, default=200, help="steps per repeat (highway-env)")
    parser.add_argument("--peer", choices=PEERS, default=PEERS[0], help="highway-env id")
    parser.add_argument("--repeats", type=positive_int, default=5)
    parser.add_argument("--seed", type=non_negative_int, default=0)
    args = parser.parse_args(argv)
    require_bench_extra(parser, "highway_env")

    ours, peer = [], []
    for r in range(args.repeats):  # interleaved, so both see the same machine load
        ours.append(ours_steps_per_second(args.num_envs, args.steps, args.seed + r))
        peer.append(highway_env_steps_per_second(args.peer, args.peer_steps, args.seed + r))
    ours_median, peer_median = statistics.median(ours), statistics.median(peer)
    print(f"config: {args.num_envs} envs x {args.steps} steps (ours), {args.peer} {args.peer_steps} steps, "
          f"{args.repeats} repeats, highway-env config {HIGHWAY_ENV_CONFIG}")
    ours_name = f"skillplan/HighwayTraffic-v0 (vector, {args.num_envs} envs)"
    print(f"{ours_name:<48}{ours_median:12,.0f} env steps/s (median)")
    print(f"{'highway-env ' + args.peer:<48}{peer_median:12,.0f} env steps/s (median)")
    print(f"ratio: {ours_median / peer_median:,.0f}x (target: at least 500x)")


if __name__ == "__main__":
    main()
