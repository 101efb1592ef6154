"""Reading MCAP files record by record, as the MCAP recovery strategy does.

A file without footer and summary (recorder killed), a truncated file, or a
chunk whose CRC-32 does not match (a flipped byte) still gives every intact
message; each problem met is one sentence naming the file (and the byte
offset where it matters).

The records are parsed here rather than by ``mcap.stream_reader`` so that
every length, size and count a file claims is checked against
:mod:`bearing_monitor.bag.limits` before anything is allocated: a record
claiming gigabytes, a chunk that inflates past its declared size (a zstd
bomb) or millions of channel records end the reading of that file with a
problem instead of exhausting memory or time.

One type per topic: the first channel of a topic (in file order, across the
files of a bag) fixes its type; a channel of the same topic under another
type (or another type hash) is reported and its messages are set aside, not
yielded, so that no reader (nor ``bag repair``) relabels them.
"""

from __future__ import annotations

import os
import pathlib
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, BinaryIO

from bearing_monitor.bag.folder import open_regular
from bearing_monitor.bag.limits import (
    MAX_CHANNEL_RECORDS,
    MAX_CHUNK_BYTES,
    MAX_PROBLEMS_PER_FILE,
    MAX_QOS_TEXT_BYTES,
    MAX_RECORD_BYTES,
    MAX_TOPICS,
)
from bearing_monitor.bag.qos import parse_qos_text

__all__ = ['MCAP_MAGIC', 'Channel', 'scan_file']

MCAP_MAGIC = b'\x89MCAP0\r\n'

_FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX = 0x02, 0x03, 0x04, 0x05, 0x06, 0x07
#: records whose body is read; the others (header, indexes, statistics, ...) are skipped
_READ = frozenset((_FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX))
_RECORD_HEADER = struct.Struct('<BQ')  # opcode, length
_MSG_HEADER = struct.Struct('<HIQQ')  # channel id, sequence, log time, publish time
_CHUNK_HEADER = struct.Struct('<QQQI')  # start, end, uncompressed size, CRC-32


@dataclass
class Channel:
    """A channel of an MCAP file: topic, type and its definition, QoS, type hash."""

    topic: str
    msgtype: str
    msgdef: str
    qos_profiles: tuple[dict[str, Any], ...]
    type_hash: str

    def same_type(self, other: Channel) -> bool:
        """True when ``other`` carries the same type (name, and hash when both have one)."""
        both = bool(self.type_hash) and bool(other.type_hash)
        return self.msgtype == other.msgtype and (not both or self.type_hash == other.type_hash)

    def type_text(self) -> str:
        """The type as a report names it (with the hash when it is what differs)."""
        return self.msgtype or '(no schema)'


class _CorruptError(Exception):
    """A record body that does not parse; the message says what is wrong."""


class _StopError(Exception):
    """The rest of the file is not read (a limit was reached)."""


class _Cursor:
    """Bounds-checked little-endian reads from one record body."""

    __slots__ = ('data', 'end', 'pos')

    def __init__(self, data: bytes, pos: int = 0, end: int | None = None) -> None:
        self.data = data
        self.pos = pos
        self.end = len(data) if end is None else end

    def take(self, n: int) -> bytes:
        if n > self.end - self.pos:
            msg = f'a field of {n} bytes overruns its record ({self.end - self.pos} left)'
            raise _CorruptError(msg)
        self.pos += n
        return self.data[self.pos - n:self.pos]

    def uint(self, fmt: str) -> int:
        size = struct.calcsize(fmt)
        value: int = struct.unpack(fmt, self.take(size))[0]
        return value

    def text(self) -> str:
        return self.take(self.uint('<I')).decode('utf-8')

    def string_map(self) -> dict[str, str]:
        sub = _Cursor(self.take(self.uint('<I')))
        out = {}
        while sub.pos < sub.end:
            key = sub.text()
            out[key] = sub.text()
        return out


