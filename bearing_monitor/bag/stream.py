"""The node set's stream in a bag: read it back as blocks, write one from samples.

:func:`read_stream` decodes ``bearing/accel``, ``bearing/rig`` and
``bearing/truth`` of a bag as the nodes receive them on replay;
:func:`read_recording` concatenates the blocks into one
:class:`~bearing_monitor.core.diagnosis.recording.Recording` (``analyze`` of a
bag folder); :func:`write_stream_bag` writes samples as a bag on the node set's
topics (``import``, the sample bags). All strict: damage raises
:class:`~bearing_monitor.errors.InputError` naming the file and the problem
(``bearing-monitor bag repair`` keeps the intact part). No rclpy: messages are
built and encoded with the wire layer and rosbags.
"""

from __future__ import annotations

import itertools
import os
import pathlib
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from bearing_monitor.bag.reader import Bag, BagMessage, deserialize, open_bag, repair_hint
from bearing_monitor.bag.typestore import jazzy_typestore, serialize_cdr
from bearing_monitor.bag.writer import BagWriter, qos_profile
from bearing_monitor.core.diagnosis.recording import Recording, RecordingBearing
from bearing_monitor.core.stream.blocks import AccelBlock, RigInfo
from bearing_monitor.errors import ConfigError, InputError
from bearing_monitor.wire.arrays import Array2D, decode_accel, encode_accel
from bearing_monitor.wire.payloads import decode_rig, decode_truth, encode_rig, encode_truth
from bearing_monitor.wire.topics import (
    ACCEL,
    RIG,
    TOPIC_TYPES,
    TRUTH,
    check_namespace,
    in_namespace,
    split_namespace,
)

__all__ = ['IMPORT_EPOCH_NS', 'BagStream', 'array_cdr', 'read_recording', 'read_stream',
           'stream_namespace', 'string_cdr', 'write_stream_bag']

ACCEL_TYPE = TOPIC_TYPES[ACCEL]
RIG_TYPE = TOPIC_TYPES[RIG]
#: Bag time of the first sample of an imported or generated recording
#: (2023-11-14T22:13:20Z): fixed, so that bags regenerate identically.
IMPORT_EPOCH_NS = 1_700_000_000_000_000_000


@dataclass(frozen=True)
class BagStream:
    """The accel stream of a bag, as the nodes would receive it on replay.

    Attributes
    ----------
    path : pathlib.Path
        The bag.
    rig : RigInfo or None
        The first ``bearing/rig`` (None when the bag has none).
    blocks : tuple of AccelBlock
        In recorded order.
    log_times_ns : tuple of int
        The recording time of each block, ns.
    truth : dict or None
        The first ``bearing/truth``.
    namespace : str
        The rig namespace whose topics these are (``'/'``: the root).
    """

    path: pathlib.Path
    rig: RigInfo | None
    blocks: tuple[AccelBlock, ...]
    log_times_ns: tuple[int, ...]
    truth: dict[str, Any] | None
    namespace: str = '/'


def stream_namespace(topics: Sequence[str], namespace: str | None = None) -> str:
    """The rig namespace of a bag's stream: ``namespace`` if given, else the bag's one.

    Parameters
    ----------
    topics
        The bag's topic names.
    namespace
        The namespace asked for (``--namespace``), or None to take the one
        namespace whose ``bearing/accel`` the bag holds (``'/'`` when it holds
        none: the error then names the root topic).

    Raises
    ------
    InputError
        A namespace that is not a ROS name, or a bag holding several rigs'
        streams with none chosen (the message lists them).
    """
    if namespace is not None:
        return check_namespace(namespace)
    found = sorted({ns for ns, rel in filter(None, map(split_namespace, topics))
                    if rel == ACCEL})
    if len(found) > 1:
        msg = (f'the bag holds the streams of {len(found)} rigs ({", ".join(found)}): '
               'choose one with --namespace NS')
        raise InputError(msg)
    return found[0] if found else '/'


def _fail_on_problems(bag: Bag) -> None:
    if bag.problems:
        first = bag.problems[0]
        more = f' (and {len(bag.problems) - 1} more problem(s))' if len(bag.problems) > 1 else ''
        msg = f'{first}{more}; {repair_hint(bag.path)}'
        raise InputError(msg)


