"""Skill files by path or shipped name: which file runs, and whether the paper's figures go beside it."""

from pathlib import Path

import pytest

from evaluation.primitive_sets import PrimitiveSpec
from skills.checkpoint import CheckpointError
from skills.shipped import SHIPPED_DIR, resolve_skill_file


def test_a_folder_is_refused_and_only_a_bare_name_means_a_shipped_file(tmp_path, monkeypatch):
    # A training run's folder named like a shipped set must not silently run the shipped set.
    monkeypatch.chdir(tmp_path)
    (tmp_path / "diayn").mkdir()
    (tmp_path / "diayn" / "skills.pt").write_bytes((SHIPPED_DIR / "diayn_prior.pt").read_bytes())
    for value in ("diayn", "./diayn", tmp_path / "diayn"):
        assert resolve_skill_file(value) == Path(value)  # the folder, not the shipped file
        with pytest.raises(CheckpointError, match=r"a directory, not a file; did you mean .*diayn/skills.pt"):
            PrimitiveSpec("skills", value).load()
        assert PrimitiveSpec("skills", value).shipped_name is None
    assert resolve_skill_file("diayn.pt").parent == SHIPPED_DIR
    with pytest.raises(FileNotFoundError, match="no skill file './diayn_prior'"):
        resolve_skill_file("./diayn_prior")
    assert resolve_skill_file("diayn_prior") == SHIPPED_DIR / "diayn_prior.pt"


def test_the_paper_column_follows_the_file_that_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert PrimitiveSpec("skills", str(SHIPPED_DIR / "diayn.pt")).shipped_name == "diayn"  # the real path
    assert PrimitiveSpec("skills", "diayn").shipped_name == "diayn"
    (tmp_path / "diayn.pt").write_bytes((SHIPPED_DIR / "diayn_prior.pt").read_bytes())  # the user's own file
    assert PrimitiveSpec("skills", "diayn.pt").shipped_name is None


def test_a_run_folder_names_its_row_but_never_as_a_shipped_set(tmp_path):
    for folder in ("my_run", "diayn"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "skills.pt").write_bytes((SHIPPED_DIR / "diayn_prior.pt").read_bytes())
    assert PrimitiveSpec("skills", str(tmp_path / "my_run" / "skills.pt")).load().name == "my_run"
    assert PrimitiveSpec("skills", str(tmp_path / "diayn" / "skills.pt")).load().name == "diayn-run"
    # skill-train --export-every writes skills_<steps>.pt: the row names the run and the length
    (tmp_path / "my_run" / "skills_150000.pt").write_bytes((SHIPPED_DIR / "diayn.pt").read_bytes())
    assert PrimitiveSpec("skills", str(tmp_path / "my_run" / "skills_150000.pt")).load().name == "my_run@150000"
    with pytest.raises(ValueError, match="a skills set needs a skill file path or a shipped name, got ''"):
        PrimitiveSpec("skills", "")
