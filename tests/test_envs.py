"""The Gymnasium environments: registration, check_env, episodes, vector == single, bad input."""

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
import shapely
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

from planner.road import ROAD, Road
from planner.traffic import TrafficConfig
from skills.checkpoint import load_skills
from skills.envs import ENV_IDS, BatchVectorEnv, SingleEnv, check_env_kwargs
from skills.highway import NEIGHBOUR_SLOTS, SENSING_RANGE, observe_ego, observe_neighbours
from skills.presets import get_preset
from skills.shipped import resolve_skill_file

IDS = sorted(ENV_IDS)
OBS_DIM = {"skillplan/Gridworld-v0": 2, "skillplan/Highway-v0": 11, "skillplan/HighwayTraffic-v0": 35}


@pytest.mark.parametrize("env_id", IDS)
def test_make_and_make_vec_build_our_envs(env_id):
    env = gym.make(env_id)
    assert isinstance(env.unwrapped, SingleEnv)
    assert env.observation_space.shape == (OBS_DIM[env_id],) and env.action_space.shape == (2,)
    obs, info = env.reset(seed=0)
    assert obs.shape == (OBS_DIM[env_id],) and obs.dtype == np.float32 and "state" in info
    envs = gym.make_vec(env_id, num_envs=3)
    assert isinstance(envs, BatchVectorEnv)
    assert envs.observation_space.shape == (3, OBS_DIM[env_id]) and envs.action_space.shape == (3, 2)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, OBS_DIM[env_id])


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes(env_id):
    check_env(gym.make(env_id).unwrapped, skip_render_check=True)


def test_highway_start_observation():
    obs, info = gym.make("skillplan/Highway-v0").reset(seed=0)
    np.testing.assert_allclose(obs, [9.25, 0.0, 21.0, 0.0, 0.85, 0.85, 0, 0, 1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(info["state"], [0.0, 9.25, 0.0, 21.0])
    assert info["lane"] == 2
    lanes = {int(gym.make("skillplan/Highway-v0", start_lane="random").reset(seed=s)[1]["lane"]) for s in range(40)}
    assert lanes == set(range(5))
    assert gym.make("skillplan/Highway-v0", start_lane=0).reset(seed=0)[1]["lane"] == 0


def test_ego_observation_is_the_roads_lane_geometry_at_any_shape():
    rng = np.random.default_rng(0)
    states = np.stack([rng.uniform(0, 100, (3, 50)), rng.uniform(-1, 19.5, (3, 50)), rng.normal(0, 0.5, (3, 50)),
                       rng.uniform(0, 40, (3, 50))], axis=-1)
    obs = observe_ego(states)
    y, heading = states[..., 1], states[..., 2]
    lane = ROAD.lane_index(y)
    assert obs.shape == (3, 50, 11) and obs.dtype == np.float32
    np.testing.assert_array_equal(obs[..., :3], states[..., 1:].astype(np.float32))
    np.testing.assert_array_equal(obs[..., 3], ROAD.lane_offset(y).astype(np.float32))
    left, right = ROAD.line_distances(y, heading)
    np.testing.assert_array_equal(obs[..., 4:6], np.stack([left, right], -1).astype(np.float32))
    np.testing.assert_array_equal(obs[..., 6:], np.eye(5, dtype=np.float32)[lane])
    with pytest.raises(ValueError, match="lane columns"):
        observe_ego(states, Road(n_lanes=4))
    with pytest.raises(ValueError, match=r"must have shape \(..., 4\), got \(3, 50, 5\)"):  # not read past its end
        observe_ego(np.zeros((3, 50, 5)))


def run_episode(env, action):
    env.reset(seed=0)
    for t in range(1, 200):
        _, _, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32))
        if terminated or truncated:
            return t, terminated, info


