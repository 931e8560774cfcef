"""Green & Kelly (2007) minimum-dispersion path sets, the classical baseline of paper 6.3.

The recipe ("Toward Optimal Sampling in the Space of Paths"):

1. Generate a large candidate set of feasible open-loop control sequences
   (``T = 10`` periods of 0.2 s, normalised ``u in [-1, 1]^2``) and simulate each
   with the shared vehicle model from one reference state (middle-lane centre,
   heading 0, 21 m/s).
2. Measure the distance between two paths pointwise at equal times.
3. Choose ``n`` of them greedily (farthest-point insertion) so that the
   *dispersion* - the largest distance from any candidate to its nearest chosen
   path - is small.

Path metric: at each time ``t = 1..T`` take the Euclidean distance between the
two poses ``(x, y, HEADING_SCALE * theta)``, then average over time. The mean
rather than the max: paths from one start diverge with time, so the max is
almost always the end-point distance and would ignore the shape of the path on
the way; the mean weighs the whole path, which is what collision checking sees.
Heading is included (scaled by the wheelbase, so 0.05 rad counts as 0.2 m)
because two paths ending at the same point with different headings lead to
different futures, and the benchmark's goal test and heuristic use heading.
Speed enters through the along-road position at equal times.

The chosen sets are replayed open-loop (not adaptive) through
``planner.primitives.OpenLoopPrimitives``. Greedy insertion is prefix-stable, so
the 10-path set is the start of the 50-path set, which is the start of the 100.

Build the shipped files with ``python -m baselines.mindisp build --n 10,50,100 --seed 0 --force``
(``--force`` because they are Table 1's baseline: without it ``build`` refuses to overwrite them);
plot them with ``python -m baselines.mindisp plot --out docs/mindisp.png``; print a set's end poses with
``python -m baselines.mindisp show 10``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from planner import vehicle
from planner.fields import (
    check_fields, check_finite, check_shape, file_in_the_way, is_int, path_argument, path_option, positive_ints,
    print_lines, random_generator,
)
from planner.primitives import OpenLoopPrimitives
from planner.road import CRUISE_SPEED, ROAD

N_STEPS = 10  #: control periods per primitive (2 s at 5 Hz)
HEADING_SCALE = vehicle.WHEELBASE  #: metres per radian of heading difference in the path metric
FORMAT_VERSION = 1  #: version of the .npz layout written by ``save_path_set``
DATA_DIR = Path(__file__).parent / "data"
SHIPPED_N = (10, 50, 100)
DEFAULT_SEED = 0
#: The reference state: start of an episode, centre of the middle lane, heading 0, 21 m/s.
REFERENCE_STATE = np.array([0.0, float(ROAD.lane_center(ROAD.n_lanes // 2)), 0.0, CRUISE_SPEED])


@dataclass(frozen=True)
class CandidateConfig:
    """How the candidate control sequences are generated.

    Three families: constant arcs (straight included) and lane-change S-curves on
    grids of steering levels x ``accel_levels``, plus ``n_random`` seeded random
    piecewise-linear profiles through ``steer_knots`` / ``accel_knots`` knots.
    """

    n_random: int = 4000
    steer_knots: int = 4
    accel_knots: int = 3
    steer_levels: int = 21  #: steering values in linspace(-1, 1) for arcs and S-curve amplitudes; odd, so 0 is one
    accel_levels: tuple[float, ...] = (-1.0, -0.5, 0.0, 0.5, 1.0)
    s_curve_steps: tuple[int, ...] = (6, 8, 10)  #: durations (periods) of the S-curve manoeuvre

    def __post_init__(self) -> None:
        check_fields(self)
        if self.n_random < 0:
            raise ValueError(f"n_random must be >= 0, got {self.n_random}")
        for name in ("steer_knots", "accel_knots"):
            if not 2 <= getattr(self, name) <= N_STEPS:
                raise ValueError(f"{name} must be in [2, {N_STEPS}], got {getattr(self, name)}")
        if self.steer_levels < 2:
            raise ValueError(f"steer_levels must be >= 2, got {self.steer_levels}")
        if not self.accel_levels or any(abs(a) > 1.0 for a in self.accel_levels):
            raise ValueError(f"accel_levels must be non-empty values in [-1, 1], got {self.accel_levels}")
        if any(not 2 <= m <= N_STEPS for m in self.s_curve_steps):
            raise ValueError(f"s_curve_steps must be in [2, {N_STEPS}], got {self.s_curve_steps}")


# --- candidates ------------------------------------------------------------------


def _knot_profiles(knots: np.ndarray) -> np.ndarray:
    """Piecewise-linear ``(N, T)`` profiles through ``(N, K)`` knots spread evenly over the T periods."""
    knot_times = np.linspace(0.0, N_STEPS - 1, knots.shape[1])
    steps = np.arange(N_STEPS)
    return np.array([np.interp(steps, knot_times, row) for row in knots]).reshape(len(knots), N_STEPS)


def _with_accels(steer: np.ndarray, accels: tuple[float, ...]) -> np.ndarray:
    """Pair every ``(S, T)`` steering profile with every constant acceleration: ``(S * A, T, 2)``."""
    accel = np.repeat(np.asarray(accels, dtype=float), len(steer))
    steer = np.tile(steer, (len(accels), 1))
    return np.stack([np.broadcast_to(accel[:, None], steer.shape), steer], axis=-1)


def candidate_controls(config: CandidateConfig, seed: int) -> np.ndarray:
    """All candidate control sequences, ``(N, T, 2)`` in ``[-1, 1]``; row 0 is straight at constant speed.

    ``config.steer_levels`` must be odd and ``config.accel_levels`` must hold 0, so that
    straight at constant speed is a candidate (the greedy selection starts from it).
    (This is checked here, where candidates are built, not in ``CandidateConfig``,
    which also describes stored path sets built before the rule.)
    """
    if config.steer_levels % 2 == 0:
        raise ValueError(f"steer_levels must be odd, so that straight (0) is a level, got {config.steer_levels}")
    if 0.0 not in config.accel_levels:
        raise ValueError(f"accel_levels must include 0, so that constant speed is a level, got {config.accel_levels}")
    levels = np.linspace(-1.0, 1.0, config.steer_levels)
    levels[config.steer_levels // 2] = 0.0  # the middle of an odd count, which linspace can miss by an ulp
    levels = levels[np.argsort(np.abs(levels), kind="stable")]  # 0 (straight) first

    # Constant arcs: one steering value for the whole horizon.
    arcs = np.repeat(levels[:, None], N_STEPS, axis=1)

    # Lane-change S-curves over the first m periods, then straight: a smoothed
    # bang-bang lobe left then right (antisymmetric, so the heading returns to
    # 0 at constant speed).
    s_curves = []
    for m in config.s_curve_steps:
        lobe = np.clip(2.0 * np.sin(2.0 * np.pi * (np.arange(m) + 0.5) / m), -1.0, 1.0)
        shape = np.concatenate([lobe, np.zeros(N_STEPS - m)])
        s_curves.append(levels[levels != 0.0][:, None] * shape)

    # Zero acceleration first, so row 0 is straight at constant speed.
    accels = tuple(sorted(config.accel_levels, key=abs))
    grid = _with_accels(np.concatenate([arcs, *s_curves]), accels)

    rng = np.random.default_rng(seed)
    steer = _knot_profiles(rng.uniform(-1.0, 1.0, (config.n_random, config.steer_knots)))
    accel = _knot_profiles(rng.uniform(-1.0, 1.0, (config.n_random, config.accel_knots)))
    random = np.stack([accel, steer], axis=-1).reshape(config.n_random, N_STEPS, 2)
    return np.concatenate([grid, random])


def reference_paths(controls: np.ndarray) -> np.ndarray:
    """Simulate ``(N, T, 2)`` controls from ``REFERENCE_STATE``: ``(N, T + 1, 4)``."""
    starts = np.broadcast_to(REFERENCE_STATE, (len(controls), vehicle.STATE_DIM))
    return vehicle.rollout(starts, controls)


# --- metric and greedy selection ---------------------------------------------------


def path_features(paths: np.ndarray) -> np.ndarray:
    """Poses ``(x, y, HEADING_SCALE * theta)`` at times 1..T, ``(N, T, 3)``, for the path metric."""
    return np.concatenate([paths[:, 1:, :2], HEADING_SCALE * paths[:, 1:, 2:3]], axis=-1)


def distances_to(features: np.ndarray, index: int) -> np.ndarray:
    """Path distance (mean over time of the pose distance, m) from path ``index`` to every path: ``(N,)``."""
    return np.linalg.norm(features - features[index], axis=-1).mean(axis=-1)


def dispersion(features: np.ndarray, chosen: np.ndarray) -> float:
    """Largest distance from any candidate to its nearest chosen path, m."""
    chosen = np.asarray(chosen)
    if chosen.size == 0:
        raise ValueError("dispersion needs at least one chosen path")
    nearest = np.min([distances_to(features, int(i)) for i in chosen], axis=0)
    return float(nearest.max())


def greedy_select(features: np.ndarray, n: int, first: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Farthest-point insertion: ``n`` indices and the dispersion after each insertion.

    Starts from candidate ``first`` (the straight path), then repeatedly adds the
    candidate farthest from its nearest chosen path; a running nearest-distance
    array makes each insertion one vectorised pass over the candidates. This is
    the classical 2-approximation of the minimum-dispersion (k-centre) subset.
    ``features`` are ``(N, T, D)`` poses, as ``path_features`` gives them.
    """
    features = np.asarray(features, dtype=float)
    check_shape("path features", features, ("N", "T", "D"))  # (N, D): `first`, then candidate 0 over and over
    check_finite("path features", features)  # NaN: the NaN candidate, then 0 over and over
    if not 1 <= n <= len(features):
        raise ValueError(f"n must be in [1, {len(features)}] (the candidate count), got {n}")
    if not 0 <= first < len(features):  # a negative index would silently start from the end
        raise ValueError(f"first must be a candidate index in [0, {len(features) - 1}], got {first}")
    chosen = np.empty(n, dtype=np.int64)
    dispersions = np.empty(n)
    chosen[0] = first
    nearest = distances_to(features, first)
    dispersions[0] = nearest.max()
    for k in range(1, n):
        chosen[k] = int(np.argmax(nearest))
        nearest = np.minimum(nearest, distances_to(features, chosen[k]))
        dispersions[k] = nearest.max()
    return chosen, dispersions


