"""Shared test set-up: one thread for torch and BLAS (small networks and matrices run fastest
on one thread, and the CI machine has two shared cores)."""

import os
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from dataclasses import replace  # noqa: E402

import pytest  # noqa: E402
import torch  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

import numpy as np  # noqa: E402

from skills import priors  # noqa: E402
from skills.checkpoint import RUN_SKILLS, save_skills, skills_from_training  # noqa: E402
from skills.diayn import DIAYN  # noqa: E402
from skills.presets import PRESETS, get_preset  # noqa: E402


# The property tests (tests/test_properties_*.py) draw the same examples on every run of one hypothesis
# version (another version draws others, and .ci/run installs the newest), with no deadline and no timing
# health check: the CI machine's two cores are shared.
settings.register_profile("skillplan", deadline=None, derandomize=True, database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("skillplan")


def pytest_addoption(parser):
    parser.addoption("--skills-dir", default=None, metavar="DIR",
                     help="check skill files you retrained (skill-train PRESET --out DIR/PRESET) in "
                          "tests/test_shipped.py instead of the shipped ones; presets without a file are skipped")


def pytest_configure(config):
    """A ``--skills-dir`` that holds no run of any preset is refused: every check would be skipped,
    and the run would end in '1 passed, 25 skipped' as if the files had been checked."""
    folder = config.getoption("--skills-dir")
    if folder is None:
        return
    if not Path(folder).is_dir():
        raise pytest.UsageError(f"--skills-dir {folder}: no such folder")
    if not any((Path(folder) / preset / RUN_SKILLS).is_file() for preset in PRESETS):
        raise pytest.UsageError(f"--skills-dir {folder}: holds no PRESET/{RUN_SKILLS} for any preset (give the folder "
                                f"that holds the run folders, e.g. runs for runs/highway_prior/{RUN_SKILLS})")


@pytest.fixture(autouse=True)
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture
def small_skill_file(tmp_path):
    """``small_skill_file(preset, overrides=(), seed=0) -> (diayn, path)``: an untrained skill file.

    The preset with 32-wide networks and its ``--set`` overrides; the policy's last layer is
    scaled up so that the untrained skills steer visibly.
    """

    def make(name: str, overrides: tuple[str, ...] = (), seed: int = 0):
        preset = get_preset(name).with_overrides(list(overrides))
        preset = replace(preset, sac=replace(preset.sac, hidden=(32, 32), buffer_size=1000),
                         diayn=replace(preset.diayn, disc_hidden=(32, 32)))
        diayn = DIAYN(preset.make_env(), preset.diayn, preset.sac, seed=seed)
        with torch.no_grad():
            diayn.sac.actor.net[-1].weight.mul_(20.0)
        path = tmp_path / f"{preset.name}-{seed}.pt"
        save_skills(skills_from_training(diayn, preset, seed), path)
        return diayn, path

    return make


class StraightPrior(priors.GaussianPrior):
    """A user's own prior: keep the heading at zero."""

    name = "straight"
    features = ("heading",)

    def mean_std(self, obs):
        mean = np.zeros((len(obs), 2))
        mean[:, 1] = np.clip(-self._feature(obs, "heading")[:, 0] / 0.5, -1, 1)
        return mean, np.full((len(obs), 2), 0.3)


@pytest.fixture
def straight_prior(monkeypatch):
    """A user's prior class, not yet registered, and a copy of the prior registry for one test,
    so that what the test registers is gone after it."""
    monkeypatch.setattr(priors, "PRIORS", dict(priors.PRIORS))
    return StraightPrior
