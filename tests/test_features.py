"""Observation features chosen by name: the discriminator's subspace selector."""

import numpy as np
import pytest

from skills.features import Feature, FeatureLayout, parse_names
from skills.highway import EGO_FEATURES, EGO_LAYOUT, TRAFFIC_LAYOUT


def test_ego_layout_columns():
    assert EGO_LAYOUT.names == ("y", "heading", "speed", "lane_offset", "dist_left_line", "dist_right_line", "lane")
    assert EGO_LAYOUT.dim == 11  # six scalars and a one-hot of five lanes
    assert TRAFFIC_LAYOUT.dim == 11 + 6 * 4
    assert EGO_LAYOUT.columns("lane") == slice(6, 11)
    assert TRAFFIC_LAYOUT.columns("front") == slice(11, 15)
    assert TRAFFIC_LAYOUT.columns("right_rear") == slice(31, 35)


@pytest.mark.parametrize(
    "spec, columns",
    [
        ("speed,lane", [2, 6, 7, 8, 9, 10]),
        ("lane, speed", [2, 6, 7, 8, 9, 10]),  # layout order, whatever the order asked
        (["speed", "lane"], [2, 6, 7, 8, 9, 10]),
        ("speed,lane,dist_left_line,dist_right_line", [2, 4, 5, 6, 7, 8, 9, 10]),
        ("y", [0]),
        ("all", list(range(11))),
    ],
)
def test_select_picks_the_named_columns(spec, columns):
    np.testing.assert_array_equal(EGO_LAYOUT.select(spec), columns)


def test_select_on_the_traffic_layout():
    np.testing.assert_array_equal(TRAFFIC_LAYOUT.select("speed,lane"), [2, 6, 7, 8, 9, 10])
    np.testing.assert_array_equal(TRAFFIC_LAYOUT.select("speed,front"), [2, 11, 12, 13, 14])


def test_unknown_or_empty_selection_raises_naming_it():
    with pytest.raises(ValueError, match="unknown observation feature 'sped'; known: y, heading, speed"):
        EGO_LAYOUT.select("sped,lane")
    with pytest.raises(ValueError, match="unknown observation feature 'front'"):
        EGO_LAYOUT.select("front")
    with pytest.raises(ValueError, match="empty observation feature selection"):
        EGO_LAYOUT.select(" , ")
    assert parse_names(" speed , lane") == ["speed", "lane"]
    with pytest.raises(TypeError, match="a feature selection must be names, as a string or a list, got a int"):
        EGO_LAYOUT.select(3)  # was "'int' object is not iterable"
    for spec in ["speed,,lane", "speed, lane,", ["speed", " "]]:  # a name left out is not dropped silently
        with pytest.raises(ValueError, match="an empty feature name in"):
            EGO_LAYOUT.select(spec)


def test_normaliser_brings_the_start_state_to_about_zero():
    offset, scale = EGO_LAYOUT.normaliser()
    assert offset.shape == scale.shape == (11,) and offset.dtype == np.float32
    start = np.array([9.25, 0.0, 21.0, 0.0, 0.85, 0.85, 0, 0, 1, 0, 0])
    np.testing.assert_allclose((start - offset) / scale, [0, 0, 0, 0, 0, 0, -0.5, -0.5, 2.0, -0.5, -0.5], atol=1e-6)


def test_layout_round_trips_through_a_dict():
    restored = FeatureLayout.from_dict(TRAFFIC_LAYOUT.to_dict())
    assert restored == TRAFFIC_LAYOUT and restored is not TRAFFIC_LAYOUT
    np.testing.assert_array_equal(restored.normaliser()[1], TRAFFIC_LAYOUT.normaliser()[1])


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Feature("a", width=0), "feature 'a' needs width >= 1"),
        (lambda: Feature("a", width=2, scale=(1.0,)), "feature 'a': scale needs 2 values"),
        (lambda: Feature("a", scale=0.0), "feature 'a': scale must be > 0"),
        (lambda: FeatureLayout([Feature("a"), Feature("a")]), "duplicate feature names"),
    ],
)
def test_bad_features_raise_naming_the_problem(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_layouts_with_another_normaliser_are_not_equal():
    """A layout is its names, widths, offsets and scales (a skill file whose layout
    disagrees with the environment's on any of them is refused)."""
    assert FeatureLayout([Feature("a", scale=2.0)]) != FeatureLayout([Feature("a")])
    assert FeatureLayout([Feature("a", offset=1.0)]) != FeatureLayout([Feature("a")])
    assert FeatureLayout([Feature("a", width=2)]) != FeatureLayout([Feature("a")])
    assert FeatureLayout(list(EGO_FEATURES)) == EGO_LAYOUT