def random_select(n_candidates: int, n: int, seed: int | np.random.Generator, first: int = 0) -> np.ndarray:
    """Candidate ``first`` (the straight path, where the greedy starts), then ``n - 1`` others drawn
    uniformly without replacement: the random path sampling min-dispersion is compared against."""
    if not (is_int(n) and 1 <= n <= n_candidates):
        raise ValueError(f"n must be an integer in [1, {n_candidates}] (the candidate count), got {n!r}")
    if not (is_int(first) and 0 <= first < n_candidates):
        raise ValueError(f"first must be a candidate index in [0, {n_candidates - 1}], got {first!r}")
    others = np.delete(np.arange(n_candidates), first)
    return np.concatenate([[first], random_generator(seed, "random_select").choice(others, n - 1, replace=False)])


# --- building, saving and loading ---------------------------------------------------


@dataclass(frozen=True)
class PathSet:
    """A chosen set: its controls, the candidate indices, and how it was made."""

    controls: np.ndarray  #: (n, T, 2)
    indices: np.ndarray  #: (n,) candidate indices, in insertion order
    dispersion: float  #: m, over the whole candidate set
    seed: int
    n_candidates: int
    config: CandidateConfig

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.dispersion >= 0 or self.seed < 0 or self.n_candidates < len(self.controls):
            raise ValueError(f"a path set needs dispersion >= 0, seed >= 0 and at least as many candidates as "
                             f"paths, got {self.dispersion}, {self.seed}, {self.n_candidates} for {len(self.controls)}")
        if len(self.indices) and (self.indices.min() < 0 or self.indices.max() >= self.n_candidates):
            raise ValueError(f"path set indices must be in [0, {self.n_candidates - 1}]")

    @property
    def n(self) -> int:
        """How many paths the set holds."""
        return len(self.controls)


