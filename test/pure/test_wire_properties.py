"""Property-based tests of every message decoder (issue 12 item 7).

Generated messages (objects with the ROS attribute names, as rclpy and the bag
reader hand them over) never make a decoder raise anything but the project's
InputError, a declared size is judged before anything is allocated for it, and
a valid message round-trips. Fixed seed (``derandomize``), bounded examples,
no example database: the run is the same every time.
"""

from __future__ import annotations

import contextlib
import json
import math
import tracemalloc
from types import SimpleNamespace as Obj
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bearing_monitor.core.stream.blocks import MAX_BLOCK_VALUES, AccelBlock, RigInfo
from bearing_monitor.errors import InputError
from bearing_monitor.wire import arrays, health, payloads, speed

SETTINGS = settings(max_examples=200, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])

names = st.lists(st.text(st.characters(codec='ascii', categories=['L', 'N']), min_size=1,
                         max_size=6), min_size=1, max_size=5, unique=True)
labels = st.one_of(
    st.text(max_size=60),
    st.builds(lambda p, ns: f'{p}:{",".join(ns)}', st.sampled_from(['channel', 'bearing', 'x']),
              names),
    st.builds(lambda p, kv: f'{p}:' + ';'.join(f'{k}={v}' for k, v in kv.items()),
              st.sampled_from(['sample', 'bin', 'window', 'health', 'y']),
              st.dictionaries(st.sampled_from(['fs_hz', 'seq', 'stamp_ns', 'df_hz',
                                               'window_seq', 'zz']),
                              st.one_of(st.integers(-5, 10**20), st.floats(),
                                        st.text(max_size=5)), max_size=4)))
sizes = st.one_of(st.integers(-3, 12), st.integers(2**20, 2**40))
values = st.lists(st.floats(width=32), max_size=40)


def _dims(draw: Any) -> list[Obj]:
    n = draw(st.integers(0, 3))
    return [Obj(label=draw(labels), size=draw(sizes), stride=draw(sizes)) for _ in range(n)]


@st.composite
def arrays_msgs(draw: Any) -> Obj:
    """Any Float32MultiArray-like object: layouts that lie, labels that mislead."""
    return Obj(layout=Obj(dim=_dims(draw), data_offset=draw(st.sampled_from([0, 0, 1, -1]))),
               data=draw(values))


DECODERS = [
    arrays.decode_accel,
    lambda m: arrays.decode_spectrum(m, 'bearing/spectrum'),
    arrays.decode_band,
    arrays.decode_fault_frequency,
    health.decode_health,
    lambda m: arrays.decode_plain_samples(m, channels=3, layout='interleaved'),
    lambda m: arrays.decode_plain_samples(m, channels=2, layout='channel_major'),
]


@SETTINGS
@given(arrays_msgs(), st.sampled_from(range(len(DECODERS))))
def test_array_decoders_raise_only_input_error(msg: Obj, which: int) -> None:
    with contextlib.suppress(InputError):
        DECODERS[which](msg)


@SETTINGS
@given(st.integers(1, 2**31), st.integers(1, 2**31), st.sampled_from(range(5)))
def test_declared_sizes_are_judged_before_allocating(rows: int, cols: int, which: int) -> None:
    """A layout claiming billions of values with 10 values of data costs nothing."""
    dims = [Obj(label='channel:a', size=rows, stride=rows * cols),
            Obj(label='sample:fs_hz=1;seq=0;stamp_ns=0', size=cols, stride=cols)]
    msg = Obj(layout=Obj(dim=dims, data_offset=0), data=[0.0] * 10)
    tracemalloc.start()
    try:
        DECODERS[which](msg)
    except InputError as exc:
        refused = str(exc)
    else:
        refused = ''
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peak < 1 << 20
    if rows * cols > MAX_BLOCK_VALUES:
        assert refused, 'a layout of more than MAX_BLOCK_VALUES values was accepted'


@SETTINGS
@given(names, st.integers(1, 300), st.floats(1.0, 1e6), st.integers(0, 2**62),
       st.integers(0, 2**62), st.data())
def test_a_valid_block_round_trips(chans: list[str], n: int, fs: float, seq: int,
                                   stamp: int, data: Any) -> None:
    x = data.draw(st.lists(st.floats(-1e6, 1e6, width=32), min_size=n * len(chans),
                           max_size=n * len(chans)))
    block = AccelBlock(np.asarray(x).reshape(len(chans), n), fs, tuple(chans), seq, stamp)
    enc = arrays.encode_accel(block)
    msg = Obj(layout=Obj(dim=[Obj(label=enc.label0, size=enc.rows, stride=enc.rows * enc.cols),
                              Obj(label=enc.label1, size=enc.cols, stride=enc.cols)],
                         data_offset=0), data=list(enc.data))
    back = arrays.decode_accel(msg)
    assert back.channel_names == block.channel_names and back.seq == seq
    assert back.stamp_ns == stamp and back.fs_hz == fs
    np.testing.assert_array_equal(back.data, block.data.astype(np.float32))


json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(),
              st.text(max_size=10)),
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(st.sampled_from(
                                ['shaft_hz', 'sample_rate_hz', 'channels', 'units',
                                 'bearings', 'preset', 'geometry', 'n_balls', 'front',
                                 'window_seq', 'source', 'signature', 'x']), inner,
                                max_size=6)),
    max_leaves=25)


@SETTINGS
@given(st.one_of(st.text(max_size=200), json_values.map(json.dumps), st.integers(),
                 st.none()))
def test_json_decoders_raise_only_input_error(text: Any) -> None:
    msg = Obj(data=text)
    for decode in (lambda m: payloads.decode_json(m, 'bearing/window_status'),
                   payloads.decode_rig, payloads.decode_truth):
        with contextlib.suppress(InputError):
            decode(msg)


rigs = st.builds(
    lambda chans, shaft, fs, preset: {
        'shaft_hz': shaft, 'sample_rate_hz': fs, 'channels': chans, 'units': 'm/s^2',
        'source': 'test',
        'bearings': {'front': {'preset': preset, 'channels': chans[:1]},
                     **({'rear': {'preset': preset, 'channels': chans[1:]}}
                        if len(chans) > 1 else {})}},
    names, st.floats(0.1, 500.0), st.floats(100.0, 1e5),
    st.sampled_from(['6205', '6206', '6203', 'ZA-2115', 'PRONOSTIA']))


@SETTINGS
@given(rigs)
def test_a_valid_rig_round_trips(rig: dict[str, Any]) -> None:
    info = RigInfo.from_dict(rig)
    back = payloads.decode_rig(Obj(data=payloads.encode_json(info.to_dict())))
    assert back == info


@SETTINGS
@given(st.one_of(st.floats(), st.integers(), st.text(max_size=4), st.none(), st.booleans()),
       st.lists(st.text(max_size=4), max_size=4), st.lists(st.floats(), max_size=5))
def test_speed_decoders_raise_only_input_error(data: Any, joint_names: list[str],
                                               velocity: list[float]) -> None:
    try:
        hz = speed.decode_float64_speed(Obj(data=data), 'speed')
        assert 0.0 < hz <= 1000.0 and math.isfinite(hz)
    except InputError:
        pass
    try:
        hz = speed.decode_joint_speed(Obj(name=joint_names, velocity=velocity), 'a', 'js')
        assert 0.0 < hz <= 1000.0 and math.isfinite(hz)
    except InputError:
        pass
