"""In-process node tests: parameters, refusal of bad values, block layout, bad input."""

from __future__ import annotations

import math
import time
from typing import Callable

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from numpy.testing import assert_array_equal
from rcl_interfaces.msg import ParameterType
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float32MultiArray, MultiArrayDimension, String

from bearing_monitor import msgs
from bearing_monitor.core.simulator import Simulator, SimulatorConfig

pytestmark = [pytest.mark.ros, pytest.mark.timeout(90)]


@pytest.fixture
def ros(ros_domain: int):
    """An initialised rclpy context on a private domain, with an executor."""
    rclpy.init()
    executor = SingleThreadedExecutor()
    yield executor
    executor.shutdown()
    rclpy.try_shutdown()


def spin_until(executor: SingleThreadedExecutor, done: Callable[[], bool],
               timeout_s: float) -> bool:
    """spin_once until ``done()`` or the deadline; return ``done()``."""
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return done()


def _listen(node, mtype, topic, qos=None):
    got = []
    node.create_subscription(mtype, topic, got.append, qos or msgs.accel_qos(100))
    return got


# ---------------------------------------------------------------- simulator
def test_simulator_declares_every_config_field(ros) -> None:
    from bearing_monitor.nodes.simulator_node import SimulatorNode

    node = SimulatorNode(parameter_overrides=[Parameter('max_blocks', value=1)])
    try:
        names = {f for f in SimulatorConfig.__dataclass_fields__}
        declared = set(node._parameters)
        assert {'model', 'bearing', 'shaft_speed_hz', 'radial_load_n', 'radial_clearance_m',
                'front_defect', 'front_defect_length_m', 'rear_defect', 'noise_std_m_s2',
                'seed', 'sample_rate_hz', 'block_samples', 'speedup'} <= declared
        assert names <= declared
        d = node.describe_parameters(['shaft_speed_hz', 'model', 'seed', 'block_samples'])
        assert d[0].type == ParameterType.PARAMETER_DOUBLE
        assert (d[0].floating_point_range[0].from_value,
                d[0].floating_point_range[0].to_value) == (0.5, 500.0)
        assert 'Shaft speed, Hz' in d[0].description
        assert d[1].read_only and d[2].read_only and d[3].read_only
        assert d[3].integer_range[0].from_value == 16
    finally:
        node.destroy_node()


def test_simulator_refuses_invalid_values_and_keeps_running(ros) -> None:
    from bearing_monitor.nodes.simulator_node import SimulatorNode

    node = SimulatorNode(parameter_overrides=[Parameter('speedup', value=20.0)])
    ros.add_node(node)
    try:
        r = node.set_parameters([Parameter('front_defect', value='crack')])[0]
        assert not r.successful and "front_defect must be one of" in r.reason
        assert "(got 'crack')" in r.reason
        r = node.set_parameters([Parameter('resonance_hz', value=4500.0)])[0]
        assert not r.successful and 'resonance_hz=4500.0' in r.reason
        r = node.set_parameters([Parameter('model', value='paper')])[0]
        assert not r.successful and 'read-only' in r.reason
        r = node.set_parameters([Parameter('shaft_speed_hz', value=-3.0)])[0]
        assert not r.successful
        assert node.get_parameter('front_defect').value == 'outer_race'
        assert node.get_parameter('shaft_speed_hz').value == 25.0
        assert spin_until(ros, lambda: node.blocks_published >= 5, 10.0)
        # a valid change is applied from the next block: the rig/truth follow it
        r = node.set_parameters([Parameter('front_defect', value='inner_race'),
                                 Parameter('shaft_speed_hz', value=20.0)])[0]
        assert r.successful
        n0 = node.blocks_published
        assert spin_until(ros, lambda: node.blocks_published >= n0 + 2, 10.0)
        assert node.rig().shaft_hz == 20.0
        truth = node._sim.ground_truth()
        assert truth['bearings']['front']['defect'] == 'inner_race'
    finally:
        node.destroy_node()


def test_simulator_block_layout_and_content(ros) -> None:
    from bearing_monitor.nodes.simulator_node import SimulatorNode

    node = SimulatorNode(parameter_overrides=[
        Parameter('speedup', value=10.0), Parameter('block_samples', value=500),
        Parameter('model', value='paper'), Parameter('seed', value=7),
        Parameter('max_blocks', value=4)])
    probe = rclpy.create_node('probe')
    ros.add_node(node)
    ros.add_node(probe)
    try:
        blocks = _listen(probe, Float32MultiArray, msgs.ACCEL_TOPIC)
        rigs = _listen(probe, String, msgs.RIG_TOPIC, msgs.latched_qos())
        clocks = _listen(probe, ClockMsg, msgs.CLOCK_TOPIC, 10)
        truths = _listen(probe, String, msgs.TRUTH_TOPIC, 10)
        assert spin_until(ros, lambda: len(blocks) >= 4 and rigs and truths, 15.0)
        m = blocks[0]
        assert m.layout.dim[0].label == 'channel:s1,s2,s3,s4'
        assert (m.layout.dim[0].size, m.layout.dim[0].stride) == (4, 2000)
        assert m.layout.dim[1].label.startswith('sample:fs_hz=10000.0;seq=0;stamp_ns=')
        assert (m.layout.dim[1].size, m.layout.dim[1].stride) == (500, 500)
        decoded = [msgs.msg_to_accel(b) for b in blocks[:4]]
        assert [b.seq for b in decoded] == [0, 1, 2, 3]
        # stamps advance by exactly one block of simulated time (50 ms)
        assert np.diff([b.stamp_ns for b in decoded]).tolist() == [50_000_000] * 3
        # content: the same samples as the core simulator with the same config
        ref = Simulator(SimulatorConfig(model='paper', seed=7)).generate(2000)
        got = np.concatenate([b.data for b in decoded], axis=1)
        assert_array_equal(got, ref.astype(np.float32).astype(np.float64))
        rig = msgs.msg_to_rig(rigs[-1])
        assert rig.bearings == {'front': {'preset': '6206', 'channels': ('s1', 's2')},
                                'rear': {'preset': '6206', 'channels': ('s3', 's4')}}
        assert (rig.shaft_hz, rig.sample_rate_hz) == (25.0, 10000.0)
        truth = msgs.msg_to_truth(truths[-1])
        assert truth['bearings']['front']['fault_hz'] == pytest.approx(
            truth['bearings']['front']['bpfo_hz'])
        assert clocks, '/clock not published'
        assert spin_until(ros, lambda: False, 0.3) is False
        assert len(blocks) == 4  # max_blocks stops the stream
    finally:
        probe.destroy_node()
        node.destroy_node()