def build_path_sets(ns: list[int], seed: int, config: CandidateConfig | None = None) -> dict[int, PathSet]:
    """Greedy sets for every ``n`` in ``ns`` from one candidate set (prefixes of one greedy run)."""
    config = config or CandidateConfig()
    if not ns or min(ns) < 1:
        raise ValueError(f"every n must be >= 1, got {ns}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    controls = candidate_controls(config, seed)
    if max(ns) > len(controls):  # checked before the paths are simulated and the greedy runs
        raise ValueError(f"every n must be at most the candidate count {len(controls)}, got {max(ns)}")
    features = path_features(reference_paths(controls))
    chosen, dispersions = greedy_select(features, max(ns))
    return {
        n: PathSet(controls[chosen[:n]], chosen[:n], float(dispersions[n - 1]), seed, len(controls), config)
        for n in ns
    }


def shipped_path(n: int) -> Path:
    """Where the shipped set of ``n`` primitives lives."""
    return DATA_DIR / f"min_dispersion_{n}.npz"


def save_path_set(path_set: PathSet, path: Path) -> None:
    """Write ``path_set`` as a pickle-free .npz (metadata as plain numbers and a JSON string)."""
    np.savez(
        path,
        format_version=np.int64(FORMAT_VERSION),
        controls=path_set.controls,
        indices=path_set.indices,
        n=np.int64(path_set.n),
        seed=np.int64(path_set.seed),
        dispersion=np.float64(path_set.dispersion),
        n_candidates=np.int64(path_set.n_candidates),
        config=np.str_(json.dumps(asdict(path_set.config))),
        metric=np.str_(f"mean over t=1..{N_STEPS} of |(dx, dy, {HEADING_SCALE:g} m/rad * dtheta)|"),
    )


def read_path_set(path: str | Path) -> PathSet:
    """Read and validate a file written by ``save_path_set``; ``ValueError`` if missing or corrupt."""
    path = path_argument("path", path)
    if path.is_dir():
        raise ValueError(f"min-dispersion file {str(path)!r} is a folder; give a .npz file in it")
    if not path.is_file():  # a pipe or a device exists, but is no file
        raise ValueError(f"min-dispersion file {str(path)!r} " + ("is not a regular file" if path.exists()
                                                                  else "does not exist"))
    if not zipfile.is_zipfile(path):  # what save_path_set writes; np.load would read other files as pickles
        raise ValueError(f"min-dispersion file {str(path)!r} is not a path set (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as data:
            version = int(data["format_version"])
            if version != FORMAT_VERSION:
                raise ValueError(f"format_version {version}, this code reads {FORMAT_VERSION}")
            controls = np.array(data["controls"], dtype=float)
            indices = np.array(data["indices"], dtype=np.int64)
            n, seed, n_candidates = int(data["n"]), int(data["seed"]), int(data["n_candidates"])
            config_dict = json.loads(str(data["config"]))
            path_set = PathSet(controls, indices, float(data["dispersion"]), seed, n_candidates,
                               CandidateConfig(**config_dict))
    except (OSError, EOFError, KeyError, TypeError, ValueError, zipfile.BadZipFile) as error:
        raise ValueError(f"min-dispersion file {str(path)!r} is corrupt or not a path set: {error}") from error
    if controls.shape != (n, N_STEPS, vehicle.ACTION_DIM) or indices.shape != (n,):
        raise ValueError(
            f"min-dispersion file {str(path)!r} is corrupt: controls {controls.shape} and indices "
            f"{indices.shape} do not match n={n}, T={N_STEPS}"
        )
    return path_set


def load_min_dispersion(n_or_path: int | str | Path) -> OpenLoopPrimitives:
    """The shipped set of ``n`` primitives (10, 50 or 100), or the set stored at a path.

    A string of digits (``"10"``, as command lines give it) is a size, any other string a
    path; a missing file that does not look like one either (no ``.npz`` ending, no folder
    in it: ``"ten"``) is refused as neither. Returns ``OpenLoopPrimitives`` named
    ``"min-dispersion-<n>"`` that replays the stored controls from any start state.
    """
    if isinstance(n_or_path, str) and re.fullmatch(r"\s*[0-9]+\s*", n_or_path):
        n_or_path = int(n_or_path)
    elif isinstance(n_or_path, str) and not Path(n_or_path).exists() and not (
            n_or_path.lower().endswith(".npz") or "/" in n_or_path or os.sep in n_or_path):
        raise ValueError(f"a min-dispersion set is a size (10, 50, 100) or a .npz file, got {n_or_path!r}")
    if isinstance(n_or_path, (str, Path)):
        path = path_argument("path", n_or_path)
    elif not is_int(n_or_path):
        raise ValueError(f"n must be an integer, got {n_or_path!r}")
    else:
        n = int(n_or_path)
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        path = shipped_path(n)
        if not path.is_file():
            raise ValueError(f"no shipped min-dispersion set with n={n}; shipped: {list(SHIPPED_N)} "
                             f"(build others with `python -m baselines.mindisp build --n {n}`)")
    path_set = read_path_set(path)
    return OpenLoopPrimitives(f"min-dispersion-{path_set.n}", path_set.controls)


# --- command line -------------------------------------------------------------------


def _parse_ns(text: str) -> list[int]:
    """``--n``'s comma-separated set sizes ("10,50,100"), at least one."""
    ns = positive_ints(text)
    if not ns:
        raise argparse.ArgumentTypeError(f"needs at least one size, got {text!r}")
    return ns


def plot_path_sets(ns: list[int], out: Path) -> Path:
    """Plot each shipped set's paths from the reference state over the lane lines; the path written."""
    import matplotlib.pyplot as plt

    from planner.plot import draw_lane_lines, save_figure

    fig, axes = plt.subplots(len(ns), 1, figsize=(8, 2.6 * len(ns)), sharex=True, squeeze=False)
    try:  # closed however it ends: an unwritable out left the figure open
        for ax, n in zip(axes[:, 0], ns):
            path_set = read_path_set(shipped_path(n))
            paths = reference_paths(path_set.controls)
            draw_lane_lines(ax)
            ax.plot(paths[:, :, 0].T, paths[:, :, 1].T, lw=0.9)
            ax.set_title(f"min-dispersion, n = {n} (dispersion {path_set.dispersion:.2f} m)")
            ax.set_ylabel("y (m)")
            ax.set_ylim(-0.5, ROAD.width + 0.5)
        axes[-1, 0].set_xlabel("x (m)")
        fig.tight_layout()
        return save_figure(fig, out, dpi=120)
    finally:
        plt.close(fig)


BUILD_HELP = "build min-dispersion sets and write them as .npz"


def _add_build_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of the ``build`` command (``mindisp build`` and ``mindisp-build``)."""
    parser.add_argument("--n", type=_parse_ns, default=list(SHIPPED_N), help="set sizes, e.g. 10,50,100")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED)
    parser.add_argument("--out", type=path_option, default=DATA_DIR, help="output folder (default: the shipped data)")
    parser.add_argument("--force", action="store_true", help="overwrite shipped sets (the Table 1 baseline)")


def _build(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """The ``build`` command; its user errors are ``parser``'s usage errors."""
    try:
        blocking = file_in_the_way(args.out)
    except OSError as error:  # a name too long
        parser.error(f"--out {args.out}: {error.strerror or error}")
    if blocking == args.out:
        parser.error(f"--out {args.out} is a file; give a folder")
    if blocking is not None:
        parser.error(f"--out {args.out}: {blocking} is a file, not a folder")
    outs = {n: args.out / shipped_path(n).name for n in args.n}
    shipped = [out for out in outs.values() if out.is_file() and out.resolve().parent == DATA_DIR.resolve()]
    if shipped and not args.force:
        parser.error(f"{shipped[0]} is a shipped set (Table 1's baseline); pass --force to overwrite it, "
                     f"or --out DIR to write elsewhere")
    folders = [out for out in outs.values() if out.is_dir()]
    if folders:  # refused before the build, not by a traceback after it
        parser.error(f"{folders[0]} is a folder, in the way of the set to write there")
    try:
        path_sets = build_path_sets(args.n, args.seed)
    except ValueError as error:
        parser.error(str(error))
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as error:  # e.g. no permission
        parser.error(f"--out {args.out}: cannot create folder: {error.strerror or error}")
    for n, path_set in path_sets.items():
        try:
            save_path_set(path_set, outs[n])
        except OSError as error:  # a full disk, a folder made read-only meanwhile
            parser.error(f"cannot write {outs[n]}: {error.strerror or error}")
        print(f"n={n:4d}  dispersion {path_set.dispersion:.3f} m  "
              f"({path_set.n_candidates} candidates, seed {args.seed}) -> {outs[n]}")


def _plot(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """The ``plot`` command; its user errors are ``parser``'s usage errors."""
    try:  # a missing or corrupt set is refused before any plotting
        for n in args.n:
            load_min_dispersion(n)
    except ValueError as error:
        parser.error(str(error))
    try:
        print(f"wrote {plot_path_sets(args.n, args.out)}")
    except (ValueError, OSError) as error:  # an unknown image format, a folder that cannot be made
        parser.error(str(error))


def _show(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """The ``show`` command: each path's end pose relative to the start lane; user errors as ``_plot``'s."""
    try:
        primitives = load_min_dispersion(args.set)
    except ValueError as error:
        parser.error(str(error))
    ends = reference_paths(primitives.controls)[:, -1]
    dys = ends[:, 1] - REFERENCE_STATE[1]
    print_lines([f"{'path':>4}  {'dy (m)':>7}  {'dy / lane':>9}  {'heading (rad)':>13}  {'v (m/s)':>7}",
                 *(f"{i:4d}  {dy:7.2f}  {dy / ROAD.lane_width:9.2f}  {end[2]:13.3f}  {end[3]:7.2f}"
                   for i, (end, dy) in enumerate(zip(ends, dys)))])


def main(argv: list[str] | None = None) -> None:
    """``build`` the shipped sets, ``plot`` them, or ``show`` one set's end poses."""
    parser = argparse.ArgumentParser(prog="mindisp", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    _add_build_arguments(commands.add_parser("build", help=BUILD_HELP))
    plot = commands.add_parser("plot", help="plot the shipped sets")
    plot.add_argument("--n", type=_parse_ns, default=list(SHIPPED_N))
    plot.add_argument("--out", type=path_option, default=Path("mindisp.png"), help="the figure (default: ./mindisp.png)")
    show = commands.add_parser("show", help="print each path's end pose relative to the start lane")
    show.add_argument("set", metavar="N_OR_PATH", help="a shipped size or a .npz file written by build --out")
    args = parser.parse_args(argv)
    run_command = {"build": _build, "plot": _plot, "show": _show}[args.command]
    run_command(args, commands.choices[args.command])


def build_main(argv: list[str] | None = None) -> None:
    """Console-script entry ``mindisp-build``: the ``build`` command, under its own name."""
    parser = argparse.ArgumentParser(prog="mindisp-build", description=BUILD_HELP)
    _add_build_arguments(parser)
    _build(parser.parse_args(argv), parser)


if __name__ == "__main__":
    main()
