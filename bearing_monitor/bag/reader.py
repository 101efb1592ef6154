"""Tolerant reader of rosbag2-format MCAP bags.

The ``.mcap`` files are read front to back record by record (the MCAP recovery
strategy), so a file without footer and summary (recorder killed), a
truncated file, or a chunk whose CRC-32 does not match (a flipped byte) still
gives every intact message; what is wrong is collected in
:attr:`Bag.problems`, one sentence each naming the file. ``metadata.yaml`` is
read when present and valid, and cross-checked against what the files hold.

:func:`read_recording` (used by ``load_recording`` / ``analyze`` for a bag
folder) and :func:`read_stream` are strict: any damage raises
:class:`~bearing_monitor.errors.InputError` naming the file and the problem
(``bearing-monitor bag repair`` keeps the intact part).
"""

from __future__ import annotations

import io
import os
import pathlib
import re
import struct
import zlib
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator

import numpy as np

from bearing_monitor.errors import InputError

ACCEL_TYPE = 'std_msgs/msg/Float32MultiArray'
RIG_TYPE = 'std_msgs/msg/String'
_MCAP_MAGIC = b'\x89MCAP0\r\n'


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    msgtype: str
    message_count: int
    qos_profiles: tuple[dict, ...]
    type_hash: str
    msgdef: str

    @property
    def known_type(self) -> bool:
        """True when the message type can be decoded (Jazzy type store or bag schema)."""
        return _typestore_has(self.msgtype) or bool(self.msgdef)


@dataclass(frozen=True)
class BagMessage:
    """One serialized message as stored (``data`` is the CDR bytes)."""

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


@dataclass
class _Channel:
    topic: str
    msgtype: str
    msgdef: str
    qos_profiles: tuple[dict, ...]
    type_hash: str


