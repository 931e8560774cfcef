"""Property-based tests (hypothesis) of the ``skills`` package: skill files under corruption, mirror
images, skill primitives, priors, the squashed Gaussian of SAC, the replay buffer, the environments
and feature selection.

Every test runs a fixed, derandomised set of examples (no example database), the same on every run of one
hypothesis version (the examples change with the version, and CI installs the newest);
``deadline=None`` because the CI machine is shared and noisy.
"""

import io
import math
import struct
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from planner import vehicle
from planner.road import ROAD
from skills.adapter import HIGHWAY_ENV, SkillPrimitives
from skills.checkpoint import CheckpointError, SkillSet, load_skills, save_skills, skill_meta
from skills.envs import ENV_IDS
from skills.gridworld import GridworldCore
from skills.highway import EGO_LAYOUT, EGO_MIRROR, TRAFFIC_LAYOUT, observe_ego
from skills.mirror import ObsMirror
from skills.priors import DiagonalPrior, LaneKeepingPrior, RowPrior
from skills.sac import Actor, ReplayBuffer
from skills.shipped import resolve_skill_file


def _settings(max_examples: int) -> settings:
    """The suite's profile (tests/conftest.py: fixed examples, no deadline) with ``max_examples``."""
    return settings(max_examples=max_examples)


#: the mirror of a planner state across the road's centre line (``skills.highway.ego_mirror``'s, on states)
STATE_FLIP = np.array([1.0, -1.0, -1.0, 1.0])
STATE_SHIFT = np.array([0.0, ROAD.width, 0.0, 0.0])
LINE_CLEARANCE = 1e-3  #: m; the lane one-hot jumps at a lane line, so starts this close to one are skipped


def _mirror_states(states: np.ndarray) -> np.ndarray:
    """Planner states ``(..., 4)`` seen across the road's centre line."""
    return STATE_SHIFT + STATE_FLIP * states


def _state() -> st.SearchStrategy[tuple[float, float, float, float]]:
    """A planner state on the paper's road: any x ahead, any y on the road, a modest heading, any speed the
    vehicle model holds (``check_rollout_inputs``)."""
    return st.tuples(st.floats(0.0, 200.0), st.floats(0.0, ROAD.width), st.floats(-0.3, 0.3),
                     st.floats(vehicle.MIN_SPEED, vehicle.MAX_SPEED))


def _state_clear_of_lines() -> st.SearchStrategy[tuple[float, float, float, float]]:
    """A ``_state()`` whose y is at least ``LINE_CLEARANCE`` from every lane line, drawn as a lane and a place
    across it: filtering ``_state()``'s instead (hypothesis favours y on a line: 0, the road's width, whole
    metres) rejected most batches, and hypothesis 6.100 failed the tests for filtering too much."""
    margin = 1.01 * LINE_CLEARANCE / ROAD.lane_width
    y = st.builds(lambda lane, across: (lane + across) * ROAD.lane_width, st.integers(0, ROAD.n_lanes - 1),
                  st.floats(margin, 1.0 - margin))
    return st.tuples(st.floats(0.0, 200.0), y, st.floats(-0.3, 0.3), st.floats(vehicle.MIN_SPEED, vehicle.MAX_SPEED))


def _states(max_rows: int = 8, clear_of_lines: bool = False) -> st.SearchStrategy[np.ndarray]:
    state = _state_clear_of_lines() if clear_of_lines else _state()
    return st.lists(state, min_size=1, max_size=max_rows).map(np.array)


def _clear_of_lines(states: np.ndarray) -> bool:
    """Every y at least ``LINE_CLEARANCE`` from a lane line (road edges included)."""
    to_line = np.abs(states[:, 1] / ROAD.lane_width - np.round(states[:, 1] / ROAD.lane_width)) * ROAD.lane_width
    return bool(np.all(to_line >= LINE_CLEARANCE))


# -- skill files under corruption ----------------------------------------------------------------------------

