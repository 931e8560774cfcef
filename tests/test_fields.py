"""Config field checks (planner.fields) and the input checks every primitive set shares."""

from dataclasses import dataclass

import numpy as np
import pytest

from baselines.mindisp import load_min_dispersion
from planner.fields import check_fields, check_finite, coerce_text, file_in_the_way, random_generator, real_array
from planner.primitives import OpenLoopPrimitives
from planner.road import ROAD, Road
from planner.scenario import Scenario
from planner.search import PlanConfig
from planner.traffic import TrafficConfig, TrafficScene
from skills.adapter import SkillPrimitives
from skills.checkpoint import load_skills
from skills.diayn import DIAYNConfig
from skills.gridworld import GridworldConfig
from skills.highway import HighwayConfig
from skills.priors import PurePursuitConfig
from skills.sac import SACConfig
from skills.shipped import resolve_skill_file


@dataclass
class _Toy:
    count: int = 1
    rate: float = 0.5
    flag: bool = False
    widths: tuple[int, ...] = (1, 2)
    pair: tuple[float, float] = (0.0, 1.0)
    label: str | None = None


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("count", 2.5, "_Toy.count must be an integer"),
        ("count", True, "_Toy.count must be an integer"),
        ("rate", float("nan"), "_Toy.rate must be a finite number"),
        ("rate", float("inf"), "_Toy.rate must be a finite number"),
        ("flag", "false", "_Toy.flag must be True or False"),
        ("widths", (2.9,), "each an integer"),
        ("widths", 12, "_Toy.widths must be a tuple"),
        ("widths", [1, 2.5], "each an integer"),
        ("pair", (0.0,), "a tuple of 2 items"),
        ("label", 3, "_Toy.label must be a string or None"),
    ],
)
def test_check_fields_refuses_values_of_the_wrong_type(field, value, message):
    check_fields(_Toy())  # the defaults pass
    with pytest.raises(ValueError, match=message):
        check_fields(_Toy(**{field: value}))


def test_check_fields_makes_numpy_scalars_and_lists_plain():
    toy = _Toy(count=np.int64(3), rate=np.float32(0.25), flag=np.True_, widths=[4, np.int64(5)], pair=np.array([1.0, 2.0]))
    check_fields(toy)
    assert (toy.count, toy.rate, toy.flag, toy.widths, toy.pair) == (3, 0.25, True, (4, 5), (1.0, 2.0))
    assert [type(v) for v in (toy.count, toy.rate, toy.flag, *toy.widths, *toy.pair)] == [int, float, bool, int, int,
                                                                                            float, float]
    assert SACConfig(hidden=[64, 64]).hidden == (64, 64)  # as JSON and --set give them
    assert TrafficConfig(window=[-60, 100]).window == (-60, 100)


