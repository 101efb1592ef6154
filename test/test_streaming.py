"""Pure streaming chain: window buffer, sequence checks, hysteresis, offline run."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from bearing_monitor.core.bearing import bearing_preset
from bearing_monitor.core.streaming import (AccelBlock, HysteresisTracker, RigInfo,
                                            StreamConfig, TrackerConfig, WindowBuffer)
from bearing_monitor.errors import ConfigError, InputError

FS = 10000.0
NAMES = ('s1', 's2')


def _blocks(n_blocks: int, n: int = 1000, *, start_seq: int = 0):
    """Blocks of a ramp (sample index) so window contents are checkable exactly."""
    out = []
    for k in range(n_blocks):
        seq = start_seq + k
        idx = np.arange(seq * n, (seq + 1) * n, dtype=np.float64)
        stamp = int(round((seq + 1) * n / FS * 1e9))  # last sample of the block
        out.append(AccelBlock(np.stack([idx, -idx]), FS, NAMES, seq, stamp))
    return out


def test_windows_have_length_overlap_and_exact_content() -> None:
    buf = WindowBuffer(StreamConfig(window_s=1.0, overlap=0.5))
    windows = [w for b in _blocks(30) for w in buf.push(b)]
    # 30 000 samples, window 10 000, hop 5 000 -> windows start at 0, 5k, ..., 20k
    assert [w.window_seq for w in windows] == [0, 1, 2, 3, 4]
    for k, w in enumerate(windows):
        assert w.data.shape == (2, 10000)
        assert_array_equal(w.data[0], np.arange(k * 5000, k * 5000 + 10000))
        assert_array_equal(w.data[1], -w.data[0])
        # stamp of the window's last sample (index k*5000 + 9999 -> time (idx+1)/fs)
        assert w.stamp_ns == int(round((k * 5000 + 10000) / FS * 1e9))
    assert buf.counters.windows == 5 and buf.counters.lost_blocks == 0


def test_window_boundary_inside_a_block() -> None:
    buf = WindowBuffer(StreamConfig(window_s=0.1, overlap=0.25))  # 1000 samples, hop 750
    windows = [w for b in _blocks(7, n=333) for w in buf.push(b)]
    starts = [int(w.data[0, 0]) for w in windows]
    assert starts == [0, 750]
    assert windows[1].stamp_ns == int(round(1750 / FS * 1e9))


def test_lost_blocks_are_counted_and_the_gap_is_not_bridged() -> None:
    blocks = _blocks(40)
    del blocks[12:15]            # seq 12, 13, 14 lost
    buf = WindowBuffer(StreamConfig(window_s=1.0, overlap=0.0))
    windows = [w for b in blocks for w in buf.push(b)]
    assert buf.counters.lost_blocks == 3
    # first window 0..9999; the partial window (blocks 10, 11) is dropped at the gap;
    # windows restart at block 15
    assert [int(w.data[0, 0]) for w in windows] == [0, 15000, 25000]
    assert windows[-1].lost_blocks == 3
    for w in windows:  # no window spans a gap: consecutive samples
        assert_array_equal(np.diff(w.data[0]), 1.0)


def test_out_of_order_and_duplicate_blocks_are_dropped() -> None:
    blocks = _blocks(12)
    stream = blocks[:5] + [blocks[3], blocks[4]] + blocks[5:]
    buf = WindowBuffer(StreamConfig(window_s=1.0, overlap=0.0))
    windows = [w for b in stream for w in buf.push(b)]
    assert buf.counters.out_of_order_blocks == 2
    assert len(windows) == 1
    assert_array_equal(windows[0].data[0], np.arange(10000))


def test_restart_and_format_change_reset_the_buffer() -> None:
    buf = WindowBuffer(StreamConfig(window_s=1.0, overlap=0.0))
    for b in _blocks(5):
        buf.push(b)
    late = _blocks(1)[0]
    restarted = AccelBlock(late.data, FS, NAMES, 0, 10**12)  # seq 0 again, newer stamp
    buf.push(restarted)
    assert buf.counters.restarts == 1 and buf.counters.out_of_order_blocks == 0
    other = AccelBlock(np.zeros((3, 100)), 20000.0, ('a', 'b', 'c'), 1, 10**12 + 1)
    buf.push(other)
    assert buf.counters.format_changes == 1
    assert buf.config.window_samples(20000.0) == 20000


@pytest.mark.parametrize(('kwargs', 'words'), [
    ({'window_s': 0.0}, 'window_s must be in (0, 60] s (got 0.0)'),
    ({'window_s': float('nan')}, 'window_s must be a finite number'),
    ({'overlap': 0.99}, 'overlap must be in [0, 0.95] (got 0.99)'),
])
def test_stream_config_rejects(kwargs: dict, words: str) -> None:
    with pytest.raises(ConfigError) as info:
        StreamConfig(**kwargs)
    assert words in str(info.value)


@pytest.mark.parametrize(('kwargs', 'words'), [
    ({'declare_windows': 0}, 'declare_windows must be an integer in [1, 100] (got 0)'),
    ({'clear_windows': 2.5}, 'clear_windows must be an integer'),
    ({'min_confidence': 1.5}, 'min_confidence must be in [0, 1] (got 1.5)'),
    ({'error_zones': ('E',)}, 'error_zones must be ISO 20816 zones'),
])
def test_tracker_config_rejects(kwargs: dict, words: str) -> None:
    with pytest.raises(ConfigError) as info:
        TrackerConfig(**kwargs)
    assert words in str(info.value)


def test_block_validation() -> None:
    with pytest.raises(InputError, match=r'non-finite samples in channel\(s\) s2'):
        AccelBlock(np.array([[0.0, 1.0], [np.inf, 0.0]]), FS, NAMES, 0, 0)
    with pytest.raises(InputError, match='seq must be an integer >= 0'):
        AccelBlock(np.zeros((2, 4)), FS, NAMES, -1, 0)
    with pytest.raises(InputError, match='exceeds the limit'):
        AccelBlock(np.zeros((1, 2**24 + 1), dtype=np.float32), FS, ('a',), 0, 0)


def _diag(fault: str = 'none', hz: float | None = None, conf: float = 0.0, zone: str = 'A',
          sensor: str = 'ok'):
    return SimpleNamespace(fault=fault, frequency_hz=hz, confidence=conf, band_hz=(2500.0, 4800.0),
                           severity={'iso_zone': zone, 'velocity_rms_mm_s': 0.5},
                           sensor_status=sensor)


def test_hysteresis_declares_after_n_windows_and_clears_the_same_way() -> None:
    tr = HysteresisTracker(TrackerConfig(declare_windows=3, clear_windows=2))
    expected = bearing_preset('6206').frequencies(25.0).as_dict()
    seq = [_diag()] + [_diag('outer_race', 89.3, 0.93)] * 3 + [_diag()] * 2
    levels, faults = [], []
    for k, d in enumerate(seq):
        dec = tr.update('front', d, expected=expected, window_seq=k)
        levels.append(dec.level)
        faults.append(dec.fault)
    assert faults == ['none', 'none', 'none', 'outer_race', 'outer_race', 'none']
    assert levels == ['OK', 'OK', 'OK', 'WARN', 'WARN', 'OK']
    tr.reset()
    for d in [_diag('outer_race', 89.3, 0.93)] * 3:
        dec = tr.update('front', d, expected=expected)
    assert dec.message == 'outer race fault, 89.3 Hz, confidence 0.93'
    assert dec.expected_hz == pytest.approx(89.444, abs=1e-3)


def test_hysteresis_ignores_flicker_and_low_confidence() -> None:
    tr = HysteresisTracker(TrackerConfig(declare_windows=3, min_confidence=0.5))
    flicker = [_diag('outer_race', 89.3, 0.9), _diag()] * 5
    weak = [_diag('outer_race', 89.3, 0.4)] * 5
    assert {tr.update('front', d).fault for d in flicker + weak} == {'none'}
    # bearings are independent
    for d in [_diag('inner_race', 135.0, 0.8)] * 3:
        rear = tr.update('rear', d)
    assert rear.fault == 'inner_race' and tr.update('front', _diag()).fault == 'none'


def test_error_zone_and_sensor_problem_levels() -> None:
    tr = HysteresisTracker(TrackerConfig(declare_windows=1))
    dec = tr.update('front', _diag('ball', 116.9, 0.7, zone='D'))
    assert dec.level == 'ERROR'
    dec = tr.update('rear', _diag(sensor='flat'))
    assert (dec.level, dec.fault) == ('WARN', 'none')
    assert dec.message == 'no fault (zone A); sensor status flat'


def test_rig_info_accepts_comma_channel_string() -> None:
    rig = RigInfo.from_dict({'bearings': {'de': {'preset': '6205', 'channels': 'DE,FE'}}})
    assert rig.bearings['de']['channels'] == ('DE', 'FE')
    assert rig.shaft_hz is None


def _sim_run(seconds: float, **config):
    """run_stream over a contact-mode simulator run with the paper rig's two bearings."""
    from bearing_monitor.core.simulator import Simulator, SimulatorConfig
    from bearing_monitor.core.streaming import run_stream

    sim = Simulator(SimulatorConfig(seed=3, **config))
    blocks = [AccelBlock(sim.generate(1000), FS, sim.channel_names, k,
                         int(round((k + 1) * 0.1e9))) for k in range(int(seconds * 10))]
    rig = {'shaft_hz': 25.0, 'sample_rate_hz': FS, 'channels': list(sim.channel_names),
           'units': 'm/s^2',
           'bearings': {b: {'preset': '6206', 'channels': list(ch)}
                        for b, ch in sim.channel_bearings.items()}}
    return sim, run_stream(blocks, rig)


