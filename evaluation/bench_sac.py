"""Gradient updates per second: this SAC + DIAYN discriminator vs Stable-Baselines3 SAC.

Both learners get the same problem: a 21-wide input (the 11-column highway observation
plus a one-hot of 10 skills), 2 actions, 2 x 300 tanh networks, batch 256, fp32,
a replay buffer prefilled with 10 000 transitions, the same torch thread count.
Ours runs ``DIAYN.update`` (discriminator step + SAC step with the pseudo-reward),
with the default foreach Adam and with ``fused_adam=True``;
SB3 runs ``SAC.train(gradient_steps=n)`` (its update alone, no discriminator).
The two are timed alternately, ``--repeats`` times, and medians are compared.

``--variants`` adds ways of running the same update that the profile
suggested and that did not pay off here: ``torch.compile`` of the loss (fp32),
matrix products in bfloat16 under ``torch.autocast`` (reduced precision), and,
with more than one thread, as many independent learners updating at once on
one thread each (the time per update of all of them together bounds what
running the independent parts of one update on separate cores could give).

``--loop`` times whole training loops instead, one gradient update per
environment step on the highway: SB3's ``learn`` (``train_freq=1``,
``gradient_steps=1``) on the single highway env versus ``DIAYN.iterate`` on its
vector env (``updates_per_iteration == steps_per_iteration``), so collection,
action selection and bookkeeping count too.

    python -m evaluation.bench_sac --updates 200 --repeats 5 --threads 1
    python -m evaluation.bench_sac --updates 200 --repeats 5 --threads 2 --variants
    python -m evaluation.bench_sac --loop --updates 500 --repeats 3 --threads 1
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from evaluation.bench_env import require_bench_extra
from planner.fields import positive_int, reader_may_stop, thread_count
from skills.diayn import DIAYN
from skills.presets import get_preset

PRESET = "highway_prior"  #: the skill preset whose learner and highway both benchmarks build
HIDDEN = (300, 300)
BATCH = 256
PREFILL = 10_000


def make_ours(seed: int = 0, fused_adam: bool = False) -> DIAYN:
    preset = get_preset(PRESET)
    diayn = DIAYN(preset.make_env(), preset.diayn, replace(preset.sac, fused_adam=fused_adam), seed=seed)
    assert preset.sac.hidden == HIDDEN and preset.sac.batch_size == BATCH
    diayn.collect(PREFILL)  # random actions (before learning_starts)
    return diayn


class _Dummy(gym.Env):
    """Only supplies spaces to SB3; never stepped."""

    def __init__(self, obs_dim: int) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)


def compiled(diayn: DIAYN) -> DIAYN:
    """``diayn`` with its loss (discriminator + SAC, forward and backward) compiled by ``torch.compile``."""
    diayn.update_losses = torch.compile(diayn.update_losses)  # type: ignore[method-assign]  # this variant only
    return diayn


def bfloat16_products(diayn: DIAYN) -> DIAYN:
    """``diayn`` with its loss computed under ``torch.autocast`` (matrix products in bfloat16)."""
    losses = diayn.update_losses

    def update_losses(batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        with torch.autocast("cpu", dtype=torch.bfloat16):
            loss, metrics = losses(batch)
        return loss.float(), metrics

    diayn.update_losses = update_losses  # type: ignore[method-assign]  # this variant only
    return diayn


def parallel_learners(n_learners: int) -> Callable[[int], None]:
    """``run(n)``: ``n`` fused-Adam updates shared among ``n_learners`` learners updating at once, one torch thread each."""
    learners = [make_ours(seed, fused_adam=True) for seed in range(n_learners)]

    def run(n: int) -> None:
        threads = torch.get_num_threads()
        torch.set_num_threads(1)  # process-wide: every learner's products run on its own thread alone
        try:
            with ThreadPoolExecutor(n_learners) as pool:
                shares = [n // n_learners + (i < n % n_learners) for i in range(n_learners)]
                for done in [pool.submit(learner.update, k) for learner, k in zip(learners, shares)]:
                    done.result()
        finally:
            torch.set_num_threads(threads)

    return run


def make_sb3(obs_dim: int, seed: int = 0, env: gym.Env | None = None) -> Any:
    """A Stable-Baselines3 ``SAC`` (the bench extra) at our sizes and settings, its buffer prefilled."""
    from stable_baselines3 import SAC as SB3SAC
    from stable_baselines3.common.logger import configure

    model = SB3SAC(
        "MlpPolicy", env or _Dummy(obs_dim), learning_rate=5e-4, buffer_size=PREFILL, batch_size=BATCH, tau=0.005,
        gamma=0.99, learning_starts=0, ent_coef="auto", target_entropy=-2.0, seed=seed, device="cpu",
        policy_kwargs={"net_arch": list(HIDDEN), "activation_fn": torch.nn.Tanh},
    )
    rng = np.random.default_rng(seed)
    for _ in range(PREFILL // 100):
        n = 100
        model.replay_buffer.extend(
            rng.normal(size=(n, 1, obs_dim)).astype(np.float32), rng.normal(size=(n, 1, obs_dim)).astype(np.float32),
            rng.uniform(-1, 1, (n, 1, 2)).astype(np.float32), rng.normal(size=(n, 1)).astype(np.float32),
            np.zeros((n, 1)), [[{}] for _ in range(n)],
        )
    model.set_logger(configure(folder=None, format_strings=[]))  # what learn() would set up
    return model


def loop_runners(updates: int) -> dict:
    """Whole training loops at one update per environment step (see the module docstring)."""
    preset = get_preset(PRESET)
    cfg = replace(preset.diayn, steps_per_iteration=updates, updates_per_iteration=updates, learning_starts=0)
    ours = DIAYN(preset.make_env(), cfg, preset.sac, seed=0)
    ours.collect(PREFILL)
    env = gym.make("skillplan/Highway-v0")
    sb3 = make_sb3(gym.spaces.flatdim(env.observation_space), env=env)
    sb3.learning_starts = 0
    return {
        "skillplan DIAYN.iterate (+ discriminator)": lambda n: ours.iterate(),
        "Stable-Baselines3 SAC.learn": lambda n: sb3.learn(total_timesteps=n, reset_num_timesteps=False),
    }


#: 256 x 300 x 300 products in one update of ours: forward through the hidden layer of the actor
#: (next and current observations), the target critics, the critics twice (replayed and policy
#: actions) and the discriminator (9); backward through the critics (input and weight gradients,
#: 4), the actor (2), the critics on the policy action (input gradient only, 2) and the
#: discriminator (2). The input and output layers are 10-70x smaller and not counted.
HIDDEN_PRODUCTS = 19


def matmul_floor(repeats: int = 200) -> float:
    """Seconds for ``HIDDEN_PRODUCTS`` hidden-layer products alone: no update can be faster at fp32."""
    x, w = torch.randn(BATCH, HIDDEN[0]), torch.randn(HIDDEN[0], HIDDEN[1])
    for _ in range(20):
        torch.mm(x, w)
    times = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats):
            torch.mm(x, w)
        times.append((time.perf_counter() - start) / repeats)
    return HIDDEN_PRODUCTS * float(np.median(times))


def time_updates(run: Callable[[int], object], n: int) -> float:
    start = time.perf_counter()
    run(n)
    return (time.perf_counter() - start) / n


@reader_may_stop()
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="skillplan-bench-sac", description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=positive_int, default=200, help="gradient updates per timed repeat")
    parser.add_argument("--repeats", type=positive_int, default=5)
    parser.add_argument("--threads", type=thread_count, default=1, help="torch threads for both learners")
    parser.add_argument("--loop", action="store_true", help="time whole training loops, 1 update per env step")
    parser.add_argument("--variants", action="store_true",
                        help="also time torch.compile, bfloat16 autocast and parallel-learner versions of the "
                             "fused-Adam update")
    args = parser.parse_args(argv)
    if args.loop and args.variants:
        parser.error("--variants times the update alone; it does not combine with --loop")
    num_envs = get_preset(PRESET).diayn.num_envs
    if args.loop and args.updates % num_envs:  # DIAYN.iterate steps all its environments together
        parser.error(f"--loop needs --updates a multiple of {num_envs} (the highway environments stepped together), "
                     f"got {args.updates}")
    require_bench_extra(parser, "stable_baselines3")
    torch.set_num_threads(args.threads)

    if args.loop:
        runners = loop_runners(args.updates)
    else:
        ours, fused = make_ours(), make_ours(fused_adam=True)
        sb3 = make_sb3(ours.sac.in_dim)
        runners = {
            "skillplan SAC + DIAYN discriminator": ours.update,
            "  the same, SACConfig(fused_adam=True)": fused.update,
        }
        if args.variants:
            runners["  fused, torch.compile of the loss"] = compiled(make_ours(fused_adam=True)).update
            runners["  fused, bfloat16 autocast (not fp32)"] = bfloat16_products(make_ours(fused_adam=True)).update
            if args.threads > 1:
                runners[f"  fused, {args.threads} learners at once, 1 thread each"] = parallel_learners(args.threads)
        runners["Stable-Baselines3 SAC (no discriminator)"] = lambda n: sb3.train(gradient_steps=n, batch_size=BATCH)
    for run in runners.values():  # warm up
        run(args.updates if args.loop else 20)
    times: dict[str, list[float]] = {name: [] for name in runners}
    for _ in range(args.repeats):
        for name, run in runners.items():
            times[name].append(time_updates(run, args.updates))
    mode = "training loop, 1 update per env step" if args.loop else "updates only"
    mode += ", fp32 unless marked"
    print(f"{mode}; torch {torch.__version__}, {args.threads} thread(s), 2 x {HIDDEN[0]} tanh, batch {BATCH}; "
          f"median of {args.repeats} x {args.updates} updates")
    medians = {name: float(np.median(t)) for name, t in times.items()}
    for name, t in medians.items():
        print(f"  {name:42s} {t * 1e3:7.2f} ms/update  {1 / t:7.1f} updates/s  (all: "
              + ", ".join(f"{x * 1e3:.2f}" for x in times[name]) + ")")
    *ours_t, sb3_t = medians.values()
    for name, t in zip(medians, ours_t):
        print(f"  ratio (updates/s, {name.strip()} / SB3): {sb3_t / t:.2f}x")
    if not args.loop:
        floor = matmul_floor()
        print(f"  floor: {HIDDEN_PRODUCTS} hidden-layer products alone take {floor * 1e3:.2f} ms, so no fp32 update "
              f"of this size beats SB3 by more than {sb3_t / floor:.2f}x on this machine")


if __name__ == "__main__":
    main()
