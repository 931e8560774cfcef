"""Pure-pursuit steering (planner.pursuit): by hand at chosen points, toward a chosen line, and bad input."""

import numpy as np
import pytest

from planner import vehicle
from planner.pursuit import pure_pursuit_steer
from planner.road import ROAD


def test_pure_pursuit_steers_toward_the_lane_centre():
    steer = pure_pursuit_steer(np.array([9.25, 10.25, 8.25, 9.25]), np.array([0.0, 0.0, 0.0, 0.05]), np.full(4, 21.0))
    assert steer[0] == 0.0
    assert steer[1] < 0 < steer[2]  # left of centre: steer right, and vice versa
    assert steer[1] == pytest.approx(-steer[2])
    assert steer[3] < 0  # heading left on the centre line: steer right
    # By hand at 21 m/s (lookahead 21 m, L = 4 m): 1 m left of centre, alpha = atan2(-1, 21) = -0.04758,
    # delta = atan(8 sin(alpha) / hypot(21, 1)) = -0.018098 rad = -0.3454 of full steering;
    # heading 0.05 on the centre line, alpha = -0.05, delta = atan(8 sin(-0.05) / 21) = -0.3633 of full steering.
    assert steer[1] == pytest.approx(-0.34537, abs=1e-5) and steer[3] == pytest.approx(-0.36331, abs=1e-5)
    for bad in ((np.nan, 0.0, 21.0), (9.25, np.inf, 21.0), (9.25, 0.0, np.nan)):
        with pytest.raises(ValueError, match="pure pursuit .*NaN or infinite"):
            pure_pursuit_steer(*(np.array([v]) for v in bad))


def test_pure_pursuit_lookahead_has_a_floor_at_low_speed():
    """Below 5 m/s the lookahead is 5 m (planner.pursuit.MIN_LOOKAHEAD), and a stopped
    car on the centre line gets a finite, zero steering command."""
    centre = ROAD.lane_center(2)
    y = np.array([centre + 1.0, centre + 1.0, centre])
    steer = pure_pursuit_steer(y, np.zeros(3), np.array([2.0, 5.0, 0.0]))
    # At 2 m/s and at 5 m/s the goal point is the same, 5 m ahead: the same command.
    assert steer[0] == steer[1]
    alpha = np.arctan2(-1.0, 5.0)
    assert steer[0] == np.clip(np.arctan(8.0 * np.sin(alpha) / np.hypot(5.0, 1.0)) / 0.0524, -1, 1)
    assert steer[2] == 0.0


@pytest.mark.parametrize("name", ["lookahead_time", "min_lookahead"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf"), True])  # True ran as 1 s or 1 m
def test_a_lookahead_that_is_not_positive_and_finite_is_refused(name, value):
    """A zero lookahead at rest gave a NaN steering, a negative one steered by a point behind the car."""
    with pytest.raises(ValueError, match=f"pure pursuit {name} must be finite and > 0"):
        pure_pursuit_steer(np.array([ROAD.lane_center(2)]), np.zeros(1), np.zeros(1), **{name: value})


def test_pure_pursuit_steers_toward_a_given_line():
    """``target_y`` replaces the current lane's centre line; the current lane's centre is the default."""
    centre = ROAD.lane_center(2)
    y, heading, speed = np.full(3, centre), np.zeros(3), np.full(3, 21.0)
    steer = pure_pursuit_steer(y, heading, speed, target_y=centre + np.array([ROAD.lane_width, -ROAD.lane_width, 0.0]))
    assert steer[0] > 0 > steer[1] and steer[0] == pytest.approx(-steer[1]) and steer[2] == 0.0  # left, right, on it
    # 3.7 m to the left at 21 m/s: alpha = atan2(3.7, 21), delta = atan(8 sin(alpha) / hypot(21, 3.7)) > MAX_STEER
    alpha = np.arctan2(ROAD.lane_width, 21.0)
    assert np.arctan(8.0 * np.sin(alpha) / np.hypot(21.0, ROAD.lane_width)) > vehicle.MAX_STEER and steer[0] == 1.0
    off = np.array([centre + 1.0])
    np.testing.assert_array_equal(pure_pursuit_steer(off, np.zeros(1), np.full(1, 21.0)),
                                  pure_pursuit_steer(off, np.zeros(1), np.full(1, 21.0), target_y=np.array([centre])))
    with pytest.raises(ValueError, match="pure pursuit target_y .*NaN or infinite"):
        pure_pursuit_steer(y, heading, speed, target_y=np.full(3, np.nan))


def test_inputs_of_different_shapes_are_refused_by_name():
    y = np.full(3, ROAD.lane_center(2))
    with pytest.raises(ValueError, match=r"broadcast to the shape of one of them.*target_y.*\(3, 1\)"):
        pure_pursuit_steer(y, np.zeros(3), np.full(3, 21.0), target_y=y[:, None])  # would broadcast to (3, 3)
    with pytest.raises(ValueError, match=r"broadcast to the shape of one of them.*heading': \(4,\)"):
        pure_pursuit_steer(y, np.zeros(4), np.full(3, 21.0))  # numpy's "could not be broadcast" named none
    # Broadcasting to an input's own shape is kept: a (1,) target, or one target per row of (B, T) states.
    one_target = pure_pursuit_steer(y, np.zeros(3), np.full(3, 21.0), target_y=np.array([ROAD.lane_center(3)]))
    np.testing.assert_array_equal(one_target, pure_pursuit_steer(y, np.zeros(3), np.full(3, 21.0),
                                                                 target_y=ROAD.lane_center(3)))
    grid = np.tile(y, (2, 1))  # (2, 3)
    per_row = pure_pursuit_steer(grid, np.zeros((2, 3)), 21.0, target_y=np.array([[ROAD.lane_center(3)],
                                                                                   [ROAD.lane_center(1)]]))
    assert per_row.shape == (2, 3) and (per_row[0] > 0).all() and (per_row[1] < 0).all()
    scalar_target = pure_pursuit_steer(y, np.zeros(3), np.full(3, 21.0), target_y=ROAD.lane_center(3))
    np.testing.assert_array_equal(scalar_target, pure_pursuit_steer(y, np.zeros(3), np.full(3, 21.0),
                                                                     target_y=np.full(3, ROAD.lane_center(3))))


def test_a_road_that_is_not_a_road_is_refused_by_name():
    with pytest.raises(ValueError, match="pure pursuit road must be a planner.road.Road, got a int"):
        pure_pursuit_steer(1.0, 0.0, 21.0, road=5)


def test_lists_and_numbers_steer_as_arrays_do():
    """Inputs are array-likes: lists and plain numbers gave a TypeError from ``lookahead_time * speed``."""
    centre = ROAD.lane_center(2)
    expected = pure_pursuit_steer(np.array([centre + 1.0]), np.zeros(1), np.full(1, 21.0), target_y=np.array([centre]))
    np.testing.assert_array_equal(pure_pursuit_steer([centre + 1.0], [0.0], [21.0], target_y=[centre]), expected)
    assert pure_pursuit_steer(centre + 1.0, 0.0, 21.0) == expected[0]
