"""The one place that maps ROS messages to arrays and back.

Topic names, their QoS and the ``MultiArrayLayout`` label format of
``docs/CONTRACTS.md`` section 3 live here; no other module touches
``msg.layout``. Only standard common_interfaces messages are used.

Array layout (all ``std_msgs/Float32MultiArray``, ``data_offset`` 0, row-major):

* ``/bearing/accel``: ``dim[0]`` label ``channel:s1,s2,s3,s4``, size C, stride
  C*N; ``dim[1]`` label ``sample:fs_hz=10000.0;seq=17;stamp_ns=...``, size N,
  stride N. Data channel-major, m/s^2.
* ``/bearing/spectrum`` and ``/bearing/envelope_spectrum``: ``dim[0]`` as
  above (size C); ``dim[1]`` label ``bin:df_hz=...;window_seq=...;stamp_ns=...``,
  size K. Bin k is at k*df_hz.
* ``/bearing/band``: ``dim[0]`` channels; ``dim[1]`` label
  ``band_hz:window_seq=...;stamp_ns=...``, size 2 (low edge, high edge), Hz.
* ``/bearing/fault_frequency``: ``dim[0]`` label ``bearing:front,rear``, size B;
  ``dim[1]`` label ``fault:window_seq=...;stamp_ns=...``, size 4: detected fault
  frequency Hz (NaN when no fault is declared), expected frequency of that
  fault Hz (NaN when none), confidence [0, 1], diagnostic level (0 OK, 1 WARN,
  2 ERROR, 3 STALE).

The decoders accept any object with the ROS attribute names (rclpy messages,
``rosbags`` or ``mcap_ros2`` decoded messages) and raise
:class:`~bearing_monitor.errors.InputError` on anything malformed.
"""

from __future__ import annotations

import array
import json
import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import numpy.typing as npt
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from rclpy.qos_overriding_options import QoSOverridingOptions
from std_msgs.msg import Float32MultiArray, MultiArrayDimension, String

from bearing_monitor.core.streaming import (MAX_BLOCK_VALUES, AccelBlock, RigInfo,
                                            _check_names)
from bearing_monitor.errors import InputError

__all__ = [
    'ACCEL_TOPIC', 'BAND_TOPIC', 'CLOCK_TOPIC', 'DIAGNOSTICS_TOPIC', 'ENVELOPE_TOPIC',
    'FAULT_FREQUENCY_TOPIC', 'RIG_TOPIC', 'SPECTRUM_TOPIC', 'TOPIC_TYPES', 'TRUTH_TOPIC',
    'WINDOW_STATUS_TOPIC',
    'AccelBlock', 'BandBlock', 'FaultFrequencyBlock', 'SpectrumBlock',
    'accel_qos', 'accel_to_msg', 'band_to_msg', 'default_depth', 'fault_frequency_to_msg',
    'json_to_msg', 'latched_qos', 'msg_to_accel', 'msg_to_band', 'msg_to_fault_frequency',
    'msg_to_json', 'msg_to_rig', 'msg_to_spectrum', 'msg_to_truth', 'qos_overrides',
    'rig_to_msg', 'spectrum_to_msg', 'truth_to_msg',
]

ACCEL_TOPIC = '/bearing/accel'
RIG_TOPIC = '/bearing/rig'
TRUTH_TOPIC = '/bearing/truth'
SPECTRUM_TOPIC = '/bearing/spectrum'
ENVELOPE_TOPIC = '/bearing/envelope_spectrum'
BAND_TOPIC = '/bearing/band'
WINDOW_STATUS_TOPIC = '/bearing/window_status'
FAULT_FREQUENCY_TOPIC = '/bearing/fault_frequency'
DIAGNOSTICS_TOPIC = '/diagnostics'
CLOCK_TOPIC = '/clock'

#: topic -> ROS type name (as rosbag2 metadata writes it)
TOPIC_TYPES: dict[str, str] = {
    ACCEL_TOPIC: 'std_msgs/msg/Float32MultiArray',
    RIG_TOPIC: 'std_msgs/msg/String',
    TRUTH_TOPIC: 'std_msgs/msg/String',
    SPECTRUM_TOPIC: 'std_msgs/msg/Float32MultiArray',
    ENVELOPE_TOPIC: 'std_msgs/msg/Float32MultiArray',
    BAND_TOPIC: 'std_msgs/msg/Float32MultiArray',
    WINDOW_STATUS_TOPIC: 'std_msgs/msg/String',
    FAULT_FREQUENCY_TOPIC: 'std_msgs/msg/Float32MultiArray',
    DIAGNOSTICS_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    CLOCK_TOPIC: 'rosgraph_msgs/msg/Clock',
}