def test_episode_ends():
    # Straight at 21 m/s: x passes 200 m on step 48 (terminated).
    t, terminated, info = run_episode(gym.make("skillplan/Highway-v0"), [0.0, 0.0])
    assert (t, terminated) == (48, True) and info["state"][0] > 200.0
    # Braking: 160 m after 10 s, truncated at step 50.
    t, terminated, info = run_episode(gym.make("skillplan/Highway-v0"), [-1.0, 0.0])
    assert (t, terminated) == (50, False) and info["state"][0] == pytest.approx(160.0)
    # Full left steering leaves the road (terminated).
    t, terminated, info = run_episode(gym.make("skillplan/Highway-v0"), [0.0, 1.0])
    assert terminated and info["off_road"] and t < 48
    # The gridworld truncates after 40 steps, pinned in the corner.
    t, terminated, info = run_episode(gym.make("skillplan/Gridworld-v0"), [1.0, 1.0])
    assert (t, terminated) == (40, False)
    np.testing.assert_array_equal(info["state"], [10.0, 10.0])


@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        ("skillplan/Gridworld-v0", {}),
        ("skillplan/Highway-v0", {"start_lane": "random"}),
        ("skillplan/HighwayTraffic-v0", {"start_lane": "random"}),
    ],
)
def test_vector_env_i_matches_single_env_seeded_s_plus_i(env_id, kwargs):
    n, seed, n_steps = 4, 11, 130  # long enough for several autoresets per environment
    envs = gym.make_vec(env_id, num_envs=n, **kwargs)
    singles = [gym.make(env_id, **kwargs) for _ in range(n)]
    obs, _ = envs.reset(seed=seed)
    for i, env in enumerate(singles):
        np.testing.assert_allclose(obs[i], env.reset(seed=seed + i)[0], rtol=1e-6, atol=1e-6)
    rng = np.random.default_rng(0)
    scale = np.array([1.0, 0.3]) if "Highway" in env_id else 1.0  # highway: some episodes reach x = 200
    ends = 0
    for _ in range(n_steps):
        actions = (rng.uniform(-1, 1, (n, 2)) * scale).astype(np.float32)
        obs, _, terminated, truncated, infos = envs.step(actions)
        for i, env in enumerate(singles):
            single_obs, _, single_term, single_trunc, single_info = env.step(actions[i])
            assert (terminated[i], truncated[i]) == (single_term, single_trunc)
            if single_term or single_trunc:  # vector autoresets in the same step
                ends += 1
                assert infos["_final_obs"][i] and infos["_final_info"][i]
                np.testing.assert_allclose(infos["final_obs"][i], single_obs, rtol=1e-6, atol=1e-6)
                assert_info_row(infos["final_info"], i, single_info)
                single_obs, single_info = env.reset()
            elif "final_obs" in infos:  # another row ended: this one's final row is its current one
                assert not (infos["_final_obs"][i] or infos["_final_info"][i])
                np.testing.assert_array_equal(infos["final_obs"][i], obs[i])
                assert_info_row(infos["final_info"], i, single_info)
            np.testing.assert_allclose(obs[i], single_obs, rtol=1e-6, atol=1e-6)
            assert_info_row(infos, i, single_info)  # like obs: the new episode's where one started
    assert ends >= 2 * n


def assert_info_row(infos, i, single_info):
    for key, value in single_info.items():
        np.testing.assert_allclose(infos[key][i], value, rtol=1e-12, atol=1e-12, err_msg=key)


def test_vector_autoreset_puts_the_final_step_in_final_info():
    """The user report: 48 straight steps end both episodes; info is the new episode's, like obs."""
    envs = gym.make_vec("skillplan/Highway-v0", num_envs=2)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    start_obs, start_info = envs.reset(seed=0)
    for _ in range(47):
        _, _, terminated, truncated, info = envs.step(np.zeros((2, 2)))
        assert not (terminated | truncated).any() and "final_info" not in info and "final_obs" not in info
    obs, _, terminated, _, info = envs.step(np.zeros((2, 2)))
    assert terminated.all() and info["_final_obs"].all() and info["_final_info"].all()
    np.testing.assert_array_equal(obs, start_obs)
    np.testing.assert_array_equal(info["state"], start_info["state"])
    np.testing.assert_allclose(info["final_info"]["state"][:, 0], 201.6)
    assert info["final_obs"][:, 0] == pytest.approx(9.25)  # y of the final step: still the middle lane