@dataclass
class Bag:
    """A bag folder opened for reading (see :func:`open_bag`).

    Attributes
    ----------
    path : pathlib.Path
        The bag folder (or the single ``.mcap`` file given).
    files : list of pathlib.Path
        Its ``.mcap`` files, in recording order.
    metadata : dict or None
        ``rosbag2_bagfile_information`` of ``metadata.yaml``; None when missing
        or unreadable.
    problems : list of str
        Damage found so far (metadata problems at open, data problems once
        :meth:`messages` or :meth:`scan` ran), each naming the file.
    """

    path: pathlib.Path
    files: list[pathlib.Path]
    metadata: dict | None
    problems: list[str] = field(default_factory=list)
    _channels: dict[str, _Channel] = field(default_factory=dict)
    _counts: dict[str, int] | None = None
    _times: tuple[int, int] | None = None

    # ------------------------------------------------------------------ iteration
    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Every intact message (of ``topics`` when given) in file order.

        Damage met on the way is appended to :attr:`problems`; iteration stops
        at the end of each file's readable part.
        """
        for _, msg in self.file_messages(topics):
            yield msg

    def file_messages(self, topics: Iterable[str] | None = None,
                      ) -> Iterator[tuple[pathlib.Path, BagMessage]]:
        """Like :meth:`messages`, each message with the ``.mcap`` file holding it."""
        wanted = None if topics is None else set(topics)
        seen = set(self.problems)
        for path in self.files:
            problems: list[str] = []
            for channel, log_time, data in _scan_file(path, problems, self._channels):
                if wanted is None or channel.topic in wanted:
                    yield path, BagMessage(channel.topic, channel.msgtype, log_time, data)
            for p in problems:
                if p not in seen:
                    seen.add(p)
                    self.problems.append(p)

    def scan(self) -> None:
        """Read everything once: fill topics, counts, time range and :attr:`problems`."""
        counts: dict[str, int] = {}
        first, last = None, None
        for msg in self.messages():
            counts[msg.topic] = counts.get(msg.topic, 0) + 1
            first = msg.log_time_ns if first is None else min(first, msg.log_time_ns)
            last = msg.log_time_ns if last is None else max(last, msg.log_time_ns)
        self._counts = counts
        self._times = None if first is None else (first, last)
        if self.metadata is not None:
            self._check_counts(counts)

    def _check_counts(self, counts: dict[str, int]) -> None:
        meta = self.metadata or {}
        for entry in meta.get('topics_with_message_count') or []:
            try:
                name = entry['topic_metadata']['name']
                listed = int(entry['message_count'])
            except (KeyError, TypeError, ValueError):
                continue
            found = counts.get(name, 0)
            text = (f'{self.path / "metadata.yaml"}: lists {listed} messages on {name}, '
                    f'the .mcap files hold {found} readable ones')
            if listed != found and text not in self.problems:
                self.problems.append(text)

    # ------------------------------------------------------------------ summary
    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topic name -> :class:`TopicInfo` (counts are the readable messages after
        :meth:`scan`, else the metadata's)."""
        out: dict[str, TopicInfo] = {}
        meta_counts: dict[str, int] = {}
        for entry in (self.metadata or {}).get('topics_with_message_count') or []:
            try:
                tm = entry['topic_metadata']
                meta_counts[tm['name']] = int(entry.get('message_count', 0))
                qos = tm.get('offered_qos_profiles') or []
                if isinstance(qos, str):
                    qos = _parse_qos_text(qos)
                qos = [q for q in qos if isinstance(q, dict)]
                out[tm['name']] = TopicInfo(tm['name'], str(tm['type']), meta_counts[tm['name']],
                                            tuple(qos), str(tm.get('type_description_hash', '')),
                                            '')
            except (KeyError, TypeError, ValueError, AttributeError):
                continue
        for ch in self._channels.values():
            # The .mcap channel wins; metadata fills what a foreign writer left out.
            meta = out.get(ch.topic)
            out[ch.topic] = TopicInfo(
                ch.topic, ch.msgtype or (meta.msgtype if meta else ''),
                meta_counts.get(ch.topic, 0), ch.qos_profiles or (meta.qos_profiles if meta
                                                                  else ()),
                ch.type_hash or (meta.type_hash if meta else ''), ch.msgdef)
        if self._counts is not None:
            out = {k: TopicInfo(v.name, v.msgtype, self._counts.get(k, 0), v.qos_profiles,
                                v.type_hash, v.msgdef) for k, v in out.items()}
        return out

    @property
    def message_count(self) -> int:
        """Readable messages after :meth:`scan`, else what the metadata says."""
        if self._counts is not None:
            return sum(self._counts.values())
        return int((self.metadata or {}).get('message_count', 0) or 0)

    @property
    def time_range_ns(self) -> tuple[int, int] | None:
        """(first, last) message time, ns since epoch, after :meth:`scan`."""
        return self._times


# --------------------------------------------------------------------- opening

def open_bag(path: str | os.PathLike) -> Bag:
    """Open a bag folder (or one ``.mcap`` file) for tolerant reading.

    Raises
    ------
    InputError
        The path does not exist, is neither a folder nor an ``.mcap`` file, or
        the folder holds neither ``metadata.yaml`` nor any ``.mcap`` file, or
        the metadata names a storage other than MCAP.
    """
    path = pathlib.Path(path)
    if not path.exists():
        msg = f'{path}: no such bag (folder or .mcap file)'
        raise InputError(msg)
    if path.is_file():
        if path.suffix != '.mcap':
            msg = f'{path}: not a bag (expected a bag folder or an .mcap file)'
            raise InputError(msg)
        return Bag(path, [path], None)
    meta_path = path / 'metadata.yaml'
    found = sorted(path.glob('*.mcap'), key=_file_order)
    if not meta_path.exists() and not found:
        msg = f'{path}: not a bag (no metadata.yaml and no .mcap file inside)'
        raise InputError(msg)
    problems: list[str] = []
    metadata = None
    if not meta_path.exists():
        problems.append(f'{meta_path}: missing (recording was not closed properly); '
                        'reading the .mcap files directly')
    else:
        metadata = _load_metadata(meta_path, problems)
    files = found
    if metadata is not None:
        storage = metadata.get('storage_identifier')
        if storage != 'mcap':
            msg = f'{meta_path}: storage_identifier is {storage!r}; only MCAP bags are supported'
            raise InputError(msg)
        listed = metadata.get('relative_file_paths') or []
        files = []
        for rel in listed:
            f = path / str(rel)
            if f.exists():
                files.append(f)
            else:
                problems.append(f'{meta_path}: lists {rel}, which does not exist')
        for f in found:
            if f not in files:
                problems.append(f'{f}: not listed in metadata.yaml; read anyway')
                files.append(f)
    if not files:
        problems.append(f'{path}: no .mcap file to read')
    return Bag(path, files, metadata, problems)