#: Fields of the second dimension of /bearing/fault_frequency, in order.
FAULT_FIELDS = ('detected_hz', 'expected_hz', 'confidence', 'level')


# ----------------------------------------------------------------------- QoS
def default_depth(fs_hz: float, block_samples: int, *, seconds: float = 1.0) -> int:
    """History depth covering ``seconds`` of blocks (at least 10).

    Parameters
    ----------
    fs_hz : float
        Sample rate, Hz.
    block_samples : int
        Samples per block.
    seconds : float
        Span of the history, s.
    """
    return max(10, int(math.ceil(seconds * fs_hz / max(1, block_samples))))


def accel_qos(depth: int = 10) -> QoSProfile:
    """RELIABLE, KEEP_LAST ``depth``, VOLATILE: the sensor-block streams."""
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      depth=int(depth), durability=DurabilityPolicy.VOLATILE)


def latched_qos() -> QoSProfile:
    """RELIABLE, KEEP_LAST 1, TRANSIENT_LOCAL: ``/bearing/rig`` (late joiners get it)."""
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def qos_overrides() -> QoSOverridingOptions:
    """Let ``qos_overrides./topic.subscription.depth`` etc. parameters override QoS."""
    return QoSOverridingOptions.with_default_policies()


# ------------------------------------------------------------------ labels
def _format_kv(name: str, values: Mapping[str, Any]) -> str:
    return name + ':' + ';'.join(f'{k}={v}' for k, v in values.items())


def _parse_kv(label: str, name: str, topic: str) -> dict[str, str]:
    head, sep, rest = str(label).partition(':')
    if head != name or not sep:
        msg = f'{topic}: dim[1] label must start with {name + ":"!r} (got {label!r})'
        raise InputError(msg)
    out: dict[str, str] = {}
    for item in filter(None, rest.split(';')):
        key, eq, value = item.partition('=')
        if not eq or not key:
            msg = f'{topic}: malformed key=value item {item!r} in label {label!r}'
            raise InputError(msg)
        out[key.strip()] = value.strip()
    return out


def _parse_names(label: str, name: str, topic: str) -> tuple[str, ...]:
    head, sep, rest = str(label).partition(':')
    if head != name or not sep:
        msg = f'{topic}: dim[0] label must start with {name + ":"!r} (got {label!r})'
        raise InputError(msg)
    try:
        return _check_names([n.strip() for n in rest.split(',')], f'{topic} dim[0] label')
    except InputError as exc:
        raise InputError(str(exc)) from None


def _get_float(kv: Mapping[str, str], key: str, topic: str, *, positive: bool = True) -> float:
    if key not in kv:
        msg = f'{topic}: label lacks {key}= (has {sorted(kv)})'
        raise InputError(msg)
    try:
        value = float(kv[key])
    except ValueError:
        msg = f'{topic}: {key} is not a number (got {kv[key]!r})'
        raise InputError(msg) from None
    if not math.isfinite(value) or (positive and value <= 0):
        msg = f'{topic}: {key} must be finite{" and > 0" if positive else ""} (got {value!r})'
        raise InputError(msg)
    return value


def _get_int(kv: Mapping[str, str], key: str, topic: str) -> int:
    if key not in kv:
        msg = f'{topic}: label lacks {key}= (has {sorted(kv)})'
        raise InputError(msg)
    try:
        value = int(kv[key])
    except ValueError:
        msg = f'{topic}: {key} is not an integer (got {kv[key]!r})'
        raise InputError(msg) from None
    if value < 0:
        msg = f'{topic}: {key} must be >= 0 (got {value})'
        raise InputError(msg)
    return value


def _to_f32(values: npt.ArrayLike) -> array.array:
    return array.array('f', np.ascontiguousarray(values, dtype=np.float32).tobytes())


