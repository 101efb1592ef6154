"""In-process node tests: parameters, refusal of bad values, block layout, bad input."""

from __future__ import annotations

import math
import pathlib
import signal
import subprocess
import sys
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


# ----------------------------------------------------------- envelope/diagnosis
def _accel_msgs(n_blocks: int, *, model: str = 'contact', fault: str = 'outer_race',
                block: int = 1000):
    sim = Simulator(SimulatorConfig(model=model, front_defect=fault))
    out = []
    for k in range(n_blocks):
        stamp = int(round(((k + 1) * block - 1) * 1e9 / sim.sample_rate_hz))
        out.append(msgs.accel_to_msg(sim.generate(block), fs_hz=sim.sample_rate_hz,
                                     channel_names=sim.channel_names, seq=k, stamp_ns=stamp))
    rig = {'shaft_hz': 25.0, 'sample_rate_hz': sim.sample_rate_hz,
           'channels': list(sim.channel_names), 'units': 'm/s^2', 'source': 'test',
           'bearings': {b: {'preset': '6206', 'channels': list(c)}
                        for b, c in sim.channel_bearings.items()}}
    return out, rig


def test_envelope_and_diagnosis_parameters(ros) -> None:
    from bearing_monitor.core.analysis import AnalysisConfig, DiagnosisConfig
    from bearing_monitor.nodes.diagnosis_node import DiagnosisNode
    from bearing_monitor.nodes.envelope_node import EnvelopeNode

    env = EnvelopeNode(parameter_overrides=[Parameter('window_s', value=0.5)])
    diag = DiagnosisNode()
    try:
        assert env.get_parameter('window_s').value == 0.5
        assert env.buffer.config.window_s == 0.5
        for f in ('band_selection', 'prewhiten', 'min_bandwidth_hz', 'envelope_max_hz'):
            assert env.get_parameter(f).value == getattr(AnalysisConfig(), f)
        d = env.describe_parameters(['overlap'])[0]
        assert d.floating_point_range[0].to_value == 0.95
        r = env.set_parameters_atomically([Parameter('overlap', value=0.9),
                                           Parameter('window_s', value=0.0)])
        assert not r.successful and 'window_s out of range' in r.reason
        assert env.get_parameter('overlap').value == 0.5  # atomic: nothing changed
        r = env.set_parameters([Parameter('band_selection', value='loudest')])[0]
        assert not r.successful and 'loudest' in r.reason
        assert env.get_parameter('band_selection').value == AnalysisConfig().band_selection
        assert env.set_parameters([Parameter('overlap', value=0.75)])[0].successful
        assert env.buffer.config.overlap == 0.75
        for f in ('harmonics', 'line_ratio', 'detect_score'):
            assert diag.get_parameter(f).value == getattr(DiagnosisConfig(), f)
        r = diag.set_parameters([Parameter('declare_windows', value=0)])[0]
        assert not r.successful
        r = diag.set_parameters([Parameter('bearing_presets', value=['6206', '9999'])])[0]
        assert not r.successful and "unknown bearing preset '9999'" in r.reason
        r = diag.set_parameters([Parameter('bearing_channels', value=['s1'])])[0]
        assert not r.successful and 'must have the same length (got 2, 2, 1)' in r.reason
        assert diag.set_parameters([Parameter('declare_windows', value=2)])[0].successful
        assert diag.describe_parameters(['qos_depth'])[0].read_only
        assert diag.rig.bearings['rear']['channels'] == ('s3', 's4')
    finally:
        env.destroy_node()
        diag.destroy_node()


