"""rosbag2-format MCAP writer (the layout ``ros2 bag record -s mcap`` produces on Jazzy).

A bag is a folder ``OUT/`` holding ``OUT_0.mcap`` (``OUT_1.mcap`` ... when split
by duration) and ``metadata.yaml`` (rosbag2 ``version: 9``). Each ``.mcap`` file
carries the ``ros2`` profile, one ``ros2msg`` schema per message type with the
full definition text (dependencies appended after ``=====`` separators, as
rosbag2 does), ``cdr`` channels whose metadata holds ``offered_qos_profiles``
and ``topic_type_hash``, chunks with CRC-32 of their uncompressed data, and, at
close, a ``rosbag2`` metadata record plus the summary section.

Crash safety: a chunk is closed and the file flushed to the operating system
whenever the bag time advanced ``flush_interval_s`` (default 0.5 s) since the
last flush (and whenever :meth:`BagWriter.flush` is called, e.g. from a timer
of the recorder). A recorder killed with SIGKILL therefore loses at most the
open chunk; ``bearing-monitor bag repair`` rebuilds summary and metadata from
the complete chunks. Flushing on bag time rather than wall time keeps the
output byte-for-byte reproducible for generated bags.

Rosbags' own MCAP writer is not used because it closes a chunk only past
1 MiB (about 6.5 s of 4 x 10 kHz float32 data), writes CRC 0 and writes no
``metadata.yaml`` until ``close()``.
"""

from __future__ import annotations

import functools
import math
import os
import pathlib
from dataclasses import dataclass, field
from types import TracebackType
from typing import Any, Sequence

from mcap.writer import CompressionType, Writer as McapWriter

from bearing_monitor import __version__
from bearing_monitor.errors import ConfigError, InputError

#: rosbag2 metadata version written by Jazzy (rosbag2_storage bag_metadata.hpp).
METADATA_VERSION = 9
#: "infinite" rmw duration as rosbag2 serializes it (RMW_DURATION_INFINITE).
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}
COMPRESSIONS = ('zstd', 'none')
_HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
_RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
_DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
_LIVELINESS = ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic', 'unknown',
               'best_available')


