"""Shaft-speed messages: ``std_msgs/Float64`` (Hz) and ``sensor_msgs/JointState`` (rad/s).

Decoders read any object with the ROS attribute names (``data``; ``name``,
``velocity``), so they are tested without rclpy. The result must be a finite
speed in (0, :data:`MAX_SPEED_HZ`] Hz; anything else is refused with an
InputError naming the topic.
"""

from __future__ import annotations

import math
from typing import Any

from bearing_monitor.errors import InputError

__all__ = ['MAX_JOINTS', 'MAX_SPEED_HZ', 'decode_float64_speed', 'decode_joint_speed']

#: Most joints a JointState may list before it is refused (a robot has tens).
MAX_JOINTS = 10_000
#: Highest shaft speed a speed message may carry, Hz (60,000 rpm).
MAX_SPEED_HZ = 1000.0


def _checked(hz: Any, topic: str, what: str) -> float:
    if isinstance(hz, bool) or not isinstance(hz, (int, float)) or not math.isfinite(hz) \
            or not 0.0 < hz <= MAX_SPEED_HZ:
        msg = (f'{topic}: {what} must give a finite shaft speed in (0, {MAX_SPEED_HZ:g}] Hz '
               f'(got {hz!r})')
        raise InputError(msg)
    return float(hz)


def decode_float64_speed(msg: Any, topic: str) -> float:
    """The shaft speed of a ``std_msgs/Float64`` (its ``data``, Hz)."""
    return _checked(getattr(msg, 'data', None), topic, 'data')


def decode_joint_speed(msg: Any, joint: str, topic: str) -> float:
    """``|velocity| / (2 pi)`` Hz of joint ``joint`` in a ``sensor_msgs/JointState``.

    Raises
    ------
    InputError
        The joint is not listed, the message has no velocity for it, more
        than :data:`MAX_JOINTS` names, or a speed outside (0, :data:`MAX_SPEED_HZ`] Hz.
    """
    names = list(getattr(msg, 'name', ()) or ())
    if len(names) > MAX_JOINTS:
        msg_ = f'{topic}: {len(names)} joints, more than the {MAX_JOINTS} accepted'
        raise InputError(msg_)
    if joint not in names:
        shown = ', '.join(map(repr, names[:8])) + (' ...' if len(names) > 8 else '')
        msg_ = f'{topic}: no joint {joint!r} in the JointState (joints: {shown or "none"})'
        raise InputError(msg_)
    velocity = list(getattr(msg, 'velocity', ()) or ())
    i = names.index(joint)
    if i >= len(velocity):
        msg_ = (f'{topic}: the JointState gives no velocity for joint {joint!r} '
                f'({len(velocity)} velocities for {len(names)} joints)')
        raise InputError(msg_)
    v = velocity[i]
    return _checked(abs(v) / (2.0 * math.pi) if isinstance(v, (int, float)) else v, topic,
                    f'joint {joint!r} velocity')