def test_nodes_match_the_offline_chain(ros) -> None:
    """Envelope + diagnosis over topics give exactly run_stream's decisions."""
    from bearing_monitor.core.streaming import run_stream
    from bearing_monitor.nodes.diagnosis_node import DiagnosisNode
    from bearing_monitor.nodes.envelope_node import EnvelopeNode

    blocks, rig = _accel_msgs(30)
    env, diag = EnvelopeNode(), DiagnosisNode()
    src = rclpy.create_node('source')
    for n in (env, diag, src):
        ros.add_node(n)
    try:
        pub = src.create_publisher(Float32MultiArray, msgs.ACCEL_TOPIC, msgs.accel_qos(100))
        rig_pub = src.create_publisher(String, msgs.RIG_TOPIC, msgs.latched_qos())
        faults = _listen(src, Float32MultiArray, msgs.FAULT_FREQUENCY_TOPIC)
        rig_pub.publish(msgs.rig_to_msg(rig))
        assert spin_until(ros, lambda: pub.get_subscription_count() >= 1
                          and diag._rig is not None, 10.0)
        for m in blocks:
            pub.publish(m)
            ros.spin_once(timeout_sec=0.01)
        # 30 blocks of 0.1 s, window 1 s, hop 0.5 s -> 5 windows
        assert spin_until(ros, lambda: len(faults) >= 5, 30.0)
        offline = run_stream([msgs.msg_to_accel(m) for m in blocks], rig)
        assert offline.counters.windows == 5
        live = [msgs.msg_to_fault_frequency(f).as_dict() for f in faults]
        for k, dec in enumerate(offline.decisions['front']):
            got = live[k]['front']
            want = dec.frequency_hz if dec.frequency_hz is not None else math.nan
            assert got['detected_hz'] == pytest.approx(want, rel=1e-6, nan_ok=True)
            assert got['confidence'] == pytest.approx(dec.confidence, rel=1e-6)
        final = offline.final['front']
        assert final.fault == 'outer_race' and final.level in ('WARN', 'ERROR')
        assert diag.decisions['front'].message == final.message
        assert env.buffer.counters.lost_blocks == 0
    finally:
        for n in (env, diag, src):
            n.destroy_node()


def _status(arrays: list, name: str) -> DiagnosticStatus | None:
    found = [s for a in arrays for s in a.status if s.name == name]
    return found[-1] if found else None


def test_malformed_messages_are_counted_reported_and_survived(ros) -> None:
    from bearing_monitor.nodes.diagnosis_node import DiagnosisNode
    from bearing_monitor.nodes.envelope_node import EnvelopeNode

    env = EnvelopeNode(parameter_overrides=[Parameter('window_s', value=0.5),
                                            Parameter('diagnostics_period_s', value=0.2)])
    diag = DiagnosisNode(parameter_overrides=[Parameter('diagnostics_period_s', value=0.2)])
    src = rclpy.create_node('source')
    for n in (env, diag, src):
        ros.add_node(n)
    try:
        pub = src.create_publisher(Float32MultiArray, msgs.ACCEL_TOPIC, msgs.accel_qos(100))
        spec_pub = src.create_publisher(Float32MultiArray, msgs.SPECTRUM_TOPIC,
                                        msgs.accel_qos(100))
        status_pub = src.create_publisher(String, msgs.WINDOW_STATUS_TOPIC, msgs.accel_qos(100))
        diags = _listen(src, DiagnosticArray, msgs.DIAGNOSTICS_TOPIC, 50)
        windows = _listen(src, String, msgs.WINDOW_STATUS_TOPIC)
        assert spin_until(ros, lambda: pub.get_subscription_count() >= 1
                          and spec_pub.get_subscription_count() >= 1, 10.0)
        good, _ = _accel_msgs(16, fault='none')
        # 1. wrong layout: one dimension
        wrong_layout = Float32MultiArray(data=[0.0] * 8)
        wrong_layout.layout.dim = [MultiArrayDimension(label='channel:a', size=8, stride=8)]
        # 2. wrong length: layout says 4 x 1000, data holds 10 values
        wrong_length = msgs.accel_to_msg(np.zeros((4, 1000)), fs_hz=1e4,
                                         channel_names=('s1', 's2', 's3', 's4'), seq=0,
                                         stamp_ns=0)
        wrong_length.data = [0.0] * 10
        # 3. NaN samples
        nan = msgs.accel_to_msg(np.zeros((4, 1000)), fs_hz=1e4,
                                channel_names=('s1', 's2', 's3', 's4'), seq=0, stamp_ns=0)
        nan.data[5] = math.nan
        # 4. absurd sample count
        absurd = msgs.accel_to_msg(np.zeros((4, 10)), fs_hz=1e4,
                                   channel_names=('s1', 's2', 's3', 's4'), seq=0, stamp_ns=0)
        absurd.layout.dim[1].size = 4_000_000_000
        for m in (wrong_layout, wrong_length, nan, absurd):
            pub.publish(m)
        spec_pub.publish(wrong_layout)
        status_pub.publish(String(data='{"window_seq": "x"'))
        status_pub.publish(String(data='[1, 2]'))
        assert spin_until(ros, lambda: env.errors.total >= 4 and diag.errors.total >= 3, 10.0)
        assert env.errors.counts == {msgs.ACCEL_TOPIC: 4}
        assert diag.errors.counts == {msgs.SPECTRUM_TOPIC: 1, msgs.WINDOW_STATUS_TOPIC: 2}
        assert env.errors.last.startswith('/bearing/accel: /bearing/accel: absurd array size')
        n0 = len(diags)
        assert spin_until(ros, lambda: _status(diags[n0:], 'bearing_monitor: envelope input')
                          is not None and _status(diags[n0:], 'bearing_monitor: diagnosis input')
                          is not None, 5.0)
        st = _status(diags[n0:], 'bearing_monitor: envelope input')
        assert st.level == DiagnosticStatus.WARN and st.message.startswith('4 malformed')
        assert {kv.key: kv.value for kv in st.values}['malformed_messages'] == '4'
        st = _status(diags[n0:], 'bearing_monitor: diagnosis input')
        assert st is not None and {kv.key: kv.value for kv in st.values}[
            'malformed_messages'] == '3'
        # the nodes survived: good blocks still become windows (1.6 s, window 0.5 s, hop 0.25 s)
        for m in good:
            pub.publish(m)
        assert spin_until(ros, lambda: len(windows) >= 2 + 5, 20.0)
        assert env.errors.total == 4
    finally:
        for n in (env, diag, src):
            n.destroy_node()