def _file_order(p: pathlib.Path) -> tuple[int, str]:
    m = re.search(r'_(\d+)\.mcap$', p.name)
    return (int(m.group(1)) if m else -1, p.name)


_REQUIRED_KEYS = ('version', 'storage_identifier', 'relative_file_paths',
                  'topics_with_message_count', 'message_count')


def _load_metadata(meta_path: pathlib.Path, problems: list[str]) -> dict | None:
    import yaml

    try:
        text = meta_path.read_text(encoding='utf-8')
        doc = yaml.safe_load(text)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        problems.append(f'{meta_path}: corrupt, not valid YAML{where} ({detail}); '
                        'reading the .mcap files directly')
        return None
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        problems.append(f'{meta_path}: corrupt, no rosbag2_bagfile_information mapping; '
                        'reading the .mcap files directly')
        return None
    missing = [k for k in _REQUIRED_KEYS if k not in info]
    if missing:
        problems.append(f'{meta_path}: corrupt, lacks {", ".join(missing)}; '
                        'reading the .mcap files directly')
        return None
    bad = _metadata_type_error(info)
    if bad:
        problems.append(f'{meta_path}: corrupt, {bad}; reading the .mcap files directly')
        return None
    version = info.get('version')
    if not isinstance(version, int) or not 1 <= version <= 9:
        problems.append(f'{meta_path}: unsupported rosbag2 metadata version {version!r} '
                        '(this reader knows 1..9)')
    return info


def _metadata_type_error(info: dict) -> str:
    """What is structurally wrong with ``rosbag2_bagfile_information`` ('' if nothing)."""
    def is_int(v: Any) -> bool:
        return isinstance(v, int) and not isinstance(v, bool) and v >= 0

    if not isinstance(info['storage_identifier'], str):
        return f'storage_identifier is not a string (got {info["storage_identifier"]!r})'
    paths = info['relative_file_paths']
    if not isinstance(paths, list) or not all(isinstance(p, str) for p in paths):
        return f'relative_file_paths is not a list of file names (got {paths!r})'
    if not is_int(info['message_count']):
        return f'message_count is not a count (got {info["message_count"]!r})'
    topics = info['topics_with_message_count']
    if topics is None:
        return ''
    if not isinstance(topics, list):
        return f'topics_with_message_count is not a list (got {topics!r})'
    for i, entry in enumerate(topics):
        tm = entry.get('topic_metadata') if isinstance(entry, dict) else None
        if not isinstance(tm, dict):
            return f'topics_with_message_count[{i}] has no topic_metadata mapping'
        for key in ('name', 'type'):
            if not isinstance(tm.get(key), str):
                return (f'topics_with_message_count[{i}] {key} is not a string '
                        f'(got {tm.get(key)!r})')
        if not is_int(entry.get('message_count')):
            return (f'topics_with_message_count[{i}] message_count is not a count '
                    f'(got {entry.get("message_count")!r})')
        qos = tm.get('offered_qos_profiles')
        if qos is not None and not isinstance(qos, (str, list)):
            return f'offered_qos_profiles of {tm["name"]} is neither a list nor a string'
    return ''


