"""Limits and consistency checks of the bag reader (issue 12, bounded work for any bag).

A length, size or count a file claims is checked against
:mod:`bearing_monitor.bag.limits` before anything is allocated; each case
asserts the exact message (file and byte offset, or metadata key) and, where
memory is the point, the peak allocation (``tracemalloc``).
"""

from __future__ import annotations

import json
import os
import pathlib
import struct
import tracemalloc

import pytest
import zstandard
from bag_helpers import ACCEL, ACCEL_TYPE, STRING, list_files, small_bag

from bearing_monitor.bag import mcap_scan
from bearing_monitor.bag.limits import (
    MAX_CHANNEL_RECORDS,
    MAX_CHUNK_BYTES,
    MAX_MESSAGE_COUNT,
    MAX_METADATA_BYTES,
    MAX_PROBLEMS_PER_FILE,
    MAX_RECORD_BYTES,
)
from bearing_monitor.bag.reader import open_bag
from bearing_monitor.bag.stream import string_cdr


@pytest.fixture
def bag(tmp_path: pathlib.Path) -> pathlib.Path:
    """A 2 s bag: 20 accel blocks of 100 samples, rig at 1 Hz (22 messages)."""
    return small_bag(tmp_path)


# ------------------------------------------------------------------ MCAP records

def _rec(opcode: int, body: bytes) -> bytes:
    return struct.pack('<BQ', opcode, len(body)) + body


def _s(text: str) -> bytes:
    raw = text.encode()
    return struct.pack('<I', len(raw)) + raw


_HEADER = _rec(0x01, _s('ros2') + _s('test'))


def _schema_rec(sid: int, name: str) -> bytes:
    return _rec(0x03, struct.pack('<H', sid) + _s(name) + _s('ros2msg') + struct.pack('<I', 0))


def _channel_rec(cid: int, sid: int, topic: str, meta: dict[str, str] | None = None) -> bytes:
    pairs = b''.join(_s(k) + _s(v) for k, v in (meta or {}).items())
    return _rec(0x04, struct.pack('<HH', cid, sid) + _s(topic) + _s('cdr')
                + struct.pack('<I', len(pairs)) + pairs)


def _message_rec(cid: int, t: int, data: bytes) -> bytes:
    return _rec(0x05, struct.pack('<HIQQ', cid, 0, t, t) + data)


def _chunk_rec(records: bytes, *, compression: str, size: int, crc: int = 0) -> bytes:
    return _rec(0x06, struct.pack('<QQQI', 0, 0, size, crc) + _s(compression)
                + struct.pack('<Q', len(records)) + records)


_PREFIX = (b'\x89MCAP0\r\n' + _HEADER + _schema_rec(1, STRING) + _channel_rec(1, 1, '/x')
           + _message_rec(1, 5, string_cdr('kept')))


def _scan(path: pathlib.Path) -> tuple[list[str], list[bytes], int]:
    """(problems, message data, peak bytes allocated) of a tolerant read of one file."""
    tracemalloc.start()
    try:
        b = open_bag(path)
        data = [m.data for m in b.messages()]
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return b.problems, data, peak


def test_a_record_claiming_gigabytes_is_refused_before_allocation(tmp_path: pathlib.Path,
                                                                  ) -> None:
    f = tmp_path / 'big.mcap'
    f.write_bytes(_PREFIX + struct.pack('<BQ', 0x06, 5 * 10**9) + bytes(100))
    problems, data, peak = _scan(f)
    assert problems == [f'{f}: record at byte {len(_PREFIX)} (opcode 0x06) claims 5000000000 '
                        f'bytes, more than the limit of {MAX_RECORD_BYTES} '
                        '(bag.limits.MAX_RECORD_BYTES); the rest of the file is unreadable']
    assert data == [string_cdr('kept')] and peak < 8 * 2**20
    # within the limit but past the end of the file: a cut, named with its offset
    f.write_bytes(_PREFIX + struct.pack('<BQ', 0x06, 10**6) + bytes(100))
    problems, data, _ = _scan(f)
    assert problems == [f'{f}: ends without footer and summary after 1 message(s) (the writer '
                        'did not finish, e.g. it was killed, or the file was cut: the record at '
                        f'byte {len(_PREFIX)} needs 1000009 bytes, 109 are left); the messages '
                        'before were read']
    assert data == [string_cdr('kept')]


