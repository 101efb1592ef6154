"""The IMU adapter stage without ROS: batching, stamps, rates, topics, bearings, status."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from bearing_monitor.core.stream.blocks import AccelBlock
from bearing_monitor.core.stream.windows import StreamConfig, WindowBuffer
from bearing_monitor.core.vocabulary import Level
from bearing_monitor.errors import ConfigError
from bearing_monitor.stages.imu import ImuSettings, ImuStage, channel_names

STEP = 250_000  # ns: 4 kHz
T0 = 1_000_000_000_000  # ns


def stamps(n: int, *, start: int = T0, step: float = STEP) -> np.ndarray:
    return (start + np.round(np.arange(n) * step)).astype(np.int64)


def ramp(n: int, offset: float = 0.0) -> np.ndarray:
    """(n, 3) acceleration whose x is the sample index (content checkable exactly)."""
    k = np.arange(n, dtype=np.float64) + offset
    return np.stack([k, -k, 0.5 * k], axis=1)


def stage(**kwargs) -> ImuStage:
    return ImuStage(ImuSettings(**kwargs))


def window_counters(blocks: list[AccelBlock]):
    """What the envelope node's window buffer makes of the blocks."""
    buf = WindowBuffer(StreamConfig(window_s=0.5, overlap=0.0))
    for b in blocks:
        buf.push(b)
    return buf.counters


# ------------------------------------------------------------------ batching
def test_blocks_have_the_shape_content_seq_and_stamps_of_the_samples() -> None:
    st = stage(block_samples=256)
    blocks = st.push_array('imu', stamps(1000), ramp(1000), now=1.0)
    assert [b.seq for b in blocks] == [0, 1, 2]
    for k, b in enumerate(blocks):
        assert b.channel_names == ('imu_x', 'imu_y', 'imu_z')
        assert b.data.shape == (3, 256)
        assert_array_equal(b.data, ramp(1000)[256 * k:256 * (k + 1)].T)
        assert b.stamp_ns == T0 + (256 * (k + 1) - 1) * STEP  # the block's last sample
        assert b.fs_hz == 4000.0
    # the 232 samples left over start the next block
    more = st.push_array('imu', stamps(100, start=T0 + 1000 * STEP), ramp(100, 1000.0), 1.1)
    assert len(more) == 1 and more[0].seq == 3
    assert_array_equal(more[0].data[0], np.arange(768, 1024))
    assert st.rig.sample_rate_hz == 4000.0 and st.rig.channels == blocks[0].channel_names


def test_message_by_message_equals_arrays() -> None:
    rng = np.random.default_rng(3)
    t, a = stamps(700), rng.normal(size=(700, 3))
    a[100, 1] = math.nan
    by_array = stage(block_samples=128).push_array(0, t, a, now=0.0)
    st = stage(block_samples=128)
    for k in range(700):
        st.push(0, int(t[k]), *a[k], now=0.0)
    by_message = st.take()
    assert len(by_message) == len(by_array) == 5
    for m, b in zip(by_message, by_array, strict=True):
        assert (m.seq, m.stamp_ns, m.fs_hz) == (b.seq, b.stamp_ns, b.fs_hz)
        assert_array_equal(m.data, b.data)
    assert st.pending == []


def test_only_the_chosen_axes_are_taken() -> None:
    st = stage(axes=('z', 'x'), bearing_channels=('imu_z,imu_x',))
    a = ramp(256)
    a[5, 1] = math.nan  # y is not used: the sample stays
    (b,) = st.push_array('imu', stamps(256), a, now=0.0)
    assert b.channel_names == ('imu_z', 'imu_x')
    assert_array_equal(b.data, a[:, [2, 0]].T)
    assert st.values(0.0)['imu invalid'] == 0


