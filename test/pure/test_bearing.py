"""Bearing geometry, presets and kinematic fault frequencies (issue 2, item 1)."""

import math

import pytest
from numpy.testing import assert_allclose

from bearing_monitor.core.physics.bearing import (
    PRESETS,
    BearingGeometry,
    bearing_preset,
)


def test_6206_frequencies_match_the_paper():
    f = bearing_preset('6206').frequencies(1500 / 60)
    assert_allclose(f.bpfo_hz, 89.44, atol=0.01)
    assert_allclose(f.bpfi_hz, 135.56, atol=0.01)
    assert_allclose(f.bsf_hz, 58.43, atol=0.01)
    assert_allclose(f.ftf_hz, 9.94, atol=0.01)
    assert_allclose(f.two_bsf_hz, 2 * 58.43, atol=0.02)


def test_6206_stiffness_period_is_eq18():
    g = bearing_preset('6206')
    assert_allclose(g.stiffness_period_s(25.0), 0.01118, atol=5e-6)
    eq18 = 120 * g.pitch_diameter_m / (1500 * 9 * (g.pitch_diameter_m - g.ball_diameter_m))
    assert_allclose(g.stiffness_period_s(25.0), eq18, rtol=1e-12)


def test_6205_orders_match_cwru():
    o = bearing_preset('6205').orders()
    assert_allclose([o.bpfo_hz, o.bpfi_hz, o.bsf_hz, o.ftf_hz],
                    [3.5848, 5.4152, 2.357, 0.3983], rtol=2e-3)


def test_6206_curvature_matches_table1():
    g = bearing_preset('6206')
    assert_allclose(g.curvature_sum_inner_per_m, 270.1, rtol=2e-3)
    assert_allclose(g.curvature_sum_outer_per_m, 184.2, rtol=2e-3)
    assert_allclose(g.curvature_difference_inner, 0.9547, rtol=2e-3)
    assert_allclose(g.curvature_difference_outer, 0.8915, rtol=2e-3)


def test_presets_and_case_insensitive_lookup():
    assert set(PRESETS) == {'6206', '6205', '6203', 'ZA-2115', 'PRONOSTIA'}
    # PRONOSTIA (13 balls, d/D = 3.5/25.6, no contact angle): BPFO = 6.5 (1 - d/D) orders
    assert_allclose(bearing_preset('pronostia').orders().bpfo_hz,
                    6.5 * (1 - 3.5 / 25.6), rtol=1e-12)
    assert bearing_preset('za-2115').n_rows == 2
    # frequencies scale linearly with speed
    g = bearing_preset('6203')
    assert_allclose(g.frequencies(30.0).bpfi_hz, 30.0 * g.orders().bpfi_hz, rtol=1e-12)
    with pytest.raises(ValueError, match="unknown bearing preset 'nope'"):
        bearing_preset('nope')


@pytest.mark.parametrize('kwargs, text', [
    ({'ball_diameter_m': 0.05, 'pitch_diameter_m': 0.04}, 'ball_diameter_m must be smaller'),
    ({'ball_diameter_m': math.nan, 'pitch_diameter_m': 0.04}, 'ball_diameter_m .* nan'),
    ({'ball_diameter_m': 0.01, 'pitch_diameter_m': math.inf}, 'pitch_diameter_m .* inf'),
])
def test_bad_geometry_is_rejected(kwargs, text):
    with pytest.raises(ValueError, match=text):
        BearingGeometry(name='x', n_balls=9, **kwargs)


def test_bad_shaft_speed_is_rejected():
    with pytest.raises(ValueError, match='shaft_hz .* -1'):
        bearing_preset('6206').frequencies(-1.0)