def _zeros_frame(n: int, *, with_size: bool) -> bytes:
    """A zstd frame of ``n`` zero bytes, built 1 MiB at a time (a bomb, not a test cost)."""
    comp = zstandard.ZstdCompressor(write_content_size=with_size).compressobj(
        size=n if with_size else -1)
    block = bytes(2**20)
    parts = [comp.compress(block[:min(2**20, n - i)]) for i in range(0, n, 2**20)]
    return b''.join([*parts, comp.flush()])


@pytest.mark.parametrize('case', ['absurd_size', 'frame_larger', 'unsized_frame', 'lz4'])
def test_decompression_bombs_are_refused(tmp_path: pathlib.Path, case: str) -> None:
    import lz4.frame

    n = 100 * 2**20  # past MAX_CHUNK_BYTES
    f = tmp_path / 'bomb.mcap'
    if case == 'absurd_size':
        chunk = _chunk_rec(zstandard.compress(b'x'), compression='zstd', size=10**12)
        why = (f'declares 1000000000000 uncompressed bytes, more than the limit of '
               f'{MAX_CHUNK_BYTES} (bag.limits.MAX_CHUNK_BYTES)')
    elif case == 'frame_larger':
        chunk = _chunk_rec(_zeros_frame(n, with_size=True), compression='zstd', size=1000)
        why = f'holds a zstd frame of {n} bytes but declares 1000 uncompressed bytes'
    elif case == 'unsized_frame':
        chunk = _chunk_rec(_zeros_frame(n, with_size=False), compression='zstd', size=1000)
        why = ('cannot be decompressed (ZstdError: decompression error: did not decompress '
               'full frame)')
    else:
        comp = lz4.frame.LZ4FrameCompressor()
        block = bytes(2**20)
        frame = comp.begin() + b''.join(comp.compress(block) for _ in range(n // 2**20))
        chunk = _chunk_rec(frame + comp.flush(), compression='lz4', size=1000)
        why = 'decompresses to more bytes, not the 1000 it declares'
    f.write_bytes(_PREFIX + chunk)
    problems, data, peak = _scan(f)
    assert problems[0] == f'{f}: chunk 1 at byte {len(_PREFIX)} {why}; its messages are skipped'
    assert data == [string_cdr('kept')]
    assert peak < 16 * 2**20  # the 100 MiB were never allocated


def test_millions_of_tiny_channels_stop_at_the_limit(tmp_path: pathlib.Path) -> None:
    f = tmp_path / 'channels.mcap'
    # the prefix holds one channel record: the flood reaches the limit
    flood = b''.join(_channel_rec(2 + i % 60000, 1, f'/t{i}')
                     for i in range(MAX_CHANNEL_RECORDS - 1))
    at = len(_PREFIX) + len(flood)
    f.write_bytes(_PREFIX + flood + _channel_rec(9, 1, '/last') + _message_rec(1, 6, b'late'))
    problems, data, _ = _scan(f)
    assert problems == [f'{f}: more than {MAX_CHANNEL_RECORDS} channel records (the next one '
                        f'at byte {at}), the limit (bag.limits.MAX_CHANNEL_RECORDS); the rest of '
                        'the file is not read']
    assert data == [string_cdr('kept')]


def test_a_chunk_of_many_tiny_messages_is_read_one_at_a_time(tmp_path: pathlib.Path) -> None:
    n = 100_000
    records = (_schema_rec(1, STRING) + _channel_rec(1, 1, '/x')
               + b''.join(_message_rec(1, i, b'') for i in range(n)))
    f = tmp_path / 'tiny.mcap'
    f.write_bytes(b'\x89MCAP0\r\n' + _HEADER + _chunk_rec(zstandard.compress(records),
                                                             compression='zstd',
                                                             size=len(records)))
    tracemalloc.start()
    try:
        b = open_bag(f)
        count = sum(1 for _ in b.messages())
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert count == n
    # the decompressed chunk (3.1 MB) plus a few objects, not 100 000 of them at once
    assert peak < len(records) + 4 * 2**20


def test_a_million_corrupt_records_give_a_bounded_list_of_problems(tmp_path: pathlib.Path,
                                                                    ) -> None:
    f = tmp_path / 'junk.mcap'
    n = MAX_PROBLEMS_PER_FILE + 50
    f.write_bytes(_PREFIX + _rec(0x05, b'') * n)  # message records shorter than their header
    problems, data, _ = _scan(f)
    assert len(problems) == MAX_PROBLEMS_PER_FILE + 2  # + the cut at the end + the count
    assert problems[0] == (f'{f}: corrupt record at byte {len(_PREFIX)} (a message record of 0 '
                           'bytes, shorter than its header); skipped')
    assert problems[-1] == (f'{f}: 50 more problem(s) not listed '
                            f'(bag.limits.MAX_PROBLEMS_PER_FILE = {MAX_PROBLEMS_PER_FILE})')
    assert data == [string_cdr('kept')]


def test_distinct_topics_stop_at_the_limit(tmp_path: pathlib.Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(mcap_scan, 'MAX_TOPICS', 2)
    f = tmp_path / 'topics.mcap'
    third = len(_PREFIX) + len(_channel_rec(2, 1, '/y'))
    f.write_bytes(_PREFIX + _channel_rec(2, 1, '/y') + _channel_rec(3, 1, '/z'))
    problems, _, _ = _scan(f)
    assert problems == [f'{f}: channel 3 (/z) at byte {third} would be topic 3 of the bag, more '
                        'than the limit of 2 (bag.limits.MAX_TOPICS); the rest of the file is '
                        'not read']


def test_a_qos_alias_bomb_in_a_channel_is_defused(tmp_path: pathlib.Path) -> None:
    # 10^9 items once expanded; only the policy names survive the reader
    bomb = ('- history: unknown\n  reliability: reliable\n  deadline: &d0 [x, x, x, x, x]\n'
            + ''.join(f'  l{i}: &d{i} [' + ', '.join([f'*d{i - 1}'] * 10) + ']\n'
                      for i in range(1, 9)))
    f = tmp_path / 'qos.mcap'
    f.write_bytes(b'\x89MCAP0\r\n' + _HEADER + _schema_rec(1, STRING)
                  + _channel_rec(1, 1, '/x', {'offered_qos_profiles': bomb})
                  + _message_rec(1, 5, string_cdr('kept')))
    b = open_bag(f)
    b.scan()
    assert b.topics['/x'].qos_profiles == ({'history': 'unknown', 'reliability': 'reliable'},)
    assert json.dumps(b.topics['/x'].qos_profiles)  # nothing nested is left to expand


@pytest.mark.parametrize('qos', ['- history: 2001-02-30\n', '- depth: 2001-13-01T99:00:00\n'])
def test_a_qos_text_with_an_impossible_date_is_no_qos(tmp_path: pathlib.Path, qos: str) -> None:
    # YAML reads these as timestamps and the datetime constructor raises ValueError
    f = tmp_path / 'date.mcap'
    f.write_bytes(b'\x89MCAP0\r\n' + _HEADER + _schema_rec(1, STRING)
                  + _channel_rec(1, 1, '/x', {'offered_qos_profiles': qos})
                  + _message_rec(1, 5, string_cdr('kept')))
    b = open_bag(f)
    assert [m.topic for m in b.messages()] == ['/x']
    assert b.topics['/x'].qos_profiles == ()


def _meta_with(bag: pathlib.Path, key: str, value: str) -> pathlib.Path:
    meta = bag / 'metadata.yaml'
    lines = meta.read_text().splitlines()
    i = next(i for i, line in enumerate(lines) if line.startswith(f'  {key}:'))
    lines[i] = f'  {key}: {value}'
    meta.write_text('\n'.join(lines) + '\n')
    return meta


def test_a_metadata_date_that_is_no_date_is_corrupt_metadata(bag: pathlib.Path) -> None:
    meta = _meta_with(bag, 'version', '2001-02-30')
    b = open_bag(bag)
    assert b.metadata is None
    assert b.problems == [f'{meta}: corrupt, not valid YAML (day is out of range for month); '
                          'reading the .mcap files directly']
    b.scan()
    assert b.message_count == 22


def test_a_message_count_of_1e18_is_corrupt_metadata(bag: pathlib.Path) -> None:
    meta = _meta_with(bag, 'message_count', str(10**18))
    b = open_bag(bag)
    assert b.metadata is None and b.message_count == 0
    assert b.problems == [f'{meta}: corrupt, message_count 1000000000000000000 exceeds the '
                          f'limit of {MAX_MESSAGE_COUNT} (bag.limits.MAX_MESSAGE_COUNT); reading '
                          'the .mcap files directly']
    b.scan()
    assert b.message_count == 22


def test_an_alias_bomb_in_metadata_is_reported_bounded(bag: pathlib.Path) -> None:
    meta = bag / 'metadata.yaml'
    text = meta.read_text()
    bomb = 'x0: &x0 [aaaaaaaa, aaaaaaaa, aaaaaaaa, aaaaaaaa]\n' + ''.join(
        f'x{i}: &x{i} [' + ', '.join([f'*x{i - 1}'] * 10) + ']\n' for i in range(1, 10))
    text = text.replace('  relative_file_paths:\n    - bag_0.mcap\n',
                        '  relative_file_paths: *x9\n')
    meta.write_text(bomb + text)
    b = open_bag(bag)
    assert len(b.problems) == 1
    problem = b.problems[0]
    # the value is quoted with reprlib: three levels, four items each, not 4 * 10^9 strings
    assert problem.startswith(f'{meta}: corrupt, relative_file_paths is not a list of file '
                              'names (got [[[[...], [...], [...], [...], ...], ')
    assert problem.endswith('...]); reading the .mcap files directly') and len(problem) < 2000
    b.scan()
    assert b.message_count == 22


def test_an_oversized_metadata_file_is_not_parsed(bag: pathlib.Path) -> None:
    meta = bag / 'metadata.yaml'
    with open(meta, 'a') as fh:
        fh.write('#' * (MAX_METADATA_BYTES + 1))
    b = open_bag(bag)
    assert b.problems == [f'{meta}: larger than the limit of {MAX_METADATA_BYTES} bytes '
                          '(bag.limits.MAX_METADATA_BYTES); not parsed, reading the .mcap files '
                          'directly']



# ------------------------------------------------------------------ consistency

def test_metadata_and_files_disagreeing_on_a_type_is_a_problem(bag: pathlib.Path) -> None:
    meta = bag / 'metadata.yaml'
    meta.write_text(meta.read_text().replace(f'type: {ACCEL_TYPE}', 'type: std_msgs/msg/Bool'))
    b = open_bag(bag)
    b.scan()
    assert b.problems == [f'{meta}: lists {ACCEL} as std_msgs/msg/Bool, the .mcap files hold '
                          f'it as {ACCEL_TYPE}']


def test_an_entry_listed_twice_is_read_once(bag: pathlib.Path) -> None:
    meta = list_files(bag, ['bag_0.mcap', './bag_0.mcap'])
    b = open_bag(bag)
    b.scan()
    assert b.problems == [f"{meta}: lists './bag_0.mcap' more than once; read once"]
    assert b.message_count == 22


def test_a_symlink_inside_the_folder_is_read(bag: pathlib.Path) -> None:
    (bag / 'data').mkdir()
    (bag / 'bag_0.mcap').rename(bag / 'data' / 'real.mcap')
    os.symlink('data/real.mcap', bag / 'bag_0.mcap')
    b = open_bag(bag)
    b.scan()
    assert b.problems == [] and b.message_count == 22
