"""Which gaps the GP leaves open at the published and at a shorter length scale
(tests/gp_gaps.py; docs/filter-history.md, "Gaps the GP closes").

Measured on the level h = c where the CBF row stops the look-ahead point (c = the
moving set's offset)."""

from __future__ import annotations

from agents.params import FilterParams
from tests.gp_gaps import gap_is_open, wall_standoff

DEFAULT = FilterParams()
C = DEFAULT.offset
PUBLISHED = FilterParams(variant="ce-cbf-paper").length_scale  # 0.18 m
SHORT = DEFAULT.length_scale  # 0.14 m, ce-cbf's own


def test_a_half_metre_gap_between_two_robots_is_closed_at_the_published_length_scale():
    assert not gap_is_open(0.50, PUBLISHED, C, between="bodies")


def test_a_half_metre_gap_between_two_robots_is_open_at_ell_0_14():
    assert gap_is_open(0.50, SHORT, C, between="bodies")


def test_a_0_6_m_gap_between_walls_is_open_only_at_ell_0_14():
    assert gap_is_open(0.60, SHORT, C, between="walls")
    assert not gap_is_open(0.60, PUBLISHED, C, between="walls")


def test_a_shorter_length_scale_lets_the_look_ahead_point_closer_to_a_wall():
    assert wall_standoff(SHORT, C) < wall_standoff(PUBLISHED, C)


def test_even_at_h_0_the_body_clears_a_wall_it_backs_towards():
    # facing away from the wall the centre is `lookahead` closer to it than the
    # look-ahead point: still more than a body radius from it
    for ell in (SHORT, PUBLISHED):
        assert wall_standoff(ell, 0.0) - DEFAULT.lookahead > DEFAULT.robot_radius