def brute_force_neighbours(ego, others, valid):
    out = []
    for k, (_, delta, front) in enumerate(NEIGHBOUR_SLOTS):
        best = None
        for j in np.flatnonzero(valid):
            dx = others[j, 0] - ego[0]
            in_lane = ROAD.lane_index(others[j, 1]) == ROAD.lane_index(ego[1]) + delta
            ahead = 0 <= dx <= SENSING_RANGE if front else -SENSING_RANGE <= dx < 0
            if in_lane and ahead and (best is None or abs(dx) < abs(others[best, 0] - ego[0])):
                best = j
        if best is None:
            out += [SENSING_RANGE if front else -SENSING_RANGE, delta * ROAD.lane_width, 0.0, 0.0]
        else:
            other = others[best]
            out += [other[0] - ego[0], other[1] - ego[1], other[2], other[3] - ego[3]]
    return np.array(out)


def test_neighbour_observation_matches_a_brute_force_search():
    envs = gym.make_vec("skillplan/HighwayTraffic-v0", num_envs=16, start_lane="random")
    envs.reset(seed=3)
    core, rng = envs.core, np.random.default_rng(3)
    found = 0
    for _ in range(5):
        ego = core.states.copy()
        ego[:, 0] += rng.uniform(-60, 60, len(ego))
        ego[:, 1] = rng.uniform(-1, 19.5, len(ego))  # off the road too: edge lanes see placeholders
        ego[:, 3] = rng.uniform(15, 27, len(ego))
        others, valid = core.traffic_now()
        got = observe_neighbours(ego, others, valid)
        for e in range(len(ego)):
            truth = brute_force_neighbours(ego[e], others[e], valid[e])
            np.testing.assert_allclose(got[e], truth, rtol=1e-5, atol=1e-4)
            found += np.sum(np.abs(truth[0::4]) < SENSING_RANGE)
        envs.step(rng.uniform(-1, 1, (16, 2)))
    assert found > 100  # most slots were filled by a real vehicle


def test_dense_traffic_fits_the_environment():
    # Every slot of every lane occupied: 5 lanes x 20 slots, more than the default config's 80.
    dense = TrafficConfig(slot_spacing=20.0, p_occupied=1.0)
    envs = gym.make_vec("skillplan/HighwayTraffic-v0", num_envs=4, start_lane="random", traffic_config=dense)
    envs.reset(seed=0)
    assert envs.core.traffic_count.max() > 80
    assert envs.core.traffic0.shape[1] == dense.max_vehicles() == 100
    obs, *_ = envs.step(np.zeros((4, 2)))
    assert np.isfinite(obs).all()


def test_collision_flag_matches_shapely():
    envs = gym.make_vec("skillplan/HighwayTraffic-v0", num_envs=64, start_lane="random")
    envs.reset(seed=5)
    core, rng = envs.core, np.random.default_rng(5)
    hits = 0
    for _ in range(5):
        traffic, valid = core.traffic_now()
        # Put each ego next to one of its own traffic vehicles, jittered: about half collide.
        pick = np.array([rng.choice(np.flatnonzero(v)) for v in valid])
        start = traffic[np.arange(64), pick] + np.column_stack(
            [rng.uniform(-7, 7, 64), rng.uniform(-3, 3, 64), rng.normal(0, 0.3, 64), np.zeros(64)]
        )
        # At traffic speed with zero action the ego keeps (nearly, when turned) its place in traffic.
        core.states = start
        terminated, _ = core.step(np.zeros((64, 2)))
        truth = []
        now, valid = core.traffic_now()
        for e in range(64):
            others = now[e][valid[e]]
            ego = shapely.box(-2.2, -1.1, 2.2, 1.1)
            ego = shapely.affinity.translate(shapely.affinity.rotate(ego, core.states[e, 2], use_radians=True), *core.states[e, :2])
            boxes = [shapely.box(o[0] - 2.2, o[1] - 1.1, o[0] + 2.2, o[1] + 1.1) for o in others]
            truth.append(any(ego.intersects(b) for b in boxes))
        np.testing.assert_array_equal(core.collided, truth)
        assert np.all(terminated[core.collided])
        hits += sum(truth)
        core.reset(np.ones(64, dtype=bool), envs._rngs)
    assert 0.2 * 320 < hits < 0.8 * 320