def _small_skill_set() -> SkillSet:
    """A random 4-skill highway policy with 8-wide layers: a skill file of a few kilobytes."""
    gen = torch.Generator().manual_seed(0)
    sizes = [EGO_LAYOUT.dim + 4, 8, 8, 2 * vehicle.ACTION_DIM]
    policy = [(torch.randn(out, inp, generator=gen), torch.randn(out, generator=gen))
              for inp, out in zip(sizes[:-1], sizes[1:])]
    offset, scale = EGO_LAYOUT.normaliser()
    meta = skill_meta(policy, env_id=HIGHWAY_ENV, env_kwargs={}, layout=EGO_LAYOUT, obs_offset=offset,
                      obs_scale=scale, features="speed,lane", n_skills=4, prior=None, beta=0.0, steps=0, seed=0,
                      preset="highway_speed_lane", log_std_bounds=(-20.0, 2.0))
    return SkillSet(meta)


#: observations of the policies' comparisons: the highway start and states around it
_OBS = observe_ego(np.column_stack([np.linspace(0, 150, 12), np.linspace(0.5, 18.0, 12), np.linspace(-0.2, 0.2, 12),
                                    np.linspace(5.0, 35.0, 12)]))


def _acts_the_same(loaded: SkillSet, original: SkillSet) -> None:
    """``loaded`` is ``original``: the same metadata and weights, so the same actions, noisy ones included."""
    assert (loaded.env_id, loaded.env_kwargs, loaded.layout, loaded.n_skills, loaded.features, loaded.mirror) == (
        original.env_id, original.env_kwargs, original.layout, original.n_skills, original.features, original.mirror)
    for (w, b), (w0, b0) in zip(loaded.layers, original.layers, strict=True):
        np.testing.assert_array_equal(w, w0)
        np.testing.assert_array_equal(b, b0)
    skills = np.arange(len(_OBS)) % original.n_skills
    np.testing.assert_array_equal(loaded.act(_OBS, skills), original.act(_OBS, skills))
    np.testing.assert_array_equal(loaded.act(_OBS, skills, deterministic=False, rng=1),
                                  original.act(_OBS, skills, deterministic=False, rng=1))


def _load_or_refuse(path: Path, original: SkillSet) -> None:
    """The damaged file at ``path`` loads as ``original`` or is refused with a ``CheckpointError`` naming it;
    any other exception propagates and fails the test."""
    try:
        loaded = load_skills(path)
    except CheckpointError as exc:
        assert str(path) in str(exc)
        return
    _acts_the_same(loaded, original)


@pytest.fixture(scope="module")
def small_file(tmp_path_factory) -> tuple[SkillSet, bytes, Path]:
    """The small skill set, its file's bytes, and a path to write damaged copies to."""
    skills = _small_skill_set()
    folder = tmp_path_factory.mktemp("corrupt")
    save_skills(skills, folder / "skills.pt")
    raw = (folder / "skills.pt").read_bytes()
    assert len(raw) < 20_000
    return skills, raw, folder / "damaged.pt"


def _flips(size: int) -> st.SearchStrategy[list[tuple[int, int]]]:
    """One to four ``(offset, xor mask)`` byte flips in a file of ``size`` bytes."""
    return st.lists(st.tuples(st.integers(0, size - 1), st.integers(1, 255)), min_size=1, max_size=4)


def _flipped(raw: bytes, flips: list[tuple[int, int]]) -> bytes:
    out = bytearray(raw)
    for offset, mask in flips:
        out[offset] ^= mask
    return bytes(out)


@_settings(150)
@given(data=st.data())
def test_a_skill_file_with_flipped_bytes_loads_unchanged_or_is_refused_by_name(small_file, data):
    """Flips anywhere (headers, central directory, pickle, tensor data) never give another exception type nor
    a set that acts differently: the zip CRCs catch damage that ``torch.load`` alone would load as weights."""
    skills, raw, path = small_file
    path.write_bytes(_flipped(raw, data.draw(_flips(len(raw)))))
    _load_or_refuse(path, skills)


#: where each field of a zip central directory entry starts (APPNOTE 4.3.12): version made by, version needed,
#: flags, method, time, date, CRC-32, sizes, name / extra / comment lengths, disk, internal and external
#: attributes, local header offset
_CENTRAL_FIELDS = (4, 6, 8, 10, 12, 14, 16, 20, 24, 28, 30, 32, 34, 36, 38, 42)