def _make(names: Sequence[str], name0: str, label1: str, values: npt.ArrayLike,
          ) -> Float32MultiArray:
    v = np.asarray(values)
    rows, cols = v.shape
    msg = Float32MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=f'{name0}:' + ','.join(names), size=rows, stride=rows * cols),
        MultiArrayDimension(label=label1, size=cols, stride=cols),
    ]
    msg.layout.data_offset = 0
    msg.data = _to_f32(v)
    return msg


def _unpack(msg: Any, topic: str, *, max_cols: int | None = None, min_cols: int = 1,
            ) -> tuple[str, str, npt.NDArray[np.float32]]:
    """Check a 2-D layout; return (label0, label1, data as (rows, cols) float32)."""
    try:
        dims = list(msg.layout.dim)
        offset = int(msg.layout.data_offset)
        raw = msg.data
    except AttributeError as exc:
        err = f'{topic}: not a Float32MultiArray ({exc})'
        raise InputError(err) from None
    if len(dims) != 2:
        err = f'{topic}: layout must have 2 dimensions (got {len(dims)})'
        raise InputError(err)
    if offset != 0:
        err = f'{topic}: layout.data_offset must be 0 (got {offset})'
        raise InputError(err)
    rows, cols = int(dims[0].size), int(dims[1].size)
    limit = MAX_BLOCK_VALUES if max_cols is None else max_cols
    if rows < 1 or cols < min_cols or rows * cols > MAX_BLOCK_VALUES or cols > limit:
        err = (f'{topic}: absurd array size {rows} x {cols} (limit {MAX_BLOCK_VALUES} values'
               f'{"" if max_cols is None else f", {max_cols} columns"})')
        raise InputError(err)
    if int(dims[0].stride) != rows * cols or int(dims[1].stride) != cols:
        err = (f'{topic}: strides must be ({rows * cols}, {cols}) for a {rows} x {cols} '
               f'row-major array (got ({dims[0].stride}, {dims[1].stride}))')
        raise InputError(err)
    data = np.asarray(raw, dtype=np.float32).ravel()
    if data.size != rows * cols:
        err = f'{topic}: layout says {rows} x {cols} = {rows * cols} values, data has {data.size}'
        raise InputError(err)
    return str(dims[0].label), str(dims[1].label), data.reshape(rows, cols)


# ------------------------------------------------------------------- accel
def accel_to_msg(data: npt.ArrayLike, *, fs_hz: float, channel_names: Sequence[str], seq: int,
                 stamp_ns: int) -> Float32MultiArray:
    """Pack one block (C, N) of m/s^2 samples into a ``/bearing/accel`` message.

    Parameters
    ----------
    data : array_like, shape (C, N)
        Samples, m/s^2, channel-major.
    fs_hz : float
        Sample rate, Hz.
    channel_names : sequence of str
        C channel names.
    seq : int
        Block sequence number.
    stamp_ns : int
        Time of the last sample, ns (publisher's clock).

    Raises
    ------
    InputError
        Through :class:`AccelBlock` validation.
    """
    block = AccelBlock(np.asarray(data), fs_hz, tuple(channel_names), seq, stamp_ns)
    label = _format_kv('sample', {'fs_hz': repr(block.fs_hz), 'seq': block.seq,
                                  'stamp_ns': block.stamp_ns})
    return _make(block.channel_names, 'channel', label, block.data)


def msg_to_accel(msg: Any) -> AccelBlock:
    """Unpack a ``/bearing/accel`` message.

    Returns
    -------
    AccelBlock
        ``data`` (C, N) float64 m/s^2, ``fs_hz``, ``channel_names``, ``seq``,
        ``stamp_ns``.

    Raises
    ------
    InputError
        Wrong layout or labels, data length not matching the layout, an
        absurd size, non-finite samples.
    """
    label0, label1, data = _unpack(msg, ACCEL_TOPIC)
    names = _parse_names(label0, 'channel', ACCEL_TOPIC)
    if len(names) != data.shape[0]:
        err = f'{ACCEL_TOPIC}: label names {len(names)} channels, dim[0].size is {data.shape[0]}'
        raise InputError(err)
    kv = _parse_kv(label1, 'sample', ACCEL_TOPIC)
    return AccelBlock(data, _get_float(kv, 'fs_hz', ACCEL_TOPIC), names,
                      _get_int(kv, 'seq', ACCEL_TOPIC), _get_int(kv, 'stamp_ns', ACCEL_TOPIC))


