"""What the bag tests of the pure tier share: the small bag, its rig, the audit of opens.

``test_bag_hostile.py``, ``test_bag_limits.py`` and ``test_bag_properties.py``
build the same 2-channel bag, rewrite its ``relative_file_paths`` and record
every file the process opens while a bag is read.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
import yaml

from bearing_monitor.bag.stream import write_stream_bag
from bearing_monitor.wire import topics

ACCEL = topics.in_namespace(topics.ACCEL)  # the absolute name a bag holds
ACCEL_TYPE = topics.TOPIC_TYPES[topics.ACCEL]
STRING = 'std_msgs/msg/String'
FS = 1000.0
NAMES = ('s1', 's2')
RIG = {'shaft_hz': 25.0, 'sample_rate_hz': FS, 'channels': list(NAMES), 'units': 'm/s^2',
       'bearings': {'front': {'preset': '6206', 'channels': list(NAMES)}}, 'source': 'test'}


def small_bag(tmp_path: pathlib.Path) -> pathlib.Path:
    """A 2 s bag: 20 accel blocks of 100 samples, rig at 1 Hz (22 messages)."""
    x = np.random.default_rng(1).standard_normal((2, 2000))
    return write_stream_bag(tmp_path / 'bag', x, fs_hz=FS, channel_names=NAMES, rig=RIG,
                            block_samples=100)


def list_files(bag: pathlib.Path, entries: list[str]) -> pathlib.Path:
    """Set ``relative_file_paths`` of the bag's metadata.yaml; its path."""
    meta = bag / 'metadata.yaml'
    doc = yaml.safe_load(meta.read_text())
    doc['rosbag2_bagfile_information']['relative_file_paths'] = entries
    meta.write_text(yaml.safe_dump(doc, sort_keys=False))
    return meta


# ------------------------------------------------------------------ audit of opened files
_OPENED: list[str] | None = None


def _audit(event: str, args: tuple[Any, ...]) -> None:
    if event == 'open' and _OPENED is not None and isinstance(args[0], (str, bytes, os.PathLike)):
        _OPENED.append(os.path.realpath(os.fsdecode(args[0])))


sys.addaudithook(_audit)


@contextlib.contextmanager
def opened_files() -> Iterator[list[str]]:
    """Every file path (resolved) this process opens inside the block."""
    global _OPENED  # noqa: PLW0603 (the audit hook cannot be removed, only gated)
    _OPENED = []
    try:
        yield _OPENED
    finally:
        _OPENED = None
