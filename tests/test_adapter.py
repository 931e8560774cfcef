"""Learned highway skills as planner primitives."""

import numpy as np
import pytest

from planner import vehicle
from planner.road import ROAD
from planner.primitives import PrimitiveSet, checked_rollout
from skills.adapter import SkillPrimitives
from skills.checkpoint import load_skills
from skills.features import FeatureLayout
from skills.highway import EGO_FEATURES, observe_ego
from skills.shipped import resolve_skill_file


@pytest.fixture
def skills_of(small_skill_file):
    """``skills_of(preset)``: the loaded untrained skill set of a preset (``conftest.small_skill_file``)."""
    return lambda name, seed=0: load_skills(small_skill_file(name, seed=seed)[1])


def _starts(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, 50, n), rng.uniform(1, 17.5, n), rng.uniform(-0.1, 0.1, n),
                            rng.uniform(15, 27, n)])


def test_shape_start_row_and_protocol(skills_of):
    prims = SkillPrimitives(skills_of("highway_prior"))
    assert isinstance(prims, PrimitiveSet)
    assert (prims.n_primitives, prims.n_steps, prims.adaptive) == (10, 10, True)
    states, idx = _starts(13), np.arange(13) % 10
    paths = checked_rollout(prims, states, idx)
    assert paths.shape == (13, 11, 4)
    np.testing.assert_array_equal(paths[:, 0], states)
    assert np.ptp(paths[:, -1, 1] - paths[:, 0, 1]) > 0.05  # skills differ


@pytest.mark.parametrize("preset", ["highway_speed_lane", "highway_prior_tied"])  # tied: mirrors in the first layer
def test_agrees_with_skillset_act_and_vehicle_step(skills_of, preset):
    skills = skills_of(preset)
    prims = SkillPrimitives(skills)
    states, idx = _starts(10, seed=1), np.arange(10)
    paths = prims.rollout(states, idx)
    expected = [states]
    for _ in range(10):
        expected.append(vehicle.step(expected[-1], skills.act(observe_ego(expected[-1]), idx)))
    np.testing.assert_allclose(paths, np.stack(expected, axis=1), atol=1e-4)
    # A batch gives the same rows as single calls.
    singles = np.concatenate([prims.rollout(states[i : i + 1], idx[i : i + 1]) for i in range(10)])
    np.testing.assert_allclose(paths, singles, atol=1e-5)


def test_refuses_traffic_and_gridworld_skills_and_bad_input(skills_of):
    with pytest.raises(ValueError, match="ego states only"):
        SkillPrimitives(skills_of("traffic_prior"))
    with pytest.raises(ValueError, match="Gridworld"):
        SkillPrimitives(skills_of("gridworld"))
    with pytest.raises(ValueError, match="needs a SkillSet, got a PosixPath.*load_skills"):
        SkillPrimitives(resolve_skill_file("diayn"))
    reordered = load_skills(resolve_skill_file("diayn"))
    reordered.layout = FeatureLayout(EGO_FEATURES[::-1])
    with pytest.raises(ValueError, match="observation layout .* is not this version's ego observation"):
        SkillPrimitives(reordered)
    for name in ["", 3]:
        with pytest.raises(ValueError, match="a primitive set's name must be a non-empty string"):
            SkillPrimitives(skills_of("highway_prior"), name=name)
    for flag in ["false", 0, None]:  # "false" is truthy: it gave a mirrored set of 20 primitives silently
        with pytest.raises(ValueError, match="mirrored must be True or False"):
            SkillPrimitives(skills_of("highway_prior"), mirrored=flag)
    assert SkillPrimitives(skills_of("highway_prior"), mirrored=np.bool_(True)).mirrored is True  # stored as a bool
    prims = SkillPrimitives(skills_of("highway_prior"))
    with pytest.raises(ValueError, match=r"indices must be in \[0, 9\], got 0\.\.10"):
        prims.rollout(_starts(2), np.array([0, 10]))
    with pytest.raises(ValueError, match=r"rollout needs states \(B, 4\) and indices \(B,\), got \(2, 3\)"):
        prims.rollout(np.zeros((2, 3)), np.array([0, 1]))
    np.testing.assert_array_equal(prims.actions(_starts(2), np.array([0, 9])), prims._actions(_starts(2), [0, 9]))
    for bad in ([-1, 0], [0, 10]):  # -1 would run skill 9, 10 fail deep in numpy
        with pytest.raises(ValueError, match=r"indices must be in \[0, 9\]"):
            prims.actions(_starts(2), np.array(bad))


def test_mirrored_primitive_is_the_mirror_image_of_its_skill(skills_of):
    skills = skills_of("highway_prior")
    plain, mirrored = SkillPrimitives(skills), SkillPrimitives(skills, mirrored=True)
    assert (mirrored.n_primitives, mirrored.name) == (20, plain.name + "+mirror")
    states, idx = _starts(10, seed=2), np.arange(10)
    # The first n_skills primitives are the skills themselves.
    np.testing.assert_array_equal(mirrored.rollout(states, idx), plain.rollout(states, idx))
    # Primitive 10 + k from a state is skill k from the mirrored state, mirrored back.
    flip = np.array([1.0, -1.0, -1.0, 1.0])
    shift = np.array([0.0, ROAD.width, 0.0, 0.0])
    expected = shift + flip * plain.rollout(shift + flip * states, idx)
    # 1e-5: the mirror acts on the float32 observation (y -> width - y rounds there), not on the state.
    np.testing.assert_allclose(mirrored.rollout(states, idx + 10), expected, atol=1e-5)
    assert np.ptp(expected[:, -1, 1] - states[:, 1]) > 0.05  # not a trivially symmetric policy


def test_skills_are_refused_on_a_road_they_were_not_trained_on():
    """The skills observe the paper's 5 x 3.7 m road whatever the scenario's road; planning them on a
    4-lane road is refused by name, where it used to steer by lanes that are not there."""
    from planner.road import Road
    from planner.scenario import Scenario
    from planner.search import plan

    skills = SkillPrimitives(load_skills(resolve_skill_file("diayn")))
    assert skills.road == ROAD and plan(Scenario.from_seed(3), skills).success
    with pytest.raises(ValueError, match=r"'diayn:highway_speed_lane' steers by the lanes of Road\(n_lanes=5.*"
                                         r"learned skills know only the road they were trained on"):
        plan(Scenario.from_seed(3, road=Road(n_lanes=4)), skills)
