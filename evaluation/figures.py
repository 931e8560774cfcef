"""Benchmark figures: success rate and samples per primitive set, and an example plan (Figure 9)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from evaluation.primitive_sets import PrimitiveSpec  # noqa: E402
from evaluation.runner import BenchmarkResult  # noqa: E402
from evaluation.scenarios import episode_seed, make_scenario  # noqa: E402
from planner.plot import plot_plan  # noqa: E402
from planner.search import PlanConfig, plan  # noqa: E402


def plot_summary(result: BenchmarkResult) -> plt.Figure:
    """Bars of success rate (with 95 % intervals) and of average samples per solved episode."""
    names = [r["name"] for r in result.results]
    rate = np.array([r["success_rate"] for r in result.results])
    ci = np.array([r["success_ci95"] for r in result.results])
    samples = [r["avg_samples"] or 0.0 for r in result.results]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.8), layout="constrained")
    x = np.arange(len(names))
    ax1.bar(x, 100 * rate, yerr=100 * np.abs(ci.T - rate), capsize=4, color="tab:blue")
    ax1.set(ylabel="success rate [%]", ylim=(max(0, 100 * ci[:, 0].min() - 10), 100.5), title="success (95 % CI)")
    ax2.bar(x, samples, color="tab:orange")
    ax2.set(ylabel="samples per solved episode", title="average samples")
    for ax in (ax1, ax2):
        ax.set_xticks(x, names, rotation=20, ha="right")
    cfg = result.config
    fig.suptitle(f"{cfg['episodes']} episodes, seed {cfg['seed']}, budget {cfg['budget']}")
    return fig


def plot_example(spec: PrimitiveSpec, run_seed: int, config: PlanConfig, episode: int = 0) -> plt.Figure:
    """One episode's plan with ``spec``'s primitives over its traffic, like the paper's Figure 9."""
    primitives = spec.load()
    scenario = make_scenario(run_seed, episode)
    result = plan(scenario, primitives, replace(config, seed=episode_seed(run_seed, episode) % 2**31))
    ax = plot_plan(scenario, result)
    outcome = "reached the goal lane" if result.success else f"failed ({result.reason})"
    ax.set_title(f"{primitives.name}: episode {episode}, lane {scenario.start_lane} -> {scenario.goal_lane}, "
                 f"{outcome} after {result.n_samples} samples")
    return ax.figure


def save_figures(result: BenchmarkResult, out_dir: Path, specs: list[PrimitiveSpec], config: PlanConfig) -> list[Path]:
    """Write ``summary.png`` and one ``example_<set>.png`` per primitive set into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "summary.png"]
    plot_summary(result).savefig(paths[0], dpi=120)
    for spec, record in zip(specs, result.results):
        path = out_dir / f"example_{record['name']}.png"
        plot_example(spec, result.config["seed"], config).savefig(path, dpi=120)
        paths.append(path)
    plt.close("all")
    return paths
