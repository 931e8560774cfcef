"""Green & Kelly minimum-dispersion path sets (issue 5)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

from baselines import mindisp
from planner import vehicle
from planner.primitives import OpenLoopPrimitives, PrimitiveSet, checked_rollout
from planner.road import ROAD


@pytest.fixture(scope="module")
def candidates() -> tuple[np.ndarray, np.ndarray]:
    """Default candidate controls and their path features."""
    controls = mindisp.candidate_controls(mindisp.CandidateConfig(), mindisp.DEFAULT_SEED)
    return controls, mindisp.path_features(mindisp.reference_paths(controls))


def test_candidate_set_is_large_and_holds_lane_changes(candidates):
    controls, _ = candidates
    assert controls.shape[1:] == (mindisp.N_STEPS, 2) and len(controls) > 4000
    assert np.all(controls[0] == 0.0)  # the straight, constant-speed path is the greedy start
    ends = mindisp.reference_paths(controls)[:, -1]
    dy = ends[:, 1] - mindisp.REFERENCE_STATE[1]
    for side in (-1, 1):  # paths that finish a lane change: goal test of REFERENCE section 8
        done = (np.abs(dy - side * ROAD.lane_width) <= 0.5) & (np.abs(ends[:, 2]) <= 0.05)
        assert done.sum() >= 10


def test_greedy_adds_the_farthest_candidate_and_dispersion_falls_with_n(candidates):
    _, features = candidates
    chosen, dispersions = mindisp.greedy_select(features, 100)
    assert np.all(np.diff(dispersions) <= 0.0)
    for k in (1, 2, 9, 50):  # insertion k is the candidate farthest from the k chosen before it
        nearest = np.min([mindisp.distances_to(features, int(i)) for i in chosen[:k]], axis=0)
        assert nearest[chosen[k]] == pytest.approx(nearest.max()) == pytest.approx(dispersions[k - 1])
    shipped = [mindisp.read_path_set(mindisp.shipped_path(n)).dispersion for n in (10, 50, 100)]
    assert shipped[0] > shipped[1] > shipped[2] > 0.0
    assert shipped == pytest.approx([dispersions[9], dispersions[49], dispersions[99]])
    # The running value is the true dispersion of the chosen prefix.
    chosen, _ = mindisp.greedy_select(features, 10)
    assert mindisp.dispersion(features, chosen) == pytest.approx(shipped[0])


@pytest.mark.parametrize("n", [10, 50])
def test_greedy_beats_median_of_random_subsets(candidates, n):
    _, features = candidates
    _, dispersions = mindisp.greedy_select(features, n)
    rng = np.random.default_rng(1)
    random = [mindisp.dispersion(features, rng.choice(len(features), n, replace=False)) for _ in range(21)]
    assert dispersions[-1] < np.median(random)


def test_shipped_files_equal_rebuild(tmp_path):
    mindisp.main(["build", "--n", "10,50,100", "--seed", str(mindisp.DEFAULT_SEED), "--out", str(tmp_path)])
    for n in mindisp.SHIPPED_N:
        shipped = mindisp.read_path_set(mindisp.shipped_path(n))
        rebuilt = mindisp.read_path_set(tmp_path / mindisp.shipped_path(n).name)
        assert shipped.n == n and shipped.seed == mindisp.DEFAULT_SEED
        np.testing.assert_array_equal(rebuilt.indices, shipped.indices)
        np.testing.assert_allclose(rebuilt.controls, shipped.controls, rtol=0, atol=1e-12)
        assert rebuilt.dispersion == pytest.approx(shipped.dispersion, rel=1e-12)
        assert (rebuilt.config, rebuilt.n_candidates) == (shipped.config, shipped.n_candidates)


def test_all_paths_respect_vehicle_limits(candidates):
    controls, _ = candidates
    paths = mindisp.reference_paths(controls)
    assert np.all(np.abs(controls) <= 1.0)
    speed = paths[..., 3]
    assert np.all((speed >= vehicle.MIN_SPEED) & (speed <= vehicle.MAX_SPEED))
    assert np.all(np.abs(np.diff(speed, axis=1)) <= vehicle.MAX_ACCEL * vehicle.DT + 1e-12)
    # Yaw rate: a period turns at most max curvature x the distance covered.
    max_turn = np.tan(vehicle.MAX_STEER) / vehicle.WHEELBASE * np.maximum(speed[:, 1:], speed[:, :-1]) * vehicle.DT
    assert np.all(np.abs(np.diff(paths[..., 2], axis=1)) <= max_turn + 1e-12)


def test_loaded_set_implements_the_primitive_interface():
    primitives = mindisp.load_min_dispersion(10)
    assert isinstance(primitives, OpenLoopPrimitives) and isinstance(primitives, PrimitiveSet)
    assert (primitives.name, primitives.n_primitives, primitives.n_steps) == ("min-dispersion-10", 10, 10)
    assert primitives.adaptive is False
    starts = np.repeat(mindisp.REFERENCE_STATE[None], 10, axis=0)
    paths = checked_rollout(primitives, starts, np.arange(10))
    np.testing.assert_allclose(paths, mindisp.reference_paths(primitives.controls))
    assert mindisp.load_min_dispersion(mindisp.shipped_path(50)).name == "min-dispersion-50"


def test_replay_from_shifted_start_is_rigid_transform():
    primitives = mindisp.load_min_dispersion(100)
    reference = mindisp.reference_paths(primitives.controls)
    x0, y0, theta0 = 37.0, 2.5, 0.3
    starts = np.tile([x0, y0, theta0, mindisp.REFERENCE_STATE[3]], (100, 1))
    shifted = primitives.rollout(starts, np.arange(100))
    local = reference[..., :2] - reference[:, :1, :2]
    rotation = np.array([[np.cos(theta0), -np.sin(theta0)], [np.sin(theta0), np.cos(theta0)]])
    np.testing.assert_allclose(shifted[..., :2], local @ rotation.T + [x0, y0], atol=1e-9)
    np.testing.assert_allclose(shifted[..., 2], reference[..., 2] + theta0, atol=1e-12)
    np.testing.assert_allclose(shifted[..., 3], reference[..., 3], atol=1e-12)


def test_bad_n_is_refused(candidates):
    _, features = candidates
    with pytest.raises(ValueError, match="n must be >= 1"):
        mindisp.load_min_dispersion(0)
    with pytest.raises(ValueError, match=r"no shipped min-dispersion set with n=7; shipped: \[10, 50, 100\]"):
        mindisp.load_min_dispersion(7)
    with pytest.raises(ValueError, match=r"candidate count"):
        mindisp.greedy_select(features, len(features) + 1)
    with pytest.raises(ValueError, match="every n must be >= 1"):
        mindisp.build_path_sets([0, 10], seed=0)
    with pytest.raises(ValueError, match="n_random"):
        mindisp.CandidateConfig(n_random=-1)
    with pytest.raises(ValueError, match="steer_knots"):
        mindisp.CandidateConfig(steer_knots=1)
    with pytest.raises(SystemExit):
        mindisp.main(["build", "--n", "0,10"])


@pytest.mark.parametrize("n", [10.7, 10.0, np.float64(10.0), True])
def test_non_integer_size_is_refused(n):
    with pytest.raises(ValueError, match="n must be an integer"):
        mindisp.load_min_dispersion(n)


def test_a_size_given_as_text_is_the_shipped_set_and_other_words_are_refused():
    assert mindisp.load_min_dispersion(" 10").name == "min-dispersion-10"
    np.testing.assert_array_equal(mindisp.load_min_dispersion("10").controls, mindisp.load_min_dispersion(10).controls)
    for word in ["ten", "-5", "10,50", "²"]:
        with pytest.raises(ValueError, match=r"a min-dispersion set is a size \(10, 50, 100\) or a .npz file, got"):
            mindisp.load_min_dispersion(word)


def test_a_set_file_is_found_by_any_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ["myset", "MySet.NPZ"]:  # no suffix, or an upper-case one: still the file
        (tmp_path / name).write_bytes(mindisp.shipped_path(10).read_bytes())
        assert mindisp.load_min_dispersion(name).n_primitives == 10
    with pytest.raises(ValueError, match="min-dispersion file 'other.NPZ' does not exist"):
        mindisp.load_min_dispersion("other.NPZ")
    (tmp_path / "notes.txt").write_text("not a path set")
    with pytest.raises(ValueError, match=r"'notes.txt' is not a path set \(not an .npz archive\)$"):
        mindisp.load_min_dispersion("notes.txt")
    (tmp_path / "built").mkdir()
    with pytest.raises(ValueError, match="'built' is a folder; give a .npz file in it"):
        mindisp.load_min_dispersion("built")


def test_show_reads_a_set_built_elsewhere(tmp_path, capsys):
    mindisp.main(["build", "--n", "7", "--out", str(tmp_path)])
    capsys.readouterr()
    mindisp.main(["show", str(tmp_path / "min_dispersion_7.npz")])
    rows = capsys.readouterr().out.splitlines()
    assert rows[0].split() == ["path", "dy", "(m)", "dy", "/", "lane", "heading", "(rad)", "v", "(m/s)"]
    assert [int(r.split()[0]) for r in rows[1:]] == list(range(7))


@pytest.mark.parametrize("unbuffered", ["1", ""])
def test_show_to_a_reader_that_stops_reading_ends_quietly(unbuffered):
    """``mindisp show 100 | head`` ended in a BrokenPipeError traceback (or, buffered, Python's 'Exception ignored')."""
    env = {**os.environ, "PYTHONUNBUFFERED": unbuffered}
    proc = subprocess.Popen([sys.executable, "-m", "baselines.mindisp", "show", "100"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the table is printed (the imports alone take longer)
    err = proc.communicate(timeout=120)[1].decode()
    assert proc.returncode == 0 and "BrokenPipeError" not in err, err


@pytest.mark.parametrize("main, prog, bad_argv, error", [
    (mindisp.main, "mindisp", ["show", "7"], "mindisp show: error: no shipped min-dispersion set with n=7"),
    (mindisp.build_main, "mindisp-build", ["--n", "0"], "mindisp-build: error: argument --n: must be an integer >= 1"),
])
def test_usage_and_errors_name_the_console_script(main, prog, bad_argv, error, capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    assert capsys.readouterr().out.startswith(f"usage: {prog} [-h]")
    with pytest.raises(SystemExit):
        main(bad_argv)
    assert capsys.readouterr().err.splitlines()[-1].startswith(error)


def test_missing_or_corrupt_file_is_refused(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        mindisp.load_min_dispersion(tmp_path / "nope.npz")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file at all")
    with pytest.raises(ValueError, match="corrupt"):
        mindisp.load_min_dispersion(garbage)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(mindisp.shipped_path(10).read_bytes()[:2000])
    with pytest.raises(ValueError, match="corrupt"):
        mindisp.load_min_dispersion(truncated)
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, format_version=np.int64(1), controls=np.array([{"evil": 1}], dtype=object))
    with pytest.raises(ValueError, match="corrupt"):
        mindisp.load_min_dispersion(pickled)
    missing = tmp_path / "missing.npz"
    np.savez(missing, format_version=np.int64(1), controls=np.zeros((10, 10, 2)))
    with pytest.raises(ValueError, match="corrupt"):
        mindisp.load_min_dispersion(missing)


def test_mismatched_shape_or_version_is_refused(tmp_path):
    with np.load(mindisp.shipped_path(10), allow_pickle=False) as data:
        fields = dict(data)
    wrong_n = tmp_path / "wrong_n.npz"
    np.savez(wrong_n, **{**fields, "n": np.int64(11)})
    with pytest.raises(ValueError, match="do not match n=11"):
        mindisp.read_path_set(wrong_n)
    wrong_version = tmp_path / "wrong_version.npz"
    np.savez(wrong_version, **{**fields, "format_version": np.int64(99)})
    with pytest.raises(ValueError, match="format_version 99"):
        mindisp.read_path_set(wrong_version)
    for key, bad in (("dispersion", np.float64(np.nan)), ("n_candidates", np.int64(5)),
                     ("indices", fields["indices"] * 0 - 1)):
        damaged = tmp_path / f"bad_{key}.npz"
        np.savez(damaged, **{**fields, key: bad})
        with pytest.raises(ValueError, match="corrupt"):
            mindisp.read_path_set(damaged)


@pytest.mark.parametrize("levels", [2, 20])
def test_candidates_need_a_straight_steering_level(levels):
    with pytest.raises(ValueError, match="steer_levels must be odd"):
        mindisp.candidate_controls(mindisp.CandidateConfig(steer_levels=levels, n_random=5), seed=0)


def test_candidates_need_constant_speed_and_may_skip_random_profiles():
    with pytest.raises(ValueError, match="accel_levels must include 0"):
        mindisp.candidate_controls(mindisp.CandidateConfig(accel_levels=(-1.0, 1.0), n_random=5), seed=0)
    grid_only = mindisp.candidate_controls(mindisp.CandidateConfig(n_random=0), seed=0)
    with_random = mindisp.candidate_controls(mindisp.CandidateConfig(n_random=5), seed=0)
    np.testing.assert_array_equal(grid_only, with_random[: len(grid_only)])
    assert len(with_random) == len(grid_only) + 5


def test_greedy_refuses_features_it_would_select_from_wrongly():
    """(N, D) features picked `first`, then candidate 0 over and over, and NaN ones the NaN candidate, then 0,
    without a word."""
    features = np.random.default_rng(0).random((5, 4, 3))
    assert len(set(mindisp.greedy_select(features, 3)[0].tolist())) == 3
    with pytest.raises(ValueError, match=r"path features must have shape \(N, T, D\), got \(5, 3\)"):
        mindisp.greedy_select(features[:, 0], 3)
    features[2, 1, 0] = np.nan
    with pytest.raises(ValueError, match=r"path features contains NaN or infinite values "
                                         r"\(first at index \[2, 1, 0\]\)"):
        mindisp.greedy_select(features, 3)


@pytest.mark.parametrize("first", [-1, 10])
def test_greedy_refuses_a_first_candidate_out_of_range(first):
    features = np.zeros((10, 3, 3))
    with pytest.raises(ValueError, match=r"first must be a candidate index in \[0, 9\]"):
        mindisp.greedy_select(features, 2, first=first)


@pytest.mark.parametrize("levels", [3, 21, 99])
def test_row_zero_is_straight_at_constant_speed(levels):
    # linspace(-1, 1, 99) misses 0 by an ulp; the straight candidate must still be exact.
    controls = mindisp.candidate_controls(mindisp.CandidateConfig(steer_levels=levels, n_random=5), seed=0)
    assert np.all(controls[0] == 0.0)


@pytest.mark.parametrize("field, value", [
    ("steer_levels", 2.5), ("n_random", float("nan")), ("accel_levels", (float("nan"),)), ("s_curve_steps", (2.5,)),
])
def test_candidate_config_refuses_values_of_the_wrong_type(field, value):
    with pytest.raises(ValueError, match=f"CandidateConfig.{field} must be"):
        mindisp.CandidateConfig(**{field: value})


@pytest.mark.parametrize("argv, message", [
    (["show", "7"], r"no shipped min-dispersion set with n=7"),
    (["plot", "--n", "10,7", "--out", "{out}/plot.png"], r"no shipped min-dispersion set with n=7"),
    (["build", "--n", "999999", "--out", "{out}"], r"at most the candidate count"),
    (["build", "--seed", "-1", "--out", "{out}"], r"seed must be >= 0"),
    (["plot", "--n", "10", "--out", "{out}.foo"], r"Format 'foo' is not supported"),
    (["build", "--n", "10", "--out", __file__], r"is a file; give a folder"),
    (["build", "--n", "3", "--out", f"{__file__}/sets"],  # refused before the build, naming the file in the way
     rf"error: --out {re.escape(__file__)}/sets: {re.escape(__file__)} is a file, not a folder\n"),
    (["build", "--n", "3", "--out", "/proc/skillplan-sets"],  # mkdir's OSError, after the build
     r"error: --out /proc/skillplan-sets: cannot create folder: "),
])
def test_cli_user_errors_are_one_line(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_info:
        mindisp.main([arg.format(out=out) for arg in argv])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "error: " in err and "Traceback" not in err
    assert re.search(message, err) and not out.exists()


def test_build_refuses_to_overwrite_shipped_sets_without_force(tmp_path, monkeypatch, capsys):
    data = tmp_path / "data"  # a stand-in for the shipped folder, so a failing test cannot damage it
    data.mkdir()
    shipped = data / mindisp.shipped_path(10).name
    shipped.write_bytes(mindisp.shipped_path(10).read_bytes())
    monkeypatch.setattr(mindisp, "DATA_DIR", data)
    with pytest.raises(SystemExit):
        mindisp.main(["build", "--n", "10", "--seed", "1"])
    assert "--force" in capsys.readouterr().err and mindisp.read_path_set(shipped).seed == 0
    mindisp.main(["build", "--n", "10", "--seed", "1", "--force"])
    assert mindisp.read_path_set(shipped).seed == 1
    mindisp.main(["build", "--n", "20", "--seed", "1"])  # a new file in the shipped folder needs no --force
    assert mindisp.read_path_set(data / "min_dispersion_20.npz").n == 20


def test_build_refuses_a_folder_where_a_set_goes_before_building(tmp_path, monkeypatch, capsys):
    """``mindisp-build --out mo`` with a folder mo/min_dispersion_10.npz ended in an IsADirectoryError traceback."""
    (tmp_path / "min_dispersion_10.npz").mkdir()
    monkeypatch.setattr(mindisp, "build_path_sets", lambda *args: pytest.fail("built before the check"))
    with pytest.raises(SystemExit) as exit_info:
        mindisp.build_main(["--n", "10", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "Traceback" not in err
    assert f"mindisp-build: error: {tmp_path / 'min_dispersion_10.npz'} is a folder, in the way of the set" in err


def test_plot_closes_its_figure_when_it_cannot_write(tmp_path):
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    with pytest.raises(ValueError, match="is a directory"):
        mindisp.plot_path_sets([10], tmp_path)
    assert plt.get_fignums() == before


def test_plot_names_the_file_it_writes(tmp_path, capsys):
    mindisp.main(["plot", "--n", "10", "--out", str(tmp_path / "figs" / "sets")])  # no extension, no folder yet
    assert capsys.readouterr().out.strip() == f"wrote {tmp_path / 'figs' / 'sets.png'}"
    assert (tmp_path / "figs" / "sets.png").stat().st_size > 0

def test_indices_of_the_wrong_length_are_refused(tmp_path):
    with np.load(mindisp.shipped_path(10), allow_pickle=False) as data:
        fields = dict(data)
    short = tmp_path / "short_indices.npz"
    np.savez(short, **{**fields, "indices": fields["indices"][:5]})
    with pytest.raises(ValueError, match="do not match n=10"):
        mindisp.read_path_set(short)


def test_loaded_sets_replay_the_stored_controls_in_insertion_order():
    for n in mindisp.SHIPPED_N:
        stored = mindisp.read_path_set(mindisp.shipped_path(n))
        np.testing.assert_array_equal(mindisp.load_min_dispersion(n).controls, stored.controls)
    # Primitive 0 is the greedy start, straight at constant speed; the sets are prefixes of each other.
    ten, fifty = mindisp.load_min_dispersion(10), mindisp.load_min_dispersion(50)
    assert np.all(ten.controls[0] == 0.0)
    np.testing.assert_array_equal(fifty.controls[:10], ten.controls)


def test_random_select_keeps_the_first_path_and_draws_distinct_others_by_seed(candidates):
    _, features = candidates
    n_candidates = len(features)
    draw = mindisp.random_select(n_candidates, 10, seed=3)
    assert draw[0] == 0 and len(set(draw.tolist())) == 10 and 0 < draw[1:].min() and draw.max() < n_candidates
    np.testing.assert_array_equal(draw, mindisp.random_select(n_candidates, 10, seed=3))
    assert not np.array_equal(draw, mindisp.random_select(n_candidates, 10, seed=4))
    assert mindisp.random_select(n_candidates, 2, seed=0, first=7)[0] == 7
    assert sorted(mindisp.random_select(5, 5, seed=0).tolist()) == [0, 1, 2, 3, 4]  # all of them: a permutation
    # The first never again, every other candidate as likely (3 of the 5 others): uniform, without replacement.
    counts = np.zeros(6, dtype=int)
    for seed in range(2000):
        small = mindisp.random_select(6, 4, seed=seed, first=2)
        assert small[0] == 2 and len(set(small.tolist())) == 4
        np.add.at(counts, small, 1)
    assert counts[2] == 2000 and np.all(np.abs(np.delete(counts, 2) / 2000 - 3 / 5) < 0.05)
    for kwargs, message in [({"n": 0}, "n must be an integer in"), ({"n": 6}, r"n must be an integer in \[1, 5\]"),
                            ({"n": 2.0}, "n must be an integer"), ({"first": 5}, r"first must be a candidate index"),
                            ({"seed": -1}, "random_select seed must be >= 0")]:
        with pytest.raises(ValueError, match=message):
            mindisp.random_select(5, **{"n": 2, "seed": 0, **kwargs})