@dataclass
class _FileScan:
    """The state of reading one file: its schemas and channels, what was lost or set aside."""

    path: pathlib.Path
    size: int
    problems: list[str]
    by_topic: dict[str, Channel]
    set_aside: dict[tuple[str, str], int] | None
    schemas: dict[int, tuple[str, str]] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    foreign: dict[int, Channel] = field(default_factory=dict)
    foreign_counts: dict[int, int] = field(default_factory=dict)
    unknown_ids: dict[int, int] = field(default_factory=dict)
    n_schemas: int = 0
    n_channels: int = 0
    chunks: int = 0
    messages: int = 0
    listed: int = 0
    bad_chunk: bool = False
    lost: int = 0

    def _problem(self, text: str) -> None:
        self.listed += 1
        if self.listed <= MAX_PROBLEMS_PER_FILE:
            self.problems.append(text)

    # -------------------------------------------------------------- records
    def run(self, fh: BinaryIO) -> Iterator[tuple[Channel, int, bytes]]:
        """Every intact message of the file; problems are appended as they are met."""
        if self.size < len(MCAP_MAGIC) or fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            self.problems.append(f'{self.path}: not an MCAP file (bad magic bytes)' if self.size
                                 else f'{self.path}: empty file (0 bytes)')
            return
        pos = len(MCAP_MAGIC)
        while True:
            record = self._next_record(fh, pos)
            if record is None:
                return
            opcode, length, body = record
            try:
                if opcode == _FOOTER:
                    self._footer(fh, pos + 9 + length)
                    return
                yield from self._dispatch(opcode, body, pos)
            except _StopError:
                return
            pos += 9 + length

    def _next_record(self, fh: BinaryIO, pos: int) -> tuple[int, int, bytes] | None:
        """(opcode, length, body) of the record at ``pos``; None (and a problem) at the end."""
        left = self.size - pos
        if left < 9:
            self._cut(pos, 9 if left else 0, left)
            return None
        opcode, length = _RECORD_HEADER.unpack(fh.read(9))
        if opcode == 0 or 0x10 <= opcode <= 0x7F:
            self.problems.append(f'{self.path}: corrupt record at byte {pos} (opcode '
                                 f'0x{opcode:02x} is no MCAP record); the rest of the file is '
                                 'unreadable')
            return None
        if length > MAX_RECORD_BYTES:
            self.problems.append(
                f'{self.path}: record at byte {pos} (opcode 0x{opcode:02x}) claims {length} '
                f'bytes, more than the limit of {MAX_RECORD_BYTES} (bag.limits.MAX_RECORD_BYTES)'
                '; the rest of the file is unreadable')
            return None
        if length > left - 9:
            self._cut(pos, 9 + length, left)
            return None
        if opcode in _READ:
            return opcode, length, fh.read(length)
        fh.seek(length, os.SEEK_CUR)
        return opcode, length, b''

    def _cut(self, pos: int, needed: int, left: int) -> None:
        """The file ends at ``pos`` or inside the record there: a killed writer or a cut."""
        where = (f'the record at byte {pos} needs {needed} bytes, {left} are left' if left
                 else f'it ends at byte {pos}')
        why = 'the writer did not finish, e.g. it was killed, or the file was cut'
        if self.chunks:
            self.problems.append(
                f'{self.path}: ends without footer and summary after {self.chunks} complete '
                f'chunk(s) ({why}: {where}); the complete chunks were read')
        elif self.messages:
            self.problems.append(
                f'{self.path}: ends without footer and summary after {self.messages} '
                f'message(s) ({why}: {where}); the messages before were read')
        else:
            self.problems.append(f'{self.path}: truncated before the first complete chunk '
                                 f'({where}; no message readable)')

    def _footer(self, fh: BinaryIO, end: int) -> None:
        if self.size - end < len(MCAP_MAGIC) or fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            self.problems.append(f'{self.path}: the footer at byte {end} is not followed by the '
                                 'closing magic bytes (the file was cut or overwritten)')

    def _dispatch(self, opcode: int, body: bytes,
                  pos: int) -> Iterator[tuple[Channel, int, bytes]]:
        if opcode == _MESSAGE_INDEX:
            if self.bad_chunk:
                # channel id (2 bytes), entries length (4), 16 bytes per entry
                n = struct.unpack_from('<I', body, 2)[0] if len(body) >= 6 else 0
                self.lost += min(n, len(body) - 6) // 16
            return
        self.bad_chunk = False
        if opcode == _CHUNK:
            yield from self._chunk(body, pos)
            return
        try:
            if opcode == _SCHEMA:
                self._schema(_Cursor(body), pos)
            elif opcode == _CHANNEL:
                self._channel(_Cursor(body), pos)
            elif opcode == _MESSAGE:
                message = self._message(body, 0, len(body))
                if message is not None:
                    yield message
        except (_CorruptError, UnicodeDecodeError) as exc:
            self._problem(f'{self.path}: corrupt record at byte {pos} ({exc}); '
                          'skipped')

    # -------------------------------------------------------------- schemas, channels
    def _schema(self, cur: _Cursor, pos: int) -> None:
        self.n_schemas += 1
        if self.n_schemas > MAX_CHANNEL_RECORDS:
            self._too_many('schema', pos)
        schema_id = cur.uint('<H')
        name = cur.text()
        cur.text()  # encoding
        data = cur.take(cur.uint('<I'))
        self.schemas[schema_id] = (name, data.decode('utf-8', 'replace'))

    def _channel(self, cur: _Cursor, pos: int) -> None:
        self.n_channels += 1
        if self.n_channels > MAX_CHANNEL_RECORDS:
            self._too_many('channel', pos)
        channel_id = cur.uint('<H')
        schema_id = cur.uint('<H')
        topic = cur.text()
        cur.text()  # message encoding
        meta = cur.string_map()
        name, msgdef = self.schemas.get(schema_id, ('', ''))
        qos_text = meta.get('offered_qos_profiles', '')
        if len(qos_text) > MAX_QOS_TEXT_BYTES:
            self._problem(
                f'{self.path}: channel {channel_id} ({topic}) at byte {pos} has '
                f'{len(qos_text)} bytes of offered_qos_profiles, more than the limit of '
                f'{MAX_QOS_TEXT_BYTES} (bag.limits.MAX_QOS_TEXT_BYTES); its QoS is ignored')
        channel = Channel(topic, name, msgdef, tuple(parse_qos_text(qos_text)),
                          meta.get('topic_type_hash', ''))
        self._place(channel_id, channel, pos)

    def _place(self, channel_id: int, channel: Channel, pos: int) -> None:
        """Keep the channel, or set it aside when its topic has another type already."""
        self.channels.pop(channel_id, None)
        self.foreign.pop(channel_id, None)
        first = self.by_topic.get(channel.topic)
        if first is None:
            if len(self.by_topic) >= MAX_TOPICS:
                self.problems.append(
                    f'{self.path}: channel {channel_id} ({channel.topic}) at byte {pos} would '
                    f'be topic {len(self.by_topic) + 1} of the bag, more than the limit of '
                    f'{MAX_TOPICS} (bag.limits.MAX_TOPICS); the rest of the file is not read')
                raise _StopError
            self.by_topic[channel.topic] = first = channel
        if first.same_type(channel):
            self.channels[channel_id] = channel
        else:
            self.foreign[channel_id] = channel
            self.foreign_counts.setdefault(channel_id, 0)

    def _too_many(self, what: str, pos: int) -> None:
        self.problems.append(
            f'{self.path}: more than {MAX_CHANNEL_RECORDS} {what} records (the next one at '
            f'byte {pos}), the limit (bag.limits.MAX_CHANNEL_RECORDS); the rest of the file is '
            'not read')
        raise _StopError

    # -------------------------------------------------------------- messages, chunks
    def _message(self, data: bytes, body: int,
                 stop: int) -> tuple[Channel, int, bytes] | None:
        if stop - body < _MSG_HEADER.size:
            msg = f'a message record of {stop - body} bytes, shorter than its header'
            raise _CorruptError(msg)
        channel_id, _, log_time, _ = _MSG_HEADER.unpack_from(data, body)
        channel = self.channels.get(channel_id)
        if channel is not None:
            self.messages += 1
            return channel, log_time, data[body + _MSG_HEADER.size:stop]
        foreign = self.foreign.get(channel_id)
        if foreign is None:
            self.unknown_ids[channel_id] = self.unknown_ids.get(channel_id, 0) + 1
            return None
        self.foreign_counts[channel_id] += 1
        if self.set_aside is not None:
            key = (foreign.topic, foreign.msgtype)
            self.set_aside[key] = self.set_aside.get(key, 0) + 1
        return None

    def _chunk(self, body: bytes, pos: int) -> Iterator[tuple[Channel, int, bytes]]:
        self.chunks += 1
        where = f'{self.path}: chunk {self.chunks} at byte {pos}'
        try:
            data = self._chunk_data(_Cursor(body))
        except _CorruptError as exc:
            self._problem(f'{where} {exc}; its messages are skipped')
            self.bad_chunk = True
            return
        # Check the whole chunk before yielding, so that a corrupt one gives nothing.
        try:
            self._check_chunk(data, pos)
        except (_CorruptError, UnicodeDecodeError) as exc:
            self._problem(f'{where} is corrupt inside ({exc}); its messages are skipped')
            self.bad_chunk = True
            return
        yield from self._chunk_messages(data)

    def _chunk_data(self, cur: _Cursor) -> bytes:
        """The decompressed, CRC-checked records of a chunk; _CorruptError says why not."""
        try:
            start, end, size, crc = _CHUNK_HEADER.unpack(cur.take(_CHUNK_HEADER.size))
            compression = cur.take(cur.uint('<I')).decode('utf-8', 'replace')
            records = cur.take(cur.uint('<Q'))
        except _CorruptError as exc:
            msg = f'has a corrupt header ({exc})'
            raise _CorruptError(msg) from None
        if size > MAX_CHUNK_BYTES:
            msg = (f'declares {size} uncompressed bytes, more than the limit of '
                   f'{MAX_CHUNK_BYTES} (bag.limits.MAX_CHUNK_BYTES)')
            raise _CorruptError(msg)
        data = _decompress(compression, records, size)
        if crc != 0 and zlib.crc32(data) != crc:
            msg = f'(messages at {start}..{end} ns) fails its CRC-32 check (corrupt bytes)'
            raise _CorruptError(msg)
        return data

    def _check_chunk(self, data: bytes, pos: int) -> None:
        """Check the record structure of a chunk's data; read its schemas and channels."""
        at, end = 0, len(data)
        while at < end:
            if end - at < 9:
                msg = f'{end - at} stray bytes at byte {at} of its records'
                raise _CorruptError(msg)
            opcode, length = _RECORD_HEADER.unpack_from(data, at)
            body, stop = at + 9, at + 9 + length
            if stop > end:
                msg = f'the record at byte {at} of its records overruns them ({length} bytes)'
                raise _CorruptError(msg)
            if opcode == _MESSAGE and length < _MSG_HEADER.size:
                msg = f'the message record at byte {at} of its records is shorter than its header'
                raise _CorruptError(msg)
            if opcode == _SCHEMA:
                self._schema(_Cursor(data, body, stop), pos)
            elif opcode == _CHANNEL:
                self._channel(_Cursor(data, body, stop), pos)
            at = stop

    def _chunk_messages(self, data: bytes) -> Iterator[tuple[Channel, int, bytes]]:
        """The messages of a checked chunk, one at a time (a chunk of millions of tiny
        messages is never held as millions of objects)."""
        at, end = 0, len(data)
        while at < end:
            opcode, length = _RECORD_HEADER.unpack_from(data, at)
            stop = at + 9 + length
            if opcode == _MESSAGE:
                message = self._message(data, at + 9, stop)
                if message is not None:
                    yield message
            at = stop

    # -------------------------------------------------------------- report
    def report(self) -> None:
        """Append what was lost or set aside in this file to the problems."""
        if self.lost:
            self.problems.append(f'{self.path}: {self.lost} message(s) lost in corrupt '
                                 'chunk(s)')
        for cid, n in self.unknown_ids.items():
            self._problem(f'{self.path}: {n} message(s) on channel id {cid}, whose '
                          'definition is missing (it was in a corrupt part)')
        for cid, n in self.foreign_counts.items():
            ch = self.foreign.get(cid)
            if ch is None:  # the id was redefined later in the file
                continue
            first = self.by_topic[ch.topic]
            second, kept = ch.type_text(), first.type_text()
            if ch.msgtype == first.msgtype:
                second = f'{second} (type hash {ch.type_hash})'
                kept = f'{kept} (type hash {first.type_hash})'
            self.problems.append(
                f'{self.path}: {ch.topic} appears under a second type, {second} (channel {cid})'
                f', besides {kept}; its {n} message(s) are set aside (a topic keeps one type)')
        if self.listed > MAX_PROBLEMS_PER_FILE:
            self.problems.append(
                f'{self.path}: {self.listed - MAX_PROBLEMS_PER_FILE} more problem(s) not listed '
                f'(bag.limits.MAX_PROBLEMS_PER_FILE = {MAX_PROBLEMS_PER_FILE})')