@pytest.mark.parametrize("env_id", IDS)
def test_bad_actions_raise_value_error_naming_them(env_id):
    env, envs = gym.make(env_id), gym.make_vec(env_id, num_envs=3)
    env.reset(seed=0)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(2,\), got \(3,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match=r"action must have shape \(3, 2\), got \(2, 2\)"):
        envs.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"action must have shape \(3, 2\), got \(2,\)"):
        envs.step(np.zeros(2))
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(ValueError, match="action contains NaN or infinite values"):
            env.step(np.array([0.0, bad]))
        with pytest.raises(ValueError, match="action contains NaN or infinite values"):
            envs.step(np.array([[0.0, 0.0], [bad, 0.0], [0.0, 0.0]]))
    # Complex actions lost their imaginary part with only a warning; words failed in numpy, naming nothing.
    with pytest.raises(ValueError, match="action must be an array of real numbers, got dtype complex128"):
        env.step(np.array([0.5j, 0.0]))
    with pytest.raises(ValueError, match="action must be an array of real numbers"):
        envs.step([["left", "up"]] * 3)


def test_bad_settings_raise_value_error_naming_them():
    with pytest.raises(ValueError, match="start_lane"):
        gym.make("skillplan/Highway-v0", start_lane="top")
    with pytest.raises(ValueError, match="start_lane"):
        gym.make_vec("skillplan/HighwayTraffic-v0", num_envs=2, start_lane=7)
    with pytest.raises(ValueError, match="max_steps"):
        gym.make("skillplan/Gridworld-v0", max_steps=0)
    # 10**9 steps: a skill file holding it loaded, then skill-plot's rollouts ran for ever; 1e308: NaN training
    for env_id in ("skillplan/Gridworld-v0", "skillplan/Highway-v0"):
        with pytest.raises(ValueError, match=r"max_steps must be an integer in \[1, 10000\], got 1000000000"):
            gym.make(env_id, max_steps=10**9)
    with pytest.raises(ValueError, match=r"half_size must be in \(0, 1e\+06\], got 1e\+308"):
        gym.make("skillplan/Gridworld-v0", half_size=1e308)
    # A misspelt or foreign setting is named with the settings there are, not as the dataclass's TypeError.
    with pytest.raises(ValueError, match=r"unknown environment setting 'start_lanes' for 'skillplan/Highway-v0' "
                                         r"\(the settings of HighwayConfig are start_lane, start_speed"):
        gym.make("skillplan/Highway-v0", start_lanes="random")
    with pytest.raises(ValueError, match=r"unknown environment setting 'start_lane' for 'skillplan/Gridworld-v0' "
                                         r"\(the settings of GridworldConfig are half_size, max_steps\)"):
        gym.make_vec("skillplan/Gridworld-v0", num_envs=2, start_lane=2)
    with pytest.raises(ValueError, match="seeds for 3 environments"):
        gym.make_vec("skillplan/Gridworld-v0", num_envs=3).reset(seed=[1, 2])