def read_stream(path: str | os.PathLike[str], *, strict: bool = True,
                require_rig: bool = True, namespace: str | None = None) -> BagStream:
    """Decode ``bearing/accel``, ``bearing/rig`` and ``bearing/truth`` of a bag.

    Parameters
    ----------
    path
        Bag folder (or ``.mcap`` file).
    strict
        Raise on any damage (default). With False, the intact part is used and
        the problems stay in the returned stream's bag (``open_bag``) only.
    require_rig
        Raise when the bag has no ``bearing/rig`` message (default). With
        False the stream's ``rig`` is None (a bag recorded with only the accel
        topic, e.g. ``ros2 bag record /rig1/bearing/accel``): the blocks still say
        their channels and sample rate, the caller supplies speed and bearing.
    namespace
        The rig namespace to read (``/rig1`` reads ``/rig1/bearing/accel`` ...);
        default: the one the bag holds (:func:`stream_namespace`).

    Raises
    ------
    InputError
        Damage (strict), an empty bag, no ``bearing/accel`` or wrong type,
        no rig metadata, undecodable messages; always naming the bag.
    """
    bag = open_bag(path)
    # The namespace is chosen from the topics the files hold too, known only once
    # they are read: a bag without metadata.yaml lists no topic before.
    accel_by_topic: dict[str, list[BagMessage]] = {}
    first: dict[str, BagMessage] = {}
    kinds: dict[str, str | None] = {}  # topic -> its node-set topic (ACCEL, RIG, ...)
    counts: dict[str, int] = {}
    for m in bag.messages():
        counts[m.topic] = counts.get(m.topic, 0) + 1
        kind = kinds.get(m.topic, '')
        if kind == '':
            split = split_namespace(m.topic)
            kind = kinds[m.topic] = split[1] if split else None
        if kind == ACCEL:
            accel_by_topic.setdefault(m.topic, []).append(m)
        elif kind in (RIG, TRUTH) and m.topic not in first:
            first[m.topic] = m
    try:
        ns = stream_namespace(sorted(set(bag.topics) | set(counts)), namespace)
    except InputError as exc:
        msg = f'{bag.path}: {exc}'
        raise InputError(msg) from None
    accel_topic, rig_topic, truth_topic = (in_namespace(t, ns) for t in (ACCEL, RIG, TRUTH))
    accel_msgs = accel_by_topic.get(accel_topic, [])
    rig_msg, truth_msg = first.get(rig_topic), first.get(truth_topic)
    bag.check_metadata(counts)
    if strict:
        _fail_on_problems(bag)
    if not counts:
        detail = f' ({bag.problems[0]})' if bag.problems else ''
        msg = f'{bag.path}: empty bag, it holds no messages{detail}'
        raise InputError(msg)
    topics = bag.topics
    accel = topics.get(accel_topic)
    if accel is None or not accel_msgs:
        msg = (f'{bag.path}: no {accel_topic} messages (topics: '
               f'{", ".join(sorted(topics)) or "none"})')
        raise InputError(msg)
    if accel.msgtype != ACCEL_TYPE:
        msg = (f'{bag.path}: {accel_topic} has message type {accel.msgtype or "(none)"!r}, '
               f'expected {ACCEL_TYPE}')
        raise InputError(msg)
    if rig_msg is None and require_rig:
        msg = (f'{bag.path}: no rig metadata (no {rig_topic} message): shaft speed and '
               'bearings of the recording are unknown')
        raise InputError(msg)
    if rig_msg is not None and rig_msg.msgtype != RIG_TYPE:
        msg = f'{bag.path}: {rig_topic} has type {rig_msg.msgtype!r}, expected {RIG_TYPE}'
        raise InputError(msg)
    try:
        rig = decode_rig(deserialize(rig_msg)) if rig_msg is not None else None
        truth = decode_truth(deserialize(truth_msg)) if truth_msg is not None else None
        blocks = tuple(decode_accel(deserialize(m)) for m in accel_msgs)
    except InputError as exc:
        msg = f'{bag.path}: {exc}'
        raise InputError(msg) from None
    return BagStream(bag.path, rig, blocks, tuple(m.log_time_ns for m in accel_msgs), truth,
                     ns)


