"""The benchmark runner: every primitive set plans on the same seeded scenarios.

``run_benchmark`` is the library entry point; ``plan-bench`` prints what it
returns. Episodes are split over a process pool in a fixed order, so results
(all but the timings) are identical for any number of workers.
"""

from __future__ import annotations

import pickle
import time
from collections import defaultdict
from collections.abc import Container, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from evaluation.primitive_sets import Entry, PrimitiveSpec, load_entry, provenance
from evaluation.scenarios import episode_seed, plan_episode
from evaluation.stats import mean_interval, paired_comparison, wilson_interval
from planner import vehicle
from planner.fields import is_bool, is_int
from planner.primitives import PRIMITIVE_SET_MEMBERS, PrimitiveSet
from planner.search import PlanConfig, check_plan_config, check_primitive_set

#: record fields that are wall-clock measurements: they differ between runs of the same seed
TIMING_FIELDS = ("t_primitives", "t_collision", "t_search", "us_per_sample", "us_per_sample_total", "wall_s")


@dataclass
class BenchmarkResult:
    """What one benchmark run produced: shared settings, one summary and episode list per set,
    and a paired comparison of every two sets (``a`` ran before ``b``)."""

    config: dict
    results: list[dict] = field(default_factory=list)
    episodes: dict[str, list[dict]] = field(default_factory=dict)
    comparisons: list[dict] = field(default_factory=list)

    def to_json(self) -> dict:
        """The JSON document of REFERENCE section 9, plus the comparisons (episodes go to CSV)."""
        return {"config": self.config, "results": self.results, "comparisons": self.comparisons}


def run_episode(primitives: PrimitiveSet, run_seed: int, episode: int, config: PlanConfig) -> dict:
    """Plan on scenario ``episode`` of run ``run_seed``; return its per-episode record."""
    scenario, result = plan_episode(primitives, run_seed, episode, config)
    return {
        "episode": episode,
        "scenario_seed": episode_seed(run_seed, episode),
        "start_lane": scenario.start_lane,
        "goal_lane": scenario.goal_lane,
        "success": result.success,
        "reason": result.reason or "",
        "samples": result.n_samples,
        "t_primitives": result.t_primitives,
        "t_collision": result.t_collision,
        "t_search": result.t_search,
    }


def warm_up(primitives: PrimitiveSet, config: PlanConfig) -> None:
    """Plan one scenario untimed, so that compiled code is ready before any episode is timed.

    The first call of each numba function compiles it, or loads it from the
    cache; in a fresh install that took seconds and counted as primitive time.
    """
    plan_episode(primitives, 0, 0, config)


# One primitive set per worker process, loaded once by the pool's initializer.
_worker_set: PrimitiveSet | None = None


def _init_worker(entry: Entry, config: PlanConfig) -> None:
    """A pool worker's start: one torch thread, ``entry`` loaded as this process's set and warmed up."""
    global _worker_set
    import torch

    torch.set_num_threads(1)
    _worker_set = load_entry(entry)
    warm_up(_worker_set, config)


def _run_chunk(args: tuple[list[int], int, PlanConfig]) -> list[dict]:
    """In a pool worker: the records of ``episodes`` of run ``run_seed``, planned with this process's set."""
    episodes, run_seed, config = args
    assert _worker_set is not None
    return [run_episode(_worker_set, run_seed, i, config) for i in episodes]


def _outcome(records: list[dict]) -> dict:
    """Episodes, successes, success rate and average samples per solved episode of non-empty ``records``."""
    successes = sum(r["success"] for r in records)
    solved = _solved_samples(records)
    return {
        "episodes": len(records),
        "successes": successes,
        "success_rate": successes / len(records),
        "avg_samples": float(np.mean(solved)) if solved else None,
    }


def _solved_samples(records: list[dict]) -> list[float]:
    """The sample counts of the episodes of ``records`` that found a plan."""
    return [r["samples"] for r in records if r["success"]]


def by_lane_distance(records: list[dict]) -> dict[str, dict]:
    """``_outcome`` per lane distance ``|goal_lane - start_lane|`` (keys are strings, for JSON).

    The average samples of a set mix short and long lane changes; split by
    distance they show where a set is cheap (one-lane moves) and where it is not.
    """
    groups: dict[int, list[dict]] = defaultdict(list)
    for r in records:
        groups[abs(r["goal_lane"] - r["start_lane"])].append(r)
    return {str(d): _outcome(groups[d]) for d in sorted(groups)}