def _zip_records(raw: bytes) -> tuple[list[int], int]:
    """The offsets of a zip archive's central directory entries, and where its end records start."""
    with zipfile.ZipFile(io.BytesIO(raw)) as archive:
        start, count = archive.start_dir, len(archive.infolist())
    entries = []
    for _ in range(count):
        assert raw[start : start + 4] == b"PK\x01\x02"
        entries.append(start)
        start += 46 + sum(struct.unpack("<HHH", raw[start + 28 : start + 34]))
    return entries, start


#: a flip ``(entry, field, byte, mask)`` of a central directory entry (counted modulo the archive's entries)
_ENTRY_FLIPS = st.lists(st.tuples(st.integers(0, 63), st.sampled_from(_CENTRAL_FIELDS), st.integers(0, 3),
                                  st.integers(1, 255)), max_size=3)
#: a flip ``(offset, mask)`` of the end records (counted modulo their length)
_END_FLIPS = st.lists(st.tuples(st.integers(0, 127), st.integers(1, 255)), max_size=2)


@_settings(200)
@given(entry_flips=_ENTRY_FLIPS, end_flips=_END_FLIPS)
@example(entry_flips=[(6, 38, 0, 0x10)], end_flips=[])  # the DOS directory bit: torch read the member as empty
@example(entry_flips=[], end_flips=[(60, 1)])  # the zip64 locator's disk number: zipfile.is_zipfile raised
def test_a_skill_file_with_a_damaged_zip_directory_loads_unchanged_or_is_refused_by_name(small_file, entry_flips,
                                                                                         end_flips):
    """Flips in the archive's directory records, where random flips seldom land: a field of a central directory
    entry (attributes, sizes, member offsets) or a byte of the end records (the zip64 end of central
    directory, its locator, the end of central directory). The CRCs do not cover these."""
    skills, raw, path = small_file
    entries, end = _zip_records(raw)
    flips = [(entries[e % len(entries)] + field + byte, mask) for e, field, byte, mask in entry_flips]
    flips += [(end + offset % (len(raw) - end), mask) for offset, mask in end_flips]
    assume(flips)
    path.write_bytes(_flipped(raw, flips))
    _load_or_refuse(path, skills)


@_settings(80)
@given(data=st.data())
def test_a_truncated_skill_file_is_refused_by_name(small_file, data):
    """A file cut off at any length (an interrupted copy) is a ``CheckpointError`` naming it."""
    skills, raw, path = small_file
    path.write_bytes(raw[: data.draw(st.integers(0, len(raw) - 1))])
    with pytest.raises(CheckpointError) as info:
        load_skills(path)
    assert str(path) in str(info.value)


@_settings(50)
@given(junk=st.binary(min_size=1, max_size=64))
def test_a_skill_file_with_junk_appended_loads_unchanged_or_is_refused_by_name(small_file, junk):
    """Bytes after the archive's end (a botched download, a concatenation) load the same set or are refused."""
    skills, raw, path = small_file
    path.write_bytes(raw + junk)
    _load_or_refuse(path, skills)


@pytest.fixture(scope="module")
def shipped_diayn(tmp_path_factory) -> tuple[SkillSet, bytes, Path]:
    """The shipped ``diayn`` set, its file's bytes, and a path to write damaged copies to."""
    path = resolve_skill_file("diayn")
    return load_skills(path), path.read_bytes(), tmp_path_factory.mktemp("corrupt_shipped") / "diayn.pt"


@_settings(30)
@given(data=st.data())
def test_a_shipped_skill_file_with_flipped_bytes_loads_unchanged_or_is_refused(shipped_diayn, data):
    """The same for a real shipped file (400 KB, ten skills of 300-wide layers)."""
    skills, raw, path = shipped_diayn
    path.write_bytes(_flipped(raw, data.draw(_flips(len(raw)))))
    _load_or_refuse(path, skills)


# -- mirror images ---------------------------------------------------------------------------------------------