def read_recording(path: str | os.PathLike[str], *, strict: bool = True,
                   namespace: str | None = None) -> Recording:
    """The bag's accel stream as one :class:`~bearing_monitor.core.diagnosis.recording.Recording`.

    Blocks are concatenated in sequence order; a gap in the block sequence
    numbers (lost blocks) or a change of sample rate or channels inside the
    bag is an error, since the result must be one contiguous record.

    Raises
    ------
    InputError
        See :func:`read_stream`; also sequence gaps and inconsistent blocks.
    """
    stream = read_stream(path, strict=strict, require_rig=False, namespace=namespace)
    blocks = sorted(stream.blocks, key=lambda b: b.seq)
    first = blocks[0]
    for prev, blk in itertools.pairwise(blocks):
        if blk.fs_hz != first.fs_hz or blk.channel_names != first.channel_names:
            msg = (f'{stream.path}: block seq {blk.seq} has fs_hz={blk.fs_hz} channels '
                   f'{blk.channel_names}, block seq {first.seq} had fs_hz={first.fs_hz} '
                   f'channels {first.channel_names}')
            raise InputError(msg)
        if blk.seq != prev.seq + 1:
            msg = (f'{stream.path}: accel blocks {prev.seq + 1}..{blk.seq - 1} are missing '
                   f'(sequence jumps from {prev.seq} to {blk.seq})')
            raise InputError(msg)
    data = np.concatenate([b.data for b in blocks], axis=1)
    rig = stream.rig
    if rig is None:
        # accel blocks alone: m/s^2 by the topic contract; speed and bearing from the caller
        return Recording(data=data, fs_hz=first.fs_hz,
                         channel_names=tuple(first.channel_names), units='m/s^2',
                         shaft_hz=None, bearings={}, source=str(stream.path))
    bearings: dict[str, RecordingBearing] = {}
    for name, spec in rig.bearings.items():
        bearings[name] = RecordingBearing(preset=spec['preset'], channels=list(spec['channels']))
        if 'geometry' in spec:
            bearings[name]['geometry'] = dict(spec['geometry'])
    return Recording(data=data, fs_hz=first.fs_hz, channel_names=tuple(first.channel_names),
                     units=rig.units, shaft_hz=rig.shaft_hz, bearings=bearings,
                     source=str(stream.path))


# -------------------------------------------------------------------- writing
def array_cdr(encoded: Array2D) -> bytes:
    """CDR bytes of a ``std_msgs/msg/Float32MultiArray`` from a wire-layer encoding."""
    types = jazzy_typestore().types
    dim = types['std_msgs/msg/MultiArrayDimension']
    layout = types['std_msgs/msg/MultiArrayLayout'](
        dim=[dim(label=label, size=size, stride=stride) for label, size, stride in encoded.dims],
        data_offset=0)
    msg = types['std_msgs/msg/Float32MultiArray'](
        layout=layout, data=np.frombuffer(encoded.data, dtype=np.float32))
    return serialize_cdr(msg, 'std_msgs/msg/Float32MultiArray')


def string_cdr(text: str) -> bytes:
    """CDR bytes of a ``std_msgs/msg/String``."""
    return serialize_cdr(jazzy_typestore().types['std_msgs/msg/String'](data=text),
                         'std_msgs/msg/String')


def _check_samples(data: npt.NDArray[np.float64], channel_names: Sequence[str]) -> None:
    if data.ndim != 2 or data.shape[1] < 1:
        msg = f'recording has no samples (shape {data.shape})'
        raise InputError(msg)
    bad = ~np.isfinite(data)
    if bad.any():
        ch, i = np.argwhere(bad)[0]
        msg = (f'{int(bad.sum())} non-finite sample(s), the first in channel '
               f'{channel_names[ch]!r} at sample {i} ({data[ch, i]}): a bag block may not '
               'carry NaN or Inf')
        raise InputError(msg)


