"""Sensor validation: every fault yields its status, and no spectrum or fault call."""

import numpy as np
import pytest
from support import impulse_train

from bearing_monitor.core.diagnosis.analysis import analyze_window
from bearing_monitor.core.diagnosis.diagnose import diagnose
from bearing_monitor.core.dsp.sensor import SensorCheckConfig, check_sensor
from bearing_monitor.core.physics.bearing import bearing_preset

FS = 10000.0
BPFO_6206 = bearing_preset('6206').frequencies(25.0).bpfo_hz


def noise(n=10000, seed=0):
    return np.random.default_rng(seed).standard_normal(n)


def faulty():
    """A clear outer-race signal: any rejected version of it must not be diagnosed."""
    return impulse_train(BPFO_6206 * 0.985, seconds=1.0, seed=11)


def corrupt(kind):
    x = faulty()
    n = x.size
    t = np.arange(n) / FS
    if kind == 'nan':
        x[1234] = np.nan
    elif kind == 'inf':
        x[99] = np.inf
    elif kind == 'flat':
        x = np.full(n, 0.37)
    elif kind == 'stuck':
        x = np.full(n, 1.5)
        x[::200] += 0.01
    elif kind == 'clipped':
        x = np.clip(x, -1.0, 1.0)
    elif kind == 'dc_step':
        x[n // 2:] += 8.0 * x.std()
    elif kind == 'ski_slope':
        x = x + 40.0 * x.std() * np.exp(-t / 0.3)
    elif kind == 'too_short':
        x = x[:3000]
    return x


EXPECTED = {'nan': 'nan', 'inf': 'nan', 'flat': 'flat', 'stuck': 'flat', 'clipped': 'clipped',
            'dc_step': 'dc_step', 'ski_slope': 'ski_slope', 'too_short': 'too_short'}


def test_good_signals_pass():
    assert check_sensor(noise(), fs_hz=FS).status == 'ok'
    assert check_sensor(faulty(), fs_hz=FS).status == 'ok'
    t = np.arange(10000) / FS
    assert check_sensor(np.sin(2 * np.pi * 25 * t), fs_hz=FS).status == 'ok'


@pytest.mark.parametrize('kind', sorted(EXPECTED))
def test_each_sensor_fault_has_its_status(kind):
    check = check_sensor(corrupt(kind), fs_hz=FS)
    assert check.status == EXPECTED[kind]
    assert check.detail and not check.ok


@pytest.mark.parametrize('kind', sorted(EXPECTED))
def test_rejected_channel_gives_no_spectrum_and_no_fault_call(kind):
    x = corrupt(kind)
    if kind in ('nan', 'inf'):
        # one invalid sample is cut out (below); 2 % of them rejects the channel
        x[::50] = x[1234] if kind == 'nan' else x[99]
    wa = analyze_window(x[None], fs_hz=FS, channel_names=['s1'])
    ch = wa.channels[0]
    assert ch.sensor_status == EXPECTED[kind]
    assert not np.any(ch.spectrum) and not np.any(ch.envelope_spectrum)
    assert ch.kurtogram is None and ch.band_hz == (0.0, 0.0)
    d = diagnose(wa, bearing=bearing_preset('6206'), shaft_hz=25.0)
    # nothing could be assessed: 'unknown' (not 'none'), with the reason
    assert d.fault == 'unknown' and d.frequency_hz is None and d.confidence == 0.0
    assert d.reason == f'no usable channel (s1 {EXPECTED[kind]})'
    assert d.sensor_status == EXPECTED[kind]
    entry = d.to_json_dict()['channels']['s1']
    assert entry['sensor_status'] == EXPECTED[kind] and entry['fault'] == 'unknown'


@pytest.mark.parametrize('burst', [1, 10, 50])
def test_a_few_invalid_samples_are_cut_out_and_the_fault_still_found(burst):
    """Up to max_invalid_fraction (1 %) of NaN/Inf samples are excised, the share
    reported, and the outer-race call survives; 2 % rejects the channel."""
    x = faulty()
    x[5000:5000 + burst] = np.nan
    x[777] = -np.inf
    wa = analyze_window(x[None], fs_hz=FS, channel_names=['s1'])
    ch = wa.channels[0]
    assert ch.sensor_status == 'ok'
    assert ch.excised_fraction == pytest.approx((burst + 1) / x.size)
    d = diagnose(wa, bearing=bearing_preset('6206'), shaft_hz=25.0)
    assert d.fault == 'outer_race'
    assert abs(d.frequency_hz - BPFO_6206 * 0.985) < 1.0
    assert d.channels['s1']['excised_fraction'] == pytest.approx((burst + 1) / x.size)
    x[:201] = np.nan                        # 2 %: more than may be cut out
    rejected = analyze_window(x[None], fs_hz=FS, channel_names=['s1']).channels[0]
    assert rejected.sensor_status == 'nan'


def test_one_bad_channel_does_not_stop_the_others():
    good = faulty()
    bad = corrupt('clipped')
    wa = analyze_window(np.vstack([good, bad]), fs_hz=FS, channel_names=['s1', 's2'])
    assert [c.sensor_status for c in wa.channels] == ['ok', 'clipped']
    assert wa.channels[0].spectrum.shape == wa.channels[1].spectrum.shape
    d = diagnose(wa, bearing=bearing_preset('6206'), shaft_hz=25.0)
    assert d.fault == 'outer_race'
    assert d.sensor_status == 'clipped'
    assert d.channels['s2']['fault'] == 'unknown'      # s2 assessed nothing
    assert d.channels['s1']['fault'] == 'outer_race'


def test_resolution_decides_too_short():
    x = noise(4000)
    assert check_sensor(x, fs_hz=FS).status == 'too_short'           # needs 5000 at 2 Hz
    cfg = SensorCheckConfig(max_resolution_hz=4.0)
    assert check_sensor(x, fs_hz=FS, config=cfg).status == 'ok'
    assert '5000 needed' in check_sensor(x, fs_hz=FS).detail


@pytest.mark.parametrize('field, value, text', [
    ('min_samples', 3, r'min_samples must be an integer in \[16, 1000000000\] \(got 3\)'),
    ('max_resolution_hz', 0.0,
     r'max_resolution_hz must be a finite number in \(0, 1e\+06\] \(got 0.0\)'),
    ('clip_fraction', 1.5, r'clip_fraction must be a finite number in \(0, 1\] \(got 1.5\)'),
    ('ski_slope_hz', float('nan'), r'ski_slope_hz must be a finite number .*\(got nan\)'),
    ('max_invalid_fraction', 0.6, r'max_invalid_fraction must be a finite number in \[0, 0.5\]'),
])
def test_config_rejects_bad_values(field, value, text):
    with pytest.raises(ValueError, match=text):
        SensorCheckConfig(**{field: value})


def test_samples_whose_powers_overflow_are_not_finite():
    """1e300 m/s^2 is no sensor reading: its square is Inf, so it is rejected as such."""
    x = noise() * 1e300
    with np.errstate(all='raise'):  # no overflow may happen on the way
        c = check_sensor(x, fs_hz=10000.0)
    assert c.status == 'nan' and 'overflow' in c.detail and '1e+75' in c.detail
    assert check_sensor(noise() * 1e70, fs_hz=10000.0).ok


def test_all_channels_at_once_equal_channel_by_channel():
    """check_sensors (what analyze_window runs) judges each row on its own: a window of
    every fault kind side by side gives each row the verdict it gets alone."""
    from bearing_monitor.core.dsp.sensor import check_sensors

    kinds = [k for k in EXPECTED if k != 'too_short']
    rows = [corrupt(k) for k in kinds] + [noise(seed=3), faulty(), noise(seed=4) * 1e300]
    x = np.vstack(rows)
    with np.errstate(all='raise'):  # decided rows must not warn later on
        batch = check_sensors(x, fs_hz=FS)
    single = [check_sensor(r, fs_hz=FS) for r in rows]
    assert batch == single
    assert [c.status for c in batch] == [EXPECTED[k] for k in kinds] + ['ok', 'ok', 'nan']
    short = np.vstack([corrupt('too_short'), corrupt('too_short')])
    assert [c.status for c in check_sensors(short, fs_hz=FS)] == ['too_short'] * 2
