"""Benchmark scenarios: episode ``i`` of a run derives its own seed from the run seed and ``i``.

So every primitive set meets exactly the same traffic, start lane and goal lane,
whatever order or process the episodes run in (REFERENCE section 8).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from planner.fields import is_int
from planner.primitives import PrimitiveSet
from planner.scenario import Scenario
from planner.search import PlanConfig, PlanResult, check_plan_config, plan


def episode_seed(run_seed: int, episode: int) -> int:
    """The seed of ``episode`` in a run seeded ``run_seed`` (independent streams per episode)."""
    for name, value in (("run seed", run_seed), ("episode index", episode)):
        if not is_int(value) or value < 0:  # numpy's message ("expected non-negative integer") names neither
            raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
    return int(np.random.SeedSequence([run_seed, episode]).generate_state(1, dtype=np.uint64)[0])


def make_scenario(run_seed: int, episode: int) -> Scenario:
    """The lane-change scenario of ``episode`` in run ``run_seed``."""
    return Scenario.from_seed(episode_seed(run_seed, episode))


def plan_episode(primitives: PrimitiveSet, run_seed: int, episode: int, config: PlanConfig) -> tuple[Scenario, PlanResult]:
    """The scenario of ``episode`` and its plan; the search's own randomness is seeded from the episode too."""
    check_plan_config(config)  # before replace(), whose TypeError names neither the argument nor its type
    scenario = make_scenario(run_seed, episode)
    return scenario, plan(scenario, primitives, replace(config, seed=episode_seed(run_seed, episode) % 2**31))