def _write_blocks(bag: BagWriter, data: npt.NDArray[np.float64], *, fs_hz: float,
                  channel_names: Sequence[str], meta: Sequence[tuple[str, bytes]], block: int,
                  start_ns: int, accel_topic: str) -> None:
    """The blocks of :func:`write_stream_bag`, with the JSON topics every second."""
    n_total = data.shape[1]
    next_meta_ns = start_ns
    names = tuple(channel_names)
    # The last block may be shorter: every sample of the recording is kept.
    for k in range(-(-n_total // block)):
        end = min((k + 1) * block, n_total)
        stamp = start_ns + round((end - 1) / fs_hz * 1e9)
        while next_meta_ns <= stamp:
            for topic, cdr in meta:
                bag.write(topic, next_meta_ns, cdr)
            next_meta_ns += 1_000_000_000
        accel = AccelBlock(data[:, k * block:end], fs_hz, names, k, stamp)
        bag.write(accel_topic, stamp, array_cdr(encode_accel(accel)))


def write_stream_bag(out: str | os.PathLike[str], data: npt.ArrayLike, *, fs_hz: float,
                     channel_names: Sequence[str], rig: RigInfo | Mapping[str, Any],
                     truth: Mapping[str, Any] | None = None, block_samples: int | None = None,
                     compression: str = 'zstd', start_ns: int = IMPORT_EPOCH_NS,
                     namespace: str = '/') -> pathlib.Path:
    """Write (C, N) m/s^2 samples as a bag on the node set's topics.

    Parameters
    ----------
    out
        Bag folder to create.
    data
        Samples, m/s^2, shape (C, N).
    fs_hz
        Sample rate, Hz.
    channel_names
        C channel names.
    rig
        ``bearing/rig`` payload (validated by ``RigInfo``).
    truth
        ``bearing/truth`` payload (simulator ground truth) or None.
    block_samples
        Samples per block (default ``round(fs_hz / 10)``: 0.1 s); the last
        block holds the remainder.
    compression
        ``'zstd'`` or ``'none'``.
    start_ns
        Bag time of sample 0, ns. Block k (samples ``kB..(k+1)B-1``) is stamped
        and logged at the time of its last sample, ``start_ns + ((k+1)B - 1)/fs``;
        rig (and truth) are written at ``start_ns`` and every second after.
    namespace
        Rig namespace of the topics (``/rig1``: ``/rig1/bearing/accel`` ...).

    Returns
    -------
    pathlib.Path
        The bag folder.

    Raises
    ------
    InputError
        No samples, non-finite samples, a rig that does not validate, a
        namespace that is not a ROS name.
    ConfigError
        ``block_samples`` < 1.
    """
    samples = np.asarray(data, dtype=np.float64)
    block = int(block_samples or max(1, round(fs_hz / 10.0)))
    if block < 1:
        msg = f'block_samples must be >= 1 (got {block})'
        raise ConfigError(msg)
    _check_samples(samples, channel_names)
    rig_text = encode_rig(rig)
    truth_text = encode_truth(truth) if truth is not None else None
    accel_topic, rig_topic, truth_topic = (in_namespace(t, namespace)
                                           for t in (ACCEL, RIG, TRUTH))
    meta = [(rig_topic, string_cdr(rig_text))]
    if truth_text is not None:
        meta.append((truth_topic, string_cdr(truth_text)))
    writer = BagWriter(out, compression=compression)
    try:
        stream_qos = [qos_profile()]
        writer.add_topic(rig_topic, RIG_TYPE,
                         qos_profiles=[qos_profile(durability='transient_local')])
        if truth is not None:
            writer.add_topic(truth_topic, TOPIC_TYPES[TRUTH], qos_profiles=stream_qos)
        writer.add_topic(accel_topic, ACCEL_TYPE, qos_profiles=stream_qos)
        _write_blocks(writer, samples, fs_hz=fs_hz, channel_names=channel_names, meta=meta,
                      block=block, start_ns=start_ns, accel_topic=accel_topic)
        writer.close()
    except BaseException:
        # nothing half-written may look like a bag: the folder is new (BagWriter
        # refuses an existing one), so it goes
        writer.abort()
        shutil.rmtree(out, ignore_errors=True)
        raise
    return pathlib.Path(out)
