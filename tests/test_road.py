"""Lane geometry of the 5 x 3.7 m highway at known points, at lane lines and off the road."""

import numpy as np
import pytest

from planner.road import ROAD, Road


def test_road_is_five_lanes_of_3_7_m():
    assert (ROAD.n_lanes, ROAD.lane_width, ROAD.width) == (5, 3.7, pytest.approx(18.5))


@pytest.mark.parametrize(
    "y, lane, offset",
    [(1.85, 0, 0.0), (0.5, 0, -1.35), (5.0, 1, -0.55), (9.25, 2, 0.0), (10.0, 2, 0.75), (16.0, 4, -0.65), (18.0, 4, 1.35)],
)
def test_lane_index_and_offset_at_known_points(y, lane, offset):
    assert ROAD.lane_index(y) == lane
    assert ROAD.lane_offset(y) == pytest.approx(offset)
    assert ROAD.lane_center(lane) == pytest.approx(1.85 + 3.7 * lane)


def test_a_lane_line_belongs_to_the_lane_on_its_left():
    lines = ROAD.lane_width * np.arange(6)  # 0, 3.7, ..., 18.5
    np.testing.assert_array_equal(ROAD.lane_index(lines), [0, 1, 2, 3, 4, 4])
    np.testing.assert_allclose(ROAD.lane_offset(lines[:5]), -1.85)
    assert ROAD.lane_offset(18.5) == pytest.approx(1.85)  # left road edge, still lane 4
    # Just right of a line is the lane below.
    np.testing.assert_array_equal(ROAD.lane_index(lines[1:] - 1e-9), [0, 1, 2, 3, 4])


def test_line_distances_at_known_points():
    # Centred and straight: (3.7 - 2.0) / 2 = 0.85 m to each line.
    left, right = ROAD.line_distances(np.array([1.85, 9.25]), np.zeros(2))
    np.testing.assert_allclose(left, 0.85)
    np.testing.assert_allclose(right, 0.85)
    # 0.5 m left of centre.
    left, right = ROAD.line_distances(9.75, 0.0)
    assert (left, right) == (pytest.approx(0.35), pytest.approx(1.35))
    # Turned across the lane, the half-extent is L/2 = 2 m: both lines crossed by 0.15 m.
    left, right = ROAD.line_distances(9.25, np.pi / 2)
    assert (left, right) == (pytest.approx(-0.15), pytest.approx(-0.15))
    # At 0.1 rad the half-extent is 2 sin(0.1) + cos(0.1), for either sign of heading.
    half = 2 * np.sin(0.1) + np.cos(0.1)
    for heading in (0.1, -0.1):
        left, right = ROAD.line_distances(9.25, heading)
        assert (left, right) == (pytest.approx(1.85 - half), pytest.approx(1.85 - half))
    # Centre exactly on the line 3.7: lane 1, right edge 1 m over its right line.
    left, right = ROAD.line_distances(3.7, 0.0)
    assert (left, right) == (pytest.approx(2.7), pytest.approx(-1.0))


def test_off_road_is_the_centre_leaving_0_to_18_5():
    y = np.array([-0.01, 0.0, 9.25, 18.5, 18.51, -5.0, 30.0])
    np.testing.assert_array_equal(ROAD.off_road(y), [True, False, False, False, True, True, True])
    assert ROAD.off_road(np.nan)  # not a position on the road
    # Off the road, lane quantities refer to the edge lane.
    np.testing.assert_array_equal(ROAD.lane_index(np.array([-1.0, 20.0])), [0, 4])
    np.testing.assert_allclose(ROAD.lane_offset(np.array([-1.0, 20.0])), [-2.85, 20.0 - 16.65])
    left, right = ROAD.line_distances(-1.0, 0.0)
    assert (left, right) == (pytest.approx(3.7), pytest.approx(-2.0))


def test_geometry_is_batched_over_any_shape():
    y = np.random.default_rng(0).uniform(0, 18.5, (3, 4, 5))
    assert ROAD.lane_index(y).shape == y.shape
    left, right = ROAD.line_distances(y, np.zeros_like(y))
    np.testing.assert_allclose(left + right, 3.7 - 2.0)  # the body fills the rest of the lane


@pytest.mark.parametrize("kwargs, field", [({"n_lanes": 0}, "n_lanes"), ({"lane_width": -1.0}, "lane_width"),
                                           ({"n_lanes": 10**6}, r"n_lanes must be in \[1, 1000\], got 1000000"),
                                           ({"lane_width": 1e308}, r"n_lanes x lane_width must be a finite width, got 5 x 1e\+308")])
def test_bad_road_settings_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Road(**kwargs)


@pytest.mark.parametrize("lane", [5, -1, 2.5, [1, 7]])
def test_lane_center_refuses_what_is_not_a_lane(lane):
    with pytest.raises(ValueError, match=r"lane must be integer lane numbers in \[0, 4\]"):
        ROAD.lane_center(lane)
    assert ROAD.lane_center([]).shape == (0,) and ROAD.lane_center(np.array([[0, 4]])).shape == (1, 2)


def test_scalars_give_numpy_float64_scalars():
    # A float32 position keeps its precision: the centre line is a float64 scalar, not a weak Python float.
    assert type(ROAD.lane_center(2)) is np.float64 and ROAD.lane_center(2) == pytest.approx(9.25)
    assert ROAD.lane_offset(np.float32(5.1)) == float(np.float32(5.1)) - (1 + 0.5) * 3.7
    assert type(ROAD.lane_index(3.0)) is np.int64


def test_lane_index_of_positions_far_off_the_road_is_the_edge_lane():
    # Beyond int64 once divided by the lane width, a position still maps to the lane of its side.
    np.testing.assert_array_equal(ROAD.lane_index(np.array([1e20, np.inf, -1e20, -np.inf, 1e300])), [4, 4, 0, 0, 4])
    assert ROAD.lane_offset(1e20) == pytest.approx(1e20)
