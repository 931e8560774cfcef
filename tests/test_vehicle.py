"""The bicycle model against its closed form (REFERENCE section 3)."""

from pathlib import Path

import numpy as np
import pytest

from planner import vehicle
from planner.fields import check_finite, check_shape


def straight(speed: float, n: int = 1) -> np.ndarray:
    return np.tile([0.0, 9.25, 0.0, speed], (n, 1))


def test_straight_line_at_21_mps_passes_200_m_after_48_steps():
    paths = vehicle.rollout(straight(21.0), np.zeros((1, 60, 2)))
    x = paths[0, :, 0]
    np.testing.assert_allclose(x, 4.2 * np.arange(61), atol=1e-9)  # 21 m/s * 0.2 s per step
    assert np.argmax(x > 200.0) == 48
    np.testing.assert_allclose(paths[0, :, 1:], [[9.25, 0.0, 21.0]] * 61, atol=1e-12)


@pytest.mark.parametrize("steer", [1.0, -1.0, 0.5, -0.25])
def test_constant_steering_turns_at_yaw_rate_on_a_circle(steer):
    speed, n = 21.0, 40
    paths = vehicle.rollout(straight(speed), np.tile([0.0, steer], (1, n, 1)))[0]
    delta = vehicle.MAX_STEER * steer
    yaw_rate = speed / vehicle.WHEELBASE * np.tan(delta)
    np.testing.assert_allclose(paths[:, 2], yaw_rate * vehicle.DT * np.arange(n + 1), atol=1e-12)
    # Circle of radius L / tan(delta) centred to the side the car turns to.
    radius = vehicle.WHEELBASE / np.tan(delta)
    centre = np.array([0.0, 9.25 + radius])
    np.testing.assert_allclose(np.hypot(*(paths[:, :2] - centre).T), abs(radius), rtol=1e-9)
    # Arc length per step is v dt: consecutive chords subtend yaw_rate * dt.
    chord = 2 * abs(radius) * np.sin(abs(yaw_rate) * vehicle.DT / 2)
    np.testing.assert_allclose(np.hypot(*np.diff(paths[:, :2], axis=0).T), chord, rtol=1e-9)


def test_full_steering_yaw_rate_is_about_0_275_rad_per_s_at_21_mps():
    # REFERENCE section 3: full steering turns about 0.275 rad/s at 21 m/s.
    heading = vehicle.rollout(straight(21.0), np.tile([0.0, 1.0], (1, 5, 1)))[0, -1, 2]  # after 1 s
    assert heading == pytest.approx(0.275, abs=0.001)


def test_constant_acceleration_follows_v0_t_plus_half_a_t_squared():
    paths = vehicle.rollout(straight(20.0), np.tile([0.5, 0.0], (1, 10, 1)))[0]
    t = vehicle.DT * np.arange(11)
    np.testing.assert_allclose(paths[:, 3], 20.0 + 0.5 * t, atol=1e-12)
    np.testing.assert_allclose(paths[:, 0], 20.0 * t + 0.25 * t**2, atol=1e-9)


@pytest.mark.parametrize(
    "v0, accel, v1, distance",
    [
        (39.9, 1.0, 40.0, 39.9 * 0.1 + 0.5 * 0.1**2 + 40.0 * 0.1),  # reaches 40 m/s after 0.1 s
        (40.0, 1.0, 40.0, 8.0),
        (0.1, -1.0, 0.0, 0.1 * 0.1 - 0.5 * 0.1**2),  # stops after 0.1 s, then stands
        (0.0, -1.0, 0.0, 0.0),
    ],
)
def test_speed_clamps_to_0_and_40_with_the_distance_travelled(v0, accel, v1, distance):
    out = vehicle.step(straight(v0), np.array([[accel, 0.0]]))[0]
    assert out[3] == pytest.approx(v1, abs=1e-12)
    assert out[0] == pytest.approx(distance, abs=1e-12)