# ---------------------------------------------------------------- spectra
@dataclass(frozen=True)
class SpectrumBlock:
    """Per-channel spectra of one analysis window.

    ``data`` (C, K) float64, bin k at ``k * df_hz`` Hz.
    """

    data: npt.NDArray[np.float64]
    df_hz: float
    channel_names: tuple[str, ...]
    window_seq: int
    stamp_ns: int


def spectrum_to_msg(spectra: npt.ArrayLike, *, df_hz: float, channel_names: Sequence[str],
                    window_seq: int, stamp_ns: int) -> Float32MultiArray:
    """Pack (C, K) spectra (raw or envelope) of one window.

    Parameters
    ----------
    spectra : array_like, shape (C, K)
        One row per channel. K may be 0 (no channel passed the sensor
        checks); NaN is allowed.
    df_hz : float
        Bin spacing, Hz (> 0; may be 0 when K is 0).
    channel_names : sequence of str
    window_seq : int
        Analysis window sequence number.
    stamp_ns : int
        Stamp of the window's last block, ns.
    """
    names = _check_names(channel_names, 'channel_names')
    s = np.asarray(spectra, dtype=np.float64).reshape(len(names), -1)
    if not (math.isfinite(df_hz) and (df_hz > 0 or (df_hz == 0 and s.shape[1] == 0))):
        err = f'df_hz must be finite and > 0 (got {df_hz!r})'
        raise InputError(err)
    label = _format_kv('bin', {'df_hz': repr(float(df_hz)), 'window_seq': int(window_seq),
                               'stamp_ns': int(stamp_ns)})
    return _make(names, 'channel', label, s)


def msg_to_spectrum(msg: Any, topic: str = SPECTRUM_TOPIC) -> SpectrumBlock:
    """Unpack a spectrum or envelope-spectrum message (NaN rows and K = 0 allowed)."""
    label0, label1, data = _unpack(msg, topic, min_cols=0)
    names = _parse_names(label0, 'channel', topic)
    if len(names) != data.shape[0]:
        err = f'{topic}: label names {len(names)} channels, dim[0].size is {data.shape[0]}'
        raise InputError(err)
    kv = _parse_kv(label1, 'bin', topic)
    df_hz = _get_float(kv, 'df_hz', topic, positive=data.shape[1] > 0)
    if df_hz < 0:
        err = f'{topic}: df_hz must be >= 0 (got {df_hz!r})'
        raise InputError(err)
    return SpectrumBlock(data.astype(np.float64), df_hz, names,
                         _get_int(kv, 'window_seq', topic), _get_int(kv, 'stamp_ns', topic))


@dataclass(frozen=True)
class BandBlock:
    """Demodulation band per channel: ``bands`` (C, 2) low/high edge, Hz."""

    bands: npt.NDArray[np.float64]
    channel_names: tuple[str, ...]
    window_seq: int
    stamp_ns: int


def band_to_msg(bands: npt.ArrayLike, *, channel_names: Sequence[str], window_seq: int,
                stamp_ns: int) -> Float32MultiArray:
    """Pack the (C, 2) demodulation bands (low, high) Hz of one window."""
    b = np.asarray(bands, dtype=np.float64).reshape(-1, 2)
    names = _check_names(channel_names, 'channel_names')
    if b.shape[0] != len(names):
        err = f'bands shape {b.shape} does not match {len(names)} channels'
        raise InputError(err)
    label = _format_kv('band_hz', {'window_seq': int(window_seq), 'stamp_ns': int(stamp_ns)})
    return _make(names, 'channel', label, b)


def msg_to_band(msg: Any) -> BandBlock:
    """Unpack a ``/bearing/band`` message."""
    label0, label1, data = _unpack(msg, BAND_TOPIC, max_cols=2)
    names = _parse_names(label0, 'channel', BAND_TOPIC)
    if len(names) != data.shape[0] or data.shape[1] != 2:
        err = f'{BAND_TOPIC}: expected {len(names)} x 2 values (got {data.shape})'
        raise InputError(err)
    kv = _parse_kv(label1, 'band_hz', BAND_TOPIC)
    return BandBlock(data.astype(np.float64), names, _get_int(kv, 'window_seq', BAND_TOPIC),
                     _get_int(kv, 'stamp_ns', BAND_TOPIC))


