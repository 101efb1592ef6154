"""Offered QoS profiles read from a bag, reduced to plain policy values.

A channel's ``offered_qos_profiles`` (a YAML text) and the metadata's lists
come from the file: they are parsed only up to
:data:`~bearing_monitor.bag.limits.MAX_QOS_TEXT_BYTES`, and only the rosbag2
policy keys with scalar values (or ``{sec, nsec}`` durations) are kept, so
that nothing nested (a YAML alias bomb) reaches ``bag info`` or ``play``.
"""

from __future__ import annotations

import functools
from typing import Any

from bearing_monitor.bag.limits import MAX_QOS_PROFILES, MAX_QOS_TEXT_BYTES

__all__ = ['clean_qos_profiles', 'parse_qos_text']

_QOS_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
             'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions')


def clean_qos_profiles(value: object) -> list[dict[str, Any]]:
    """The offered QoS profiles of a parsed YAML value, reduced to plain policy values.

    Keeps at most :data:`~bearing_monitor.bag.limits.MAX_QOS_PROFILES` mappings
    and of each only the rosbag2 policy keys with a scalar value (name or
    number) or a ``{sec, nsec}`` duration, so that nothing nested (a YAML
    alias bomb) reaches the callers.
    """
    if not isinstance(value, list):
        return []
    out = []
    for item in value[:MAX_QOS_PROFILES]:
        if not isinstance(item, dict):
            continue
        profile: dict[str, Any] = {}
        for key in _QOS_KEYS:
            v = item.get(key)
            if isinstance(v, (str, int, float, bool)):
                profile[key] = v
            elif isinstance(v, dict) and all(isinstance(v.get(k), int) for k in ('sec', 'nsec')):
                profile[key] = {'sec': v['sec'], 'nsec': v['nsec']}
        out.append(profile)
    return out


@functools.lru_cache(maxsize=256)
def _parsed_qos(text: str) -> tuple[dict[str, Any], ...]:
    import yaml

    loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
    try:
        value = yaml.load(text, Loader=loader)
    except (yaml.YAMLError, RecursionError, ValueError):
        # ValueError: a YAML timestamp that is no date (2001-02-30), from datetime
        return ()
    return tuple(clean_qos_profiles(value))


def parse_qos_text(text: str) -> list[dict[str, Any]]:
    """The offered QoS profiles of a channel's ``offered_qos_profiles`` YAML text."""
    if not text or len(text) > MAX_QOS_TEXT_BYTES:
        return []
    return [{k: dict(v) if isinstance(v, dict) else v for k, v in q.items()}
            for q in _parsed_qos(text)]
