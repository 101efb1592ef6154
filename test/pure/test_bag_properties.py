"""Property-based tests of the bag reader over malformed input (hypothesis, fixed seed).

Over random bytes after the MCAP magic, random record sequences, truncations
and bit flips of a valid bag's ``.mcap``, corrupted ``metadata.yaml`` values
and hostile ``relative_file_paths``, the reader (``open_bag`` + ``scan`` +
``read_stream``) raises nothing but :class:`~bearing_monitor.errors.InputError`,
opens no file outside the bag folder (an audit hook records every open; a
valid bait bag sits beside the folder), and gives out only messages that were
written, in order. ``bag repair`` fails only with ``InputError`` or a write
error and leaves no temporary folder. A valid bag round-trips.

Examples are derandomized and bounded; the whole file runs in well under 40 s.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import shutil
import struct
import tempfile
import zlib
from collections.abc import Iterator
from typing import Any

import bag_helpers
import numpy as np
import pytest
import yaml
import zstandard
from bag_helpers import FS, NAMES, opened_files
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bearing_monitor.bag.reader import open_bag
from bearing_monitor.bag.repair import repair_bag
from bearing_monitor.bag.stream import read_stream, string_cdr, write_stream_bag
from bearing_monitor.bag.writer import BagWriteError, BagWriter
from bearing_monitor.commands.bag import bag_summary
from bearing_monitor.errors import InputError

MAGIC = b'\x89MCAP0\r\n'
RIG = dict(bag_helpers.RIG, source='prop')


def _settings(n: int) -> Any:
    return settings(max_examples=n, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


# ------------------------------------------------------------------ the valid bag and a bait
class _World:
    """A valid bag (its .mcap bytes, metadata and messages) and a bait bag outside."""

    def __init__(self, base: pathlib.Path) -> None:
        self.base = base
        x = np.random.default_rng(3).standard_normal((2, 1000))
        bag = write_stream_bag(base / 'valid', x, fs_hz=FS, channel_names=NAMES, rig=RIG,
                               block_samples=100)
        self.mcap = (bag / 'valid_0.mcap').read_bytes()
        self.metadata = yaml.safe_load((bag / 'metadata.yaml').read_text())
        self.messages = [(m.topic, m.data) for m in open_bag(bag).messages()]
        self.boundaries = _record_boundaries(self.mcap)
        with BagWriter(base / 'bait') as w:
            w.add_topic('/secret', 'std_msgs/msg/String')
            w.write('/secret', 1, string_cdr('secret'))
        self.bait = base / 'bait' / 'bait_0.mcap'
        # warm up every lazy import, so that the audit sees only bag files later
        read_stream(bag)
        bag_summary(str(bag))
        repair_bag(bag)

    @contextlib.contextmanager
    def folder(self) -> Iterator[pathlib.Path]:
        d = pathlib.Path(tempfile.mkdtemp(dir=self.base, prefix='ex'))
        bag = d / 'run'
        bag.mkdir()
        try:
            yield bag
        finally:
            shutil.rmtree(d)

    def write(self, bag: pathlib.Path, mcap: bytes, metadata: str | None = None) -> None:
        (bag / 'run_0.mcap').write_bytes(mcap)
        if metadata is not None:
            (bag / 'metadata.yaml').write_text(metadata, encoding='utf-8', errors='replace')

    def valid_metadata(self) -> str:
        info = dict(self.metadata['rosbag2_bagfile_information'])
        info['relative_file_paths'] = ['run_0.mcap']
        return yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False)


def _record_boundaries(mcap: bytes) -> list[int]:
    """Offsets where the records of a valid file start (after the magic)."""
    out, at = [], len(MAGIC)
    while at + 9 <= len(mcap):
        out.append(at)
        at += 9 + struct.unpack_from('<Q', mcap, at + 1)[0]
    return out


@pytest.fixture(scope='module')
def world(tmp_path_factory: pytest.TempPathFactory) -> _World:
    return _World(tmp_path_factory.mktemp('bagprops'))


def _read(bag: pathlib.Path) -> list[tuple[str, bytes]]:
    """Everything the reader gives, through every entry point; only InputError may escape.

    Returns the messages of the tolerant read ([] when the bag cannot be opened).
    """
    try:
        b = open_bag(bag)
    except InputError:
        return []
    b.scan()
    got = [(m.topic, m.data) for m in b.messages()]
    assert b.message_count == len(got)
    assert all(isinstance(p, str) and '\n' not in p for p in b.problems)
    _ = (b.topics, b.time_range_ns, b.notes, b.set_aside)
    for strict in (True, False):
        with contextlib.suppress(InputError):
            read_stream(bag, strict=strict)
    with contextlib.suppress(InputError):
        bag_summary(str(bag))
    return got


def _check(world: _World, bag: pathlib.Path) -> list[tuple[str, bytes]]:
    """:func:`_read` under the audit: no file outside ``bag`` opened, no bait message."""
    with opened_files() as opened:
        got = _read(bag)
    root = os.path.realpath(bag)
    outside = [p for p in opened if os.path.commonpath([root, p]) != root]
    assert outside == []
    assert all(topic != '/secret' for topic, _ in got)
    return got


def _is_subsequence(got: list[Any], original: list[Any]) -> bool:
    it = iter(original)
    return all(any(g == o for o in it) for g in got)


# ------------------------------------------------------------------ random MCAP content

@_settings(150)
@given(tail=st.binary(max_size=600), with_metadata=st.booleans())
def test_random_bytes_after_the_magic(world: _World, tail: bytes, with_metadata: bool) -> None:
    with world.folder() as bag:
        world.write(bag, MAGIC + tail, world.valid_metadata() if with_metadata else None)
        got = _check(world, bag)
    assert _is_subsequence(got, world.messages)


def _record(opcode: int, body: bytes, length: int | None = None) -> bytes:
    return struct.pack('<BQ', opcode, len(body) if length is None else length) + body


@st.composite
def _chunks(draw: st.DrawFn) -> bytes:
    inner = b''.join(_record(draw(st.sampled_from([3, 4, 5, 9, 0x80])),
                             draw(st.binary(max_size=40)))
                     for _ in range(draw(st.integers(0, 4))))
    compression = draw(st.sampled_from(['', 'zstd', 'lz4', 'bogus']))
    if compression == 'zstd':
        payload = zstandard.compress(inner)
    elif compression == 'lz4':
        import lz4.frame

        payload = lz4.frame.compress(inner)
    else:
        payload = inner
    size = draw(st.one_of(st.just(len(inner)), st.integers(0, 2**64 - 1)))
    crc = draw(st.sampled_from([0, zlib.crc32(inner), draw(st.integers(0, 2**32 - 1))]))
    name = compression.encode()
    body = (struct.pack('<QQQI', 0, 0, size, crc) + struct.pack('<I', len(name)) + name
            + struct.pack('<Q', len(payload)) + payload)
    return _record(6, body)


_RECORDS = st.one_of(
    st.builds(_record, st.sampled_from([0, 1, 2, 3, 4, 5, 7, 8, 0x0F, 0x20, 0x80]),
              st.binary(max_size=48)),
    st.builds(_record, st.sampled_from([3, 4, 5, 6]), st.binary(max_size=16),
              st.integers(0, 2**64 - 1)),
    _chunks(),
)


@_settings(150)
@given(data=st.data(), records=st.lists(_RECORDS, max_size=6), footer=st.booleans())
def test_random_record_sequences(world: _World, data: st.DataObject, records: list[bytes],
                                 footer: bool) -> None:
    # random records after the first records of a valid file, so that they meet its channels
    start = data.draw(st.sampled_from(world.boundaries[:12]), label='start')
    mcap = world.mcap[:start] + b''.join(records)
    if footer:
        mcap += _record(2, bytes(20)) + MAGIC
    with world.folder() as bag:
        world.write(bag, mcap)
        got = _check(world, bag)
    assert _is_subsequence(got, world.messages)


# ------------------------------------------------------------------ damage to a valid bag

@_settings(120)
@given(data=st.data())
def test_truncations_give_a_prefix_of_the_messages(world: _World, data: st.DataObject) -> None:
    cut = data.draw(st.integers(0, len(world.mcap)), label='cut')
    with world.folder() as bag:
        world.write(bag, world.mcap[:cut], world.valid_metadata())
        got = _check(world, bag)
    assert got == world.messages[:len(got)]
    if cut == len(world.mcap):
        assert got == world.messages


@_settings(120)
@given(data=st.data())
def test_bit_flips_never_give_a_message_that_was_not_written(world: _World,
                                                             data: st.DataObject) -> None:
    flips = data.draw(st.lists(st.tuples(st.integers(0, len(world.mcap) - 1),
                                         st.integers(0, 7)), min_size=1, max_size=4),
                      label='flips')
    damaged = bytearray(world.mcap)
    for at, bit in flips:
        damaged[at] ^= 1 << bit
    with world.folder() as bag:
        world.write(bag, bytes(damaged), world.valid_metadata())
        got = _check(world, bag)
    assert _is_subsequence(got, world.messages)


# ------------------------------------------------------------------ metadata.yaml

_YAML_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-2**70, 2**70) | st.floats()
    | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner,
                                                                max_size=4),
    max_leaves=12)
_KEYS = ['version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
         'topics_with_message_count', 'relative_file_paths', 'files', 'custom_data',
         'topic.name', 'topic.type', 'topic.offered_qos_profiles', 'topic.message_count',
         'topic.entry', 'info']


@_settings(150)
@given(key=st.sampled_from(_KEYS), value=_YAML_VALUES)
def test_corrupted_metadata_values(world: _World, key: str, value: Any) -> None:
    doc = yaml.safe_load(world.valid_metadata())
    info = doc['rosbag2_bagfile_information']
    topic = info['topics_with_message_count'][0]
    if key == 'info':
        doc['rosbag2_bagfile_information'] = value
    elif key == 'topic.entry':
        info['topics_with_message_count'][0] = value
    elif key.startswith('topic.'):
        field = key.split('.')[1]
        (topic if field == 'message_count' else topic['topic_metadata'])[field] = value
    else:
        info[key] = value
    with world.folder() as bag:
        world.write(bag, world.mcap, yaml.safe_dump(doc))
        got = _check(world, bag)
    assert got == world.messages  # the .mcap file is intact whatever the metadata says


@_settings(60)
@given(text=st.text(max_size=300))
def test_metadata_that_is_any_text(world: _World, text: str) -> None:
    with world.folder() as bag:
        world.write(bag, world.mcap, text)
        got = _check(world, bag)
    assert got == world.messages


def _hostile_entries(world: _World) -> st.SearchStrategy[str]:
    return st.sampled_from([
        '../../../../etc/passwd', '/etc/passwd', '../bait/bait_0.mcap', str(world.bait),
        f'../../{world.bait.parent.name}/bait_0.mcap', 'link.mcap', 'sub/bait_0.mcap',
        'fifo.mcap', 'run_0.mcap', './run_0.mcap', 'sub/../run_0.mcap', '.', '', 'a\x00b',
        'x' * 5000, 'missing.mcap', 'loop.mcap']) | st.text(max_size=20)


@_settings(100)
@given(data=st.data())
def test_hostile_relative_file_paths_open_nothing_outside(world: _World,
                                                         data: st.DataObject) -> None:
    entries = data.draw(st.lists(_hostile_entries(world), max_size=5), label='entries')
    doc = yaml.safe_load(world.valid_metadata())
    doc['rosbag2_bagfile_information']['relative_file_paths'] = entries
    with world.folder() as bag:
        os.symlink(world.bait, bag / 'link.mcap')
        os.symlink(world.bait.parent, bag / 'sub')
        os.symlink('loop.mcap', bag / 'loop.mcap')
        os.mkfifo(bag / 'fifo.mcap')
        world.write(bag, world.mcap, yaml.safe_dump(doc))
        got = _check(world, bag)
    assert _is_subsequence(got, world.messages * 2)


# ------------------------------------------------------------------ repair, round trip

@_settings(40)
@given(data=st.data())
def test_repair_fails_cleanly_or_gives_an_intact_bag(world: _World, data: st.DataObject) -> None:
    damaged = bytearray(world.mcap[:data.draw(st.integers(0, len(world.mcap)), label='cut')])
    for at in data.draw(st.lists(st.integers(0, max(0, len(damaged) - 1)), max_size=2),
                        label='flips'):
        if damaged:
            damaged[at] ^= 0x10
    with world.folder() as bag:
        world.write(bag, bytes(damaged), world.valid_metadata()
                    if data.draw(st.booleans(), label='metadata') else None)
        try:
            report = repair_bag(bag, backup=False)
        except (InputError, BagWriteError):
            report = None
        assert sorted(p.name for p in bag.parent.iterdir()) == ['run']  # no temporary left
        if report is not None:
            after = open_bag(bag)
            after.scan()
            assert after.problems == []
            assert _is_subsequence([(m.topic, m.data) for m in after.messages()],
                                   world.messages)


@_settings(30)
@given(x=arrays(np.float64, st.tuples(st.integers(1, 3), st.integers(1, 400)),
                elements=st.floats(-1e6, 1e6, width=32)),
       block=st.integers(1, 150), compression=st.sampled_from(['zstd', 'none']))
def test_a_valid_bag_round_trips(world: _World, x: np.ndarray, block: int,
                                 compression: str) -> None:
    names = tuple(f'c{i}' for i in range(x.shape[0]))
    rig = dict(RIG, channels=list(names),
               bearings={'b': {'preset': '6206', 'channels': list(names)}})
    with world.folder() as bag:
        shutil.rmtree(bag)
        write_stream_bag(bag, x, fs_hz=FS, channel_names=names, rig=rig, block_samples=block,
                         compression=compression)
        stream = read_stream(bag)
    assert [b.seq for b in stream.blocks] == list(range(-(-x.shape[1] // block)))
    np.testing.assert_array_equal(np.concatenate([b.data for b in stream.blocks], axis=1), x)
    assert all(b.channel_names == names and b.fs_hz == FS for b in stream.blocks)
    assert stream.rig is not None and list(stream.rig.channels) == list(names)
