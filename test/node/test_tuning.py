"""CPU wake-up latency (PM QoS) requests: the request object and the nodes that hold it."""

from __future__ import annotations

import pathlib
from collections.abc import Iterator

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from support import listen, spin_until, status_values

from bearing_monitor.errors import ConfigError
from bearing_monitor.nodes.tuning import PROCESS_WAKE_REQUEST, WakeLatencyRequest
from bearing_monitor.wire import topics

pytestmark = pytest.mark.timeout(90)


@pytest.fixture
def wake_device(tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[pathlib.Path]:
    """A file standing in for /dev/cpu_dma_latency under the process' request."""
    dev = tmp_path / 'cpu_dma_latency'
    dev.write_bytes(b'')
    PROCESS_WAKE_REQUEST.release()
    monkeypatch.setattr(PROCESS_WAKE_REQUEST, 'device', str(dev))
    yield dev
    PROCESS_WAKE_REQUEST.release()


def _requests(dev: pathlib.Path) -> list[int]:
    return list(np.frombuffer(dev.read_bytes(), dtype='=i4'))


def test_cpu_wake_latency_is_written_lowered_never_raised(tmp_path: pathlib.Path) -> None:
    dev = tmp_path / 'cpu_dma_latency'
    dev.write_bytes(b'')
    req = WakeLatencyRequest(str(dev))
    assert req.hold(50) == ''
    assert req.held_us == 50
    assert _requests(dev) == [50]  # the kernel's format: one native s32, us
    assert req.hold(100) == ''  # a looser request keeps the held one
    assert _requests(dev) == [50]
    assert req.hold(0) == ''  # a tighter one rewrites it on the same fd
    assert _requests(dev) == [50, 0]
    req.release()
    assert req.held_us is None
    missing = tmp_path / 'no' / 'device'
    assert WakeLatencyRequest(str(missing)).hold(0) == f'{missing}: No such file or directory'
    # opened, but the write fails: the reason is given and nothing is held
    full = WakeLatencyRequest('/dev/full')
    assert full.hold(0) == '/dev/full: No space left on device'
    assert full.held_us is None
    for bad in (-1, 2**31, 1.5, True):
        with pytest.raises(ConfigError, match=r'cpu wake-up latency must be an integer in '
                                              r'\[0, 2147483647\] us \(got'):
            req.hold(bad)


def test_nodes_hold_the_wake_latency_they_are_given_and_say_so(ros, wake_device,
                                                               monkeypatch) -> None:
    from bearing_monitor.nodes.diagnosis_node import DiagnosisNode
    from bearing_monitor.nodes.envelope_node import EnvelopeNode

    off = DiagnosisNode()
    env = EnvelopeNode(parameter_overrides=[Parameter('cpu_wake_latency_us', value=0)])
    try:
        d = env.describe_parameters(['cpu_wake_latency_us'])[0]
        assert d.read_only and d.integer_range[0].from_value == -1
        assert off.get_parameter('cpu_wake_latency_us').value == -1
        assert _requests(wake_device) == [0]
        values = off.statuses()[-1].values
        # the node asked for nothing, but shares the process that holds 0
        assert values['cpu_wake_latency'] == 'not requested (this process holds 0 us)'
        got = listen(env, DiagnosticArray, topics.DIAGNOSTICS, 10)
        ros.add_node(env)
        assert spin_until(ros, lambda: got, 5.0)
        assert status_values(got[0].status[0])['cpu_wake_latency'] == '0 us held'
    finally:
        off.destroy_node()
        env.destroy_node()
    PROCESS_WAKE_REQUEST.release()
    # A system that refuses the request: the node starts and says why.
    monkeypatch.setattr(PROCESS_WAKE_REQUEST, 'device', str(wake_device.parent / 'none'))
    diag = DiagnosisNode(parameter_overrides=[Parameter('cpu_wake_latency_us', value=10)])
    try:
        assert diag.statuses()[-1].values['cpu_wake_latency'] == (
            f'10 us not applied: {wake_device.parent / "none"}: No such file or directory')
    finally:
        diag.destroy_node()
    assert PROCESS_WAKE_REQUEST.held_us is None
    monkeypatch.setattr(PROCESS_WAKE_REQUEST, 'device', str(wake_device))
    assert PROCESS_WAKE_REQUEST.hold(0) == ''
    diag = DiagnosisNode(parameter_overrides=[Parameter('cpu_wake_latency_us', value=50)])
    try:  # a looser request than the process' own: the status says which one is in force
        assert diag.statuses()[-1].values['cpu_wake_latency'] == '50 us requested, 0 us held'
    finally:
        diag.destroy_node()
