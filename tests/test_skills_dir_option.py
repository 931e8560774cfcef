"""``pytest tests/test_shipped.py --skills-dir DIR``: a DIR with no run in it is refused, not all-skipped."""

import subprocess
import sys
from pathlib import Path

import pytest

from skills.checkpoint import RUN_SKILLS

REPO = Path(__file__).resolve().parent.parent


def run_shipped_tests(skills_dir: Path, *select: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_shipped.py",
                           "--skills-dir", str(skills_dir), *select], cwd=REPO, capture_output=True, text=True)


@pytest.mark.parametrize("given, words", [
    ("runs", "no such folder"),  # the README's line run before any skill-train
    ("", "holds no PRESET/skills.pt for any preset"),  # a folder with no run in it
    ("highway_prior", "holds no PRESET/skills.pt for any preset"),  # a run folder, not the folder above it
], ids=["missing", "empty", "run-folder"])
def test_a_skills_dir_without_any_run_is_a_usage_error(tmp_path, given, words):
    (tmp_path / "highway_prior").mkdir()
    (tmp_path / "highway_prior" / RUN_SKILLS).write_bytes(b"")
    folder = tmp_path / "empty" if given == "" else tmp_path / given
    if given == "":
        folder.mkdir()
    proc = run_shipped_tests(folder)
    assert proc.returncode == 4, proc.stdout + proc.stderr  # pytest's usage error, not 0 with everything skipped
    assert f"--skills-dir {folder}: {words}" in proc.stderr, proc.stderr


def test_a_skills_dir_with_one_run_checks_it_and_skips_the_others(tmp_path, small_skill_file):
    _, path = small_skill_file("gridworld")
    (tmp_path / "gridworld").mkdir()
    (tmp_path / "gridworld" / RUN_SKILLS).write_bytes(path.read_bytes())
    proc = run_shipped_tests(tmp_path, "-k", "full_run")
    assert "1 failed" in proc.stdout and "skipped" in proc.stdout, proc.stdout  # an untrained 40k-step preset