@pytest.mark.timeout(120)
def test_line_transmitted_to_the_healthy_bearing_is_attributed_to_the_faulty_one() -> None:
    # The rear sensors see the front outer-race impacts too (same 88 Hz line,
    # 25 dB weaker above 1 kHz): the rear bearing must stay healthy, and say why.
    sim, res = _sim_run(4.0, front_defect='outer_race', rear_defect='none')
    truth = sim.ground_truth()['bearings']['front']['fault_hz']
    front, rear = res.final['front'], res.final['rear']
    assert front.fault == 'outer_race'
    assert abs(front.frequency_hz - truth) < 0.005 * truth
    assert rear.fault == 'none' and rear.level == 'OK'
    assert all(d.candidate == 'none' for d in res.decisions['rear'])
    assert 'transmitted from front' in rear.message


@pytest.mark.timeout(120)
def test_two_faulty_bearings_both_keep_their_fault() -> None:
    # A (smaller) defect on the rear bearing too, as on the paper's rig: both
    # bearings vibrate strongly, so neither line is explained as transmission.
    _, res = _sim_run(4.0, front_defect='outer_race', rear_defect='outer_race',
                      rear_defect_length_m=1.0e-3, rear_defect_depth_m=0.5e-3)
    assert res.final['front'].fault == 'outer_race'
    assert res.final['rear'].fault == 'outer_race'
    assert 'transmitted' not in res.final['rear'].message