def test_vector_reset_takes_numpy_integer_seeds_and_refuses_others():
    envs = gym.make_vec("skillplan/Highway-v0", num_envs=2, start_lane="random")
    np.testing.assert_array_equal(envs.reset(seed=np.int64(3))[0], envs.reset(seed=3)[0])
    np.testing.assert_array_equal(envs.reset(seed=np.array([3, 4]))[0], envs.reset(seed=[3, 4])[0])
    np.testing.assert_array_equal(envs.reset(seed=range(3, 5))[0], envs.reset(seed=[3, 4])[0])
    for bad in (True, 2.0, "3", [1, 2.5]):
        with pytest.raises(ValueError, match="seed must be an integer or one integer per environment"):
            envs.reset(seed=bad)
    env = gym.make("skillplan/Highway-v0", start_lane="random")
    np.testing.assert_array_equal(env.reset(seed=np.int64(3))[0], env.reset(seed=3)[0])
    with pytest.raises(ValueError, match="seed must be an integer, got 2.0"):
        env.reset(seed=2.0)


def test_preset_make_env_refuses_zero_environments():
    assert get_preset("gridworld").make_env().num_envs == 10
    with pytest.raises(ValueError, match="num_envs must be an integer >= 1, got 0"):
        get_preset("gridworld").make_env(0)


@pytest.mark.parametrize("env_id, value", [("skillplan/Highway-v0", True), ("skillplan/HighwayTraffic-v0", False),
                                            ("skillplan/Highway-v0", False)])
def test_traffic_is_fixed_by_the_env_id_not_a_setting(env_id, value):
    hint = (r"'traffic' is fixed by the environment id.*use skillplan/Highway-v0 \(traffic=False\) or "
            r"skillplan/HighwayTraffic-v0 \(traffic=True\) instead")
    with pytest.raises(ValueError, match=hint):
        gym.make(env_id, traffic=value)
    with pytest.raises(ValueError, match=hint):
        gym.make_vec(env_id, num_envs=2, traffic=value)
    with pytest.raises(ValueError, match=hint):
        check_env_kwargs(env_id, {"start_lane": 0, "traffic": value})
    with pytest.raises(ValueError, match=r"the settings of HighwayConfig are start_lane, start_speed") as error:
        check_env_kwargs(env_id, {"lanes": 3})
    assert "traffic," not in str(error.value)


def test_traffic_config_without_traffic_is_refused_not_ignored():
    dense = TrafficConfig(p_occupied=1.0)
    assert gym.make("skillplan/HighwayTraffic-v0", traffic_config=dense).unwrapped.core.config.traffic_config == dense
    for make in (lambda **kw: gym.make("skillplan/Highway-v0", **kw),
                 lambda **kw: gym.make_vec("skillplan/Highway-v0", num_envs=2, **kw)):
        with pytest.raises(ValueError, match=r"traffic_config has no effect in 'skillplan/Highway-v0', which has no "
                                             r"traffic: use skillplan/HighwayTraffic-v0"):
            make(traffic_config=dense)
    preset = get_preset("highway_speed_lane")  # a traffic-free preset: refused when built, not when training starts
    with pytest.raises(ValueError, match="traffic_config has no effect in 'skillplan/Highway-v0'"):
        replace(preset, env_kwargs={**preset.env_kwargs, "traffic_config": {"p_occupied": 1.0}})


@pytest.mark.parametrize("num_envs", [0, -1, 2.0, True, "2"])
def test_make_vec_refuses_a_bad_number_of_envs(num_envs):
    with pytest.raises(ValueError, match=f"num_envs must be an integer >= 1, got {num_envs!r}"):
        gym.make_vec("skillplan/HighwayTraffic-v0", num_envs=num_envs)


@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_names_num_envs_it_cannot_allocate(env_id):
    # were a MemoryError naming only an array shape, and numpy's unnamed ValueError; each keeps its type
    for num_envs, error in ((10**17, MemoryError), (10**20, ValueError)):
        with pytest.raises(error, match=f"num_envs={num_envs}: {env_id} cannot allocate that many"):
            gym.make_vec(env_id, num_envs=num_envs)