def test_envelope_follows_the_stream_format(ros) -> None:
    """Nothing fixed to 4 channels or 10 kHz: 3 channels at 12.8 kHz; lost and out-of-order
    blocks counted from the sequence numbers."""
    from bearing_monitor.nodes.envelope_node import EnvelopeNode

    env = EnvelopeNode(parameter_overrides=[Parameter('window_s', value=0.5),
                                            Parameter('overlap', value=0.0)])
    src = rclpy.create_node('source')
    for n in (env, src):
        ros.add_node(n)
    try:
        pub = src.create_publisher(Float32MultiArray, msgs.ACCEL_TOPIC, msgs.accel_qos(100))
        spectra = _listen(src, Float32MultiArray, msgs.ENVELOPE_TOPIC)
        statuses = _listen(src, String, msgs.WINDOW_STATUS_TOPIC)
        assert spin_until(ros, lambda: pub.get_subscription_count() >= 1, 10.0)
        fs, n = 12800.0, 640
        rng = np.random.default_rng(1)
        # seq 10 lost, seq 12 arrives twice (the second copy is out of order)
        for seq in [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 12, 14, 15, 16, 17, 18, 19, 20, 21]:
            pub.publish(msgs.accel_to_msg(rng.normal(size=(3, n)), fs_hz=fs,
                                          channel_names=('x', 'y', 'z'), seq=seq,
                                          stamp_ns=(seq + 1) * 50_000_000))
        assert spin_until(ros, lambda: len(statuses) >= 2, 20.0)
        s = msgs.msg_to_spectrum(spectra[0], msgs.ENVELOPE_TOPIC)
        assert s.channel_names == ('x', 'y', 'z')
        first = msgs.msg_to_json(statuses[0], msgs.WINDOW_STATUS_TOPIC)
        second = msgs.msg_to_json(statuses[1], msgs.WINDOW_STATUS_TOPIC)
        assert (first['fs_hz'], first['n_samples']) == (fs, 6400)
        assert set(first['channels']) == {'x', 'y', 'z'}
        assert first['lost_blocks'] == 0 and second['lost_blocks'] == 1
        assert second['out_of_order_blocks'] == 1
        assert second['last_block_seq'] == 20
    finally:
        env.destroy_node()
        src.destroy_node()