# --------------------------------------------------------------------- stamps
def test_rate_and_jitter_come_from_the_stamps() -> None:
    rng = np.random.default_rng(0)
    n = 256 * 20
    t = (T0 + np.arange(n) * 250_000.0 + rng.normal(0.0, 5_000.0, n)).astype(np.int64)
    st = stage()
    blocks = st.push_array('imu', t, ramp(n), now=0.0)
    assert len(blocks) == 20
    # the first block (256 samples, 5 us jitter) fixes the rate to about 0.01 %
    assert blocks[0].fs_hz == pytest.approx(4000.0, rel=2e-4)
    assert {b.fs_hz for b in blocks} == {blocks[0].fs_hz}  # kept: no envelope restart
    v = st.values(0.0)
    # over 16 blocks the rate is known to a few ppm; the step jitter is sqrt(2) * 5 us
    assert v['imu rate_hz'] == pytest.approx(4000.0, rel=2e-5)
    assert v['imu step_jitter_us'] == pytest.approx(5.0 * math.sqrt(2), rel=0.15)
    assert v['imu missing'] == 0 and v['imu gaps'] == 0
    report = st.status(0.0)
    assert report.level == Level.OK
    assert report.message == (f'20 blocks of 256 samples at {blocks[0].fs_hz:.6g} Hz from 1 '
                              'topic(s)')


def test_a_gap_drops_the_partial_block_and_the_seq_jumps() -> None:
    t = stamps(2000)
    keep = np.r_[0:600, 640:2000]  # 40 samples (10 ms) missing inside the third block
    st = stage(gap_factor=3.0, data_timeout_s=10.0)
    blocks = st.push_array('imu', t[keep], ramp(2000)[keep], now=5.0)
    seqs = [b.seq for b in blocks]
    assert seqs[:2] == [0, 1]
    # samples 512..599 (the partial block) are dropped; the next block starts after the gap
    assert blocks[2].data[0, 0] == 640.0
    assert blocks[2].stamp_ns == t[640 + 255]
    # 1.5 blocks of time from block 1's end to block 2's: the seq says one was lost
    assert seqs[2] == 3 and seqs[3:] == list(range(4, 3 + len(blocks) - 2))
    assert window_counters(blocks).lost_blocks == 1
    v = st.values(5.0)
    assert v['imu gaps'] == 1
    report = st.status(6.0)
    assert report.level == Level.WARN
    assert report.message == ('1 gap(s) on imu, partial block dropped (last: 10.25 ms without '
                              'samples (41.0 steps))')
    assert st.status(5.0 + 3.1).level == Level.OK  # warn_hold_s later
    # one lost message is a 2-step stamp step: stitched over and counted, not a gap
    st = stage()
    one = np.r_[0:300, 301:1000]
    assert len(st.push_array(0, t[one], ramp(1000)[one], now=0.0)) == 3
    assert st.values(0.0)['imu missing'] == 1 and st.values(0.0)['imu gaps'] == 0


def test_a_stamp_going_back_restarts_the_batching() -> None:
    t = np.r_[stamps(600), stamps(800, start=T0 - 10**9)]  # a replay from 1 s earlier
    a = np.r_[ramp(600), ramp(800, 10_000.0)]
    st = stage()
    blocks = st.push_array('imu', t, a, now=2.0)
    assert len(blocks) == 2 + 3
    # the 88 samples after block 1 are dropped; the new run starts its own blocks
    assert blocks[2].data[0, 0] == 10_000.0
    assert blocks[2].stamp_ns == T0 - 10**9 + 255 * STEP
    assert [b.seq for b in blocks] == [0, 1, 2, 3, 4]
    assert window_counters(blocks).restarts == 1  # the envelope node starts over too
    assert st.values(2.0)['imu restarts'] == 1
    report = st.status(2.0)
    assert report.level == Level.WARN
    assert report.message == ('batching restarted 1 time(s) on imu (last: stamp went back by '
                              '1.14975 s)')


