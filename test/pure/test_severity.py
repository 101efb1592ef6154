"""ISO 20816-3 velocity RMS (10-1000 Hz) and zones against analytic values."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from bearing_monitor.core.diagnosis.analysis import analyze_window
from bearing_monitor.core.dsp.severity import G, iso_zone, velocity_rms_mm_s

FS = 10000.0
T = np.arange(20000) / FS


def accel_of_velocity(v_peak_m_s, f_hz):
    """a(t) = d/dt [v sin(2 pi f t)] in m/s^2."""
    return v_peak_m_s * 2 * np.pi * f_hz * np.cos(2 * np.pi * f_hz * T)


@pytest.mark.parametrize('f', [25.0, 89.5, 400.0])
def test_velocity_rms_of_a_sine(f):
    a = accel_of_velocity(4e-3, f)                   # 4 mm/s peak -> 2.828 mm/s RMS
    assert_allclose(velocity_rms_mm_s(a, fs_hz=FS), 4 / math.sqrt(2), rtol=1e-3)
    assert_allclose(velocity_rms_mm_s(a / G, fs_hz=FS, units='g'), 4 / math.sqrt(2), rtol=1e-3)


def test_content_outside_10_1000_hz_does_not_count():
    a = accel_of_velocity(4e-3, 5.0) + accel_of_velocity(1e-3, 2000.0)
    assert velocity_rms_mm_s(a, fs_hz=FS) < 0.01
    two = accel_of_velocity(3e-3, 50.0) + accel_of_velocity(4e-3, 300.0)
    assert_allclose(velocity_rms_mm_s(two, fs_hz=FS), 5 / math.sqrt(2), rtol=1e-3)


def test_unknown_units_give_nan_and_no_zone():
    assert math.isnan(float(velocity_rms_mm_s(np.ones(100), fs_hz=FS, units='V')))
    assert iso_zone(float('nan')) == ''


@pytest.mark.parametrize('v, group, support, zone', [
    (1.39, 2, 'rigid', 'A'), (1.41, 2, 'rigid', 'B'), (2.81, 2, 'rigid', 'C'),
    (4.6, 2, 'rigid', 'D'), (2.2, 1, 'rigid', 'A'), (7.0, 1, 'flexible', 'B'),
    (10.0, 1, 'flexible', 'C'), (7.2, 2, 'flexible', 'D'),
])
def test_zone_boundaries(v, group, support, zone):
    assert iso_zone(v, group=group, support=support) == zone


def test_unknown_group_is_rejected():
    with pytest.raises(ValueError, match='group/support must be one of'):
        iso_zone(1.0, group=3)


def test_analyze_window_reports_velocity_and_zone_per_channel():
    rng = np.random.default_rng(0)
    x = np.vstack([accel_of_velocity(4e-3, 25.0), accel_of_velocity(1e-3, 25.0)])
    x = x + 1e-3 * rng.standard_normal(x.shape)
    wa = analyze_window(x, fs_hz=FS, channel_names=['a', 'b'])
    assert_allclose([c.velocity_rms_mm_s for c in wa.channels], [2.828, 0.707], rtol=0.01)
    assert [c.iso_zone for c in wa.channels] == ['C', 'A']
    wg = analyze_window(x, fs_hz=FS, channel_names=['a', 'b'], units='volt')
    assert all(math.isnan(c.velocity_rms_mm_s) and c.iso_zone == '' for c in wg.channels)
