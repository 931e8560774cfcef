"""``pytest tests/test_shipped.py --skills-dir DIR`` checks retrained files, as the README says:
the paper's claims are asserted on ``DIR/PRESET/skills.pt`` instead of the shipped sets."""

import shutil
import subprocess
import sys
from pathlib import Path

from skills.shipped import resolve_skill_file

ROOT = Path(__file__).resolve().parents[1]


def check_folder(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-rfs", "-p", "no:cacheprovider",
                           str(ROOT / "tests" / "test_shipped.py"), "--skills-dir", str(folder)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)


def put(folder: Path, preset: str, shipped_name: str) -> None:
    (folder / preset).mkdir(parents=True)
    shutil.copy(resolve_skill_file(shipped_name), folder / preset / "skills.pt")


def test_a_retrained_prior_set_passes_and_presets_without_a_file_are_skipped(tmp_path):
    put(tmp_path, "highway_prior", "diayn_prior")  # what skill-train highway_prior reproduces bit for bit
    done = check_folder(tmp_path)
    assert done.returncode == 0, done.stdout
    assert "5 passed, 21 skipped" in done.stdout and f"no {tmp_path / 'gridworld' / 'skills.pt'}" in done.stdout


def test_a_set_that_does_not_keep_lanes_fails_the_prior_checks(tmp_path):
    put(tmp_path, "highway_prior", "highway_lines")  # no prior: neither its preset nor on lane centres
    done = check_folder(tmp_path)
    assert done.returncode == 1
    failed = {line.split("::")[1].split(" ")[0] for line in done.stdout.splitlines() if line.startswith("FAILED")}
    assert failed == {"test_each_set_is_its_presets_full_run[highway_prior-diayn_prior]",
                      "test_lane_keeping_prior_keeps_skills_on_lane_centres[diayn_prior]"}, done.stdout