def summarise(name: str, entry: Entry, n_primitives: int, records: list[dict], wall_s: float) -> dict:
    """The result record of one primitive set: REFERENCE section 9's fields and more.

    Beyond the contract: the intervals of success and of samples per solved
    episode, the planner's whole time per sample, where the set came from, and
    the outcome per lane distance. ``us_per_sample`` is the time in the set's
    ``rollout`` calls per sample; ``us_per_sample_total`` adds the planner's
    collision checks and bookkeeping. ``wall_s`` is the elapsed time of the
    set's whole run, worker start-up and warm-up plans included, so it depends
    on ``workers``.
    """
    outcome, described = _outcome(records), provenance(entry)
    total_samples = max(sum(r["samples"] for r in records), 1)
    t_prim = sum(r["t_primitives"] for r in records)
    t_all = t_prim + sum(r["t_collision"] + r["t_search"] for r in records)
    low, high = wilson_interval(outcome["successes"], len(records))
    return {
        "name": name,
        "kind": described["kind"],
        "n_primitives": int(n_primitives),  # a user's set may declare a numpy integer
        **outcome,
        "success_ci95": [low, high],
        "samples_ci95": mean_interval(_solved_samples(records)),
        "us_per_sample": 1e6 * t_prim / total_samples,
        "us_per_sample_total": 1e6 * t_all / total_samples,
        "wall_s": wall_s,
        **{k: v for k, v in described.items() if k != "kind"},
        "by_lane_distance": by_lane_distance(records),
    }


#: The most episodes one run plans per set: its records stay in memory, and a pool of workers gets its whole
#: job list at once (10**20 episodes used to grow without bound before the first was planned). A longer
#: study is several runs with different seeds.
MAX_EPISODES = 100_000


def check_run_settings(episodes: int, seed: int, workers: int) -> None:
    """Refuse run settings ``run_benchmark`` cannot use (callers check them before any long set-up)."""
    for name, value, minimum in (("episodes", episodes, 1), ("seed", seed, 0), ("workers", workers, 1)):
        if not is_int(value):
            raise ValueError(f"{name} must be an integer, got {value!r}")
        if value < minimum:
            raise ValueError(f"{name} must be >= {minimum}, got {value}")
    if episodes > MAX_EPISODES:
        raise ValueError(f"episodes must be at most {MAX_EPISODES} per run (run more seeds for more), got {episodes}")


def _check_entries(primitive_sets: list[Entry], workers: int) -> None:
    """Refuse an empty list, an entry that is neither a ``PrimitiveSpec`` nor a ``PrimitiveSet``, and,
    with ``workers > 1``, a user's set that cannot be pickled to the workers."""
    if not primitive_sets:
        raise ValueError("no primitive set to benchmark")
    for entry in primitive_sets:
        if not isinstance(entry, (PrimitiveSpec, PrimitiveSet)):
            if any(hasattr(entry, m) for m in PRIMITIVE_SET_MEMBERS if m != "name"):  # meant as a set (a Path has a name)
                check_primitive_set(entry)
            raise ValueError(f"run_benchmark takes PrimitiveSpec entries, e.g. PrimitiveSpec('skills', 'diayn'), "
                             f"or primitive sets (planner.primitives.PrimitiveSet); got {entry!r}")
        if workers > 1 and not isinstance(entry, PrimitiveSpec):
            try:
                pickle.dumps(entry)
            except Exception as exc:  # pickling raises many types
                raise ValueError(f"primitive set {getattr(entry, 'name', entry)!r} cannot be sent to worker processes "
                                 f"({type(exc).__name__}: {exc}); define its class at module level (no lambdas "
                                 f"or local functions in it), or run it with workers=1") from None


