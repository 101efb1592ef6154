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

from bearing_monitor.bag.reader import open_bag
from bearing_monitor.bag.writer import BagWriter, type_definition
from bearing_monitor.errors import InputError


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
        Not a bag folder, nothing recoverable (no intact message and no topic
        definition), or the backup folder exists already.
    """
    bag = open_bag(path)
    bag.scan()
    folder = pathlib.Path(path)
    if not folder.is_dir():
        msg = f'{folder}: bag repair works on a bag folder (got a file)'
        raise InputError(msg)
    topics = bag.topics
    counts = {name: t.message_count for name, t in topics.items()}
    if not bag.problems:
        return RepairReport(folder, (), bag.message_count, counts, None, False)
    if not any(t.msgtype for t in topics.values()):
        msg = (f'{folder}: nothing recoverable ({bag.problems[0]}); no topic definition '
               'survived')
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
