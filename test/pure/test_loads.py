"""Load distribution with clearance (Eq. 9-12), stiffness (Eq. 14), Fourier fit (Table 3)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from bearing_monitor.core.physics.bearing import bearing_preset
from bearing_monitor.core.physics.defects import Defect
from bearing_monitor.core.physics.fourier import fit_fourier, r2_by_order
from bearing_monitor.core.physics.hertz import ball_stiffness
from bearing_monitor.core.physics.loads import load_distribution, time_varying_stiffness

G = bearing_preset('6206')
K = ball_stiffness(G).combined_n_m15
PAPER_DEFECT = Defect('outer_race', 2.0e-3, 1.5e-3, 0.0)


def test_equilibrium_and_stribeck_without_clearance():
    ld = load_distribution(G, radial_load_n=600.0, clearance_m=0.0)
    assert_allclose(np.dot(ld.ball_loads_n, np.cos(ld.ball_angles_rad)), 600.0, rtol=1e-9)
    assert_allclose(np.dot(ld.ball_loads_n, np.sin(ld.ball_angles_rad)), 0.0, atol=1e-6)
    # zero clearance: Q_max = F_r / sum cos^2.5 over the loaded half (Eq. 7 without defect)
    c = np.cos(ld.ball_angles_rad)
    assert_allclose(ld.max_load_n, 600.0 / np.sum(c[c > 0] ** 2.5), rtol=1e-6)
    assert 4.0 < 9 * ld.max_load_n / 600.0 < 4.5  # Stribeck: Z Q_max / F_r = 4.37 at G_r = 0


def test_clearance_narrows_the_load_zone_and_raises_max_load():
    tight = load_distribution(G, radial_load_n=600.0, clearance_m=0.0)
    loose = load_distribution(G, radial_load_n=600.0, clearance_m=20e-6)
    assert np.count_nonzero(loose.ball_loads_n) < np.count_nonzero(tight.ball_loads_n)
    assert loose.max_load_n > tight.max_load_n
    # Eq. 9: delta_j = y cos psi - G_r/2 for every ball
    assert_allclose(loose.deflections_m,
                    loose.displacement_y_m * np.cos(loose.ball_angles_rad)
                    + loose.displacement_x_m * np.sin(loose.ball_angles_rad) - 10e-6,
                    atol=1e-15)
    assert_allclose(loose.ball_loads_n, K * np.maximum(loose.deflections_m, 0) ** 1.5,
                    rtol=1e-12)


def test_defect_unloads_the_ball_above_it():
    ld = load_distribution(G, radial_load_n=600.0, clearance_m=10e-6, defect=PAPER_DEFECT)
    assert ld.ball_loads_n[0] == 0.0  # ball 0 sits at psi = 0, in the 0.106 mm notch
    assert_allclose(np.dot(ld.ball_loads_n, np.cos(ld.ball_angles_rad)), 600.0, rtol=1e-9)
    healthy = load_distribution(G, radial_load_n=600.0, clearance_m=10e-6)
    assert ld.displacement_y_m > healthy.displacement_y_m


def test_stiffness_is_the_force_jacobian():
    ld = load_distribution(G, radial_load_n=600.0, clearance_m=10e-6, cage_angle_rad=0.2)
    h = 1e-10
    psi = ld.ball_angles_rad
    d_plus = np.maximum((ld.displacement_y_m + h) * np.cos(psi)
                        + ld.displacement_x_m * np.sin(psi) - 5e-6, 0)
    fy_plus = np.dot(K * d_plus ** 1.5, np.cos(psi))
    assert_allclose((fy_plus - 600.0) / h, ld.stiffness_y_n_m, rtol=1e-3)


def test_stiffness_period_and_fourier_r2():
    tv = time_varying_stiffness(G, shaft_hz=25.0, radial_load_n=600.0, clearance_m=0.0)
    assert_allclose(tv.period_s, 0.01118, atol=5e-6)
    for k in (tv.stiffness_x_n_m, tv.stiffness_y_n_m):
        r2 = r2_by_order(tv.time_s, k, fundamental_hz=tv.fundamental_hz)
        assert len(r2) == 8
        assert np.all(np.diff(r2) >= -1e-12)
        assert r2[-1] >= 0.99
    # the mean vertical stiffness of a 6206 at 600 N is of order 1e8 N/m
    assert 5e7 < tv.stiffness_y_n_m.mean() < 2e8


def test_defective_stiffness_dips_once_per_period_and_r2_grows():
    tv = time_varying_stiffness(G, shaft_hz=25.0, radial_load_n=600.0, clearance_m=10e-6,
                                defect=PAPER_DEFECT)
    ky = tv.stiffness_y_n_m
    low = ky < 0.9 * np.median(ky)
    # the dip lasts about theta_b / (2 pi / Z) of the period
    assert_allclose(low.mean(), 0.0714 / (2 * math.pi / 9), atol=0.03)
    for k in (tv.stiffness_x_n_m, ky):
        r2 = r2_by_order(tv.time_s, k, fundamental_hz=tv.fundamental_hz)
        assert np.all(np.diff(r2) >= -1e-12)
        assert r2[-1] > 0.85


def test_fourier_fit_recovers_a_known_series():
    t = np.linspace(0, 0.02, 400, endpoint=False)
    y = 5.0 + 2.0 * np.cos(2 * np.pi * 100 * t) - 0.5 * np.sin(2 * np.pi * 300 * t)
    fit = fit_fourier(t, y, fundamental_hz=100.0, order=3)
    assert_allclose(fit.a0, 5.0, atol=1e-12)
    assert_allclose(fit.a, [2.0, 0.0, 0.0], atol=1e-12)
    assert_allclose(fit.b, [0.0, 0.0, -0.5], atol=1e-12)
    assert_allclose(fit.r2, 1.0)
    assert_allclose(fit(t), y, atol=1e-12)


@pytest.mark.parametrize('kwargs, text', [
    ({'radial_load_n': -5.0, 'clearance_m': 0.0}, r'radial_load_n .* -5\.0'),
    ({'radial_load_n': 600.0, 'clearance_m': -1e-6}, r'clearance_m .* -1e-06'),
    ({'radial_load_n': math.nan, 'clearance_m': 0.0}, 'radial_load_n .* nan'),
])
def test_bad_load_input(kwargs, text):
    with pytest.raises(ValueError, match=text):
        load_distribution(G, **kwargs)


def test_bad_fourier_order():
    with pytest.raises(ValueError, match='order must be an integer in 1..8 .got 9'):
        fit_fourier(np.arange(40.0), np.arange(40.0), fundamental_hz=1.0, order=9)
