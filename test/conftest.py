"""Shared test fixtures.

ROS hygiene: discovery stays on this host and every test that touches ROS
gets its own ROS_DOMAIN_ID (``ros_domain`` fixture), so two tests never see
each other's participants.
"""

from __future__ import annotations

import itertools
import os
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
SHARED_DATA = (REPO / '..' / 'shared' / 'data').resolve()

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')

# Domain IDs 1..100 are valid for Fast DDS on localhost; start from a value
# derived from the pid so that two pytest runs on one machine rarely collide.
_DOMAINS = itertools.count(1 + os.getpid() % 50)


@pytest.fixture
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> int:
    """A fresh ROS_DOMAIN_ID for this test, exported to child processes."""
    domain = 1 + (next(_DOMAINS) - 1) % 100
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return domain


@pytest.fixture(scope='session')
def shared_data() -> pathlib.Path:
    """The real recordings in ../shared/data (read-only)."""
    if not SHARED_DATA.is_dir():
        pytest.fail(f'real data folder missing: {SHARED_DATA}')
    return SHARED_DATA
