"""Simulator node: streams the rotor-bearing model's accelerometer channels block by block.

Publishes ``/bearing/accel`` (one block every ``block_samples / sample_rate_hz``
seconds of simulated time, paced at ``speedup`` times real time),
``/bearing/rig`` (latched) and ``/bearing/truth`` at 1 Hz, ``/clock`` (the
simulated time, for nodes run with ``use_sim_time``) and its own status on
``/diagnostics``.

Every scalar field of :class:`~bearing_monitor.core.simulator.SimulatorConfig`
is a parameter of the same name; a change is validated by that dataclass and,
when accepted, restarts the model with the new values from the next block
(sequence numbers and stamps continue). Structural ones (model, bearing,
sample rate, seed, block length) are read-only.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float32MultiArray, String

from bearing_monitor import msgs
from bearing_monitor.core.simulator import Simulator, SimulatorConfig
from bearing_monitor.core.streaming import RigInfo
from bearing_monitor.errors import SimulationError
from bearing_monitor.nodes.common import (accepted, config_from_changes, declare, declare_config,
                                          declare_wake_latency, make_status, rejected, spin_node)

#: Parameter ranges of SimulatorConfig fields (the dataclass still validates).
RANGES = {
    'shaft_speed_hz': (0.5, 500.0),
    'radial_load_n': (0.0, 1.0e5),
    'radial_clearance_m': (0.0, 1.0e-4),
    'front_defect_length_m': (0.0, 0.05),
    'front_defect_depth_m': (0.0, 0.01),
    'front_defect_angle_rad': (-6.2832, 6.2832),
    'rear_defect_length_m': (0.0, 0.05),
    'rear_defect_depth_m': (0.0, 0.01),
    'rear_defect_angle_rad': (-6.2832, 6.2832),
    'slip_percent': (0.0, 10.0),
    'noise_std_m_s2': (0.0, 1.0e3),
    'seed': (0, 2**31 - 1),
    'sample_rate_hz': (100.0, 1.0e6),
}
READ_ONLY = ('model', 'bearing', 'sample_rate_hz', 'seed', 'internal_rate_hz', 'fourier_order',
             'preroll_s')
#: At most this many blocks are produced in one timer callback (keeps the executor
#: responsive when the model falls behind; the backlog is reported, never dropped).
MAX_CATCHUP = 20


class SimulatorNode(Node):
    """ROS 2 node wrapping :class:`~bearing_monitor.core.simulator.Simulator`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('simulator_node', **kwargs)
        self._config: SimulatorConfig = declare_config(self, SimulatorConfig,
                                                       read_only=READ_ONLY, ranges=RANGES)
        self._block = int(declare(self, 'block_samples', 1000,
                                  'Samples per channel in one /bearing/accel block',
                                  read_only=True, value_range=(16, 1_000_000)))
        self._speedup = float(declare(self, 'speedup', 1.0,
                                      'Simulated seconds per wall-clock second',
                                      value_range=(0.01, 1000.0)))
        self._publish_clock = bool(declare(self, 'publish_clock', True,
                                           'Publish the simulated time on /clock'))
        self._max_blocks = int(declare(self, 'max_blocks', 0,
                                       'Stop streaming after this many blocks (0: never)',
                                       value_range=(0, 2**31 - 1)))
        self._wait_for = int(declare(self, 'wait_for_subscribers', 0,
                                     'Start streaming only once /bearing/accel has this many '
                                     'subscribers (0: at once)', value_range=(0, 100)))
        depth = int(declare(self, 'qos_depth', 0,
                            'History depth of /bearing/accel (0: one second of blocks)',
                            read_only=True, value_range=(0, 100_000)))
        period = float(declare(self, 'info_period_s', 1.0,
                               'Period of /bearing/rig, /bearing/truth and /diagnostics, s',
                               read_only=True, value_range=(0.05, 60.0)))
        self._wake_latency = declare_wake_latency(self)
        self._sim = Simulator(self._config)
        self._fs = float(self._sim.sample_rate_hz)
        self._pending: SimulatorConfig | None = None
        if depth == 0:
            depth = msgs.default_depth(self._fs, self._block)
        self._pub = self.create_publisher(Float32MultiArray, msgs.ACCEL_TOPIC,
                                          msgs.accel_qos(depth),
                                          qos_overriding_options=msgs.qos_overrides())
        self._rig_pub = self.create_publisher(String, msgs.RIG_TOPIC, msgs.latched_qos())
        self._truth_pub = self.create_publisher(String, msgs.TRUTH_TOPIC, 10)
        self._clock_pub = self.create_publisher(ClockMsg, msgs.CLOCK_TOPIC, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, msgs.DIAGNOSTICS_TOPIC, 10)
        self.add_on_set_parameters_callback(self._on_set)
        # Sample i is at origin + i / fs: simulated time, anchored to the node clock.
        self._origin_ns = self.get_clock().now().nanoseconds
        self._samples = 0
        self._seq = 0
        self._error = ''
        self._gen_s = 0.0
        self._behind_blocks = 0
        self._restart_pacing()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        tick = max(0.002, self._block / self._fs / self._speedup)
        self._timer = self.create_timer(tick, self._tick, clock=steady)
        self._info_timer = self.create_timer(period, self._publish_info, clock=steady)
        self._publish_info()
        self.get_logger().info(
            f'streaming {len(self._sim.channel_names)} channels at {self._fs:g} Hz in blocks of '
            f'{self._block} ({self._config.model} model, front {self._config.front_defect}, '
            f'rear {self._config.rear_defect}, speedup {self._speedup:g})')

    # ----------------------------------------------------------- parameters
    def _on_set(self, params: list) -> Any:
        try:
            config, rest = config_from_changes(self._pending or self._config, params)
        except (ValueError, TypeError) as exc:
            return rejected(str(exc))
        speedup = None
        for p in rest:
            if p.name == 'speedup':
                speedup = float(p.value)
            elif p.name == 'publish_clock':
                self._publish_clock = bool(p.value)
            elif p.name == 'max_blocks':
                self._max_blocks = int(p.value)
            elif p.name == 'wait_for_subscribers':
                self._wait_for = int(p.value)
        if config is not (self._pending or self._config):
            self._pending = config
        if speedup is not None:
            self._speedup = speedup
            self._restart_pacing()
            self._timer.timer_period_ns = int(max(0.002, self._block / self._fs / speedup) * 1e9)
        return accepted()

    def _restart_pacing(self) -> None:
        self._t0 = time.monotonic()
        self._base = self._seq

    # -------------------------------------------------------------- stream
    @property
    def blocks_published(self) -> int:
        """Blocks sent so far."""
        return self._seq

    def _tick(self) -> None:
        if self._error or (self._max_blocks and self._seq >= self._max_blocks):
            return
        if self._seq == 0 and self._pub.get_subscription_count() < self._wait_for:
            # not streaming yet: sample 0 will be stamped when the stream starts
            self._origin_ns = self.get_clock().now().nanoseconds
            self._restart_pacing()
            return
        if self._pending is not None:
            self._apply(self._pending)
        due = int((time.monotonic() - self._t0) * self._speedup * self._fs / self._block)
        due -= self._seq - self._base
        n = min(due, MAX_CATCHUP)
        if self._max_blocks:
            n = min(n, self._max_blocks - self._seq)
        for _ in range(max(0, n)):
            self._publish_block()
        self._behind_blocks = max(0, due - n)

    def _apply(self, config: SimulatorConfig) -> None:
        self._pending = None
        try:
            sim = Simulator(config)
        except (ValueError, SimulationError) as exc:
            self.get_logger().error(f'cannot apply new parameters: {exc}')
            return
        self._sim, self._config = sim, config
        self.get_logger().info(f'model restarted: front {config.front_defect}, rear '
                               f'{config.rear_defect}, shaft {config.shaft_speed_hz:g} Hz')
        self._publish_info()

    def _publish_block(self) -> None:
        t = time.perf_counter()
        try:
            data = self._sim.generate(self._block)
        except (SimulationError, ValueError) as exc:
            self._error = str(exc)
            self.get_logger().error(f'simulation stopped: {exc}')
            return
        self._gen_s += time.perf_counter() - t
        self._samples += self._block
        stamp = self._origin_ns + int(round((self._samples - 1) * 1e9 / self._fs))
        self._pub.publish(msgs.accel_to_msg(data, fs_hz=self._fs,
                                            channel_names=self._sim.channel_names,
                                            seq=self._seq, stamp_ns=stamp))
        self._seq += 1
        if self._publish_clock:
            now = self._origin_ns + int(round(self._samples * 1e9 / self._fs))
            self._clock_pub.publish(ClockMsg(clock=Time(sec=now // 10**9,
                                                        nanosec=now % 10**9)))

    def rig(self) -> RigInfo:
        """The ``/bearing/rig`` description of the simulated machine."""
        cfg = self._config
        return RigInfo(
            bearings={name: {'preset': cfg.bearing, 'channels': chans}
                      for name, chans in self._sim.channel_bearings.items()},
            shaft_hz=float(cfg.shaft_speed_hz), sample_rate_hz=self._fs,
            channels=tuple(self._sim.channel_names), units='m/s^2',
            source=f'simulator ({cfg.model} model)',
            # The paper model is the shaft's rigid-body response: its defect shows
            # as BPFO lines in the raw spectrum, not as a modulated resonance.
            signature='spectrum' if cfg.model == 'paper' else 'envelope')

    def _publish_info(self) -> None:
        self._rig_pub.publish(msgs.rig_to_msg(self.rig()))
        self._truth_pub.publish(msgs.truth_to_msg(self._sim.ground_truth()))
        sim_s = self._samples / self._fs
        rtf = sim_s / self._gen_s if self._gen_s > 0 else 0.0
        behind_s = self._behind_blocks * self._block / self._fs
        if self._error:
            level, text = 'ERROR', f'simulation stopped: {self._error}'
        elif behind_s > 1.0:
            level, text = 'WARN', f'{behind_s:.1f} s behind the requested speed-up'
        else:
            level, text = 'OK', f'streaming, {sim_s:.1f} s simulated'
        status = make_status('bearing_monitor: simulator', 'simulator', level, text, {
            'model': self._config.model, 'blocks': self._seq, 'simulated_s': sim_s,
            'speedup': self._speedup, 'model_real_time_factor': rtf, 'behind_s': behind_s,
            'front_defect': self._config.front_defect, 'rear_defect': self._config.rear_defect,
            'cpu_wake_latency': self._wake_latency()})
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)


def main(args: list[str] | None = None) -> int:
    """Run the simulator node (``ros2 run bearing_monitor simulator_node``)."""
    return spin_node('simulator_node', SimulatorNode, args)


if __name__ == '__main__':
    sys.exit(main())