def test_use_sim_time_follows_the_simulator_clock(ros) -> None:
    """With use_sim_time the downstream nodes run on /clock (10x faster than the wall)."""
    from bearing_monitor.nodes.diagnosis_node import DiagnosisNode
    from bearing_monitor.nodes.simulator_node import SimulatorNode

    sim = SimulatorNode(parameter_overrides=[Parameter('speedup', value=10.0),
                                             Parameter('model', value='paper')])
    diag = DiagnosisNode(parameter_overrides=[Parameter('use_sim_time', value=True)])
    for n in (sim, diag):
        ros.add_node(n)
    try:
        assert spin_until(ros, lambda: sim.blocks_published >= 30, 10.0)
        # Freeze the simulator, then let the diagnosis node take the last /clock
        # (on a loaded machine it may still be in flight).
        ros.remove_node(sim)
        sim_now = sim._origin_ns + int(sim.blocks_published * 1000 * 1e9 / 10000.0)
        spin_until(ros, lambda: abs(diag.get_clock().now().nanoseconds - sim_now)
                   <= 100_000_000, 2.0)
        diag_now = diag.get_clock().now().nanoseconds
        wall_now = time.time_ns()
        # the node clock is the simulator's /clock (the last block's end), not the wall clock,
        # which 30 simulated blocks at 10x have left about 2.7 s behind
        assert abs(diag_now - sim_now) <= 100_000_000
        assert sim_now - wall_now > 1_000_000_000
    finally:
        sim.destroy_node()
        diag.destroy_node()


def test_a_flat_sensor_is_reported_not_diagnosed(ros) -> None:
    from bearing_monitor.nodes.diagnosis_node import DiagnosisNode
    from bearing_monitor.nodes.envelope_node import EnvelopeNode

    sim = Simulator(SimulatorConfig(front_defect='none'))
    env, diag = EnvelopeNode(), DiagnosisNode()
    src = rclpy.create_node('source')
    for n in (env, diag, src):
        ros.add_node(n)
    try:
        pub = src.create_publisher(Float32MultiArray, msgs.ACCEL_TOPIC, msgs.accel_qos(100))
        assert spin_until(ros, lambda: pub.get_subscription_count() >= 1, 10.0)
        for k in range(15):
            x = sim.generate(1000)
            x[1] = 0.25  # s2 stuck at a constant value
            pub.publish(msgs.accel_to_msg(x, fs_hz=1e4, channel_names=sim.channel_names, seq=k,
                                          stamp_ns=(k + 1) * 100_000_000))
            ros.spin_once(timeout_sec=0.01)
        assert spin_until(ros, lambda: diag.decisions.get('front') is not None
                          and diag.decisions['front'].window_seq >= 1, 20.0)
        front, rear = diag.decisions['front'], diag.decisions['rear']
        assert (front.level, front.fault, front.sensor_status) == ('WARN', 'none', 'flat')
        assert front.message.endswith('; sensor status flat')
        assert (rear.level, rear.sensor_status) == ('OK', 'ok')
        statuses = {st.name: st for st in diag.statuses()}
        st = statuses['bearing_monitor: front bearing']
        assert st.level == DiagnosticStatus.WARN and st.hardware_id == 'front:6206'
        assert {kv.key: kv.value for kv in st.values}['sensor_status'] == 'flat'
    finally:
        for n in (env, diag, src):
            n.destroy_node()


# ------------------------------------------------------------ start and stop
def test_integer_literal_sets_a_double_parameter(ros) -> None:
    from bearing_monitor.nodes.envelope_node import EnvelopeNode
    from bearing_monitor.nodes.simulator_node import SimulatorNode

    # what `-p shaft_speed_hz:=30` and `fixed_band_hz:=[1000, 3000]` give rclpy: integers
    sim = SimulatorNode(parameter_overrides=[Parameter('shaft_speed_hz', value=30),
                                             Parameter('max_blocks', value=1)])
    env = EnvelopeNode(parameter_overrides=[Parameter('fixed_band_hz', value=[1000, 3000])])
    try:
        p = sim.get_parameter('shaft_speed_hz')
        assert p.type_ == Parameter.Type.DOUBLE and p.value == 30.0
        assert sim.rig().shaft_hz == 30.0
        assert sim._sim.ground_truth()['shaft_hz'] == 30.0
        band = env.get_parameter('fixed_band_hz')
        assert band.type_ == Parameter.Type.DOUBLE_ARRAY and list(band.value) == [1000.0, 3000.0]
    finally:
        sim.destroy_node()
        env.destroy_node()


def _run_node(module: str, *ros_args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', f'bearing_monitor.nodes.{module}',
                           '--ros-args', *ros_args],
                          capture_output=True, text=True, timeout=60)