# ----------------------------------------------------------- fault frequency
@dataclass(frozen=True)
class FaultFrequencyBlock:
    """Decoded ``/bearing/fault_frequency``: one row per bearing.

    ``values`` (B, 4): detected Hz (NaN: no fault declared), expected Hz,
    confidence, diagnostic level (0..3).
    """

    values: npt.NDArray[np.float64]
    bearing_names: tuple[str, ...]
    window_seq: int
    stamp_ns: int

    def as_dict(self) -> dict[str, dict[str, float]]:
        """``{bearing: {'detected_hz', 'expected_hz', 'confidence', 'level'}}``."""
        return {b: dict(zip(FAULT_FIELDS, map(float, row)))
                for b, row in zip(self.bearing_names, self.values)}


def fault_frequency_to_msg(values: npt.ArrayLike, *, bearing_names: Sequence[str],
                           window_seq: int, stamp_ns: int) -> Float32MultiArray:
    """Pack (B, 4) rows ``(detected_hz, expected_hz, confidence, level)``."""
    v = np.asarray(values, dtype=np.float64).reshape(-1, len(FAULT_FIELDS))
    names = _check_names(bearing_names, 'bearing_names')
    if v.shape[0] != len(names):
        err = f'fault values shape {v.shape} does not match {len(names)} bearings'
        raise InputError(err)
    label = _format_kv('fault', {'window_seq': int(window_seq), 'stamp_ns': int(stamp_ns)})
    return _make(names, 'bearing', label, v)


def msg_to_fault_frequency(msg: Any) -> FaultFrequencyBlock:
    """Unpack a ``/bearing/fault_frequency`` message."""
    topic = FAULT_FREQUENCY_TOPIC
    label0, label1, data = _unpack(msg, topic, max_cols=len(FAULT_FIELDS))
    names = _parse_names(label0, 'bearing', topic)
    if len(names) != data.shape[0] or data.shape[1] != len(FAULT_FIELDS):
        err = f'{topic}: expected {len(names)} x {len(FAULT_FIELDS)} values (got {data.shape})'
        raise InputError(err)
    kv = _parse_kv(label1, 'fault', topic)
    return FaultFrequencyBlock(data.astype(np.float64), names, _get_int(kv, 'window_seq', topic),
                               _get_int(kv, 'stamp_ns', topic))


# -------------------------------------------------------------------- JSON
def json_to_msg(payload: Mapping[str, Any]) -> String:
    """Serialise a JSON-ready mapping into a ``std_msgs/String``."""
    return String(data=json.dumps(payload, allow_nan=True, sort_keys=True))


def msg_to_json(msg: Any, topic: str) -> dict[str, Any]:
    """Parse a ``std_msgs/String`` holding one JSON object."""
    try:
        text = msg.data
    except AttributeError:
        err = f'{topic}: not a std_msgs/String'
        raise InputError(err) from None
    try:
        value = json.loads(text)
    except (TypeError, ValueError) as exc:
        err = f'{topic}: invalid JSON ({exc})'
        raise InputError(err) from None
    if not isinstance(value, dict):
        err = f'{topic}: JSON must be an object (got {type(value).__name__})'
        raise InputError(err)
    return value


def rig_to_msg(rig: RigInfo | Mapping[str, Any]) -> String:
    """``/bearing/rig`` message from a :class:`RigInfo` or its dict (validated)."""
    info = rig if isinstance(rig, RigInfo) else RigInfo.from_dict(rig)
    return json_to_msg(info.to_dict())


def msg_to_rig(msg: Any) -> RigInfo:
    """Parse and validate a ``/bearing/rig`` message."""
    return RigInfo.from_dict(msg_to_json(msg, RIG_TOPIC))


def truth_to_msg(truth: Mapping[str, Any]) -> String:
    """``/bearing/truth`` message from ``Simulator.ground_truth()``."""
    if 'bearings' not in truth:
        err = f"ground truth lacks 'bearings' (keys: {sorted(truth)})"
        raise InputError(err)
    return json_to_msg(truth)


def msg_to_truth(msg: Any) -> dict[str, Any]:
    """Parse ``/bearing/truth``; the dict of ``Simulator.ground_truth()``."""
    truth = msg_to_json(msg, TRUTH_TOPIC)
    if not isinstance(truth.get('bearings'), dict):
        err = f"{TRUTH_TOPIC}: JSON lacks a 'bearings' object (keys: {sorted(truth)})"
        raise InputError(err)
    return truth
