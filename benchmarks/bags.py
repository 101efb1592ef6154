#!/usr/bin/env python3
"""Bag write/read throughput: 60 s of 4 x 10 kHz accelerometer blocks.

The recording is 600 ``/bearing/accel`` blocks of 4 x 1000 float32 samples
(16 kB of CDR each, 9.6 MB in all) plus the 1 Hz rig message, serialized once
up front. Timed (best of ``--repeat``):

* ``write``: :class:`bearing_monitor.bag.writer.BagWriter` writing the
  serialized messages and closing the bag (0.5 s CRC'd chunks, metadata.yaml);
* ``read``: :func:`bearing_monitor.bag.reader.open_bag` + ``messages()``, the
  tolerant reader (every chunk decompressed and CRC-checked), bytes only;
* ``decode``: :func:`bearing_monitor.bag.stream.read_stream`, i.e. read plus
  decoding every block into float64 arrays (what ``analyze BAG`` needs);
* ``raw_write`` / ``raw_read``: rosbags' own rosbag2 MCAP writer
  (``Writer(version=9, storage_plugin=MCAP)``) and reader on the same bytes,
  the ceiling.

MB/s counts message payload bytes; x real time is 60 s over the elapsed time.
Both sides use the same compression (``--compression``, default none; zstd
maps to rosbags' chunk compression ``CompressionMode.STORAGE``). The last
stdout line is one JSON object.

Run: ``.venv/bin/python benchmarks/bags.py [--compression zstd] [--repeat 3]``
(``taskset -c 0`` for steadier numbers on a shared machine).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import shutil
import tempfile
import time

import numpy as np

SECONDS = 60.0
FS = 10000.0
BLOCK = 1000
NAMES = ('s1', 's2', 's3', 's4')


def _messages() -> list[tuple[str, int, bytes]]:
    from bearing_monitor.bag.stream import IMPORT_EPOCH_NS, array_cdr, string_cdr
    from bearing_monitor.core.stream.blocks import AccelBlock, RigInfo
    from bearing_monitor.wire.arrays import encode_accel
    from bearing_monitor.wire.payloads import encode_json
    from bearing_monitor.wire.topics import ACCEL, RIG, in_namespace

    accel_topic, rig_topic = in_namespace(ACCEL), in_namespace(RIG)

    rng = np.random.default_rng(0)
    rig = {'shaft_hz': 25.0, 'sample_rate_hz': FS, 'channels': list(NAMES), 'units': 'm/s^2',
           'bearings': {'front': {'preset': '6206', 'channels': ['s1', 's2']},
                        'rear': {'preset': '6206', 'channels': ['s3', 's4']}},
           'source': 'benchmark'}
    out = [(rig_topic, IMPORT_EPOCH_NS, string_cdr(encode_json(RigInfo.from_dict(rig).to_dict())))]
    for k in range(int(SECONDS * FS / BLOCK)):
        stamp = IMPORT_EPOCH_NS + int(round(((k + 1) * BLOCK - 1) / FS * 1e9))
        block = rng.standard_normal((4, BLOCK))
        out.append((accel_topic, stamp,
                    array_cdr(encode_accel(AccelBlock(block, FS, NAMES, k, stamp)))))
    return out


def _best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--compression', choices=('none', 'zstd'), default='none')
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args()

    from rosbags.rosbag2 import Reader, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

    from bearing_monitor.bag.reader import open_bag
    from bearing_monitor.bag.stream import read_stream
    from bearing_monitor.bag.writer import BagWriter, qos_profile

    messages = _messages()
    payload_mb = sum(len(m[2]) for m in messages) / 1e6
    types = {'/bearing/rig': 'std_msgs/msg/String',
             '/bearing/accel': 'std_msgs/msg/Float32MultiArray'}
    work = pathlib.Path(tempfile.mkdtemp(prefix='bagbench-'))

    def ours_write() -> None:
        path = work / 'ours'
        shutil.rmtree(path, ignore_errors=True)
        with BagWriter(path, compression=args.compression) as w:
            for topic, msgtype in types.items():
                w.add_topic(topic, msgtype, qos_profiles=[qos_profile()])
            for topic, t, data in messages:
                w.write(topic, t, data)

    def raw_write() -> None:
        from rosbags.typesys import Stores, get_typestore

        path = work / 'raw'
        shutil.rmtree(path, ignore_errors=True)
        store = get_typestore(Stores.ROS2_JAZZY)
        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        if args.compression == 'zstd':
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        with writer:
            conns = {topic: writer.add_connection(topic, msgtype, typestore=store)
                     for topic, msgtype in types.items()}
            for topic, t, data in messages:
                writer.write(conns[topic], t, data)

    def ours_read() -> None:
        n = sum(len(m.data) for m in open_bag(work / 'ours').messages())
        assert abs(n / 1e6 - payload_mb) < 1e-9

    def ours_decode() -> None:
        assert len(read_stream(work / 'ours').blocks) == len(messages) - 1

    def raw_read() -> None:
        with Reader(work / 'raw') as reader:
            n = sum(len(raw) for _, _, raw in reader.messages())
        assert abs(n / 1e6 - payload_mb) < 1e-9

    try:
        t_write = _best(ours_write, args.repeat)
        t_raw_write = _best(raw_write, args.repeat)
        t_read = _best(ours_read, args.repeat)
        t_decode = _best(ours_decode, args.repeat)
        t_raw_read = _best(raw_read, args.repeat)
        size_ours = sum(f.stat().st_size for f in (work / 'ours').iterdir()) / 1e6
        size_raw = sum(f.stat().st_size for f in (work / 'raw').iterdir()) / 1e6
    finally:
        shutil.rmtree(work, ignore_errors=True)

    def line(name: str, t: float) -> str:
        return (f'{name:<28} {t * 1e3:8.1f} ms  {payload_mb / t:8.1f} MB/s  '
                f'{SECONDS / t:8.0f} x real time')

    print(f'{SECONDS:g} s of 4 x {FS:g} Hz float32 in {len(messages) - 1} blocks: '
          f'{payload_mb:.2f} MB payload, compression {args.compression}')
    print(f'bag size: ours {size_ours:.2f} MB, rosbags {size_raw:.2f} MB')
    print(line('write (BagWriter)', t_write))
    print(line('write (rosbags raw)', t_raw_write))
    print(line('read (tolerant reader)', t_read))
    print(line('read + decode (read_stream)', t_decode))
    print(line('read (rosbags raw)', t_raw_read))
    print(f'ratio ours/raw: write {t_raw_write / t_write:.2f}, read {t_raw_read / t_read:.2f}')
    print(json.dumps({'write_mb_s': round(payload_mb / t_write, 1),
                      'read_mb_s': round(payload_mb / t_read, 1),
                      'raw_write_mb_s': round(payload_mb / t_raw_write, 1),
                      'raw_read_mb_s': round(payload_mb / t_raw_read, 1)}))


if __name__ == '__main__':
    main()