@_settings(40)
@given(states=_states(16), actions=st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=1).map(np.array))
def test_the_ego_mirror_twice_is_the_identity(states, actions):
    """Mirroring is an involution: every column but y comes back bit for bit (a signed permutation), y to within
    float32 rounding of ``width - (width - y)``, and actions exactly."""
    obs = observe_ego(states)
    twice = EGO_MIRROR(EGO_MIRROR(obs))
    np.testing.assert_array_equal(twice[:, 1:], obs[:, 1:])
    np.testing.assert_allclose(twice[:, 0], obs[:, 0], rtol=0, atol=4e-6)
    actions = actions.astype(np.float32)
    np.testing.assert_array_equal(EGO_MIRROR.actions(EGO_MIRROR.actions(actions)), actions)


@st.composite
def _mirrors_and_normalisers(draw: st.DrawFn) -> tuple[ObsMirror, np.ndarray, np.ndarray]:
    """A random signed-permutation mirror and a normaliser whose scale is shared along each cycle of the
    permutation (what ``ObsMirror.normalised`` requires)."""
    dim = draw(st.integers(1, 8))
    perm = draw(st.permutations(range(dim)))
    sign = draw(st.lists(st.sampled_from([-1.0, 1.0]), min_size=dim, max_size=dim))
    shift = draw(st.lists(st.floats(-20, 20), min_size=dim, max_size=dim))
    action_sign = draw(st.lists(st.sampled_from([-1.0, 1.0]), min_size=2, max_size=2))
    scale, seen = np.empty(dim), set()
    for start in range(dim):  # one scale per cycle
        if start in seen:
            continue
        value, j = draw(st.floats(0.1, 10.0)), start
        while j not in seen:
            seen.add(j)
            scale[j] = value
            j = perm[j]
    offset = np.array(draw(st.lists(st.floats(-10, 10), min_size=dim, max_size=dim)))
    return ObsMirror(tuple(perm), tuple(sign), tuple(shift), tuple(action_sign)), offset, scale


@_settings(60)
@given(case=_mirrors_and_normalisers(), seed=st.integers(0, 2**16))
def test_a_mirror_is_its_definition_and_commutes_with_the_normaliser(case, seed):
    """``mirror(obs) == obs[perm] * sign + shift`` bit for bit (it is computed as a matrix product), and the
    ``normalised`` mirror maps ``(obs - offset) / scale`` to ``(mirror(obs) - offset) / scale`` (what a tied
    actor computes on its network's inputs)."""
    mirror, offset, scale = case
    obs = np.random.default_rng(seed).uniform(-30, 30, (5, len(mirror.perm))).astype(np.float32)
    by_index = obs[:, list(mirror.perm)] * np.float32(mirror.sign) + np.float32(mirror.shift)
    np.testing.assert_array_equal(mirror(obs), by_index)
    normalised = mirror.normalised(offset, scale)
    x = (obs.astype(float) - offset) / scale
    expected = (obs[:, list(mirror.perm)] * np.asarray(mirror.sign) + np.asarray(mirror.shift) - offset) / scale
    np.testing.assert_allclose(x[:, list(normalised.perm)] * normalised.sign + normalised.shift, expected, atol=1e-9)


@pytest.fixture(scope="module")
def shipped_primitives() -> dict[str, SkillPrimitives]:
    """The shipped plain set with its mirror images added, and the shipped tied set (mirrors trained in)."""
    return {"diayn+mirror": SkillPrimitives(load_skills(resolve_skill_file("diayn")), mirrored=True),
            "tied": SkillPrimitives(load_skills(resolve_skill_file("diayn_prior_tied")))}


@_settings(60)
@given(name=st.sampled_from(["diayn+mirror", "tied"]), states=_states(clear_of_lines=True), data=st.data())
def test_a_mirrored_primitive_drives_the_mirror_image_of_its_skill(shipped_primitives, name, states, data):
    """Primitive ``m + k`` from a state drives the mirror image of primitive ``k``'s path from the mirrored
    state, wherever on the road it starts (a lane change to the left becomes one to the right)."""
    assume(_clear_of_lines(states))
    prims = shipped_primitives[name]
    m = prims.n_primitives // 2
    skills = np.array(data.draw(st.lists(st.integers(0, m - 1), min_size=len(states), max_size=len(states))))
    mirrored = prims.rollout(states, skills + m)
    expected = _mirror_states(prims.rollout(_mirror_states(states), skills))
    # The mirror acts on the float32 observation (y -> width - y rounds there): 1e-5 m.
    np.testing.assert_allclose(mirrored, expected, rtol=0, atol=1e-5)


