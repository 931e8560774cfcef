"""Benchmark figures: success rate and samples per primitive set, and an example plan (Figure 9)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import cast

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from evaluation.primitive_sets import Entry, load_entry  # noqa: E402
from evaluation.runner import BenchmarkResult, unique_name  # noqa: E402
from evaluation.scenarios import plan_episode  # noqa: E402
from planner.plot import plot_plan  # noqa: E402
from planner.search import PlanConfig  # noqa: E402


def _error_bars(values: np.ndarray, intervals: Sequence[Sequence[float] | None]) -> np.ndarray:
    """``(2, n)`` distances from each value down and up to its interval (0 where there is none)."""
    bounds = np.array([iv if iv is not None else [v, v] for v, iv in zip(values, intervals)], dtype=float)
    return np.abs(bounds.T - values)


def plot_summary(result: BenchmarkResult) -> plt.Figure:
    """Bars of success rate and of average samples per solved episode, both with 95 % intervals."""
    names = [r["name"] for r in result.results]
    rate = 100 * np.array([r["success_rate"] for r in result.results])
    rate_ci = [[100 * b for b in r["success_ci95"]] for r in result.results]
    samples = np.array([r["avg_samples"] or 0.0 for r in result.results])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.8), layout="constrained")
    x = np.arange(len(names))
    ax1.bar(x, rate, yerr=_error_bars(rate, rate_ci), capsize=4, color="tab:blue")
    ax1.set(ylabel="success rate [%]", ylim=(max(0, min(lo for lo, _ in rate_ci) - 10), 100.5),
            title="success (95 % CI)")
    ax2.bar(x, samples, yerr=_error_bars(samples, [r.get("samples_ci95") for r in result.results]),
            capsize=4, color="tab:orange")
    ax2.set(ylabel="samples per solved episode", title="average samples (95 % CI)")
    for ax in (ax1, ax2):
        ax.set_xticks(x, names, rotation=20, ha="right")
    cfg = result.config
    fig.suptitle(f"{cfg['episodes']} episodes, seed {cfg['seed']}, budget {cfg['budget']}")
    return fig


def plot_example(entry: Entry, run_seed: int, config: PlanConfig, episode: int = 0) -> plt.Figure:
    """One episode's plan with ``entry``'s primitives over its traffic, like the paper's Figure 9."""
    primitives = load_entry(entry)
    scenario, result = plan_episode(primitives, run_seed, episode, config)
    axes = plot_plan(scenario, result, label=f"{primitives.name}, episode {episode}: ")
    return cast(plt.Figure, axes.figure)  # a new figure of its own: plot_plan was given no axes


SUMMARY_FILE, EXAMPLE_PREFIX = "summary.png", "example_"  #: the file names save_figures writes


def is_figure_file(name: str) -> bool:
    """Whether a file named ``name`` in the ``--plots`` folder is one that ``save_figures`` may write."""
    return name == SUMMARY_FILE or (name.startswith(EXAMPLE_PREFIX) and name.endswith(".png"))


class _CaseFolded(set):
    """File stems taken, compared as a case-insensitive file system compares them."""

    def add(self, stem: str) -> None:
        super().add(stem.casefold())

    def __contains__(self, stem: object) -> bool:
        return isinstance(stem, str) and super().__contains__(stem.casefold())


def save_figures(result: BenchmarkResult, out_dir: str | Path, entries: Sequence[Entry], config: PlanConfig) -> list[Path]:
    """Write ``summary.png`` and one ``example_<set>.png`` per primitive set into ``out_dir``
    (characters of a set's name that a file name cannot hold, such as ``/``, become ``_``; names that then
    agree, ``a b`` and ``a_b`` (or ``A_B``, on a case-insensitive file system), become ``example_a_b.png`` and
    ``example_a_b (2).png``, not one file)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / SUMMARY_FILE]
    plot_summary(result).savefig(paths[0], dpi=120)
    stems = _CaseFolded()  # 'A' and 'a' are one file on macOS and Windows
    for entry, record in zip(entries, result.results):
        stem = unique_name(EXAMPLE_PREFIX + re.sub(r"[^\w.@+()-]+", "_", record["name"]), stems)
        stems.add(stem)
        path = out_dir / (stem + ".png")
        plot_example(entry, result.config["seed"], config).savefig(path, dpi=120)
        paths.append(path)
    plt.close("all")
    return paths
