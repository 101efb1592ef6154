"""Hertz contact constants (issue 2, item 2) against the physics notes."""

import pytest
from numpy.testing import assert_allclose
from scipy import special

from bearing_monitor.core.physics.bearing import bearing_preset
from bearing_monitor.core.physics.hertz import (
    ball_stiffness,
    ellipticity,
    hertz_contact,
)


def test_6206_contacts_match_the_physics_notes():
    s = ball_stiffness(bearing_preset('6206'))
    assert_allclose(s.inner.kappa, 11.05, rtol=0.02)
    assert_allclose(s.outer.kappa, 6.37, rtol=0.02)
    assert_allclose(s.inner.delta_star, 0.563, rtol=0.01)
    assert_allclose(s.outer.delta_star, 0.693, rtol=0.01)
    # N/mm^1.5 -> N/m^1.5 is a factor 1000**1.5
    assert_allclose(s.inner.stiffness_n_m15 / 1000 ** 1.5, 9.78e5, rtol=0.02)
    assert_allclose(s.outer.stiffness_n_m15 / 1000 ** 1.5, 8.69e5, rtol=0.02)
    # combined ball constant within 10 % of 1.0e10 N/m^1.5 (3.3e5 N/mm^1.5)
    assert_allclose(s.combined_n_m15, 1.0e10, rtol=0.10)
    assert_allclose(s.combined_n_m15 / 1000 ** 1.5, 3.3e5, rtol=0.10)


def test_ellipticity_solves_the_elliptic_relation():
    for f_rho in (0.5, 0.8915, 0.9547):
        k = ellipticity(f_rho)
        m = 1 - 1 / k ** 2
        e, kk = special.ellipe(m), special.ellipk(m)
        assert_allclose(((k ** 2 + 1) * e - 2 * kk) / ((k ** 2 - 1) * e), f_rho, rtol=1e-10)


def test_series_combination():
    s = ball_stiffness(bearing_preset('6206'))
    # equal load Q through both contacts: deflections add
    q = 250.0
    d = (q / s.inner.stiffness_n_m15) ** (2 / 3) + (q / s.outer.stiffness_n_m15) ** (2 / 3)
    assert_allclose(s.combined_n_m15 * d ** 1.5, q, rtol=1e-12)


@pytest.mark.parametrize('value', [0.0, 1.0, -0.2, float('nan')])
def test_bad_curvature_difference(value):
    with pytest.raises(ValueError, match='curvature_difference'):
        ellipticity(value)


def test_bad_curvature_sum():
    with pytest.raises(ValueError, match=r'curvature_sum_per_m .* -1\.0'):
        hertz_contact(-1.0, 0.9)