_CLEARANCE = 'simulator_node:\n  ros__parameters:\n    radial_clearance_m: -1.0e-6\n'


@pytest.mark.timeout(240)
@pytest.mark.parametrize('module, args, files, line', [
    ('simulator_node', ['-p', 'shaft_speed_hz:=-1'], {},
     'simulator_node: parameter shaft_speed_hz must be in [0.5, 500] (got -1)'),
    ('simulator_node', ['-p', 'shaft_speed_hz:=.nan'], {},
     'simulator_node: parameter shaft_speed_hz must be in [0.5, 500] (got nan)'),
    ('simulator_node', ['-p', 'shaft_speed_hz:=fast'], {},
     "simulator_node: parameter shaft_speed_hz must be of type double (got 'fast' of type "
     'string)'),
    ('simulator_node', ['--params-file', '{clearance}'], {'clearance': _CLEARANCE},
     'simulator_node: parameter radial_clearance_m must be in [0, 0.0001] (got -1e-06)'),
    ('simulator_node', ['--params-file', '{broken}'], {'broken': 'a: [1, 2\n'},
     "simulator_node: params file '{broken}' is not valid YAML (line 2): expected ',' "
     "or ']', but got '<stream end>'"),
    ('simulator_node', ['--params-file', '{missing}'], {},
     "simulator_node: params file '{missing}' cannot be read: No such file or directory"),
    ('envelope_node', ['-p', 'overlap:=1.5'], {},
     'envelope_node: parameter overlap must be in [0, 0.95] (got 1.5)'),
    ('diagnosis_node', ['-p', 'declare_windows:=0'], {},
     'diagnosis_node: parameter declare_windows must be in [1, 100] (got 0)'),
    ('monitor', ['--params-file', '{broken}'], {'broken': 'simulator_node: [\n'},
     "monitor: params file '{broken}' is not valid YAML (line 2): expected the node "
     "content, but found '<stream end>'"),
])
def test_bad_start_parameters_exit_2_with_one_line(ros_domain: int, tmp_path, module: str,
                                                   args: list[str], files: dict[str, str],
                                                   line: str) -> None:
    paths = {name: str(tmp_path / f'{name}.yaml') for name in ('clearance', 'broken', 'missing')}
    for name, text in files.items():
        pathlib.Path(paths[name]).write_text(text)
    out = _run_node(module, *(a.format_map(paths) for a in args))
    assert out.returncode == 2, out.stderr[-3000:]
    assert out.stderr.strip().splitlines() == [line.format_map(paths)]


@pytest.mark.timeout(120)
def test_sigterm_stops_the_simulator_cleanly(ros_domain: int, tmp_path) -> None:
    # Fast small blocks: the timer is often publishing when SIGTERM shuts the context down.
    for k in range(4):
        log = tmp_path / f'sim{k}.log'
        with open(log, 'w') as f:
            proc = subprocess.Popen([sys.executable, '-m', 'bearing_monitor.nodes.simulator_node',
                                     '--ros-args', '-p', 'speedup:=10.0', '-p',
                                     'block_samples:=100'], stdout=f, stderr=subprocess.STDOUT)
        try:
            deadline = time.monotonic() + 30.0
            while 'streaming 4 channels' not in log.read_text() and time.monotonic() < deadline:
                assert proc.poll() is None, log.read_text()
                time.sleep(0.1)
            time.sleep(0.5 + 0.3 * k)
            proc.send_signal(signal.SIGTERM)
            rc = proc.wait(timeout=15)
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                proc.wait(timeout=15)
        text = log.read_text()
        assert rc == 0, text[-3000:]
        assert 'Traceback' not in text and 'RCLError' not in text


def test_demo_rejects_a_seed_out_of_range(ros_domain: int) -> None:
    for seed in ('-1', '99999999999'):
        out = subprocess.run([sys.executable, '-m', 'bearing_monitor.cli', 'demo', '--seed',
                              seed, '--json'], capture_output=True, text=True, timeout=60)
        assert out.returncode == 2, out.stderr[-3000:]
        assert out.stderr.strip().splitlines() == [
            f'bearing-monitor demo: --seed must be in [0, 2147483647] (got {seed})']
        assert out.stdout == ''


