"""``pytest tests/test_shipped.py --skills-dir DIR`` checks retrained files, as the README says:
the paper's claims are asserted on ``DIR/PRESET/skills.pt`` instead of the shipped sets."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

from skills.shipped import resolve_skill_file

ROOT = Path(__file__).resolve().parents[1]


def check_folder(folder: Path) -> tuple[int, dict[str, set[str]]]:
    """Run tests/test_shipped.py on ``folder``: its exit code and its tests by outcome (PASSED, ...)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTEST_ADDOPTS"}
    done = subprocess.run([sys.executable, "-m", "pytest", "-v", "-p", "no:cacheprovider",
                           str(ROOT / "tests" / "test_shipped.py"), "--skills-dir", str(folder)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    outcomes: dict[str, set[str]] = {}
    for line in done.stdout.splitlines():
        if line.startswith("tests/test_shipped.py::") and " " in line:
            name, outcome = line.split("::")[1].split()[:2]
            outcomes.setdefault(outcome, set()).add(name)
    return done.returncode, outcomes


def put(folder: Path, preset: str, shipped_name: str) -> None:
    (folder / preset).mkdir(parents=True)
    shutil.copy(resolve_skill_file(shipped_name), folder / preset / "skills.pt")


def uses_highway_prior(test: str) -> bool:
    """Whether a test of tests/test_shipped.py reads the highway_prior set (``diayn_prior``), by its id."""
    return any(mark in test for mark in ("[diayn_prior]", "[diayn_prior-", "[highway_prior-"))


def test_a_retrained_prior_set_passes_and_presets_without_a_file_are_skipped(tmp_path):
    put(tmp_path, "highway_prior", "diayn_prior")  # what skill-train highway_prior reproduces bit for bit
    code, outcomes = check_folder(tmp_path)
    assert code == 0 and set(outcomes) == {"PASSED", "SKIPPED"}, outcomes
    assert "test_lane_keeping_prior_keeps_skills_on_lane_centres[diayn_prior]" in outcomes["PASSED"]
    # every test of the prior set ran (and passed), every test of a set without a file was skipped
    assert all(uses_highway_prior(t) for t in outcomes["PASSED"] - {"test_every_preset_is_shipped"})
    assert not any(uses_highway_prior(t) for t in outcomes["SKIPPED"])
    assert "test_gridworld_skills_settle_at_distinct_points" in outcomes["SKIPPED"]


def test_a_set_that_does_not_keep_lanes_fails_the_prior_checks(tmp_path):
    put(tmp_path, "highway_prior", "highway_lines")  # no prior: neither its preset nor on lane centres
    code, outcomes = check_folder(tmp_path)
    assert code == 1
    assert outcomes["FAILED"] == {"test_each_set_is_its_presets_full_run[highway_prior-diayn_prior]",
                                  "test_lane_keeping_prior_keeps_skills_on_lane_centres[diayn_prior]"}, outcomes