def test_actions_saturate_at_plus_minus_one():
    states = straight(21.0, 2)
    np.testing.assert_array_equal(
        vehicle.step(states, np.array([[5.0, -3.0], [-2.0, 7.0]])),
        vehicle.step(states, np.array([[1.0, -1.0], [-1.0, 1.0]])),
    )


def test_step_is_batched_row_by_row():
    rng = np.random.default_rng(0)
    states = np.column_stack([rng.uniform(0, 100, 32), rng.uniform(0, 18.5, 32), rng.normal(0, 0.2, 32), rng.uniform(0, 40, 32)])
    actions = rng.uniform(-1, 1, (32, 2))
    batched = vehicle.step(states, actions)
    for b in range(32):
        np.testing.assert_array_equal(batched[b], vehicle.step(states[b : b + 1], actions[b : b + 1])[0])
    assert vehicle.rollout(states[:, None].repeat(3, 1), np.zeros((32, 3, 5, 2))).shape == (32, 3, 6, 4)


def test_check_finite_and_shape_name_the_bad_input():
    with pytest.raises(ValueError, match="start states.*NaN"):
        check_finite("start states", np.array([[0.0, np.nan, 0.0, 21.0]]))
    with pytest.raises(ValueError, match="controls.*NaN or infinite"):
        check_finite("controls", np.array([np.inf]))
    with pytest.raises(ValueError, match=r"action must have shape \(N, 2\), got \(3, 3\)"):
        check_shape("action", np.zeros((3, 3)), (None, 2))
    with pytest.raises(ValueError, match=r"controls must have shape \(P, T, 2\), got \(10, 2\)"):
        check_shape("controls", np.zeros((10, 2)), ("P", "T", 2))
    check_shape("controls", np.zeros((10, 3, 2)), ("P", "T", np.int64(2)))  # numpy sizes are sizes
    with pytest.raises(ValueError, match="shape"):
        check_shape("controls", np.zeros((10, 3, 3)), ("P", "T", np.int64(2)))


@pytest.mark.parametrize("start_speed", [21.0, 0.3, 39.8])  # free ramp, and both clamps
def test_rollout_equals_repeated_steps(start_speed):
    rng = np.random.default_rng(3)
    states = np.column_stack([rng.uniform(-50, 50, 64), rng.uniform(0, 18.5, 64),
                              rng.uniform(-0.5, 0.5, 64), np.full(64, start_speed)])
    controls = rng.uniform(-1.5, 1.5, (64, 10, 2))  # includes saturated inputs
    paths = vehicle.rollout(states, controls)
    expected = [states]
    for t in range(10):
        expected.append(vehicle.step(expected[-1], controls[:, t]))
    np.testing.assert_allclose(paths, np.stack(expected, axis=1), rtol=0, atol=1e-9)


def test_float32_actions_keep_numpys_float32_arithmetic():
    # Skill policies emit float32 actions; numpy computes the acceleration and the
    # curvature from them in float32, and retraining a shipped skill file bit for
    # bit depends on the compiled step doing the same.
    rng = np.random.default_rng(3)
    states = np.column_stack([np.zeros(64), rng.uniform(0, 18.5, 64), rng.normal(0, 0.1, 64), rng.uniform(5, 35, 64)])
    actions = rng.uniform(-1, 1, (64, 2)).astype(np.float32)
    out = vehicle.step(states, actions)
    accel = np.float32(vehicle.MAX_ACCEL) * actions[:, 0]
    v1 = states[:, 3] + accel * np.float32(vehicle.DT)
    curvature = np.tan(np.float32(vehicle.MAX_STEER) * actions[:, 1]) / np.float32(vehicle.WHEELBASE)
    np.testing.assert_array_equal(out[:, 3], v1)
    np.testing.assert_array_equal(out[:, 2], states[:, 2] + curvature * (0.5 * (states[:, 3] + v1) * vehicle.DT))
    assert not np.array_equal(out, vehicle.step(states, actions.astype(np.float64)))