_FAULTS_SCRIPT = r'''
import resource, sys
import numpy as np
from bearing_monitor.core.analysis import analyze_window
if sys.argv[1] == "keep":
    from bearing_monitor.nodes.common import keep_heap
    assert keep_heap()
x = np.random.default_rng(0).standard_normal((4, 10000))
for _ in range(3):
    analyze_window(x, fs_hz=10000.0, channel_names=["a", "b", "c", "d"])
r0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(10):
    analyze_window(x, fs_hz=10000.0, channel_names=["a", "b", "c", "d"])
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - r0)
'''


@pytest.mark.timeout(120)
def test_keep_heap_stops_the_page_faults_of_each_window():
    """Nodes call keep_heap() at start: repeated windows then reuse the heap's pages."""
    faults = {}
    for mode in ('default', 'keep'):
        out = subprocess.run([sys.executable, '-c', _FAULTS_SCRIPT, mode], capture_output=True,
                             text=True, timeout=100, check=True)
        faults[mode] = int(out.stdout.split()[-1])
    # glibc maps and unmaps the window's arrays: hundreds of faults per window
    assert faults['default'] > 1000, faults
    assert faults['keep'] < faults['default'] / 10, faults


_GC_SCRIPT = r'''
import gc, sys, time
import rclpy
from bearing_monitor.nodes.diagnosis_node import DiagnosisNode
from bearing_monitor.nodes.envelope_node import EnvelopeNode
from bearing_monitor.nodes.common import freeze_startup_objects
rclpy.init()
nodes = [EnvelopeNode(), DiagnosisNode()]
before = len(gc.get_objects())
frozen = freeze_startup_objects()
print(before, frozen, len(gc.get_objects()))
for n in nodes:
    n.destroy_node()
rclpy.try_shutdown()
'''


@pytest.mark.timeout(120)
def test_node_start_up_objects_are_frozen_out_of_full_collections(ros_domain):
    """spin_node(), monitor and demo call freeze_startup_objects() once the nodes exist:
    the tens of thousands of import-time objects leave the collector's full passes."""
    out = subprocess.run([sys.executable, '-c', _GC_SCRIPT], capture_output=True, text=True,
                         timeout=100, check=True)
    before, frozen, after = map(int, out.stdout.split())
    assert before > 30_000  # rclpy + numpy + scipy + the nodes
    assert frozen >= before * 0.9
    assert after < 2_000


# ------------------------------------------------------- CPU wake-up latency
@pytest.fixture
def wake_device(tmp_path, monkeypatch):
    """A file standing in for /dev/cpu_dma_latency; the request is dropped afterwards."""
    from bearing_monitor.nodes import common

    dev = tmp_path / 'cpu_dma_latency'
    dev.write_bytes(b'')
    monkeypatch.setattr(common, 'CPU_LATENCY_DEVICE', str(dev))
    common.release_cpu_wake_latency()
    yield dev
    common.release_cpu_wake_latency()


def _requests(dev: pathlib.Path) -> list[int]:
    raw = dev.read_bytes()
    return list(np.frombuffer(raw, dtype='=i4'))


def test_cpu_wake_latency_is_written_lowered_never_raised(wake_device) -> None:
    from bearing_monitor.errors import ConfigError
    from bearing_monitor.nodes.common import (held_cpu_wake_latency, hold_cpu_wake_latency,
                                              release_cpu_wake_latency)

    assert hold_cpu_wake_latency(50) == ''
    assert held_cpu_wake_latency() == 50
    assert _requests(wake_device) == [50]  # the kernel's format: one native s32, us
    assert hold_cpu_wake_latency(100) == ''  # a looser request keeps the held one
    assert _requests(wake_device) == [50]
    assert hold_cpu_wake_latency(0) == ''  # a tighter one rewrites it on the same fd
    assert _requests(wake_device) == [50, 0]
    release_cpu_wake_latency()
    assert held_cpu_wake_latency() is None
    missing = wake_device.parent / 'no' / 'device'
    why = hold_cpu_wake_latency(0, device=str(missing))
    assert why == f'{missing}: No such file or directory'
    # opened, but the write fails: the reason is given and nothing is held
    assert hold_cpu_wake_latency(0, device='/dev/full') == '/dev/full: No space left on device'
    assert held_cpu_wake_latency() is None
    for bad in (-1, 2**31, 1.5, True):
        with pytest.raises(ConfigError, match=r'cpu wake-up latency must be an integer in '
                                              r'\[0, 2147483647\] us \(got'):
            hold_cpu_wake_latency(bad)