def test_repeated_stamps_are_dropped_and_counted() -> None:
    t, a = stamps(512), ramp(512)
    t2 = np.insert(t, 100, t[99])  # message 99 delivered twice
    a2 = np.insert(a, 100, a[99], axis=0)
    st = stage()
    blocks = st.push_array('imu', t2, a2, now=0.0)
    assert len(blocks) == 2
    assert_array_equal(np.concatenate([b.data for b in blocks], axis=1), a.T)
    assert st.values(0.0)['imu repeated'] == 1
    assert 'repeated stamp(s) dropped on imu' in st.status(0.0).message


def test_non_finite_samples_are_dropped_with_a_count() -> None:
    t, a = stamps(800), ramp(800)
    a[[10, 11, 300], [0, 2, 1]] = [math.nan, math.inf, -math.inf]
    st = stage()
    blocks = st.push_array('imu', t, a, now=0.0)
    assert len(blocks) == 3
    got = np.concatenate([b.data for b in blocks], axis=1)
    assert np.isfinite(got).all()
    assert_array_equal(got[0, :12], [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 13])
    assert 300.0 not in got[0]
    assert st.values(0.0)['imu invalid'] == 3
    assert st.values(0.0)['imu gaps'] == 0  # a dropped sample or two is no gap
    report = st.status(1.0)
    assert report.level == Level.WARN
    assert report.message == '3 sample(s) with non-finite acceleration dropped on imu'


# ---------------------------------------------------------------------- rates
def test_a_rate_drifting_from_the_declared_one_is_a_warn() -> None:
    st = stage(sample_rate_hz=4000.0, rate_tolerance=0.02)
    blocks = st.push_array('imu', stamps(1024, step=1e9 / 4100.0), ramp(1024), now=0.0)
    assert len(blocks) == 4 and {b.fs_hz for b in blocks} == {4000.0}  # the declared rate
    report = st.status(0.0)
    assert report.level == Level.WARN
    assert report.message == 'imu stamps give 4100 Hz, +2.50 % from the declared 4000 Hz'
    st = stage(sample_rate_hz=4000.0, rate_tolerance=0.02)
    st.push_array('imu', stamps(1024, step=1e9 / 4040.0), ramp(1024), now=0.0)
    assert st.status(0.0).level == Level.OK  # 1 % is within the tolerance


def test_a_rate_change_in_the_stamps_is_followed_and_reported() -> None:
    st = stage(data_timeout_s=10.0)
    first = st.push_array('imu', stamps(512), ramp(512), now=0.0)
    slower = st.push_array('imu', stamps(512, start=T0 + 512 * STEP, step=2 * STEP),
                           ramp(512), now=1.0)
    assert first[0].fs_hz == 4000.0
    # the first slow block starts a new measurement: the new rate at once, one change
    assert [b.fs_hz for b in slower] == [2000.0, 2000.0]
    assert st.rate_changes == 1 and st.rig.sample_rate_hz == 2000.0
    report = st.status(1.0)
    assert report.level == Level.WARN
    assert report.message == 'imu rate changed 4000 -> 2000 Hz'
    assert st.status(4.1).level == Level.OK


def test_a_rate_four_times_lower_is_found_again_not_taken_for_gaps() -> None:
    st = stage(data_timeout_s=10.0)
    st.push_array('imu', stamps(512), ramp(512), now=0.0)
    slow = st.push_array('imu', stamps(1024, start=T0 + 512 * STEP, step=4 * STEP),
                         ramp(1024), now=1.0)
    assert [b.fs_hz for b in slow] == [1000.0] * 3  # the first partial block went to the gap
    assert st.values(1.0)['imu gaps'] == 1


# --------------------------------------------------------------------- topics
def two_topics(**kwargs) -> ImuStage:
    return stage(imu_topics=('front/imu', 'rear/imu'), axes=('x', 'y'),
                 bearing_names=('front', 'rear'), bearing_presets=('6206', '6206'),
                 bearing_channels=('front_imu_x,front_imu_y', 'rear_imu_x,rear_imu_y'),
                 **kwargs)