def qos_profile(*, reliability: str = 'reliable', durability: str = 'volatile',
                history: str = 'unknown', depth: int = 0,
                deadline: dict | None = None, lifespan: dict | None = None,
                liveliness: str = 'automatic',
                liveliness_lease_duration: dict | None = None,
                avoid_ros_namespace_conventions: bool = False) -> dict[str, Any]:
    """One offered QoS profile in the rosbag2 v9 form (policy names, not numbers).

    The defaults are what rosbag2 Jazzy stores for a default rclpy publisher:
    ``history: unknown, depth: 0`` (a publisher's history is not discoverable),
    reliable, volatile, infinite deadline/lifespan/lease, automatic liveliness.

    Raises
    ------
    ConfigError
        A policy name is not one rmw knows.
    """
    for name, value, allowed in (('history', history, _HISTORY),
                                 ('reliability', reliability, _RELIABILITY),
                                 ('durability', durability, _DURABILITY),
                                 ('liveliness', liveliness, _LIVELINESS)):
        if value not in allowed:
            msg = f'QoS {name} must be one of {allowed} (got {value!r})'
            raise ConfigError(msg)
    if not isinstance(depth, int) or depth < 0:
        msg = f'QoS depth must be a non-negative integer (got {depth!r})'
        raise ConfigError(msg)
    return {
        'history': history,
        'depth': depth,
        'reliability': reliability,
        'durability': durability,
        'deadline': dict(deadline or INFINITE_DURATION),
        'lifespan': dict(lifespan or INFINITE_DURATION),
        'liveliness': liveliness,
        'liveliness_lease_duration': dict(liveliness_lease_duration or INFINITE_DURATION),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


# --------------------------------------------------------------------------- YAML
# rosbag2 writes metadata.yaml with yaml-cpp: block style, list items indented
# two spaces under their key, empty strings as "", null as ~. Reproducing that
# style (rather than PyYAML's) makes our files diff cleanly against rosbag2's.

def _scalar(value: Any) -> str:
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    text = str(value)
    plain_ok = (text and text.strip() == text and not text[0] in '!&*-?[]{}|>@`"\'%#,'
                and ': ' not in text and ' #' not in text and '\n' not in text
                and text.lower() not in ('true', 'false', 'null', '~', 'yes', 'no')
                and not _looks_numeric(text))
    if plain_ok:
        return text
    escaped = text.replace('\\', '\\\\').replace('"', '\\"').replace('\n', '\\n')
    return f'"{escaped}"'


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _emit(value: Any, indent: int, lines: list[str]) -> None:
    pad = ' ' * indent
    if isinstance(value, dict):
        for key, item in value.items():
            if isinstance(item, dict) and item:
                lines.append(f'{pad}{key}:')
                _emit(item, indent + 2, lines)
            elif isinstance(item, list) and item:
                lines.append(f'{pad}{key}:')
                _emit(item, indent + 2, lines)
            elif isinstance(item, (dict, list)):
                lines.append(f'{pad}{key}: {"{}" if isinstance(item, dict) else "[]"}')
            else:
                lines.append(f'{pad}{key}: {_scalar(item)}')
    elif isinstance(value, list):
        for item in value:
            if isinstance(item, (dict, list)) and item:
                sub: list[str] = []
                _emit(item, indent + 2, sub)
                first = sub[0][indent + 2:]
                lines.append(f'{pad}- {first}')
                lines.extend(sub[1:])
            else:
                lines.append(f'{pad}- {_scalar(item)}')
    else:
        lines.append(f'{pad}{_scalar(value)}')


def dump_yaml(value: dict | list) -> str:
    """Serialize nested dicts/lists/scalars in the yaml-cpp style of rosbag2."""
    lines: list[str] = []
    _emit(value, 0, lines)
    return '\n'.join(lines) + '\n'


# --------------------------------------------------------------------------- types

@functools.lru_cache(maxsize=1)
def jazzy_typestore() -> Any:
    """rosbags' ROS 2 Jazzy type store (built once; no rclpy needed)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def type_definition(msgtype: str) -> tuple[str, str]:
    """Full ``ros2msg`` definition text and RIHS01 hash of a ROS 2 Jazzy message type.

    Uses rosbags' Jazzy type store, whose RIHS01 hashes equal the ones rclpy
    reports and rosbag2 stores (e.g. ``std_msgs/msg/String`` is
    ``RIHS01_df668c74...``).

    Raises
    ------
    InputError
        The type is not in the Jazzy type store.
    """
    store = jazzy_typestore()
    if msgtype not in store.fielddefs:
        msg = (f'message type {msgtype!r} is unknown to the ROS 2 Jazzy type store; '
               'give its definition and type hash explicitly')
        raise InputError(msg)
    text, _ = store.generate_msgdef(msgtype, ros_version=2)
    return text, store.hash_rihs01(msgtype)


@dataclass
class _Topic:
    name: str
    msgtype: str
    msgdef: str
    type_hash: str
    qos_profiles: list[dict]
    serialization_format: str = 'cdr'
    count: int = 0


@dataclass
class _File:
    path: pathlib.Path
    start_ns: int | None = None
    end_ns: int | None = None
    count: int = 0
    counts: dict[str, int] = field(default_factory=dict)


class BagWriter:
    """Write a rosbag2 (Jazzy, metadata version 9) bag with MCAP storage.

    Parameters
    ----------
    path
        Bag folder to create; must not exist (or be an empty folder).
    compression
        ``'zstd'`` (chunk compression, rosbag2's ``storage_preset_profile:
        zstd_fast`` equivalent) or ``'none'``.
    split_duration_s
        Start a new ``.mcap`` file when a message's time is this many seconds
        past the first message of the current file (``None``: one file).
    chunk_size_bytes
        Close a chunk once its uncompressed size exceeds this.
    flush_interval_s
        Close the chunk and flush the file once the bag time advanced this much
        since the last flush; bounds what a SIGKILL loses.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / 'demo'
    >>> with BagWriter(out) as bag:
    ...     bag.add_topic('/chatter', 'std_msgs/msg/String')
    ...     cdr = b'\\x00\\x01\\x00\\x00' + b'\\x03\\x00\\x00\\x00hi\\x00'
    ...     bag.write('/chatter', 1_000_000_000, cdr)
    >>> sorted(p.name for p in out.iterdir())
    ['demo_0.mcap', 'metadata.yaml']
    """

    def __init__(self, path: str | os.PathLike, *, compression: str = 'zstd',
                 split_duration_s: float | None = None, chunk_size_bytes: int = 256 * 1024,
                 flush_interval_s: float = 0.5) -> None:
        if compression not in COMPRESSIONS:
            msg = f'compression must be one of {COMPRESSIONS} (got {compression!r})'
            raise ConfigError(msg)
        if split_duration_s is not None and not (math.isfinite(split_duration_s)
                                                 and split_duration_s > 0):
            msg = f'split_duration_s must be a positive number of seconds (got {split_duration_s})'
            raise ConfigError(msg)
        if not (math.isfinite(flush_interval_s) and flush_interval_s > 0):
            msg = f'flush_interval_s must be positive (got {flush_interval_s})'
            raise ConfigError(msg)
        if chunk_size_bytes < 1024:
            msg = f'chunk_size_bytes must be at least 1024 (got {chunk_size_bytes})'
            raise ConfigError(msg)
        self.path = pathlib.Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            msg = f'{self.path} exists already and is not an empty folder; not overwriting'
            raise InputError(msg)
        self.path.mkdir(parents=True, exist_ok=True)
        self.compression = compression
        self.split_ns = None if split_duration_s is None else int(round(split_duration_s * 1e9))
        self.chunk_size_bytes = int(chunk_size_bytes)
        self.flush_ns = int(round(flush_interval_s * 1e9))
        self._topics: dict[str, _Topic] = {}
        self._files: list[_File] = []
        self._writer: McapWriter | None = None
        self._stream = None
        self._channel_ids: dict[str, int] = {}
        self._last_flush_ns: int | None = None
        self._closed = False
        self._open_file()

    # ----------------------------------------------------------------- public API
    @property
    def topics(self) -> dict[str, str]:
        """Topic name -> message type of every topic added so far."""
        return {name: t.msgtype for name, t in self._topics.items()}

    def add_topic(self, name: str, msgtype: str, *, qos_profiles: Sequence[dict] = (),
                  msgdef: str | None = None, type_hash: str | None = None) -> None:
        """Declare a topic before writing to it.

        Parameters
        ----------
        name, msgtype
            Topic name (``/bearing/accel``) and ROS 2 type (``std_msgs/msg/String``).
        qos_profiles
            Offered QoS profiles of the recorded publishers (see :func:`qos_profile`);
            ``play`` re-offers the first one.
        msgdef, type_hash
            Definition text and RIHS01 hash; looked up in the Jazzy type store
            when omitted. Give ``msgdef=''`` and ``type_hash=''`` for a type
            nothing here knows: its bytes are stored, readers are told the
            definition is missing.
        """
        self._check_open()
        if not name.startswith('/'):
            msg = f'topic name must be absolute, starting with "/" (got {name!r})'
            raise ConfigError(msg)
        if msgtype.count('/') != 2:
            msg = f'message type must look like "pkg/msg/Type" (got {msgtype!r})'
            raise ConfigError(msg)
        if name in self._topics:
            if self._topics[name].msgtype != msgtype:
                msg = (f'topic {name} was added as {self._topics[name].msgtype}, '
                       f'cannot add it again as {msgtype}')
                raise ConfigError(msg)
            return
        if msgdef is None or type_hash is None:
            found_def, found_hash = type_definition(msgtype)
            msgdef = found_def if msgdef is None else msgdef
            type_hash = found_hash if type_hash is None else type_hash
        topic = _Topic(name, msgtype, msgdef, type_hash, [dict(q) for q in qos_profiles])
        self._topics[name] = topic
        self._register(topic)

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Append one serialized (CDR) message received at ``timestamp_ns`` (ns since epoch)."""
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            msg = f'topic {topic} was not added to bag {self.path} (call add_topic first)'
            raise ConfigError(msg)
        timestamp_ns = int(timestamp_ns)
        current = self._files[-1]
        if (self.split_ns is not None and current.start_ns is not None
                and timestamp_ns - current.start_ns >= self.split_ns):
            self.split()
            current = self._files[-1]
        # Close the chunk before a message that is flush_interval past the
        # last flush, so that a chunk spans less than flush_interval of bag time.
        if self._last_flush_ns is None:
            self._last_flush_ns = timestamp_ns
        elif timestamp_ns - self._last_flush_ns >= self.flush_ns:
            self.flush()
            self._last_flush_ns = timestamp_ns
        assert self._writer is not None
        self._writer.add_message(self._channel_ids[topic], log_time=timestamp_ns,
                                 data=bytes(data), publish_time=timestamp_ns)
        entry.count += 1
        current.count += 1
        current.counts[topic] = current.counts.get(topic, 0) + 1
        current.start_ns = timestamp_ns if current.start_ns is None else min(current.start_ns,
                                                                             timestamp_ns)
        current.end_ns = timestamp_ns if current.end_ns is None else max(current.end_ns,
                                                                         timestamp_ns)

    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the OS."""
        if self._writer is not None and not self._closed:
            self._writer.flush()

    def close(self) -> None:
        """Finish the current file (summary, ``rosbag2`` record) and write ``metadata.yaml``."""
        if self._closed:
            return
        self._finish_file()
        self._closed = True
        self._write_metadata()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # ----------------------------------------------------------------- internals
    def _check_open(self) -> None:
        if self._closed:
            msg = f'bag {self.path} is closed'
            raise InputError(msg)

    def _open_file(self) -> None:
        index = len(self._files)
        path = self.path / f'{self.path.name}_{index}.mcap'
        self._stream = open(path, 'wb')  # noqa: SIM115 (closed in _finish_file)
        compression = CompressionType.ZSTD if self.compression == 'zstd' else CompressionType.NONE
        self._writer = McapWriter(self._stream, chunk_size=self.chunk_size_bytes,
                                  compression=compression, enable_crcs=True,
                                  enable_data_crcs=True)
        self._writer.start(profile='ros2', library=f'bearing_monitor {__version__}')
        self._files.append(_File(path))
        self._channel_ids = {}
        self._schema_ids: dict[str, int] = {}
        for topic in self._topics.values():
            self._register(topic)

    def _register(self, topic: _Topic) -> None:
        assert self._writer is not None
        # A type without known definition still gets a schema record (empty
        # data) so that the type name survives in the .mcap file itself.
        schema_id = self._schema_ids.get(topic.msgtype)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                name=topic.msgtype, encoding='ros2msg', data=topic.msgdef.encode())
            self._schema_ids[topic.msgtype] = schema_id
        metadata = {'offered_qos_profiles': _qos_string(topic.qos_profiles),
                    'topic_type_hash': topic.type_hash}
        self._channel_ids[topic.name] = self._writer.register_channel(
            topic=topic.name, message_encoding=topic.serialization_format,
            schema_id=schema_id, metadata=metadata)

    def _finish_file(self) -> None:
        assert self._writer is not None and self._stream is not None
        info = self._metadata_dict()['rosbag2_bagfile_information']
        self._writer.add_metadata('rosbag2', {'serialized_metadata': dump_yaml(info).rstrip()})
        self._writer.finish()
        self._stream.close()
        self._writer = None
        self._stream = None

    def split(self) -> None:
        """Finish the current ``.mcap`` file and continue in the next one."""
        self._check_open()
        self._finish_file()
        self._write_metadata()
        self._open_file()

    def _metadata_dict(self) -> dict:
        starts = [f.start_ns for f in self._files if f.start_ns is not None]
        ends = [f.end_ns for f in self._files if f.end_ns is not None]
        start = min(starts) if starts else 0
        duration = (max(ends) - start) if ends else 0
        files = []
        for f in self._files:
            f_start = f.start_ns if f.start_ns is not None else 0
            files.append({
                'path': f.path.name,
                'starting_time': {'nanoseconds_since_epoch': f_start},
                'duration': {'nanoseconds': (f.end_ns - f_start) if f.end_ns else 0},
                'message_count': f.count,
            })
        return {'rosbag2_bagfile_information': {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': sum(t.count for t in self._topics.values()),
            'topics_with_message_count': [
                {'topic_metadata': {
                    'name': t.name,
                    'type': t.msgtype,
                    'serialization_format': t.serialization_format,
                    'offered_qos_profiles': t.qos_profiles,
                    'type_description_hash': t.type_hash,
                }, 'message_count': t.count}
                for t in self._topics.values()],
            # Chunk compression is internal to MCAP; rosbag2 then leaves both empty.
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [f.path.name for f in self._files],
            'files': files,
            'custom_data': None,
            'ros_distro': 'jazzy',
        }}

    def _write_metadata(self) -> None:
        tmp = self.path / 'metadata.yaml.tmp'
        tmp.write_text(dump_yaml(self._metadata_dict()), encoding='utf-8')
        tmp.replace(self.path / 'metadata.yaml')


def _qos_string(profiles: list[dict]) -> str:
    """The channel-metadata form of offered QoS: the v9 YAML list as one string."""
    if not profiles:
        return ''
    return dump_yaml(profiles).rstrip('\n')

