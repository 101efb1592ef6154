"""Status reports and input-error counters of the stages (pure)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar, Protocol, TypeVar

from bearing_monitor.core.vocabulary import Level

__all__ = ['InputErrors', 'StatusReport', 'default_hardware_id', 'format_value',
           'with_hardware_id']


class _RigSettings(Protocol):
    """A settings dataclass naming its rig in ``hardware_id``."""

    __dataclass_fields__: ClassVar[dict[str, Any]]

    @property
    def hardware_id(self) -> str: ...


_S = TypeVar('_S', bound=_RigSettings)


def default_hardware_id(namespace: str) -> str:
    """The rig's name from a node namespace: ``/plant/rig1`` -> ``plant/rig1``, ``/`` -> ``rig``.

    Two rigs on one graph run in two namespaces, so this tells their statuses apart.
    """
    return namespace.strip('/') or 'rig'


def with_hardware_id(settings: _S, namespace: str) -> _S:
    """``settings`` with an empty ``hardware_id`` set to ``default_hardware_id(namespace)``.

    Every node names its rig so: the parameter when given, else the namespace.
    """
    return replace(settings, hardware_id=settings.hardware_id or default_hardware_id(namespace))


def format_value(value: Any) -> str:
    """A diagnostic key/value as text (floats to 6 significant digits, lists comma-joined)."""
    if isinstance(value, float):
        return 'nan' if math.isnan(value) else f'{value:.6g}'
    if isinstance(value, (list, tuple)):
        return ','.join(format_value(v) for v in value)
    return str(value)


@dataclass(frozen=True)
class StatusReport:
    """One ``diagnostic_msgs/DiagnosticStatus`` before it becomes a message.

    Attributes
    ----------
    task : str
        What the status is about (``'input'``, ``'front bearing'``); the node
        names it ``'<node fully qualified name>: <task>'`` (diagnostic_updater's
        convention).
    hardware_id : str
        What it is about physically (``'rig1/front:6206'``).
    level : Level
        OK, WARN, ERROR or STALE.
    message : str
        One human sentence.
    values : dict
        Key/values (text after :func:`format_value`).
    """

    task: str
    hardware_id: str
    level: Level
    message: str
    values: Mapping[str, Any] = field(default_factory=dict)


class InputErrors:
    """Counts refused input messages per topic; remembers the last one and when.

    Parameters
    ----------
    hold_s : float
        How long after the last refused message :meth:`recent` says so, s.
    """

    def __init__(self, *, hold_s: float = 3.0) -> None:
        self.hold_s = hold_s
        self.counts: dict[str, int] = {}
        self.last: str = ''
        self.last_time: float = -math.inf

    @property
    def total(self) -> int:
        """All refused messages seen."""
        return sum(self.counts.values())

    def count(self, topic: str, error: BaseException, now: float) -> int:
        """Count one refused message on ``topic`` at time ``now`` (s); its count on the topic."""
        self.counts[topic] = self.counts.get(topic, 0) + 1
        text = str(error)
        self.last = text if text.startswith(topic) else f'{topic}: {text}'
        self.last_time = now
        return self.counts[topic]

    def recent(self, now: float) -> bool:
        """True when a message was refused less than ``hold_s`` before ``now``."""
        return now - self.last_time < self.hold_s

    def values(self) -> dict[str, Any]:
        """Key/values for a diagnostic status."""
        out: dict[str, Any] = {'malformed_messages': self.total}
        out.update({f'malformed {t}': n for t, n in self.counts.items()})
        if self.last:
            out['last_error'] = self.last
        return out
