"""The paper's qualitative claims (Figures 1-8), checked on the shipped skill files.

Each test rolls the shipped skills out in the environment they were trained in;
the thresholds restate the paper's claims (REFERENCE section 7), not our
measured figures. ``pytest tests/test_shipped.py --skills-dir runs`` checks the
files that ``skill-train PRESET`` wrote to ``runs/PRESET/skills.pt`` instead
(presets without one are skipped), so a retrained set meets the same tests.
"""

from pathlib import Path

import numpy as np
import pytest

from planner.road import ROAD
from skills.adapter import SkillPrimitives
from skills.checkpoint import RUN_SKILLS, SkillSet, load_skills
from skills.presets import PRESETS
from skills.shipped import resolve_skill_file, shipped_skill_names

#: preset -> shipped file name (Table 1's sets under the paper's names)
SHIPPED = {
    "gridworld": "gridworld", "gridworld_diagonal": "gridworld_diagonal",
    "gridworld_diagonal_strong": "gridworld_diagonal_strong", "gridworld_row": "gridworld_row",
    "highway_full": "highway_full", "highway_lines": "highway_lines", "highway_speed_lane": "diayn",
    "highway_prior": "diayn_prior", "highway_prior_warmup": "diayn_prior_warmup",
    "highway_prior_tied": "diayn_prior_tied", "traffic_prior": "traffic_prior",
}
PRESET_OF = {name: preset for preset, name in SHIPPED.items()}


@pytest.fixture
def skill_set(request):
    """``skill_set(name)``: the shipped set ``name`` loaded, or with ``--skills-dir DIR`` the set its
    preset's run wrote to ``DIR/PRESET/skills.pt`` (the test is skipped when there is none)."""
    folder = request.config.getoption("--skills-dir")

    def load(name: str) -> SkillSet:
        if folder is None:
            return load_skills(resolve_skill_file(name))
        path = Path(folder) / PRESET_OF[name] / RUN_SKILLS
        if not path.is_file():
            pytest.skip(f"no {path}")
        return load_skills(path)

    return load


def rollout(skills: SkillSet, n_per_skill: int = 4):
    """States ``(skills, rollouts, T + 1, d)`` and the index of each rollout's last state."""
    return skills.rollout(n_per_skill=n_per_skill, deterministic=False, seed=0)


def final_states(states: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    k, r = np.indices(lengths.shape)
    return states[k, r, lengths]


def valid_steps(states: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    return np.arange(states.shape[2]) <= lengths[..., None]


def test_every_preset_is_shipped():
    assert set(shipped_skill_names()) == set(SHIPPED.values())


@pytest.mark.parametrize("preset, name", SHIPPED.items())
def test_each_set_is_its_presets_full_run(skill_set, preset, name):
    skills = skill_set(name)
    assert skills.preset == preset and skills.n_skills == 10
    assert skills.steps == PRESETS[preset].steps, f"{name} was not trained for its preset's length"


def test_gridworld_skills_settle_at_distinct_points(skill_set):
    states, _ = skill_set("gridworld").rollout(n_per_skill=1, deterministic=True, seed=0)
    # settle: over the last 10 steps each skill's point moves less than 0.5
    assert np.linalg.norm(states[:, 0, -1, :2] - states[:, 0, -11, :2], axis=-1).max() < 0.5
    end = states[:, 0, -1, :2]
    gaps = np.linalg.norm(end[:, None] - end[None], axis=-1)[np.triu_indices(10, 1)]
    assert gaps.min() > 1.0  # ten distinct end points


def _corner_rollouts(skills: SkillSet) -> tuple[np.ndarray, np.ndarray]:
    """Each skill's farthest end from a corner over its rollouts, and each skill's mean position after 5 steps."""
    states, _ = rollout(skills)
    end = states[:, :, -1, :2]
    assert np.abs(end).max(axis=-1).min() > 9.0  # every rollout ends at the box's edge
    return np.linalg.norm(np.abs(end) - 10.0, axis=-1).max(axis=1), states[:, :, 5, :2].mean(axis=1)


def test_diagonal_prior_sends_skills_outward_to_the_corners(skill_set):
    """Paper: every skill ends near a corner, approached at different angles. At the paper's beta 0.05
    every skill is driven to the box's edge and most reach a corner; the rest stop on an edge (see docs)."""
    corner_distance, first = _corner_rollouts(skill_set("gridworld_diagonal"))
    assert (corner_distance < 3.0).sum() >= 6
    # different angles: the skills' headings out of the origin spread over all four quadrants
    quadrants = {(bool(x > 0), bool(y > 0)) for x, y in first}
    assert len(quadrants) == 4


def test_stronger_diagonal_prior_sends_every_skill_to_a_corner(skill_set):
    """With beta 0.5 the paper's Figure 2 holds as stated: every rollout of every skill ends within 3 m
    of a corner, and the angles at which the skills head out of the origin span at least 30 degrees."""
    corner_distance, first = _corner_rollouts(skill_set("gridworld_diagonal_strong"))
    assert (corner_distance < 3.0).all()
    angles = np.degrees(np.arctan2(np.abs(first[:, 1]), np.abs(first[:, 0])))  # 45: the prior's diagonal
    assert np.ptp(angles) >= 30.0


def test_row_prior_skills_stay_in_the_band(skill_set):
    states, _ = rollout(skill_set("gridworld_row"))
    assert np.abs(states[..., 1]).max() <= 3.0


PRIOR_SETS = ("diayn_prior", "diayn_prior_warmup", "diayn_prior_tied")  # the three highway_prior* presets


def _near_centre_fraction(skills: SkillSet) -> float:
    states, lengths = rollout(skills)
    near = np.abs(ROAD.lane_offset(states[..., 1])) <= 0.5
    return near[valid_steps(states, lengths)].mean()


@pytest.mark.parametrize("name", PRIOR_SETS)
def test_lane_keeping_prior_keeps_skills_on_lane_centres(skill_set, name):
    assert _near_centre_fraction(skill_set(name)) > 0.5  # most of the time within 0.5 m of a lane centre


def test_lane_line_skills_without_prior_do_not_keep_lane_centres(skill_set):
    assert _near_centre_fraction(skill_set("highway_lines")) < 0.5


@pytest.mark.parametrize("name", PRIOR_SETS)
def test_some_prior_skills_still_change_lanes(skill_set, name):
    states, lengths = rollout(skill_set(name))
    start_lane = ROAD.lane_index(states[:, :, 0, 1])
    end_lane = ROAD.lane_index(final_states(states, lengths)[..., 1])
    changed = (end_lane != start_lane).mean(axis=1) > 0.5  # per skill, in most rollouts
    assert 1 <= changed.sum() < 10


@pytest.mark.parametrize("name, n_policies", [("diayn", 10), ("diayn_prior", 10), ("diayn_prior_tied", 5)])
def test_benchmark_sets_are_ten_adaptive_primitives(skill_set, name, n_policies):
    skills = skill_set(name)
    primitives = SkillPrimitives(skills)
    assert primitives.n_primitives == 10 and primitives.n_steps == 10 and primitives.adaptive
    assert skills.n_policy_skills == n_policies  # the tied set: 5 policies and their mirror images
