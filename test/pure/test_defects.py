"""Defect geometry and paper Eq. 2-3 (issue 2, item 3)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from bearing_monitor.core.physics.bearing import bearing_preset
from bearing_monitor.core.physics.defects import (
    Defect,
    additional_displacement,
    defect_profile,
)

G = bearing_preset('6206')


def test_narrow_paper_defect_drop_is_chord_limited():
    p = defect_profile(G, Defect('outer_race', 2.0e-3, 1.5e-3, 0.0))
    assert p.narrow
    assert_allclose(p.effective_depth_m, 0.106e-3, rtol=0.01)
    assert_allclose(p.theta_b_rad, 0.0714, rtol=1e-3)
    # triangle: peak at the middle, zero outside
    g = np.array([-0.01, 0.0, p.theta_b_rad / 4, p.theta_b_rad / 2, p.theta_b_rad, 0.08])
    assert_allclose(additional_displacement(g, p),
                    [0, 0, p.effective_depth_m / 2, p.effective_depth_m, 0, 0], atol=1e-12)


def test_wide_defect_follows_eq2_and_eq3():
    d = Defect('outer_race', 8.0e-3, 0.2e-3, 0.0)  # L_b < D_w, shallow
    p = defect_profile(G, d)
    assert p.narrow  # 8 mm < D_w, but the shallow notch is reached: plateau at H_b
    assert_allclose(p.effective_depth_m, 0.2e-3)
    r, da = G.ball_diameter_m / 2, G.outer_raceway_diameter_m
    theta_in = math.asin(math.sqrt(r ** 2 - (r - 0.2e-3) ** 2) / (da / 2))  # Eq. 2
    assert_allclose(p.theta_in_rad, theta_in, rtol=1e-12)
    tb = p.theta_b_rad
    g = np.array([theta_in / 2, theta_in, tb / 2, tb - theta_in / 2])
    assert_allclose(additional_displacement(g, p), [1e-4, 2e-4, 2e-4, 1e-4], rtol=1e-9)


def test_truly_wide_defect_on_a_small_ball_bearing():
    g = bearing_preset('6203')
    d = Defect('outer_race', 7.5e-3, 1.0e-3, 0.0, width_m=5e-3)  # L_b > D_w = 6.75 mm
    p = defect_profile(g, d)
    assert not p.narrow
    assert_allclose(p.effective_depth_m, 1.0e-3)


def test_inner_race_uses_inner_diameter():
    p = defect_profile(G, Defect('inner_race', 2.0e-3, 1.5e-3, 0.3))
    assert_allclose(p.theta_b_rad, 2 * 2.0e-3 / G.inner_raceway_diameter_m)
    assert_allclose(p.effective_depth_m, 0.106e-3, rtol=0.01)


@pytest.mark.parametrize('kwargs, text', [
    ({'length_m': -1e-3, 'depth_m': 1e-3}, r'length_m .* -0\.001'),
    ({'length_m': 1e-3, 'depth_m': -2e-3}, r'depth_m .* -0\.002'),
    ({'length_m': 1e-3, 'depth_m': math.nan}, 'depth_m .* nan'),
    ({'length_m': 1e-3, 'depth_m': 1e-3, 'angle_rad': math.inf}, 'angle_rad .* inf'),
])
def test_bad_defect_values(kwargs, text):
    with pytest.raises(ValueError, match=text):
        Defect('outer_race', **kwargs)


def test_defect_wider_than_raceway_is_rejected():
    with pytest.raises(ValueError, match=r'raceway width .* \(got 0\.012\)'):
        defect_profile(G, Defect('outer_race', 2e-3, 1e-3, width_m=12e-3))


def test_unknown_kind():
    with pytest.raises(ValueError, match=r"kind must be one of .* \(got 'cage'\)"):
        Defect('cage', 1e-3, 1e-3)
