"""The ``bearing/health`` array: per bearing health index, RUL, its interval and onset.

``std_msgs/Float32MultiArray``, B x 8, labelled like the other array topics
(:mod:`bearing_monitor.wire.arrays`): ``dim[0]`` label ``bearing:front,rear``
(size B, stride B*8); ``dim[1]`` label ``health:window_seq=...;stamp_ns=...``
(size 8, stride 8), the columns :data:`HEALTH_FIELDS`:

``health_index``
    Smoothed index, ln of the ratio to the bearing's baseline (0 while learning).
``rul_s``, ``rul_low_s``, ``rul_high_s``
    RUL and its 90 % interval, s (NaN while the baseline is learned): the
    degradation model's from onset on, the life-based estimate before.
``onset_s``
    Time of the onset from the start of the bearing's history, s (NaN: none).
``life_s``
    Time of this row from the start of the bearing's history, s.
``level``
    0 OK, 1 WARN (onset), 2 ERROR (past the error level): ``Level`` values.
``state``
    0 learning the baseline, 1 tracking (no onset), 2 degrading (the RUL is
    the degradation model's).

Times are relative to the start of each history so that float32 keeps them
to the second over a hundred days.
"""

from __future__ import annotations

import array
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from bearing_monitor.core.stream.blocks import check_channel_names
from bearing_monitor.errors import InputError
from bearing_monitor.wire.arrays import Array2D, MultiArrayLike, unpack
from bearing_monitor.wire.labels import format_kv, format_names, get_int, parse_kv, parse_names
from bearing_monitor.wire.topics import HEALTH

__all__ = ['HEALTH_FIELDS', 'HEALTH_STATES', 'HealthBlock', 'decode_health', 'encode_health']

#: Columns of ``bearing/health``, in order.
HEALTH_FIELDS = ('health_index', 'rul_s', 'rul_low_s', 'rul_high_s', 'onset_s', 'life_s',
                 'level', 'state')
#: Meaning of the ``state`` column's values 0, 1, 2.
HEALTH_STATES = ('learning', 'tracking', 'degrading')


@dataclass(frozen=True)
class HealthBlock:
    """Decoded ``bearing/health``: ``values`` (B, 8) in :data:`HEALTH_FIELDS` order."""

    values: npt.NDArray[np.float64]
    bearing_names: tuple[str, ...]
    window_seq: int
    stamp_ns: int

    def as_dict(self) -> dict[str, dict[str, float]]:
        """``{bearing: {field: value}}``."""
        return {b: dict(zip(HEALTH_FIELDS, map(float, row), strict=True))
                for b, row in zip(self.bearing_names, self.values, strict=True)}


def encode_health(values: npt.ArrayLike, *, bearing_names: Sequence[str], window_seq: int,
                  stamp_ns: int) -> Array2D:
    """(B, 8) rows in :data:`HEALTH_FIELDS` order (NaN where a value is missing)."""
    names = check_channel_names(bearing_names, 'bearing_names')
    v = np.asarray(values, dtype=np.float64).reshape(-1, len(HEALTH_FIELDS))
    if v.shape[0] != len(names):
        err = f'health values shape {v.shape} does not match {len(names)} bearings'
        raise InputError(err)
    label = format_kv('health', {'window_seq': int(window_seq), 'stamp_ns': int(stamp_ns)})
    data = array.array('f', np.ascontiguousarray(v, dtype=np.float32).tobytes())
    return Array2D(format_names('bearing', list(names)), label, v.shape[0], v.shape[1], data)


def decode_health(msg: MultiArrayLike) -> HealthBlock:
    """Unpack a ``bearing/health`` message.

    Raises
    ------
    InputError
        Wrong layout, labels or column count.
    """
    label0, label1, data = unpack(msg, HEALTH, max_cols=len(HEALTH_FIELDS))
    names = parse_names(label0, 'bearing', HEALTH)
    if len(names) != data.shape[0] or data.shape[1] != len(HEALTH_FIELDS):
        err = (f'{HEALTH}: expected {len(names)} x {len(HEALTH_FIELDS)} values '
               f'(got {data.shape})')
        raise InputError(err)
    kv = parse_kv(label1, 'health', HEALTH)
    return HealthBlock(data.astype(np.float64), names, get_int(kv, 'window_seq', HEALTH),
                       get_int(kv, 'stamp_ns', HEALTH))
