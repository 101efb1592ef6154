"""Declared bounds of configuration fields: the one validator of every config.

A config is a frozen dataclass whose fields are declared with :func:`param`
(default, bounds, choices); its ``__post_init__`` calls :func:`validate`, which
checks and normalises every declared field, and then adds the cross-field
checks that one field alone cannot express. The ROS nodes read the same
:class:`Bound` objects (:func:`bounds`) to build their parameter descriptors,
and validate a parameter change by building the dataclass again, so a bound
is written once and a value is judged the same way from Python, a params file,
the command line or ``ros2 param set``.

Every rejection is a :class:`~bearing_monitor.errors.ConfigError` naming the
field, the bound and the value, e.g. ``'window_s must be a finite number in
[0.5, 60] (got 0.2)'``.

Examples
--------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Window:
...     window_s: float = param(1.0, lo=0.5, hi=60.0)
...     def __post_init__(self) -> None:
...         validate(self)
>>> Window(window_s=2).window_s
2.0
>>> Window(window_s=0.2)
Traceback (most recent call last):
...
bearing_monitor.errors.ConfigError: window_s must be a finite number in [0.5, 60] (got 0.2)
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from bearing_monitor.errors import ConfigError

__all__ = ['BOUND_KEY', 'READ_ONLY_KEY', 'Bound', 'bounds', 'check', 'param', 'read_only',
           'validate']

#: Key of a field's ``metadata`` holding its :class:`Bound`.
BOUND_KEY = 'bearing_monitor.bound'
#: Key of a field's ``metadata`` marking it structural: fixed once a node runs.
READ_ONLY_KEY = 'bearing_monitor.read_only'

_KINDS = (float, int, bool, str)
T = TypeVar('T')


def _num(v: float) -> str:
    return f'{v:g}' if isinstance(v, float) else str(v)


@dataclass(frozen=True)
class Bound:
    """What one field accepts.

    Parameters
    ----------
    kind : type
        ``float``, ``int``, ``bool`` or ``str``: the type of the value, or of
        every item when ``length`` is given.
    lo, hi : float or None
        Lower and upper bound (None: unbounded on that side).
    lo_open, hi_open : bool
        The bound itself is excluded.
    choices : tuple of str, optional
        The accepted strings (``kind`` str).
    length : int or None
        The value is a sequence of exactly this many items (0: any number);
        None for a scalar.
    nullable : bool
        ``None`` is accepted.
    """

    kind: type
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None
    nullable: bool = False

    def describe(self) -> str:
        """The bound in words: ``'a finite number in (0, 60]'``, ``'an integer >= 1'``..."""
        if self.kind is bool:
            return 'True or False'
        if self.kind is str:
            return f'one of {self.choices}' if self.choices else 'a string'
        noun = 'an integer' if self.kind is int else 'a finite number'
        if self.lo is not None and self.hi is not None:
            left = '(' if self.lo_open else '['
            right = ')' if self.hi_open else ']'
            return f'{noun} in {left}{_num(self.lo)}, {_num(self.hi)}{right}'
        if self.lo is not None:
            return f'{noun} {">" if self.lo_open else ">="} {_num(self.lo)}'
        if self.hi is not None:
            return f'{noun} {"<" if self.hi_open else "<="} {_num(self.hi)}'
        return 'an integer' if self.kind is int else 'a finite number'

    def _scalar(self, name: str, value: Any, what: str) -> Any:
        """Check and normalise one scalar; ``what`` names the bound in the error."""
        if self.kind is bool:
            if isinstance(value, (bool, np.bool_)):
                return bool(value)
            return self._fail(name, value, what)
        if self.kind is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                return self._fail(name, value, what)
            return value
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float,
                                                                         np.integer,
                                                                         np.floating)):
            return self._fail(name, value, what)
        if self.kind is int:
            if isinstance(value, (float, np.floating)):
                return self._fail(name, value, what)
            value = int(value)
        else:
            value = float(value)
            if not math.isfinite(value):
                return self._fail(name, value, what)
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            return self._fail(name, value, what)
        if self.hi is not None and (value > self.hi or (self.hi_open and value == self.hi)):
            return self._fail(name, value, what)
        return value

    @staticmethod
    def _fail(name: str, value: Any, what: str) -> Any:
        msg = f'{name} must be {what} (got {value!r})'
        raise ConfigError(msg)

    def check(self, name: str, value: Any) -> Any:
        """``value`` normalised (int -> float, list -> tuple), or ConfigError.

        Raises
        ------
        ConfigError
            The value is of the wrong type or outside the bound; the message
            names ``name``, the bound and the value.
        """
        if value is None and self.nullable:
            return None
        if self.length is None:
            return self._scalar(name, value, self.describe())
        count = f'{self.length} ' if self.length else ''
        what = f'a sequence of {count}values, each {self.describe()}'
        if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
            return self._fail(name, value, what)
        items = tuple(value)
        if self.length and len(items) != self.length:
            return self._fail(name, value, what)
        try:
            return tuple(self._scalar(name, v, what) for v in items)
        except ConfigError:
            return self._fail(name, value, what)


def param(default: Any, *, lo: float | None = None, hi: float | None = None,
          lo_open: bool = False, hi_open: bool = False,
          choices: Sequence[str] | None = None, length: int | None = None,
          nullable: bool = False, kind: type | None = None, read_only: bool = False) -> Any:
    """A dataclass field with its :class:`Bound` (``kind`` from the default's type).

    Parameters
    ----------
    default
        Default value (``dataclasses.MISSING``: a required field); a tuple
        default makes a sequence field (``length`` defaults to its length, 0
        for an empty tuple).
    lo, hi, lo_open, hi_open, choices, length, nullable
        See :class:`Bound`.
    kind : type, optional
        Needed when ``default`` is None or an empty tuple.
    read_only : bool
        Structural: a running node does not accept a change (sample rate,
        model, seed...).
    """
    if kind is None:
        if default is dataclasses.MISSING:
            msg = 'param: a field without a default needs kind='
            raise TypeError(msg)
        sample = default[0] if isinstance(default, tuple) and default else default
        kind = type(sample)
        if isinstance(default, tuple) and length is None:
            length = len(default)
        if kind not in _KINDS:
            msg = f'param: cannot infer the kind of default {default!r}; pass kind='
            raise TypeError(msg)
    elif isinstance(default, tuple) and length is None:
        length = len(default)
    bound = Bound(kind=kind, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
                  choices=tuple(choices) if choices is not None else None, length=length,
                  nullable=nullable)
    metadata = {BOUND_KEY: bound, READ_ONLY_KEY: read_only}
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def validate(config: Any) -> None:
    """Check and normalise every :func:`param` field of a (frozen) dataclass instance.

    Raises
    ------
    ConfigError
        The first field whose value its bound refuses.
    """
    for f in dataclasses.fields(config):
        bound = f.metadata.get(BOUND_KEY)
        if bound is not None:
            object.__setattr__(config, f.name, bound.check(f.name, getattr(config, f.name)))


def bounds(cls: type) -> dict[str, Bound]:
    """``{field: Bound}`` of the :func:`param` fields of a dataclass type."""
    return {f.name: f.metadata[BOUND_KEY] for f in dataclasses.fields(cls)
            if BOUND_KEY in f.metadata}


def read_only(cls: type) -> frozenset[str]:
    """Names of the :func:`param` fields of ``cls`` declared ``read_only``."""
    return frozenset(f.name for f in dataclasses.fields(cls) if f.metadata.get(READ_ONLY_KEY))


def check(name: str, value: Any, *, kind: type = float, lo: float | None = None,
          hi: float | None = None, lo_open: bool = False, hi_open: bool = False) -> Any:
    """Check one function argument against a bound (same rule and message as a field).

    >>> check('shaft_hz', 25, lo=0.0, lo_open=True)
    25.0
    """
    return Bound(kind=kind, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open).check(name, value)
