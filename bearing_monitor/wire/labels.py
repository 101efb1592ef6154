"""The ``MultiArrayLayout`` labels of the array topics: ``name:a,b`` and ``name:k=v;k=v``.

``dim[0].label`` names the rows (``channel:s1,s2,s3,s4``), ``dim[1].label``
carries the fields a consumer needs (``sample:fs_hz=10000.0;seq=17;stamp_ns=...``).
Every parse error is an :class:`~bearing_monitor.errors.InputError` naming the
topic and the label.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

from bearing_monitor.core.stream.blocks import check_channel_names
from bearing_monitor.errors import InputError

__all__ = ['format_kv', 'format_names', 'get_float', 'get_int', 'parse_kv', 'parse_names']

T = TypeVar('T')


def format_kv(name: str, values: Mapping[str, Any]) -> str:
    """``'name:k1=v1;k2=v2'``."""
    return name + ':' + ';'.join(f'{k}={v}' for k, v in values.items())


def format_names(name: str, names: tuple[str, ...] | list[str]) -> str:
    """``'name:a,b,c'``."""
    return f'{name}:' + ','.join(names)


def parse_kv(label: str, name: str, topic: str) -> dict[str, str]:
    """The ``k=v`` items of a ``dim[1]`` label that must start with ``name:``."""
    head, sep, rest = str(label).partition(':')
    if head != name or not sep:
        msg = f'{topic}: dim[1] label must start with {name + ":"!r} (got {label!r})'
        raise InputError(msg)
    out: dict[str, str] = {}
    for item in filter(None, rest.split(';')):
        key, eq, value = item.partition('=')
        if not eq or not key:
            msg = f'{topic}: malformed key=value item {item!r} in label {label!r}'
            raise InputError(msg)
        out[key.strip()] = value.strip()
    return out


def parse_names(label: str, name: str, topic: str) -> tuple[str, ...]:
    """The row names of a ``dim[0]`` label that must start with ``name:``."""
    head, sep, rest = str(label).partition(':')
    if head != name or not sep:
        msg = f'{topic}: dim[0] label must start with {name + ":"!r} (got {label!r})'
        raise InputError(msg)
    return check_channel_names([n.strip() for n in rest.split(',')], f'{topic} dim[0] label')


def _field(kv: Mapping[str, str], key: str, topic: str, parse: Callable[[str], T],
           what: str) -> T:
    if key not in kv:
        msg = f'{topic}: label lacks {key}= (has {sorted(kv)})'
        raise InputError(msg)
    try:
        return parse(kv[key])
    except ValueError:
        msg = f'{topic}: {key} is not {what} (got {kv[key]!r})'
        raise InputError(msg) from None


def get_float(kv: Mapping[str, str], key: str, topic: str, *, positive: bool = True) -> float:
    """A finite (and by default positive) number of a parsed label."""
    value = _field(kv, key, topic, float, 'a number')
    if not math.isfinite(value) or (positive and value <= 0):
        msg = f'{topic}: {key} must be finite{" and > 0" if positive else ""} (got {value!r})'
        raise InputError(msg)
    return value


def get_int(kv: Mapping[str, str], key: str, topic: str) -> int:
    """A non-negative integer of a parsed label."""
    value = _field(kv, key, topic, int, 'an integer')
    if value < 0:
        msg = f'{topic}: {key} must be >= 0 (got {value})'
        raise InputError(msg)
    return value