def test_two_topics_are_aligned_on_their_stamps() -> None:
    st = two_topics()
    # rear starts 3 samples later, its clock 100 us off; x carries the time in samples
    t_front = stamps(1100)
    t_rear = stamps(1100, start=T0 + 3 * STEP + 100_000)
    k_front = (t_front - T0) / STEP
    k_rear = (t_rear - T0) / STEP
    out = []
    for lo in range(0, 1100, 50):  # interleaved arrival, as from an executor
        out += st.push_array('front/imu', t_front[lo:lo + 50], np.c_[k_front[lo:lo + 50],
                             -k_front[lo:lo + 50], k_front[lo:lo + 50]], now=0.0)
        out += st.push_array('rear/imu', t_rear[lo:lo + 50], np.c_[k_rear[lo:lo + 50],
                             -k_rear[lo:lo + 50], k_rear[lo:lo + 50]], now=0.0)
    assert len(out) == 4 and [b.seq for b in out] == [0, 1, 2, 3]
    b = out[0]
    assert b.channel_names == ('front_imu_x', 'front_imu_y', 'rear_imu_x', 'rear_imu_y')
    assert b.data.shape == (4, 256)
    # front drops its first 3 samples; then sample times agree within half a step
    assert b.data[0, 0] == 3.0
    assert np.abs(np.concatenate([x.data[2] - x.data[0] for x in out])).max() <= 0.5
    assert_array_equal(b.data[1], -b.data[0])
    assert st.status(0.0).level == Level.OK  # unmatched samples at the start are normal
    assert st.values(0.0)['front/imu unmatched'] == 3


def test_topics_at_different_rates_are_a_warn_and_give_no_blocks() -> None:
    st = two_topics()
    out = []
    for lo in range(0, 2048, 64):
        out += st.push_array(0, stamps(64, start=T0 + lo * STEP), ramp(64), now=0.0)
        if lo < 1024:
            out += st.push_array(1, stamps(32, start=T0 + lo * STEP, step=2 * STEP),
                                 ramp(32), now=0.0)
    assert out == [] and st.withheld >= 1 and st.blocks == 0
    report = st.status(0.0)
    assert report.level == Level.WARN
    assert report.message.startswith('rear/imu at 2000 Hz against front/imu at 4000 Hz: rates '
                                     'differ by more than 2 %, no blocks')
    assert report.values['withheld_blocks'] == st.withheld


def test_a_rate_too_low_for_the_bearing_is_an_error_and_withholds_blocks() -> None:
    # 6206 at 25 Hz: BPFI 137 Hz needs fs > 821 Hz; a 400 Hz robot IMU cannot see it
    st = stage(block_samples=64)
    out = st.push_array('imu', stamps(640, step=2.5e6), ramp(640), now=0.0)
    assert out == [] and st.withheld == 10 and st.fs_hz == 400.0
    report = st.status(0.0)
    assert report.level == Level.ERROR
    assert report.message.startswith("bearing 'bearing': sample rate 400 Hz cannot resolve "
                                     'bearing 6206 at 1500 rpm')
    assert report.message.endswith('; blocks withheld')
    # at a lower shaft speed the same rate resolves it: blocks flow again
    st.configure(ImuSettings(block_samples=64, shaft_speed_hz=10.0))
    assert st.unresolvable == ''
    assert len(st.push_array('imu', stamps(128, start=T0 + 640 * 2_500_000, step=2.5e6),
                             ramp(128), now=1.0)) == 2
    # a declared rate is judged before any data
    report = stage(sample_rate_hz=500.0).status(0.0)
    assert report.level == Level.ERROR and 'sample rate 500 Hz cannot resolve' in report.message