def _decompress(compression: str, records: bytes, size: int) -> bytes:
    """Decompress a chunk's records to exactly ``size`` bytes, never more."""
    try:
        if compression == '':
            return records
        if compression == 'zstd':
            import zstandard

            if size == 0:
                return b''
            declared = zstandard.frame_content_size(records)
            if declared >= 0 and declared != size:
                msg = (f'holds a zstd frame of {declared} bytes but declares {size} '
                       'uncompressed bytes')
                raise _CorruptError(msg)
            # the frame size equals ``size`` (<= the limit) or is bounded by max_output_size
            data: bytes = zstandard.decompress(records, max_output_size=size)
        elif compression == 'lz4':
            import lz4.frame

            data = lz4.frame.LZ4FrameDecompressor().decompress(records, max_length=size + 1)
        else:
            msg = f'uses compression {compression!r}, which no reader here knows'
            raise _CorruptError(msg)
    except _CorruptError:
        raise
    except Exception as exc:  # zstd/lz4 raise their own types
        msg = f'cannot be decompressed ({type(exc).__name__}: {exc})'
        raise _CorruptError(msg) from None
    if len(data) != size:
        msg = (f'decompresses to {"more" if len(data) > size else len(data)} bytes, '
               f'not the {size} it declares')
        raise _CorruptError(msg)
    return data