def _run_episodes(
    entry: Entry, primitives: PrimitiveSet, episodes: int, seed: int, config: PlanConfig, workers: int, bar: tqdm,
) -> list[dict]:
    """The records of episodes ``0 .. episodes - 1`` of one set, in episode order: planned here with
    ``primitives`` (``workers == 1``, warmed up already), or in chunks by a pool whose workers each load
    and warm up ``entry``."""
    if workers == 1:
        records = []
        for i in range(episodes):
            records.append(run_episode(primitives, seed, i, config))
            bar.update()
        return records
    chunk = max(1, min(25, episodes // (4 * workers)))
    jobs = [(list(range(a, min(a + chunk, episodes))), seed, config) for a in range(0, episodes, chunk)]
    records = []
    # no more processes than chunks: a pool forks all its workers at once, and idle ones only cost memory
    with ProcessPoolExecutor(min(workers, len(jobs)), initializer=_init_worker, initargs=(entry, config)) as pool:
        for part in pool.map(_run_chunk, jobs):
            records.extend(part)
            bar.update(len(part))
    return records


def _timed_warm_up(entry: Entry, primitives: PrimitiveSet, config: PlanConfig, workers: int) -> float:
    """Seconds ``warm_up`` took on the set. With workers, a set of the user's own is warmed up on a copy, so
    that the workers get it as it was given (a set building state on its first rollout, picklable or not,
    reaches them as it would without this warm-up)."""
    start = time.perf_counter()
    on_a_copy = workers > 1 and not isinstance(entry, PrimitiveSpec)
    warm_up(pickle.loads(pickle.dumps(primitives)) if on_a_copy else primitives, config)
    return time.perf_counter() - start


def _shared_settings(episodes: int, seed: int, config: PlanConfig) -> dict:
    """The settings every set of a run shares, as the result's ``config`` record reports them."""
    return {"episodes": int(episodes), "seed": int(seed), "budget": config.budget, "horizon_steps": config.horizon,
            "epsilon": config.epsilon, "expand": config.expand, "lattice": list(config.lattice) or None,
            "dt": vehicle.DT}


def unique_name(name: str, taken: Container[str]) -> str:
    """``name``, or ``"name (2)"``, ``"name (3)"``, ... if it is taken (two files both called skills.pt:
    their rows are kept apart)."""
    unique, k = name, 2
    while unique in taken:
        unique, k = f"{name} ({k})", k + 1
    return unique


def run_benchmark(
    primitive_sets: Iterable[Entry],
    episodes: int,
    seed: int = 0,
    config: PlanConfig = PlanConfig(),
    workers: int = 1,
    progress: bool = False,
) -> BenchmarkResult:
    """Plan ``episodes`` scenarios of run ``seed`` with every primitive set; return the records.

    Each entry is a ``PrimitiveSpec`` (loaded in every worker) or any ``PrimitiveSet``
    (a user's own, reported as kind ``"custom"``; with ``workers > 1`` it is pickled
    to the workers). Episode ``i``'s scenario and its search's own random draws are
    seeded from ``(seed, i)``, so ``config.seed`` must stay at its default 0.
    """
    check_run_settings(episodes, seed, workers)
    check_plan_config(config)
    if not is_bool(progress):  # the string "no" is truthy: it would draw the bars
        raise ValueError(f"progress must be True or False, got {progress!r}")
    # One entry: list() would fail on it, or split a name into letters.
    if isinstance(primitive_sets, (str, PrimitiveSpec, PrimitiveSet)):
        raise ValueError(f"run_benchmark takes a list of primitive sets, got one: {primitive_sets!r}; "
                         f"pass it in a list")
    primitive_sets = list(primitive_sets)  # a generator would be used up by the checks below
    if config.seed != PlanConfig.seed:
        raise ValueError(f"run_benchmark seeds each episode's search from the run seed (seed=...); "
                         f"config.seed={config.seed} would be ignored, leave it at {PlanConfig.seed}")
    _check_entries(primitive_sets, workers)
    out = BenchmarkResult(config=_shared_settings(episodes, seed, config))
    # Load and warm up every set up front, so that a bad file, or a set that fails its first plan, fails
    # here with its own error: before any long run starts, and not as a broken pool of workers.
    loaded = [load_entry(entry) for entry in primitive_sets]
    warm_s = [_timed_warm_up(entry, primitives, config, workers) for entry, primitives in zip(primitive_sets, loaded)]
    for entry, primitives, warm in zip(primitive_sets, loaded, warm_s):
        bar = tqdm(total=episodes, desc=primitives.name, disable=not progress, unit="ep", leave=True)
        start = time.perf_counter()
        records = _run_episodes(entry, primitives, episodes, seed, config, workers, bar)
        bar.close()
        # wall_s includes the warm-up plan, as the workers' start-up and warm-up count with workers > 1
        wall = time.perf_counter() - start + (warm if workers == 1 else 0.0)
        name = unique_name(primitives.name, out.episodes)
        out.results.append(summarise(name, entry, primitives.n_primitives, records, wall))
        out.episodes[name] = records
    names = list(out.episodes)
    out.comparisons = [{"a": a, "b": b, **paired_comparison(out.episodes[a], out.episodes[b])}
                       for i, a in enumerate(names) for b in names[i + 1:]]
    return out
