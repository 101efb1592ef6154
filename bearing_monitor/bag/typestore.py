"""The ROS 2 Jazzy message types of rosbags: definitions, hashes, CDR (no rclpy)."""

from __future__ import annotations

import functools
from typing import Any

from bearing_monitor.errors import InputError

__all__ = ['deserialize_cdr', 'has_type', 'jazzy_typestore', 'serialize_cdr', 'type_definition']


@functools.lru_cache(maxsize=1)
def jazzy_typestore() -> Any:
    """rosbags' ROS 2 Jazzy type store (built once; no rclpy needed)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def type_definition(msgtype: str) -> tuple[str, str]:
    """Full ``ros2msg`` definition text and RIHS01 hash of a ROS 2 Jazzy message type.

    Uses rosbags' Jazzy type store, whose RIHS01 hashes equal the ones rclpy
    reports and rosbag2 stores (e.g. ``std_msgs/msg/String`` is
    ``RIHS01_df668c74...``).

    Raises
    ------
    InputError
        The type is not in the Jazzy type store.
    """
    store = jazzy_typestore()
    if msgtype not in store.fielddefs:
        msg = (f'message type {msgtype!r} is unknown to the ROS 2 Jazzy type store; '
               'give its definition and type hash explicitly')
        raise InputError(msg)
    text, _ = store.generate_msgdef(msgtype, ros_version=2)
    return text, store.hash_rihs01(msgtype)


def has_type(msgtype: str) -> bool:
    """True when ``msgtype`` (``pkg/msg/Type``) is a ROS 2 Jazzy message type."""
    return msgtype in jazzy_typestore().fielddefs


def deserialize_cdr(data: bytes, msgtype: str, *, what: str) -> Any:
    """Decode CDR bytes of a Jazzy message type into a rosbags message object.

    Raises
    ------
    InputError
        Unknown type, or bytes that are not a valid CDR message of it; the
        message starts with ``what`` (topic and time).
    """
    if not has_type(msgtype):
        err = (f'{what}: message type {msgtype or "(none)"!r} is unknown '
               '(not a ROS 2 Jazzy type); cannot decode it')
        raise InputError(err)
    try:
        return jazzy_typestore().deserialize_cdr(data, msgtype)
    except Exception as exc:
        err = f'{what} is not a valid {msgtype} ({type(exc).__name__}: {exc})'
        raise InputError(err) from None


def serialize_cdr(obj: Any, msgtype: str) -> bytes:
    """CDR bytes of a rosbags message object (alignment padding zeroed: reproducible)."""
    return bytes(jazzy_typestore().serialize_cdr(obj, msgtype))