# -- skill primitives -----------------------------------------------------------------------------------------

#: m: how far a row's path may move with its batch (the BLAS's last float32 bits, carried on by the closed
#: loop: up to 3.7e-5 m seen over 14000 random batches a set, ``SkillPrimitives``); mixing rows up moves it by metres
BATCH_BITS = 1e-4


@_settings(60)
@given(name=st.sampled_from(["diayn+mirror", "tied"]), states=_states(), data=st.data())
def test_primitive_rollouts_are_their_actions_stepped_and_rows_are_independent(shipped_primitives, name, states,
                                                                               data):
    """A rollout is ``actions`` then ``vehicle.step`` period after period (bit for bit, the same batch), the same
    every call, and a row's path does not depend on the other rows: shuffled, or alone, it is the same path to
    within the last-bit BLAS caveat of ``SkillPrimitives``."""
    prims = shipped_primitives[name]
    indices = np.array(data.draw(st.lists(st.integers(0, prims.n_primitives - 1), min_size=len(states),
                                          max_size=len(states))))
    paths = prims.rollout(states, indices)
    stepped = [states]
    for _ in range(prims.n_steps):
        stepped.append(vehicle.step(stepped[-1], prims.actions(stepped[-1], indices)))
    np.testing.assert_array_equal(paths, np.stack(stepped, axis=1))
    np.testing.assert_array_equal(prims.rollout(states, indices), paths)
    order = np.array(data.draw(st.permutations(range(len(states)))))
    np.testing.assert_allclose(prims.rollout(states[order], indices[order]), paths[order], rtol=0, atol=BATCH_BITS)
    row = data.draw(st.integers(0, len(states) - 1))
    np.testing.assert_allclose(prims.rollout(states[row : row + 1], indices[row : row + 1])[0], paths[row],
                               rtol=0, atol=BATCH_BITS)


# -- priors ---------------------------------------------------------------------------------------------------

LANE_KEEPING = LaneKeepingPrior(EGO_LAYOUT)


@_settings(40)
@given(states=_states(16, clear_of_lines=True), data=st.data())
def test_the_lane_keeping_prior_is_symmetric_about_the_centre_line(states, data):
    """The prior at the mirrored state is the mirrored Gaussian: steering mean negated, the same widths, so
    ``log_prob`` of the mirrored action is the same. The tied sets' mirror skills rely on it (``skills.mirror``)."""
    assume(_clear_of_lines(states))
    actions = np.array(data.draw(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=len(states),
                                          max_size=len(states))))
    obs, mirrored_obs = observe_ego(states), observe_ego(_mirror_states(states))
    mean, std = LANE_KEEPING.mean_std(obs.astype(float))
    mirrored_mean, mirrored_std = LANE_KEEPING.mean_std(mirrored_obs.astype(float))
    np.testing.assert_allclose(mirrored_mean, mean * EGO_MIRROR.action_sign, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(mirrored_std, std)
    np.testing.assert_allclose(LANE_KEEPING.log_prob(mirrored_obs, actions * EGO_MIRROR.action_sign),
                               LANE_KEEPING.log_prob(obs, actions), rtol=1e-6, atol=1e-3)


_GRID_LAYOUT = GridworldCore(1).layout
_CORNER_OR_INSIDE = st.one_of(st.sampled_from([-1.0, 1.0]), st.floats(-1.0, 1.0))


@st.composite
def _prior_cases(draw: st.DrawFn) -> tuple[object, np.ndarray, np.ndarray]:
    """A shipped prior, observations anywhere its environment can put them (off the highway too, where episodes
    end), and actions in the action box, its corners included."""
    n = draw(st.integers(1, 8))
    kind = draw(st.sampled_from(["diagonal", "row", "lane_keeping"]))
    if kind == "lane_keeping":
        rows = st.tuples(st.floats(0, 250), st.floats(-3.0, ROAD.width + 3.0), st.floats(-math.pi, math.pi),
                         st.floats(vehicle.MIN_SPEED, vehicle.MAX_SPEED))
        obs = observe_ego(np.array(draw(st.lists(rows, min_size=n, max_size=n))))
        prior = LANE_KEEPING
    else:
        obs = np.array(draw(st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10)), min_size=n, max_size=n)))
        prior = (DiagonalPrior if kind == "diagonal" else RowPrior)(_GRID_LAYOUT)
    actions = np.array(draw(st.lists(st.tuples(_CORNER_OR_INSIDE, _CORNER_OR_INSIDE), min_size=n, max_size=n)))
    return prior, obs, actions