def test_skill_rollouts_name_a_number_of_envs_they_cannot_allocate():
    diayn = load_skills(resolve_skill_file("diayn"))  # its rollouts run in one vector env of n_skills x n_per_skill
    with pytest.raises(ValueError, match="cannot allocate that many environments"):
        diayn.rollout(10**20)


@pytest.mark.parametrize("env_id", IDS)
def test_reset_refuses_options(env_id):
    env, envs = gym.make(env_id).unwrapped, gym.make_vec(env_id, num_envs=2)
    for options in (None, {}):  # no options at all is fine
        env.reset(seed=0, options=options)
        envs.reset(seed=0, options=options)
    for reset in (env.reset, envs.reset):
        with pytest.raises(ValueError, match=r"unsupported reset options 'start_lane', 'speed': .* take none"):
            reset(seed=0, options={"start_lane": 0, "speed": 3.0})


def test_nan_states_raise_value_error_when_observed():
    states = np.array([[0.0, 9.25, 0.0, 21.0], [0.0, np.nan, 0.0, 21.0]])
    with pytest.raises(ValueError, match="vehicle states to observe contains NaN"):
        observe_ego(states)


@pytest.mark.parametrize("env_id", IDS)
def test_render_mode_none_is_accepted_and_others_refused(env_id):
    # Generic Gymnasium code passes render_mode explicitly, usually None.
    assert gym.make(env_id, render_mode=None).render_mode is None
    assert gym.make_vec(env_id, num_envs=2, render_mode=None).num_envs == 2
    with pytest.raises(ValueError, match="do not render"):
        gym.make(env_id, render_mode="rgb_array")


@pytest.mark.parametrize("env_id", IDS)
def test_render_says_what_to_use_instead(env_id):
    """As Gymnasium environments made with render_mode=None do: a warning, and no frame."""
    env, envs = gym.make(env_id), gym.make_vec(env_id, num_envs=2)
    env.reset(seed=0)
    for target in (env, envs):
        assert target.render_mode is None
        with pytest.warns(UserWarning, match="do not render.*skill-plot or planner.plot"):
            assert target.render() is None


@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_refuses_a_step_before_reset(env_id):
    envs = gym.make_vec(env_id, num_envs=2)
    with pytest.raises(gym.error.ResetNeeded, match=r"Cannot call step\(\) before calling reset\(\)"):
        envs.step(np.zeros((2, 2)))
    envs.reset(seed=0)
    assert envs.step(np.zeros((2, 2)))[0].shape == (2, OBS_DIM[env_id])
    restored = gym.make_vec(env_id, num_envs=2)
    restored.set_state(envs.get_state())  # where a resumed training run's episodes were: no reset needed
    np.testing.assert_array_equal(restored.step(np.zeros((2, 2)))[0], envs.step(np.zeros((2, 2)))[0])


def test_gridworld_clips_actions_to_the_unit_box():
    """An action outside [-1, 1]^2 moves the point by at most 1 per axis."""
    env = gym.make("skillplan/Gridworld-v0")
    env.reset(seed=0)
    *_, info = env.step(np.array([5.0, -3.0], dtype=np.float32))
    np.testing.assert_array_equal(info["state"], [1.0, -1.0])


def test_an_episode_ending_on_its_last_step_is_terminated_not_truncated():
    """At 20.2 m/s x passes 200 m on step 50, the last step: terminated, not truncated."""
    env = gym.make("skillplan/Highway-v0", start_speed=20.2)
    env.reset(seed=0)
    for t in range(1, 51):
        _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        if t < 50:
            assert not (terminated or truncated)
    assert info["state"][0] > 200.0 and terminated and not truncated


