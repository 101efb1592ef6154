"""Rebuild a bag a killed recorder (or a damaged disk) left unfinished.

What is rebuilt: every ``.mcap`` file is rewritten from its intact records
(complete chunks whose CRC matches; the MCAP recovery strategy, as
``mcap recover`` does), with footer, summary and ``rosbag2`` record, and
``metadata.yaml`` is written from what was actually recovered. Message bytes,
times, topics, types, definitions, type hashes and QoS are kept as they were.
The damaged originals are moved to ``<BAG>.orig/`` beside the bag unless
``backup=False``.
"""

from __future__ import annotations

import os
import pathlib
import shutil
from dataclasses import dataclass

from bearing_monitor.bag.reader import _MCAP_MAGIC, open_bag
from bearing_monitor.bag.writer import BagWriter, type_definition
from bearing_monitor.errors import InputError


_HEADER_OPCODE = 0x01  # MCAP Header record


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair_bag` found and did."""

    path: pathlib.Path
    problems: tuple[str, ...]
    recovered_messages: int
    counts: dict[str, int]
    backup: pathlib.Path | None
    repaired: bool


def repair_bag(path: str | os.PathLike, *, backup: bool = True) -> RepairReport:
    """Rewrite the intact part of the bag at ``path`` as a complete bag, in place.

    Parameters
    ----------
    path
        Bag folder.
    backup
        Move the original files to ``<path>.orig/`` (default) instead of
        deleting them.

    Returns
    -------
    RepairReport
        ``repaired`` is False when nothing was wrong (the bag is left as is).

    Raises
    ------
    InputError
        Not a bag folder, nothing recoverable (no intact message, or no topic
        definition; the files are then left as they are), or the backup folder
        exists already.
    """
    folder = pathlib.Path(path)
    bag = open_bag(path)
    if not folder.is_dir():
        msg = f'{folder}: bag repair works on a bag folder (got a file)'
        raise InputError(msg)
    scratch = folder.with_name(folder.name + '.magic-tmp')
    try:
        return _repair(bag, folder, scratch, backup)
    finally:
        if scratch.exists():
            shutil.rmtree(scratch)


def _restore_magic(bag, scratch: pathlib.Path) -> dict[pathlib.Path, pathlib.Path]:
    """Point ``bag.files`` whose magic bytes are overwritten to copies with them restored.

    Only a file whose next byte is the Header record's opcode (0x01) is
    patched: its records can then be read as they were written. Returns
    ``{copy: original}``.
    """
    patched = {}
    for i, f in enumerate(bag.files):
        try:
            with open(f, 'rb') as fh:
                head = fh.read(len(_MCAP_MAGIC) + 1)
        except OSError:
            continue
        if len(head) <= len(_MCAP_MAGIC) or head[:len(_MCAP_MAGIC)] == _MCAP_MAGIC or \
                head[len(_MCAP_MAGIC)] != _HEADER_OPCODE:
            continue
        scratch.mkdir(exist_ok=True)
        copy = scratch / f.name
        shutil.copyfile(f, copy)
        with open(copy, 'r+b') as fh:
            fh.write(_MCAP_MAGIC)
        patched[copy] = f
        bag.files[i] = copy
    return patched


def _repair(bag, folder: pathlib.Path, scratch: pathlib.Path, backup: bool) -> RepairReport:
    patched = _restore_magic(bag, scratch)
    bag.scan()
    for copy, f in patched.items():
        bag.problems[:] = [p.replace(str(copy), str(f)) for p in bag.problems]
        bag.problems.insert(0, f'{f}: not an MCAP file (bad magic bytes); the records '
                               'after them were read')
    topics = bag.topics
    counts = {name: t.message_count for name, t in topics.items()}
    if not bag.problems:
        return RepairReport(folder, (), bag.message_count, counts, None, False)
    if not any(t.msgtype for t in topics.values()):
        msg = (f'{folder}: nothing recoverable ({bag.problems[0]}); no topic definition '
               'survived')
        raise InputError(msg)
    if bag.message_count == 0:
        # Rewriting would only replace the originals by an empty bag.
        files = ', '.join(str(patched.get(f, f)) for f in bag.files)
        where = f'in {files}' if files else '(no .mcap file)'
        msg = (f'{folder}: nothing recoverable, no intact message {where} '
               f'({"; ".join(bag.problems[:2])}); the bag was left untouched')
        raise InputError(msg)
    problems = tuple(bag.problems)
    tmp = folder.with_name(folder.name + '.repair-tmp')
    orig = folder.with_name(folder.name + '.orig')
    if backup and orig.exists():
        msg = f'{orig}: backup folder exists already; move it away before repairing again'
        raise InputError(msg)
    if tmp.exists():
        shutil.rmtree(tmp)
    written = 0
    # The writer names files after its folder, so build under the final name
    # inside a temporary parent, then swap folders.
    tmp.mkdir()
    target = tmp / folder.name
    writer = BagWriter(target, compression='zstd')
    try:
        for t in topics.values():
            if not t.msgtype:
                continue
            writer.add_topic(t.name, t.msgtype, qos_profiles=t.qos_profiles,
                             msgdef=t.msgdef or _known_definition(t.msgtype),
                             type_hash=t.type_hash)
        current_file = None
        for source, msg in bag.file_messages():
            if current_file is not None and source != current_file:
                writer.split()  # keep the original file boundaries
            current_file = source
            writer.write(msg.topic, msg.log_time_ns, msg.data)
            written += 1
    finally:
        writer.close()
    if backup:
        folder.rename(orig)
    else:
        shutil.rmtree(folder)
    target.rename(folder)
    tmp.rmdir()
    repaired = open_bag(folder)
    repaired.scan()
    return RepairReport(folder, problems, written,
                        {n: t.message_count for n, t in repaired.topics.items()},
                        orig if backup else None, True)


def _known_definition(msgtype: str) -> str:
    """Definition text from the Jazzy type store, '' for a type it does not know."""
    try:
        return type_definition(msgtype)[0]
    except InputError:
        return ''