@_settings(60)
@given(case=_prior_cases(), seed=st.integers(0, 2**32 - 1))
def test_prior_log_probs_are_finite_and_samples_reproducible_in_the_box(case, seed):
    """Every action the policy can take has a finite log-probability under each prior (else the pseudo-reward is
    NaN), and a sample is in the action box and a function of its seed."""
    prior, obs, actions = case
    log_prob = prior.log_prob(obs, actions)
    assert log_prob.shape == (len(obs),) and np.all(np.isfinite(log_prob))
    sample = prior.sample(obs, seed)
    assert np.all(np.abs(sample) <= 1.0)
    np.testing.assert_array_equal(sample, prior.sample(obs, np.random.default_rng(seed)))


# -- the squashed Gaussian of SAC -------------------------------------------------------------------------------

def _constant_actor(mean: list[float], log_std: list[float]) -> Actor:
    """An actor whose output layer ignores its input: pre-squash mean ``mean``, log std ``log_std`` (clamped)."""
    actor = Actor(3, 2, (4,), (-20.0, 2.0))
    with torch.no_grad():
        actor.net[-1].weight.zero_()
        actor.net[-1].bias.copy_(torch.tensor([*mean, *log_std]))
    return actor


@_settings(80)
@given(mean=st.lists(st.floats(-12, 12), min_size=2, max_size=2),
       log_std=st.lists(st.floats(-25, 4), min_size=2, max_size=2), seed=st.integers(0, 2**31))
def test_squashed_log_prob_is_the_change_of_variables_formula(mean, log_std, seed):
    """``Actor.sample``'s log-probability is ``log N(u; mean, std) - sum log(1 - tanh(u)^2)``, computed here in
    float64 as ``-2 log cosh u``, for any pre-squash sample (saturated ones, where ``atanh`` of the action fails,
    included), with the log std clamped to its bounds; the action ``tanh(u)`` is in the box, and the
    deterministic action is ``tanh(mean)``."""
    actor = _constant_actor(mean, log_std)
    x = torch.randn(16, 3, generator=torch.Generator().manual_seed(seed))
    with torch.no_grad():
        action, log_prob = actor.sample(x, torch.Generator().manual_seed(seed + 1))
        deterministic = actor.act(x, deterministic=True)
    eps = torch.randn((16, 2), generator=torch.Generator().manual_seed(seed + 1)).double().numpy()
    clamped = np.clip(np.float32(log_std), -20.0, 2.0).astype(float)
    u = np.float32(mean) + np.exp(clamped) * eps
    expected = (-0.5 * eps**2 - clamped - 0.5 * math.log(2 * math.pi) + 2.0 * np.log(np.cosh(u))).sum(-1)
    np.testing.assert_allclose(log_prob.double().numpy(), expected, rtol=1e-5, atol=1e-3)
    np.testing.assert_allclose(action.double().numpy(), np.tanh(u), rtol=0, atol=1e-6)
    assert torch.all(action.abs() <= 1.0)
    # torch's float32 tanh and numpy's can differ in the last bit
    np.testing.assert_allclose(deterministic.numpy(), np.tanh(np.float32(mean))[None].repeat(16, 0), rtol=2e-7, atol=0)


# -- the replay buffer ----------------------------------------------------------------------------------------

def _add_rows(buf: ReplayBuffer, first: int, n: int) -> None:
    """Add rows ``first .. first + n - 1``: column ``a`` is the row number, ``b`` is ``(-row, 2 row)``."""
    rows = torch.arange(first, first + n, dtype=torch.float32)[:, None]
    buf.add(a=rows, b=torch.cat([-rows, 2 * rows], 1))


