"""Plot one plan over its traffic, coloured by primitive (like the paper's Figure 9).

Traffic and ego footprints are drawn at a few time steps along the plan, one
colour per time (traffic filled, ego outlined in the same colour), each time only
the traffic within ``window`` metres of the ego, so a reader can see where the
vehicles are when the ego passes them without the snapshots piling up.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from planner import vehicle  # noqa: E402
from planner.fields import check_instance, file_in_the_way, is_finite_real, is_int, path_argument  # noqa: E402
from planner.road import ROAD, Road  # noqa: E402
from planner.scenario import Scenario  # noqa: E402
from planner.search import PlanResult  # noqa: E402


def save_figure(fig: plt.Figure, out: str | Path, dpi: int = 110) -> Path:
    """Save ``fig`` as ``out``, with ``.png`` added when it has no extension, creating its folder; the path written.

    An ``out`` that is a folder is refused (``ValueError``), rather than written beside it as ``out.png``.
    """
    path = path_argument("out", out)
    if path.is_dir():
        raise ValueError(f"{str(out)!r} is a directory; give an image file path, e.g. {path / 'figure.png'}")
    if not path.suffix:  # matplotlib would add it silently
        path = path.with_name(f"{path.name}.png")
    blocking = file_in_the_way(path.parent)
    if blocking is not None:
        raise ValueError(f"cannot write {path}: {blocking} is a file, not a folder")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def draw_lane_lines(ax: Axes, road: Road = ROAD) -> None:
    """The road's edges (solid) and lane lines (dashed) across ``ax``."""
    check_instance("draw_lane_lines road", road, Road)
    for line in range(road.n_lanes + 1):
        edge = line in (0, road.n_lanes)
        ax.axhline(line * road.lane_width, color="0.3", lw=1.2 if edge else 0.6, ls="-" if edge else "--")


def footprint(state: np.ndarray) -> np.ndarray:
    """The four corners ``(4, 2)`` of the body at ``state`` ``(x, y, theta, v)``."""
    x, y, theta = state[0], state[1], state[2]
    half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [0.5 * vehicle.LENGTH, 0.5 * vehicle.WIDTH]
    rotation = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    return half @ rotation.T + [x, y]


#: The most ego snapshots ``plot_plan`` draws (one per time step of a 2000-step path; 10**10 asked for 74.5 GiB).
MAX_SNAPSHOTS = 2000


def plot_plan(
    scenario: Scenario, result: PlanResult, ax: Axes | None = None, n_snapshots: int = 5, window: float = 30.0,
    label: str = "",
) -> Axes:
    """Draw lane lines, traffic and ego at ``n_snapshots`` times, and the path coloured by primitive.

    ``result`` must be ``plan(scenario, ...)``'s: the traffic drawn is the scenario's. A result whose path
    does not start at ``scenario.start`` was planned on another scenario and is refused (``ValueError``).
    Traffic is drawn within ``window`` m (finite, > 0) of the ego at each of ``n_snapshots`` (>= 0) times,
    and the x axis spans the path plus ``window`` m either side. The title gives the lanes, the outcome
    and the samples, after ``label``.
    """
    check_instance("plot_plan scenario", scenario, Scenario)
    check_instance("plot_plan result", result, PlanResult)
    if ax is not None:
        check_instance("plot_plan ax", ax, Axes)
    if not np.array_equal(result.path[0], scenario.start):
        raise ValueError(f"plot_plan: the result's path starts at {result.path[0].tolist()}, not at the scenario's "
                         f"start {scenario.start.tolist()}: it was planned on another scenario")
    if not (is_int(n_snapshots) and 0 <= n_snapshots <= MAX_SNAPSHOTS):
        raise ValueError(f"plot_plan n_snapshots must be an integer in [0, {MAX_SNAPSHOTS}], got {n_snapshots!r}")
    if not (is_finite_real(window) and window > 0):
        raise ValueError(f"plot_plan window must be a finite number of metres > 0, got {window!r}")
    if not isinstance(label, str):
        raise ValueError(f"plot_plan label must be a string (the title's prefix), got {label!r}")
    if ax is None:
        _, ax = plt.subplots(figsize=(12, 3.2), layout="constrained")
    road = scenario.road
    path = result.path
    x_low, x_high = path[:, 0].min() - window, path[:, 0].max() + window

    draw_lane_lines(ax, road)
    ax.axhspan(scenario.goal_y - road.lane_width / 2, scenario.goal_y + road.lane_width / 2, color="gold", alpha=0.12)

    snapshot_steps = np.unique(np.linspace(0, len(path) - 1, n_snapshots).round().astype(int))
    times = plt.get_cmap("copper")
    for i, step in enumerate(snapshot_steps):
        colour = times(i / max(len(snapshot_steps) - 1, 1))
        for state in scenario.traffic.states_at(step):
            if abs(state[0] - path[step, 0]) < window:
                ax.add_patch(Polygon(footprint(state), closed=True, color=colour, alpha=0.5, lw=0))
        ax.add_patch(Polygon(footprint(path[step]), closed=True, fill=False, edgecolor=colour, lw=1.5))
        ax.annotate(f"t={step * vehicle.DT:.1f}s", (path[step, 0], path[step, 1] + 2.0), fontsize=7, color=colour, ha="center")

    colours = plt.get_cmap("tab10")
    for k, (index, segment) in enumerate(zip(result.primitives, result.segments())):
        legend = f"primitive {index}" if index not in result.primitives[:k] else None
        ax.plot(segment[:, 0], segment[:, 1], color=colours(int(index) % 10), lw=2.5, label=legend)
    ax.plot(*path[0, :2], "ko", ms=4)

    outcome = "reached the goal lane" if result.success else f"failed ({result.reason})"
    ax.set_title(f"{label}lane {scenario.start_lane} -> {scenario.goal_lane}: {outcome}, {result.n_samples} samples")
    ax.set_xlim(x_low, x_high)
    ax.set_ylim(-1.0, road.width + 1.0)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if len(result.primitives):
        ax.legend(loc="upper right", fontsize=7, ncol=min(len(set(result.primitives.tolist())), 5))
    return ax