# --------------------------------------------------------------------- status
def test_stale_names_the_topics_and_their_publishers() -> None:
    st = ImuStage(two_topics().settings, names=('/r1/front/imu', '/r1/rear/imu'), now=10.0)
    assert st.status(11.0).level == Level.OK  # not yet data_timeout_s (2 s) since start
    report = st.status(13.0, publishers={'/r1/front/imu': 1, '/r1/rear/imu': 0})
    assert report.level == Level.STALE
    assert report.message == ('no messages received on /r1/front/imu, 1 publisher(s); no '
                              'messages received on /r1/rear/imu, 0 publisher(s)')
    st.push_array(0, stamps(10), ramp(10), now=13.0)
    report = st.status(16.0)
    assert report.level == Level.STALE
    assert report.message == ('no messages on /r1/front/imu for 3.0 s; no messages received '
                              'on /r1/rear/imu')
    assert repr(st.status(16.0)) == repr(report)  # pure: same state and time, same report
    assert report.values['/r1/front/imu messages'] == 10


def test_problems_are_listed_worst_first() -> None:
    st = stage(sample_rate_hz=300.0, block_samples=16)
    a = ramp(64)
    a[3, 0] = math.nan
    st.push_array('imu', stamps(64, step=1e9 / 300.0), a, now=0.0)
    report = st.status(5.0)  # stale, and the rate is too low; the NaN is 5 s old
    assert report.level == Level.STALE
    parts = report.message.split('; ')
    assert parts[0] == 'no messages on imu for 5.0 s'
    assert 'cannot resolve' in parts[1] and parts[-1] == 'blocks withheld'
    assert 'non-finite' not in report.message
    assert 'non-finite' in st.status(1.0).message


# ------------------------------------------------------------------- settings
def test_channel_names_follow_the_topics_and_axes() -> None:
    assert channel_names(['imu'], ['x', 'y', 'z']) == ('imu_x', 'imu_y', 'imu_z')
    assert channel_names(['/robot/base/imu_data_raw'], ['z']) == ('imu_data_raw_z',)
    assert channel_names(['front/imu', '~/rear/imu'], ['x']) == ('front_imu_x', 'rear_imu_x')


@pytest.mark.parametrize('kwargs, words', [
    ({'axes': ('x', 'x')}, 'axes must be distinct axes of x, y, z'),
    ({'axes': ('w',)}, "axes must be a sequence of values, each one of ('x', 'y', 'z')"),
    ({'imu_topics': ()}, 'imu_topics must be distinct ROS topic names, at least one'),
    ({'imu_topics': ('imu', 'bad topic')}, "imu_topics must be distinct ROS topic names"),
    ({'bearing_channels': ('imu_x,imu_w',)},
     "rig bearing 'bearing' channels ['imu_w'] are not among the stream channels"),
    ({'bearing_presets': ('6206', '6205')},
     'bearing_names, bearing_presets and bearing_channels must have the same length'),
    ({'bearing_presets': ('9999',)}, "unknown bearing preset '9999'"),
    ({'shaft_speed_hz': 0.0}, 'shaft_speed_hz must be a finite number in [0.01, 1000]'),
    ({'gap_factor': 1.0}, 'gap_factor must be a finite number in [1.5, 1000]'),
    ({'input_reliability': 'fast'}, "input_reliability must be one of ('best_effort'"),
])
def test_settings_refuse(kwargs: dict, words: str) -> None:
    with pytest.raises(ConfigError, match=words.replace('(', r'\(').replace(')', r'\)')
                       .replace('[', r'\[').replace(']', r'\]')):
        ImuSettings(**kwargs)


def test_bearings_by_geometry_as_the_diagnosis_node_takes_them() -> None:
    s = ImuSettings(bearing_presets=('spindle',), bearing_n_balls=(9,),
                    bearing_ball_diameter_m=(0.00794,), bearing_pitch_diameter_m=(0.04604,),
                    shaft_speed_hz=30.0)
    rig = s.rig(4000.0)
    assert rig.bearings['bearing']['geometry']['n_balls'] == 9
    assert_allclose(rig.geometry('bearing').frequencies(30.0).bpfo_hz,
                    0.5 * 9 * 30.0 * (1 - 0.00794 / 0.04604))
    assert (rig.shaft_hz, rig.sample_rate_hz, rig.units) == (30.0, 4000.0, 'm/s^2')
    assert rig.source == 'imu_adapter imu'