@_settings(60)
@given(capacity=st.integers(1, 12), batches=st.lists(st.integers(1, 20), max_size=8), more=st.integers(1, 20))
def test_the_replay_buffer_holds_the_last_capacity_rows_in_order(capacity, batches, more):
    """Against a list model: after any sequence of ``add`` batches (ones larger than the buffer included) the
    buffer holds the last ``capacity`` rows added, oldest first, and a copy loaded from its ``state_dict``
    goes on exactly as it does."""
    buf, model = ReplayBuffer(capacity, {"a": 1, "b": 2}), []
    for n in batches:
        _add_rows(buf, len(model), n)
        model.extend(range(len(model), len(model) + n))
    kept = model[-capacity:]
    state = buf.state_dict()
    assert buf.size == len(kept) and state["data"][:, 0].tolist() == kept
    assert state["data"][:, 1:].tolist() == [[-r, 2 * r] for r in kept]
    copy = ReplayBuffer(capacity, {"a": 1, "b": 2})
    copy.load_state_dict(state)
    for b in (buf, copy):
        _add_rows(b, len(model), more)
    assert copy.state_dict()["data"].tolist() == buf.state_dict()["data"].tolist()
    assert buf.state_dict()["data"][:, 0].tolist() == (model + list(range(len(model), len(model) + more)))[-capacity:]


# -- environments -----------------------------------------------------------------------------------------------

@_settings(16)
@given(env_id=st.sampled_from(sorted(ENV_IDS)), seed=st.integers(0, 2**20),
       actions=st.lists(st.tuples(_CORNER_OR_INSIDE, _CORNER_OR_INSIDE), min_size=2, max_size=60))
def test_environments_stay_finite_and_in_their_spaces_under_any_actions(env_id, seed, actions):
    """Actions anywhere in the box, its corners included, never give NaN observations or rewards; observations
    are in the observation space, speeds in the vehicle's range, and row ``i`` of a vector env seeded ``s`` is
    the single env seeded ``s + i`` through its autoresets."""
    kwargs = {} if "Gridworld" in env_id else {"start_lane": "random"}
    envs, singles = gym.make_vec(env_id, num_envs=2, **kwargs), [gym.make(env_id, **kwargs) for _ in range(2)]
    obs, _ = envs.reset(seed=seed)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=seed + i)[0])
    for t in range(0, len(actions) - 1, 2):
        step_actions = np.array(actions[t : t + 2], dtype=np.float32)
        obs, reward, terminated, truncated, infos = envs.step(step_actions)
        assert envs.observation_space.contains(obs) and np.array_equal(reward, np.zeros(2))
        states = infos.get("final_info", infos)["state"]
        assert np.all(np.isfinite(states))
        if "Gridworld" not in env_id:
            assert np.all((states[:, 3] >= vehicle.MIN_SPEED) & (states[:, 3] <= vehicle.MAX_SPEED))
        for i, env in enumerate(singles):
            single_obs, single_reward, single_term, single_trunc, _ = env.step(step_actions[i])
            assert (terminated[i], truncated[i], single_reward) == (single_term, single_trunc, 0.0)
            if single_term or single_trunc:
                np.testing.assert_allclose(infos["final_obs"][i], single_obs, rtol=1e-6, atol=1e-6)
                single_obs, _ = env.reset()
            np.testing.assert_allclose(obs[i], single_obs, rtol=1e-6, atol=1e-6)


# -- feature selection ----------------------------------------------------------------------------------------

@_settings(60)
@given(names=st.lists(st.sampled_from(TRAFFIC_LAYOUT.names), min_size=1, max_size=16))
def test_selecting_features_gives_their_columns_in_layout_order(names):
    """``select`` of any names, in any order and repeated, is the union of their columns in increasing order:
    a subspace is a set of features (``"lane,speed"`` selects what ``"speed,lane"`` does)."""
    columns = TRAFFIC_LAYOUT.select(", ".join(names))
    wanted = sorted({c for n in names for c in range(TRAFFIC_LAYOUT.dim)[TRAFFIC_LAYOUT.columns(n)]})
    assert columns.tolist() == wanted
    np.testing.assert_array_equal(TRAFFIC_LAYOUT.select(list(reversed(names))), columns)