def test_collision_flag_is_cleared_when_an_episode_restarts():
    """After a collision the autoreset row's info is the new episode's (no collision);
    the collision is reported in final_info."""
    envs = gym.make_vec("skillplan/HighwayTraffic-v0", num_envs=2, start_lane="random")
    envs.reset(seed=0)
    traffic, valid = envs.core.traffic_now()
    envs.core.states[0] = traffic[0, np.flatnonzero(valid[0])[0]]  # ego on top of a traffic vehicle
    _, _, terminated, _, info = envs.step(np.zeros((2, 2)))
    assert terminated[0] and info["final_info"]["collision"][0]
    assert not info["collision"][0]
    single = gym.make("skillplan/HighwayTraffic-v0").unwrapped
    single.reset(seed=0)
    traffic, valid = single.core.traffic_now()
    single.core.states[0] = traffic[0, np.flatnonzero(valid[0])[0]]
    assert single.step(np.zeros(2))[4]["collision"]
    assert not single.reset(seed=1)[1]["collision"]


def test_left_and_right_neighbour_slots_follow_the_lane_numbering():
    """y grows to the left, so the lane to the left is lane index + 1 (REFERENCE 1, 2, 4)."""
    ego = np.array([[0.0, ROAD.lane_center(2), 0.0, 21.0]])
    others = np.array([[[10.0, ROAD.lane_center(3), 0.0, 21.0],     # left lane, ahead
                        [20.0, ROAD.lane_center(1), 0.0, 23.0],     # right lane, ahead
                        [-15.0, ROAD.lane_center(3), 0.0, 20.0]]])  # left lane, behind
    obs = observe_neighbours(ego, others, np.ones((1, 3), dtype=bool)).reshape(6, 4)
    front, rear, left_front, left_rear, right_front, right_rear = obs
    np.testing.assert_allclose(left_front, [10.0, ROAD.lane_width, 0.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(left_rear, [-15.0, ROAD.lane_width, 0.0, -1.0], atol=1e-5)
    np.testing.assert_allclose(right_front, [20.0, -ROAD.lane_width, 0.0, 2.0], atol=1e-5)
    np.testing.assert_allclose(right_rear, [-SENSING_RANGE, -ROAD.lane_width, 0.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(front, [SENSING_RANGE, 0.0, 0.0, 0.0], atol=1e-5)


def test_neighbour_slots_at_their_boundaries():
    """A vehicle level with the ego (dx = 0) is in a front slot, one exactly 50 m away is still seen,
    one a hair farther is not: as ``brute_force_neighbours`` (and appendix B.1's sensing range) says."""
    ego = np.array([[100.0, ROAD.lane_center(2), 0.0, 21.0]])
    others = np.array([[[100.0, ROAD.lane_center(3), 0.0, 21.0],                    # left lane, level
                        [100.0 - SENSING_RANGE, ROAD.lane_center(1), 0.0, 21.0],    # right lane, 50 m behind
                        [100.0 + SENSING_RANGE, ROAD.lane_center(2), 0.0, 22.0],    # own lane, 50 m ahead
                        [100.0 - SENSING_RANGE - 1e-9, ROAD.lane_center(2), 0.0, 20.0]]])  # own lane, just out
    valid = np.ones((1, 4), dtype=bool)
    obs = observe_neighbours(ego, others, valid).reshape(6, 4)
    np.testing.assert_allclose(obs.ravel(), brute_force_neighbours(ego[0], others[0], valid[0]), atol=1e-5)
    front, rear, left_front, left_rear, right_front, right_rear = obs
    np.testing.assert_allclose(left_front, [0.0, ROAD.lane_width, 0.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(left_rear, [-SENSING_RANGE, ROAD.lane_width, 0.0, 0.0], atol=1e-5)  # placeholder
    np.testing.assert_allclose(right_rear, [-SENSING_RANGE, -ROAD.lane_width, 0.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(front, [SENSING_RANGE, 0.0, 0.0, 1.0], atol=1e-5)  # the real car: dv = 1
    np.testing.assert_allclose(rear, [-SENSING_RANGE, 0.0, 0.0, 0.0], atol=1e-5)  # placeholder, not the car (dv -1)
