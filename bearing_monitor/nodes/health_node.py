"""Health node: accel blocks -> per-bearing health index, onset and RUL -> bearing/health.

Subscribes to ``bearing/accel`` and ``bearing/rig`` (relative names: the node
works in any namespace), computes each bearing's condition indicators on a
window every ``row_period_s`` of stream time, follows them with a
:class:`~bearing_monitor.core.health.tracker.HealthTracker` per bearing
(:class:`~bearing_monitor.stages.health.HealthStage`), stores every row in the
SQLite trend history ``db_path`` (empty: in memory only), and publishes
``bearing/health`` (B x 8, :mod:`bearing_monitor.wire.health`) per row and, on
``/diagnostics`` every ``diagnostics_period_s``, one status per bearing named
``<node fully qualified name>: bearing <name>`` (OK; WARN at onset, with the
indicator that moved; ERROR past ``error_level``; STALE without rows) with the
health index, RUL and interval as key/values, plus the input status (WARN for
refused input, a refused prior, a locked, corrupt or newer database).

Parameters: the fields of ``StreamConfig`` (health windows; default 1 s, no
overlap), ``IndicatorConfig``, ``TrackerConfig`` (``core.health``) and
``HealthSettings``; config/health.yaml lists them.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float32MultiArray, String

from bearing_monitor import msgs
from bearing_monitor.core.health.indicators import IndicatorConfig
from bearing_monitor.core.health.tracker import TrackerConfig
from bearing_monitor.core.stream.windows import StreamConfig
from bearing_monitor.nodes.diagnostics import diagnostic_array, guarded
from bearing_monitor.nodes.params import Reconfigurable, declare_config
from bearing_monitor.nodes.process import spin_nodes
from bearing_monitor.stages.health import (
    HEALTH_STREAM,
    HealthSettings,
    HealthStage,
    HealthUpdate,
    health_values,
)
from bearing_monitor.stages.status import StatusReport, with_hardware_id
from bearing_monitor.wire import topics
from bearing_monitor.wire.arrays import decode_accel
from bearing_monitor.wire.payloads import decode_rig


class HealthNode(Node):
    """ROS 2 node running the health stage on the accel stream."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('health_node', **kwargs)
        stream = declare_config(self, StreamConfig,
                                defaults=dataclasses.asdict(HEALTH_STREAM))
        indicators = declare_config(self, IndicatorConfig)
        tracker = declare_config(self, TrackerConfig)
        settings = declare_config(self, HealthSettings)
        self.stage = HealthStage(stream, indicators, tracker,
                                 with_hardware_id(settings, self.get_namespace()),
                                 now=time.monotonic())
        self._params = Reconfigurable(self, [stream, indicators, tracker, settings],
                                      self._reconfigure, check=self._check)
        qos = msgs.accel_qos(settings.qos_depth)
        self._health_pub = self.create_publisher(Float32MultiArray, topics.HEALTH, qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        errors = self.stage.errors
        self.create_subscription(Float32MultiArray, topics.ACCEL,
                                 guarded(self, errors, topics.ACCEL, self._on_block),
                                 qos, qos_overriding_options=msgs.qos_overrides())
        self.create_subscription(String, topics.RIG,
                                 guarded(self, errors, topics.RIG, self._on_rig),
                                 msgs.latched_qos())
        self.create_timer(settings.diagnostics_period_s, self.publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        for problem in (self.stage.open_error, self.stage.prior_error):
            if problem:
                self.get_logger().warning(problem)

    def _check(self, new: list[Any]) -> None:
        """Refuse a health index the prior was not fitted for (ConfigError)."""
        _, _, tracker, _ = new
        if tuple(tracker.hi_indicators) != tuple(self.stage.prior.hi_indicators):
            msg = (f'hi_indicators {tracker.hi_indicators} do not match the prior\'s '
                   f'{self.stage.prior.hi_indicators}: refit the prior (trend --fit-prior)')
            raise ValueError(msg)

    def _reconfigure(self, new: list[Any]) -> None:
        stream, indicators, tracker, settings = new
        self.stage.configure(stream, indicators, tracker,
                             with_hardware_id(settings, self.get_namespace()))

    def _on_rig(self, msg: String) -> None:
        self.stage.set_rig(decode_rig(msg))
        for name, how in self.stage.resumed.items():
            self.get_logger().info(f'bearing {name}: {how}', once=True)

    def _on_block(self, msg: Float32MultiArray) -> None:
        block = decode_accel(msg)  # InputError -> counted as malformed by guarded()
        problem = self.stage.db_error
        for update in self.stage.push(block, time.monotonic()):
            self._publish(update)
        if self.stage.db_error and self.stage.db_error != problem:
            self.get_logger().warning(f'trend history: {self.stage.db_error}',
                                      throttle_duration_sec=10.0)

    def _publish(self, update: HealthUpdate) -> None:
        self._health_pub.publish(msgs.health_to_msg(
            [health_values(r) for r in update.rows],
            bearing_names=[r.bearing for r in update.rows],
            window_seq=update.window_seq, stamp_ns=update.stamp_ns))

    def statuses(self) -> list[StatusReport]:
        """The reports /diagnostics carries now (one per bearing, and the input)."""
        return self.stage.statuses(time.monotonic())

    def publish_diagnostics(self) -> None:
        """Publish the /diagnostics array now."""
        self._diag_pub.publish(diagnostic_array(self, self.statuses()))

    def destroy_node(self) -> None:
        """Write pending rows and close the history, then destroy the node."""
        self.stage.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the health node (``ros2 run bearing_monitor health_node``)."""
    return spin_nodes('health_node', [HealthNode], args)


if __name__ == '__main__':
    sys.exit(main())
