"""The shaft speed of a speed topic, per analysis window (what the diagnosis node uses).

A machine whose speed changes between windows is diagnosed at its current
speed: the speed samples received while a window's data was recorded give that
window's shaft speed, and a speed that changes inside the window by more than
the fault combs tolerate makes the window ``unknown`` (reported, not
diagnosed): its lines are smeared over the change.

The samples are placed on the receiving node's clock (a ``std_msgs/Float64``
has no stamp), as are the windows, so a window ending at arrival time ``t``
covers ``[t - span - margin, t]``: the margin is the pipeline's delay (block
publication, envelope analysis), a fraction of a second.

Sources (:data:`SPEED_SOURCES`): ``rig`` (the ``bearing/rig`` JSON or the
``shaft_speed_hz`` parameter: no topic), ``float64`` (``std_msgs/Float64``,
Hz), ``joint_state`` (``sensor_msgs/JointState``: the velocity of the joint
named ``speed_joint``, rad/s, taken as ``|v| / 2 pi`` Hz).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

__all__ = ['SPEED_SOURCES', 'SpeedTrack', 'WindowSpeed']

SPEED_SOURCES = ('rig', 'float64', 'joint_state')
#: Longest history kept, s (windows are at most 60 s).
_HISTORY_S = 180.0


@dataclass(frozen=True)
class WindowSpeed:
    """The shaft speed over one window, or why there is none.

    Attributes
    ----------
    shaft_hz : float or None
        Mean of the window's speed samples, Hz (None: no usable speed).
    change : float
        (max - min) / mean of the samples, 0 for one sample.
    samples : int
        Speed samples inside the window.
    reason : str
        Why the window cannot be diagnosed at a known speed ('' when it can).
    """

    shaft_hz: float | None
    change: float
    samples: int
    reason: str


class SpeedTrack:
    """Speed samples on the receiving clock, and the speed of a window from them.

    Parameters
    ----------
    tolerance : float
        Largest relative change inside a window that is still diagnosed.
    timeout_s : float
        A window without a sample of its own uses the last one if it is at
        most this old, s.
    margin_s : float
        How much before the window's span samples still count, s (the
        pipeline's delay).
    """

    def __init__(self, *, tolerance: float, timeout_s: float, margin_s: float = 0.5) -> None:
        self.tolerance, self.timeout_s, self.margin_s = tolerance, timeout_s, margin_s
        self._t: list[float] = []
        self._hz: list[float] = []

    def add(self, t_s: float, shaft_hz: float) -> None:
        """One speed sample (Hz) received at ``t_s`` (s, the node's monotonic clock)."""
        if self._t and t_s < self._t[-1]:
            t_s = self._t[-1]  # a clock never runs back; a late callback is "now"
        self._t.append(t_s)
        self._hz.append(shaft_hz)
        cut = bisect.bisect_left(self._t, t_s - _HISTORY_S)
        if cut:
            del self._t[:cut], self._hz[:cut]

    @property
    def last(self) -> tuple[float, float] | None:
        """``(t_s, shaft_hz)`` of the newest sample."""
        return (self._t[-1], self._hz[-1]) if self._t else None

    def window(self, end_s: float, span_s: float, topic: str) -> WindowSpeed:
        """The speed over the window whose data ended (arrived) at ``end_s``, ``span_s`` long."""
        lo = bisect.bisect_left(self._t, end_s - span_s - self.margin_s)
        hi = bisect.bisect_right(self._t, end_s)
        inside = self._hz[lo:hi]
        if not inside:
            if hi and end_s - self._t[hi - 1] <= self.timeout_s:
                return WindowSpeed(self._hz[hi - 1], 0.0, 0, '')
            age = f'for {end_s - self._t[-1]:.1f} s' if self._t else 'received'
            return WindowSpeed(None, 0.0, 0, f'no shaft speed on {topic} {age}')
        mean = sum(inside) / len(inside)
        change = (max(inside) - min(inside)) / mean
        if change > self.tolerance:
            why = (f'shaft speed changed from {min(inside):.3f} to {max(inside):.3f} Hz '
                   f'within the window ({100 * change:.1f} %, more than the '
                   f'{100 * self.tolerance:g} % the fault combs tolerate)')
            return WindowSpeed(None, change, len(inside), why)
        return WindowSpeed(mean, change, len(inside), '')