def test_coerce_text_reads_command_line_values_by_field_type():
    assert coerce_text("false", bool) is False and coerce_text("TRUE", bool) is True
    assert coerce_text("1e4", int) == 10000 and isinstance(coerce_text("1e4", int), int)
    assert coerce_text("1e4", float) == 1e4 and coerce_text("2.5", int) == 2.5  # left for check_fields to refuse
    assert isinstance(coerce_text("1", float), float) and isinstance(coerce_text("1", float | None), float)
    assert isinstance(coerce_text("1", int | float), int)  # a field that takes both keeps what was written
    assert coerce_text("(256, 256)", tuple[int, ...]) == (256, 256)
    assert coerce_text("random", str | int) == "random" and coerce_text("2", str | int) == 2
    assert coerce_text("None", str | None) is None
    assert coerce_text("false", str) == "false"  # only bool fields read words as booleans


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: SACConfig(lr=float("inf")), "SACConfig.lr must be a finite number"),
        (lambda: SACConfig(target_entropy=float("nan")), "SACConfig.target_entropy must be a finite number"),
        (lambda: SACConfig(hidden=(2.9,)), "SACConfig.hidden must be a tuple of items that are each an integer"),
        (lambda: SACConfig(fused_adam="false"), "SACConfig.fused_adam must be True or False"),
        # what --set diayn.learning_starts=1e400 gives
        (lambda: DIAYNConfig(learning_starts=float("inf")), "DIAYNConfig.learning_starts must be an integer"),
        (lambda: DIAYNConfig(n_skills=2.5), "DIAYNConfig.n_skills must be an integer"),
        (lambda: DIAYNConfig(beta=float("inf")), "DIAYNConfig.beta must be a finite number"),
        (lambda: DIAYNConfig(mirror_skills="false"), "DIAYNConfig.mirror_skills must be True or False"),
        (lambda: HighwayConfig(max_steps=float("nan")), "HighwayConfig.max_steps must be an integer"),
        (lambda: HighwayConfig(start_lane=2.7), "HighwayConfig.start_lane must be a string or an integer"),
        (lambda: GridworldConfig(half_size=float("inf")), "GridworldConfig.half_size must be a finite number"),
        (lambda: PurePursuitConfig(steer_std=float("nan")), "PurePursuitConfig.steer_std must be a finite number"),
        (lambda: TrafficConfig(window=(-float("inf"), float("inf"))), "TrafficConfig.window must be a tuple of items"),
        (lambda: TrafficConfig(clear_ahead=-50.0), "clear_behind and clear_ahead must be >= 0"),
        (lambda: Road(n_lanes=2.5), "Road.n_lanes must be an integer"),
        (lambda: PlanConfig(budget=True), "PlanConfig.budget must be an integer"),
        (lambda: PlanConfig(seed=-1), "seed must be an integer >= 0"),
    ],
)
def test_configs_refuse_non_finite_and_mistyped_fields(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_diagonal_prior_needs_a_positive_std():
    from skills.gridworld import GridworldCore
    from skills.priors import DiagonalPrior

    layout = GridworldCore(1).layout
    for std in (0.0, -0.2, float("nan")):
        with pytest.raises(ValueError, match="std > 0"):
            DiagonalPrior(layout, std=std)


def test_traffic_scene_checks_its_time_step_and_shape():
    car = [[50.0, ROAD.lane_center(1), 0.0, 21.0]]
    for dt in (float("nan"), 0.0, -0.2):
        with pytest.raises(ValueError, match="dt must be"):
            TrafficScene(np.array(car), dt=dt)
    with pytest.raises(ValueError, match=r"traffic vehicle states must have shape \(N, 4\)"):
        TrafficScene(np.array([[50.0, 5.55, 0.0]] * 4))  # (x, y, v) rows: not silently re-cut into 4-wide rows
    assert TrafficScene(np.zeros(0)).n_vehicles == 0 and TrafficScene(np.array(car)).n_vehicles == 1
    with pytest.raises(ValueError, match=r"must have shape \(N, 4\)"):
        Scenario.from_vehicles([[50.0, 5.55, 0.0]] * 4, [0.0, ROAD.lane_center(2), 0.0, 21.0], 3)


def test_scenario_refuses_impossible_starts():
    y = ROAD.lane_center(1)
    for start, message in (([0.0, y, 0.0, -21.0], "start speed must be in"), ([0.0, y, 0.0, 500.0], "start speed must be in"),
                           ([0.0, y, 2 * np.pi, 21.0], "start heading must be in")):
        with pytest.raises(ValueError, match=message):
            Scenario.from_vehicles([], start, 3)
    with pytest.raises(ValueError, match="the traffic's road .* is not the scenario's road Road\\(n_lanes=4"):
        Scenario(TrafficScene.empty(), np.array([0.0, y, 0.0, 21.0]), 1, Road(n_lanes=4))
    with pytest.raises(ValueError, match="goal_lane must be an integer"):
        Scenario(TrafficScene.empty(), np.array([0.0, y, 0.0, 21.0]), 2.5)


@pytest.fixture(scope="module")
def primitive_sets():
    steer = np.zeros((3, 10, 2))
    return [OpenLoopPrimitives("toy", steer), load_min_dispersion(10),
            SkillPrimitives(load_skills(resolve_skill_file("diayn")))]


@pytest.mark.parametrize(
    "states, indices, message",
    [
        (np.zeros((1, 4)) + [0, 5.55, 0, 21], np.array([-1]), "indices must be in"),
        (np.zeros((1, 4)) + [0, 5.55, 0, 21], np.array([1.0]), "indices must be integers"),
        (np.zeros((2, 4)) + [0, 5.55, 0, 21], np.array([0]), r"rollout needs states \(B, 4\) and indices \(B,\)"),
        (np.array([[0.0, np.nan, 0.0, 21.0]]), np.array([0]), "NaN or infinite"),
        (np.array([[0.0, 5.55, 0.0, -5.0]]), np.array([0]), r"start speeds must be in \[0.0, 40.0\]"),
        (np.array([[0.0, 5.55, 0.0, 50.0]]), np.array([0]), r"start speeds must be in \[0.0, 40.0\]"),
        (np.array([[0.0, 5.55, 0.0, 50.0], [0.0, np.nan, 0.0, 21.0]]), np.array([0, 0]),
         r"NaN or infinite values \(first at index \[1, 1\]\)"),  # a NaN is named whatever else is wrong
        # Were run as numbers: True as 1 m/s, complex ones with only numpy's warning.
        (np.array([[False, True, False, True]]), np.array([0]), "start states .* must be an array of real numbers, got dtype bool"),
        (np.array([[0.0, 5.55, 0.0, 21.0 + 1j]]), np.array([0]), "must be an array of real numbers, got dtype complex128"),
    ],
)
def test_every_primitive_set_refuses_the_same_bad_rollout_calls(primitive_sets, states, indices, message):
    for primitives in primitive_sets:
        with pytest.raises(ValueError, match=message) as error:
            primitives.rollout(states, indices)
        assert repr(primitives.name) in str(error.value)


def test_every_primitive_set_refuses_an_index_one_past_its_last(primitive_sets):
    start = np.array([[0.0, 5.55, 0.0, 21.0]])
    for primitives in primitive_sets:
        primitives.rollout(start, np.array([primitives.n_primitives - 1]))  # the last one runs
        with pytest.raises(ValueError, match="indices must be in"):
            primitives.rollout(start, np.array([primitives.n_primitives]))


@pytest.mark.parametrize("n_steps", [float("nan"), 2.5, 0, True, 10_001, 10**20])  # 10**20: failed only at rollout
def test_skill_primitives_need_a_whole_number_of_steps_up_to_10000(n_steps):
    with pytest.raises(ValueError, match=r"n_steps must be an integer in \[1, 10000\]"):
        SkillPrimitives(load_skills(resolve_skill_file("diayn")), n_steps=n_steps)


def test_cli_integer_types_refuse_what_they_cannot_take():
    import argparse

    from planner.fields import non_negative_int, positive_int, positive_ints

    assert (positive_int("3"), non_negative_int("0"), positive_ints("10,100"), positive_ints("")) == (3, 0, [10, 100], [])
    for parse, text in ((positive_int, "0"), (positive_int, "2.5"), (non_negative_int, "-1"), (positive_ints, "10,,100")):
        with pytest.raises(argparse.ArgumentTypeError, match="must be an integer"):
            parse(text)


def test_random_generator_passes_generators_through_and_seeds_new_ones():
    gen, legacy = np.random.default_rng(1), np.random.RandomState(1)
    assert random_generator(gen) is gen and random_generator(legacy) is legacy
    assert random_generator(np.int64(5)).integers(1000) == np.random.default_rng(5).integers(1000)
    assert isinstance(random_generator(None), np.random.Generator)
    for bad in ("5", 1.5, True, np.random):
        with pytest.raises(TypeError, match="noise rng must be a numpy Generator or RandomState, an integer seed"):
            random_generator(bad, "noise rng")
    with pytest.raises(ValueError, match="noise rng seed must be >= 0, got -2"):
        random_generator(-2, "noise rng")


def test_file_in_the_way_names_the_file_where_a_folder_should_be(tmp_path):
    (tmp_path / "f").write_text("")
    assert file_in_the_way(tmp_path / "f" / "a" / "b") == tmp_path / "f"
    assert file_in_the_way(tmp_path / "f") == tmp_path / "f"
    assert file_in_the_way(tmp_path / "new" / "folder") is None and file_in_the_way(tmp_path) is None


def test_check_finite_names_an_array_that_is_not_numbers():
    from planner.pursuit import pure_pursuit_steer

    with pytest.raises(ValueError, match="lane y must be numbers, got dtype <U3"):
        check_finite("lane y", np.array(["1.0"]))
    with pytest.raises(ValueError, match="pure pursuit y must be numbers, got dtype <U1"):
        pure_pursuit_steer("1", 0.0, 21.0)  # was numpy's TypeError about ufunc 'isfinite'


def test_real_array_copies_no_array_of_real_numbers_and_refuses_what_float_array_refuses():
    obs = np.zeros((3, 2), dtype=np.float32)
    assert real_array("obs", obs, np.float32) is obs  # a per-step input is not copied
    assert real_array("obs", [[1, 2]]).dtype == np.float64
    with pytest.raises(ValueError, match="obs must be an array of real numbers, got dtype complex128"):
        real_array("obs", [1j, 0.0])
    with pytest.raises(ValueError, match="obs must be an array of real numbers"):
        real_array("obs", ["left"])


def test_a_broken_pipe_that_is_not_stdouts_is_raised_as_ever():
    """``reader_may_stop`` quiets only a reader of stdout that has gone, not, say, a worker's broken pipe."""
    from planner.fields import reader_may_stop

    @reader_may_stop()
    def command() -> None:
        raise BrokenPipeError("a worker's pipe")

    with pytest.raises(BrokenPipeError, match="a worker's pipe"):
        command()


@pytest.mark.parametrize("call, name", [
    (lambda p: resolve_skill_file(p), "skill file"),
    (lambda p: load_skills(p), "path"),
])
@pytest.mark.parametrize("bad, problem", [
    (None, "must be a path, a str or os.PathLike, got a NoneType"),  # was pathlib's unnamed TypeError
    ("", "must be a path, got an empty string"),  # was Path('.'): "a directory" or the current folder
])
def test_a_path_that_is_none_or_empty_is_refused_by_name(call, name, bad, problem):
    with pytest.raises(ValueError, match=f"^{name} {problem}"):
        call(bad)


def test_an_empty_min_dispersion_path_is_refused_not_read_as_the_current_folder():
    with pytest.raises(ValueError, match="^path must be a path, got an empty string"):
        load_min_dispersion("")


def test_writers_refuse_an_empty_path_before_writing_into_the_current_folder(tmp_path, monkeypatch):
    from planner.plot import save_figure
    from skills.checkpoint import save_atomic
    from skills.train import train

    monkeypatch.chdir(tmp_path)
    for write in (lambda: save_atomic({"x": 1}, ""), lambda: save_figure(None, ""),
                  lambda: train("gridworld", out="", steps=400)):
        with pytest.raises(ValueError, match="must be a path, got an empty string"):
            write()
    assert list(tmp_path.iterdir()) == []