def scan_file(path: pathlib.Path, problems: list[str], channels_by_topic: dict[str, Channel],
              set_aside: dict[tuple[str, str], int] | None = None,
              ) -> Iterator[tuple[Channel, int, bytes]]:
    """Yield (channel, log_time_ns, data) of every intact message of one file.

    Implements the MCAP format's recovery reading: records are parsed from the
    start, chunks are decompressed and their CRC checked one by one; a bad
    chunk is skipped (its message indexes tell how many messages it held), a
    cut record ends the file. ``channels_by_topic`` (shared by the files of a
    bag) gets the first channel of each topic; messages of a later channel of
    the same topic under another type are counted in ``set_aside`` (keyed by
    topic and type) instead of being yielded. The file is opened only if it
    is a regular file (:func:`~bearing_monitor.bag.folder.open_regular`).
    """
    try:
        fh = open_regular(path)
        size = os.fstat(fh.fileno()).st_size
    except OSError as exc:
        problems.append(f'{path}: cannot be read ({exc.strerror})')
        return
    scan = _FileScan(path, size, problems, channels_by_topic, set_aside)
    try:
        yield from scan.run(fh)
    except OSError as exc:
        problems.append(f'{path}: read error ({exc.strerror}); the rest of the file is '
                        'unreadable')
    finally:
        fh.close()
        scan.report()