def _parse_qos_text(text: str) -> list[dict]:
    import yaml

    if not text:
        return []
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return [q for q in value if isinstance(q, dict)] if isinstance(value, list) else []


# --------------------------------------------------------------------- scanning

def _scan_file(path: pathlib.Path, problems: list[str],
               channels_by_topic: dict[str, _Channel]) -> Iterator[tuple[_Channel, int, bytes]]:
    """Yield (channel, log_time_ns, data) of every intact message of one file.

    Implements the MCAP format's recovery reading: records are parsed from the
    start, chunks are decompressed and their CRC checked one by one; a bad
    chunk is skipped (its message indexes tell how many messages it held), a
    cut record ends the file.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Chunk, DataEnd, Footer, Message, MessageIndex, Schema
    from mcap.stream_reader import CRCValidationError, StreamReader

    try:
        size = path.stat().st_size
        stream = open(path, 'rb')  # noqa: SIM115 (closed in finally)
    except OSError as exc:
        problems.append(f'{path}: cannot be read ({exc.strerror})')
        return
    schemas: dict[int, Schema] = {}
    channels: dict[int, _Channel] = {}
    unknown_ids: dict[int, int] = {}
    bad_chunk = False
    lost = 0
    chunks = 0
    try:
        if size < len(_MCAP_MAGIC) or stream.read(len(_MCAP_MAGIC)) != _MCAP_MAGIC:
            problems.append(f'{path}: not an MCAP file (bad magic bytes)' if size
                            else f'{path}: empty file (0 bytes)')
            return
        stream.seek(0)
        reader = StreamReader(stream, emit_chunks=True, record_size_limit=size)
        records = reader.records
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except (McapError, struct.error, ValueError, UnicodeDecodeError, MemoryError,
                    EOFError) as exc:
                at = stream.tell()
                if at >= size:
                    if chunks:
                        problems.append(
                            f'{path}: ends without footer and summary after {chunks} '
                            'complete chunk(s) (the writer did not finish, e.g. it was '
                            'killed, or the file was cut); the complete chunks were read')
                    else:
                        problems.append(f'{path}: truncated before the first complete chunk '
                                        '(no message readable)')
                else:
                    problems.append(f'{path}: corrupt record near byte {at} ({exc}); '
                                    'the rest of the file is unreadable')
                break
            if isinstance(record, MessageIndex):
                if bad_chunk:
                    lost += len(record.records)
                continue
            bad_chunk = False
            if isinstance(record, Chunk):
                try:
                    inner = _chunk_records(record)
                except CRCValidationError:
                    problems.append(
                        f'{path}: chunk {chunks + 1} (messages at {record.message_start_time}'
                        f'..{record.message_end_time} ns) fails its CRC-32 check (corrupt '
                        'bytes); its messages are skipped')
                    bad_chunk = True
                    chunks += 1
                    continue
                except Exception as exc:  # noqa: BLE001 (zstd/lz4 raise their own types)
                    problems.append(f'{path}: chunk {chunks + 1} cannot be decompressed '
                                    f'({type(exc).__name__}: {exc}); its messages are skipped')
                    bad_chunk = True
                    chunks += 1
                    continue
                chunks += 1
            elif isinstance(record, (Footer, DataEnd)):
                inner = []
            else:
                inner = [record]
            for rec in inner:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = _make_channel(rec, schemas)
                    channels_by_topic.setdefault(channels[rec.id].topic, channels[rec.id])
                elif isinstance(rec, tuple):  # (channel_id, log_time, data) from a chunk
                    ch = channels.get(rec[0])
                    if ch is None:
                        unknown_ids[rec[0]] = unknown_ids.get(rec[0], 0) + 1
                        continue
                    yield ch, rec[1], rec[2]
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is None:
                        unknown_ids[rec.channel_id] = unknown_ids.get(rec.channel_id, 0) + 1
                        continue
                    yield ch, rec.log_time, rec.data
    finally:
        stream.close()
        if lost:
            problems.append(f'{path}: {lost} message(s) lost in corrupt chunk(s)')
        for cid, n in unknown_ids.items():
            problems.append(f'{path}: {n} message(s) on channel id {cid}, whose definition '
                            'is missing (it was in a corrupt part)')


_MSG_HEADER = struct.Struct('<HIQQ')  # channel id, sequence, log time, publish time
_RECORD_HEADER = struct.Struct('<BQ')  # opcode, length


def _chunk_records(chunk: Any) -> list:
    """Records of a chunk: Schema/Channel objects and (channel_id, log_time, data) tuples.

    Decompresses and checks the CRC-32 as :func:`mcap.stream_reader.breakup_chunk`
    does, then slices the message records directly (faster than building
    ``mcap`` Message objects; see benchmarks/bags.py).

    Raises
    ------
    mcap.stream_reader.CRCValidationError
        The uncompressed data does not match the chunk's CRC.
    """
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Schema
    from mcap.stream_reader import CRCValidationError, get_chunk_data_stream

    if chunk.compression == '':
        data = bytes(chunk.data)
    elif chunk.compression == 'zstd':
        import zstandard

        data = zstandard.decompress(chunk.data, chunk.uncompressed_size)
    else:
        stream, _ = get_chunk_data_stream(chunk, validate_crc=False)
        data = stream.read(chunk.uncompressed_size) if chunk.uncompressed_size else b''
    if chunk.uncompressed_crc != 0:
        crc = zlib.crc32(data)
        if crc != chunk.uncompressed_crc:
            raise CRCValidationError(expected=chunk.uncompressed_crc, actual=crc, record=chunk)
    out: list = []
    pos, end = 0, len(data)
    view = memoryview(data)
    while pos + 9 <= end:
        opcode, length = _RECORD_HEADER.unpack_from(data, pos)
        body = pos + 9
        stop = body + length
        if stop > end:
            msg = f'record of {length} bytes overruns its chunk'
            raise ValueError(msg)
        if opcode == 0x05:
            channel_id, _, log_time, _ = _MSG_HEADER.unpack_from(data, body)
            out.append((channel_id, log_time, bytes(view[body + 22:stop])))
        elif opcode in (0x03, 0x04):
            rs = ReadDataStream(io.BytesIO(data[body:stop]))
            out.append(Schema.read(rs) if opcode == 0x03 else Channel.read(rs))
        pos = stop
    return out


def _make_channel(rec: Any, schemas: dict[int, Any]) -> _Channel:
    schema = schemas.get(rec.schema_id)
    msgtype = schema.name if schema is not None else ''
    msgdef = schema.data.decode('utf-8', 'replace') if schema is not None else ''
    meta = dict(rec.metadata or {})
    return _Channel(rec.topic, msgtype, msgdef,
                    tuple(_parse_qos_text(meta.get('offered_qos_profiles', ''))),
                    meta.get('topic_type_hash', ''))


# --------------------------------------------------------------------- decoding

def _typestore():
    from bearing_monitor.bag.writer import jazzy_typestore

    return jazzy_typestore()


def _typestore_has(msgtype: str) -> bool:
    return msgtype in _typestore().fielddefs


def deserialize(msg: BagMessage) -> Any:
    """Decode one message with the Jazzy type store (rosbags), no rclpy needed.

    Raises
    ------
    InputError
        Unknown type, or bytes that are not a valid CDR message of it.
    """
    if not _typestore_has(msg.msgtype):
        err = (f'{msg.topic}: message type {msg.msgtype or "(none)"!r} is unknown '
               '(not a ROS 2 Jazzy type); cannot decode it')
        raise InputError(err)
    try:
        return _typestore().deserialize_cdr(msg.data, msg.msgtype)
    except Exception as exc:  # noqa: BLE001 (rosbags raises assorted errors on bad bytes)
        err = (f'{msg.topic}: message at {msg.log_time_ns} ns is not a valid '
               f'{msg.msgtype} ({type(exc).__name__}: {exc})')
        raise InputError(err) from None


def serialize(obj: Any, msgtype: str) -> bytes:
    """CDR bytes of a rosbags message object (``typestore.types[msgtype](...)``)."""
    return bytes(_typestore().serialize_cdr(obj, msgtype))


def message_class(msgtype: str) -> Any:
    """The rosbags dataclass of a Jazzy message type (to build messages without rclpy)."""
    return _typestore().types[msgtype]


@dataclass(frozen=True)
class BagStream:
    """The accel stream of a bag, as the nodes would receive it on replay.

    ``blocks`` are :class:`bearing_monitor.core.streaming.AccelBlock` in
    recorded order; ``rig`` the first ``/bearing/rig``
    (:class:`~bearing_monitor.core.streaming.RigInfo`); ``truth`` the first
    ``/bearing/truth`` dict or None; ``log_times_ns`` the recording time of
    each block.
    """

    path: pathlib.Path
    rig: Any
    blocks: tuple[Any, ...]
    log_times_ns: tuple[int, ...]
    truth: dict | None


def _fail_on_problems(bag: Bag) -> None:
    if bag.problems:
        first = bag.problems[0]
        more = f' (and {len(bag.problems) - 1} more problem(s))' if len(bag.problems) > 1 else ''
        msg = f'{first}{more}; {repair_hint(bag.path)}'
        raise InputError(msg)


def repair_hint(path: str | pathlib.Path) -> str:
    """How to recover a damaged bag at ``path`` (``bag repair`` takes a bag folder)."""
    p = pathlib.Path(path)
    if p.is_file():
        return (f'`bearing-monitor bag repair` keeps the intact part of a bag folder: put '
                f'{p.name} in a folder of its own and repair that folder')
    return f'`bearing-monitor bag repair {p}` keeps the intact part'


def read_stream(path: str | os.PathLike, *, strict: bool = True,
                require_rig: bool = True) -> BagStream:
    """Decode ``/bearing/accel``, ``/bearing/rig`` and ``/bearing/truth`` of a bag.

    Parameters
    ----------
    path
        Bag folder (or ``.mcap`` file).
    strict
        Raise on any damage (default). With False, the intact part is used and
        the problems stay in the returned stream's bag (``open_bag``) only.
    require_rig
        Raise when the bag has no ``/bearing/rig`` message (default). With
        False the stream's ``rig`` is None (a bag recorded with only the accel
        topic, e.g. ``ros2 bag record /bearing/accel``): the blocks still say
        their channels and sample rate, the caller supplies speed and bearing.

    Raises
    ------
    InputError
        Damage (strict), an empty bag, no ``/bearing/accel`` or wrong type,
        no rig metadata, undecodable messages; always naming the bag.
    """
    from bearing_monitor import msgs

    bag = open_bag(path)
    accel_msgs: list[BagMessage] = []
    rig_msg = truth_msg = None
    counts: dict[str, int] = {}
    for m in bag.messages():
        counts[m.topic] = counts.get(m.topic, 0) + 1
        if m.topic == msgs.ACCEL_TOPIC:
            accel_msgs.append(m)
        elif m.topic == msgs.RIG_TOPIC and rig_msg is None:
            rig_msg = m
        elif m.topic == msgs.TRUTH_TOPIC and truth_msg is None:
            truth_msg = m
    if bag.metadata is not None:
        bag._check_counts(counts)
    if strict:
        _fail_on_problems(bag)
    if not counts:
        detail = f' ({bag.problems[0]})' if bag.problems else ''
        msg = f'{bag.path}: empty bag, it holds no messages{detail}'
        raise InputError(msg)
    topics = bag.topics
    accel = topics.get(msgs.ACCEL_TOPIC)
    if accel is None or not accel_msgs:
        msg = (f'{bag.path}: no {msgs.ACCEL_TOPIC} messages (topics: '
               f'{", ".join(sorted(topics)) or "none"})')
        raise InputError(msg)
    if accel.msgtype != ACCEL_TYPE:
        msg = (f'{bag.path}: {msgs.ACCEL_TOPIC} has message type {accel.msgtype or "(none)"!r}, '
               f'expected {ACCEL_TYPE}')
        raise InputError(msg)
    if rig_msg is None and require_rig:
        msg = (f'{bag.path}: no rig metadata (no {msgs.RIG_TOPIC} message): shaft speed and '
               'bearings of the recording are unknown')
        raise InputError(msg)
    if rig_msg is not None and rig_msg.msgtype != RIG_TYPE:
        msg = f'{bag.path}: {msgs.RIG_TOPIC} has type {rig_msg.msgtype!r}, expected {RIG_TYPE}'
        raise InputError(msg)
    try:
        rig = msgs.msg_to_rig(deserialize(rig_msg)) if rig_msg is not None else None
        truth = msgs.msg_to_truth(deserialize(truth_msg)) if truth_msg is not None else None
        blocks = tuple(msgs.msg_to_accel(deserialize(m)) for m in accel_msgs)
    except InputError as exc:
        msg = f'{bag.path}: {exc}'
        raise InputError(msg) from None
    return BagStream(bag.path, rig, blocks, tuple(m.log_time_ns for m in accel_msgs), truth)


def read_recording(path: str | os.PathLike, *, strict: bool = True):
    """The bag's accel stream as a :class:`bearing_monitor.recording.Recording`.

    Blocks are concatenated in sequence order; a gap in the block sequence
    numbers (lost blocks) or a change of sample rate or channels inside the
    bag is an error, since the result must be one contiguous record.

    Raises
    ------
    InputError
        See :func:`read_stream`; also sequence gaps and inconsistent blocks.
    """
    stream = read_stream(path, strict=strict, require_rig=False)
    blocks = sorted(stream.blocks, key=lambda b: b.seq)
    first = blocks[0]
    for prev, blk in zip(blocks, blocks[1:]):
        if blk.fs_hz != first.fs_hz or blk.channel_names != first.channel_names:
            msg = (f'{stream.path}: block seq {blk.seq} has fs_hz={blk.fs_hz} channels '
                   f'{blk.channel_names}, block seq {first.seq} had fs_hz={first.fs_hz} '
                   f'channels {first.channel_names}')
            raise InputError(msg)
        if blk.seq != prev.seq + 1:
            msg = (f'{stream.path}: accel blocks {prev.seq + 1}..{blk.seq - 1} are missing '
                   f'(sequence jumps from {prev.seq} to {blk.seq})')
            raise InputError(msg)
    from bearing_monitor.recording import Recording

    data = np.concatenate([b.data for b in blocks], axis=1)
    rig = stream.rig
    if rig is None:
        # accel blocks alone: m/s^2 by the topic contract; speed and bearing from the caller
        return Recording(data=data, fs_hz=first.fs_hz,
                         channel_names=tuple(first.channel_names), units='m/s^2',
                         shaft_hz=None, bearings={}, source=str(stream.path))
    bearings = {name: {'preset': spec['preset'], 'channels': list(spec['channels'])}
                for name, spec in rig.bearings.items()}
    return Recording(data=data, fs_hz=first.fs_hz, channel_names=tuple(first.channel_names),
                     units=rig.units, shaft_hz=rig.shaft_hz, bearings=bearings,
                     source=str(stream.path))