def test_step_and_observation_give_the_bits_of_the_numpy_code_shipped_skills_were_trained_with():
    # tests/data/step_golden.npz holds inputs on a fixed grid (speed clamps reached part-way and at the
    # start, straight and saturated steering, float32 actions, broadcasting, 3-D batches) and the outputs
    # of the numpy implementation at commit 2187389. The compiled loops must reproduce them bit for bit:
    # shipped skill files retrain bit for bit only then.
    #
    # numpy's float32 tan is the CPU's: the file's machine (presumably AVX-512) and an AVX2 one differ by one ulp on
    # 3 of its 96 steering angles, and the file holds the file machine's (tan_f32). A float32 row is
    # checked where this machine's numpy gives the same tan; the others cannot carry those bits here.
    from skills.highway import observe_ego

    golden = np.load(Path(__file__).parent / "data" / "step_golden.npz")
    states, actions = golden["states"], golden["actions"]
    f32 = actions.astype(np.float32)
    same_tan = np.tan(np.float32(vehicle.MAX_STEER) * np.clip(f32[:, 1], -1, 1)) == golden["tan_f32"]
    assert same_tan.sum() >= 90, f"numpy's float32 tan differs from the file's on {np.sum(~same_tan)} of 96 angles"
    every_row = np.ones(len(states), dtype=bool)
    got = {  # name: (output, the rows it is checked on)
        "step_f64": (vehicle.step(states, actions), every_row),
        "step_f32": (vehicle.step(states, f32), same_tan),
        "step_broadcast": (vehicle.step(states[:1], f32), same_tan),
        "step_3d": (vehicle.step(states.reshape(4, 24, 4), f32.reshape(4, 24, 2)), same_tan.reshape(4, 24)),
        "rollout": (vehicle.rollout(states, np.repeat(f32[:, None], 10, axis=1)), same_tan),
        "observe": (observe_ego(states), every_row),
    }
    for name, (value, rows) in got.items():
        assert value.dtype == golden[name].dtype and value.shape == golden[name].shape, name
        assert value[rows].tobytes() == golden[name][rows].tobytes(), name


def test_step_refuses_states_or_actions_of_the_wrong_width():
    with pytest.raises(ValueError, match=r"states \(..., 4\) and actions \(..., 2\), got \(4, 4\) and \(4, 1\)"):
        vehicle.step(np.zeros((4, 4)), np.zeros((4, 1)))
    with pytest.raises(ValueError, match="got \\(4, 3\\) and \\(4, 2\\)"):
        vehicle.step(np.zeros((4, 3)), np.zeros((4, 2)))


@pytest.mark.parametrize("dt", [0.0, -0.2, float("nan"), float("inf"), True, "0.2"])
def test_step_and_rollout_refuse_a_period_that_is_not_positive(dt):
    with pytest.raises(ValueError, match="dt must be a finite number of seconds > 0, got"):
        vehicle.step(np.zeros((1, 4)), np.zeros((1, 2)), dt=dt)
    with pytest.raises(ValueError, match="dt must be a finite number of seconds > 0, got"):
        vehicle.rollout(np.zeros((1, 4)), np.zeros((1, 3, 2)), dt=dt)


@pytest.mark.parametrize("dt", [0.1, 1, np.float32(0.1), np.array(0.1)])
def test_a_period_may_be_any_real_number(dt):
    state = np.array([[0.0, 5.0, 0.0, 10.0]])
    np.testing.assert_allclose(vehicle.step(state, np.zeros((1, 2)), dt=dt)[0, 0], 10.0 * float(dt), rtol=1e-6)


@pytest.mark.parametrize("states, controls", [((2, 3), (2, 5, 2)), ((2, 4), (3, 5, 2)), ((2, 4), (2, 5, 1))])
def test_rollout_refuses_mismatched_shapes(states, controls):
    with pytest.raises(ValueError, match=r"rollout needs states \(B, 4\) and controls \(B, T, 2\)"):
        vehicle.rollout(np.zeros(states), np.zeros(controls))