def test_nodes_hold_the_wake_latency_they_are_given_and_say_so(ros, wake_device,
                                                               monkeypatch) -> None:
    from bearing_monitor.nodes import common
    from bearing_monitor.nodes.diagnosis_node import DiagnosisNode
    from bearing_monitor.nodes.envelope_node import EnvelopeNode

    off = DiagnosisNode()
    env = EnvelopeNode(parameter_overrides=[Parameter('cpu_wake_latency_us', value=0)])
    try:
        d = env.describe_parameters(['cpu_wake_latency_us'])[0]
        assert d.read_only and d.integer_range[0].from_value == -1
        assert off.get_parameter('cpu_wake_latency_us').value == -1
        assert _requests(wake_device) == [0]
        values = {kv.key: kv.value for kv in off.statuses()[-1].values}
        # the node asked for nothing, but shares the process that holds 0
        assert values['cpu_wake_latency'] == 'not requested (this process holds 0 us)'
        got = _listen(env, DiagnosticArray, msgs.DIAGNOSTICS_TOPIC, 10)
        ros.add_node(env)
        assert spin_until(ros, lambda: got, 5.0)
        values = {kv.key: kv.value for kv in got[0].status[0].values}
        assert values['cpu_wake_latency'] == '0 us held'
    finally:
        off.destroy_node()
        env.destroy_node()
    common.release_cpu_wake_latency()
    # A system that refuses the request: the node starts and says why.
    monkeypatch.setattr(common, 'CPU_LATENCY_DEVICE', str(wake_device.parent / 'none'))
    diag = DiagnosisNode(parameter_overrides=[Parameter('cpu_wake_latency_us', value=10)])
    try:
        values = {kv.key: kv.value for kv in diag.statuses()[-1].values}
        assert values['cpu_wake_latency'] == (
            f'10 us not applied: {wake_device.parent / "none"}: No such file or directory')
    finally:
        diag.destroy_node()
    assert common.held_cpu_wake_latency() is None
    assert common.hold_cpu_wake_latency(0, device=str(wake_device)) == ''
    diag = DiagnosisNode(parameter_overrides=[Parameter('cpu_wake_latency_us', value=50)])
    try:  # a looser request than the process' own: the status says which one is in force
        values = {kv.key: kv.value for kv in diag.statuses()[-1].values}
        assert values['cpu_wake_latency'] == '50 us requested, 0 us held'
    finally:
        diag.destroy_node()


_WAKE_SCRIPT = r'''
import sys, time
from bearing_monitor.nodes.common import hold_cpu_wake_latency
print(repr(hold_cpu_wake_latency(7)), flush=True)
sys.stdin.readline()
'''


@pytest.mark.timeout(60)
def test_the_kernel_sees_the_wake_latency_request_while_the_process_lives() -> None:
    """On the real device: held while the process runs, gone when it exits (or refused
    with the device named, where this user may not write it)."""
    import os
    import struct

    from bearing_monitor.nodes.common import CPU_LATENCY_DEVICE

    def current() -> int:
        with open(CPU_LATENCY_DEVICE, 'rb') as f:
            return struct.unpack('=i', f.read(4))[0]

    readable = os.access(CPU_LATENCY_DEVICE, os.R_OK)
    before = current() if readable else None
    if before is not None and before <= 7:
        pytest.fail(f'another process holds a PM QoS request of {before} us (a benchmark?): '
                    f'this test cannot see its own 7 us request under it; stop that process')
    proc = subprocess.Popen([sys.executable, '-c', _WAKE_SCRIPT], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    try:
        answer = proc.stdout.readline().strip()
        if os.access(CPU_LATENCY_DEVICE, os.R_OK | os.W_OK):
            assert answer == "''"
            assert current() == 7
        else:
            assert answer.startswith(repr(CPU_LATENCY_DEVICE + ':')[:-1]), answer
    finally:
        proc.communicate('\n', timeout=30)
    if readable:
        assert current() == before  # the request ended with the process
