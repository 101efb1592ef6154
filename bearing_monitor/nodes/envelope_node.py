"""Envelope-analysis node: blocks -> analysis windows -> spectra, envelope spectra, bands.

Subscribes to ``/bearing/accel`` (channels and sample rate are read from every
block, nothing is fixed to four channels or 10 kHz) and ``/bearing/rig`` (for
the units of the stream). Every ``window_s * (1 - overlap)`` seconds of data it
runs :func:`bearing_monitor.core.analysis.analyze_window` on the last
``window_s`` seconds and publishes, with the same ``window_seq``:
``/bearing/spectrum``, ``/bearing/envelope_spectrum``, ``/bearing/band`` and
``/bearing/window_status`` (JSON), plus its input status on ``/diagnostics``.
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
from bearing_monitor.core.analysis import AnalysisConfig
from bearing_monitor.core.streaming import (StreamConfig, WindowBuffer, analyze_stream_window,
                                            window_status)
from bearing_monitor.nodes.common import (InputErrors, accepted, config_from_changes, declare,
                                          declare_config, declare_wake_latency, guarded,
                                          make_status, rejected, spin_node)

STREAM_RANGES = {'window_s': (0.01, 60.0), 'overlap': (0.0, 0.95)}
#: Descriptor ranges of AnalysisConfig fields (the dataclass still validates).
ANALYSIS_RANGES = {'kurtogram_max_level': (1, 10), 'min_bandwidth_hz': (1.0, 1.0e6),
                   'envelope_max_hz': (1.0, 1.0e6), 'envelope_segment_s': (0.01, 60.0),
                   'spectrum_segment_s': (0.01, 60.0), 'taper_fraction': (0.0, 1.0),
                   'iso_group': (1, 2)}


class EnvelopeNode(Node):
    """ROS 2 node running the analysis core on windows of the accel stream."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('envelope_node', **kwargs)
        self._stream: StreamConfig = declare_config(self, StreamConfig, ranges=STREAM_RANGES)
        band = declare(self, 'fixed_band_hz', [0.0, 0.0],
                       'Demodulation band (low, high) Hz used when band_selection is fixed; '
                       '[0, 0] = none')
        self._analysis: AnalysisConfig = declare_config(
            self, AnalysisConfig, ranges=ANALYSIS_RANGES,
            defaults={'fixed_band_hz': self._band(band)})
        depth = int(declare(self, 'qos_depth', 100,
                            'History depth of the subscription and of the outputs',
                            read_only=True, value_range=(1, 100_000)))
        period = float(declare(self, 'diagnostics_period_s', 1.0,
                               'Period of the input status on /diagnostics, s',
                               read_only=True, value_range=(0.05, 60.0)))
        self._wake_latency = declare_wake_latency(self)
        self._buffer = WindowBuffer(self._stream)
        self._errors = InputErrors(self)
        self._units = 'm/s^2'
        self._last_block = 0.0
        self._analysis_ms = 0.0
        self._reported_lost = 0
        self._reported_ooo = 0
        self._reported_bad = 0
        self._analysis_errors = 0
        self._reported_analysis_errors = 0
        self._last_analysis_error = ''
        qos = msgs.accel_qos(depth)
        over = msgs.qos_overrides()
        self._spec_pub = self.create_publisher(Float32MultiArray, msgs.SPECTRUM_TOPIC, qos)
        self._env_pub = self.create_publisher(Float32MultiArray, msgs.ENVELOPE_TOPIC, qos)
        self._band_pub = self.create_publisher(Float32MultiArray, msgs.BAND_TOPIC, qos)
        self._status_pub = self.create_publisher(String, msgs.WINDOW_STATUS_TOPIC, qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, msgs.DIAGNOSTICS_TOPIC, 10)
        self.create_subscription(Float32MultiArray, msgs.ACCEL_TOPIC,
                                 guarded(self, self._errors, msgs.ACCEL_TOPIC, self._on_block),
                                 qos, qos_overriding_options=over)
        self.create_subscription(String, msgs.RIG_TOPIC,
                                 guarded(self, self._errors, msgs.RIG_TOPIC, self._on_rig),
                                 msgs.latched_qos())
        self.add_on_set_parameters_callback(self._on_set)
        self.create_timer(period, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def errors(self) -> InputErrors:
        """Counter of malformed input messages."""
        return self._errors

    @property
    def buffer(self) -> WindowBuffer:
        """The window buffer (its counters tell lost / out-of-order blocks)."""
        return self._buffer

    @staticmethod
    def _band(band: Any) -> tuple[float, float] | None:
        band = [float(b) for b in band]
        if len(band) != 2:
            msg = f'fixed_band_hz must hold two values (low, high) Hz (got {band})'
            raise ValueError(msg)
        return None if band == [0.0, 0.0] else (band[0], band[1])

    def _on_set(self, params: list) -> Any:
        try:
            stream, rest = config_from_changes(self._stream, params)
            base = self._analysis
            for p in rest:
                if p.name == 'fixed_band_hz':
                    base = dataclasses.replace(base, band_selection='negentropy',
                                               fixed_band_hz=self._band(p.value))
            analysis, _ = config_from_changes(base, [p for p in rest
                                                     if p.name != 'fixed_band_hz'])
            if not any(p.name == 'band_selection' for p in rest):
                analysis = dataclasses.replace(analysis,
                                               band_selection=self._analysis.band_selection)
        except (ValueError, TypeError) as exc:
            return rejected(str(exc))
        if stream != self._stream:
            counters = self._buffer.counters
            self._buffer = WindowBuffer(stream)
            self._buffer.counters = counters
        self._stream, self._analysis = stream, analysis
        return accepted()

    def _on_rig(self, msg: String) -> None:
        self._units = msgs.msg_to_rig(msg).units

    def _on_block(self, msg: Float32MultiArray) -> None:
        block = msgs.msg_to_accel(msg)  # InputError -> counted as malformed by guarded()
        self._last_block = time.monotonic()
        for window in self._buffer.push(block):
            t = time.perf_counter()
            try:
                analysis = analyze_stream_window(window, config=self._analysis,
                                                 units=self._units)
                self._publish_window(window, analysis)
            except (ValueError, ArithmeticError) as exc:
                # the block was fine; the analysis could not use this window
                self._analysis_errors += 1
                self._last_analysis_error = f'window {window.window_seq}: {exc}'
                self.get_logger().error(f'analysis failed on {self._last_analysis_error}',
                                        throttle_duration_sec=5.0)
            self._analysis_ms = 1e3 * (time.perf_counter() - t)

    def _publish_window(self, window: Any, analysis: Any) -> None:
        names = tuple(ch.name for ch in analysis.channels)
        seq, stamp = window.window_seq, window.stamp_ns
        self._spec_pub.publish(msgs.spectrum_to_msg(
            [ch.spectrum for ch in analysis.channels], df_hz=analysis.channels[0].spectrum_df_hz,
            channel_names=names, window_seq=seq, stamp_ns=stamp))
        self._env_pub.publish(msgs.spectrum_to_msg(
            [ch.envelope_spectrum for ch in analysis.channels],
            df_hz=analysis.channels[0].envelope_df_hz, channel_names=names, window_seq=seq,
            stamp_ns=stamp))
        self._band_pub.publish(msgs.band_to_msg([ch.band_hz for ch in analysis.channels],
                                                channel_names=names, window_seq=seq,
                                                stamp_ns=stamp))
        status = window_status(window, analysis)
        status['analysis_ms'] = self._analysis_ms
        self._status_pub.publish(msgs.json_to_msg(status))

    def _publish_diagnostics(self) -> None:
        c = self._buffer.counters
        quiet = time.monotonic() - self._last_block if self._last_block else float('inf')
        new_lost = c.lost_blocks - self._reported_lost
        new_ooo = c.out_of_order_blocks - self._reported_ooo
        new_bad = self._errors.total - self._reported_bad
        self._reported_lost, self._reported_ooo = c.lost_blocks, c.out_of_order_blocks
        self._reported_bad = self._errors.total
        new_failed = self._analysis_errors - self._reported_analysis_errors
        self._reported_analysis_errors = self._analysis_errors
        if new_failed:
            level, text = 'ERROR', f'analysis failed: {self._last_analysis_error}'
        elif new_bad or new_lost or new_ooo:
            level = 'WARN'
            text = (f'{self._errors.total} malformed messages, {c.lost_blocks} lost and '
                    f'{c.out_of_order_blocks} out-of-order blocks')
        elif quiet > 5.0:
            level, text = 'STALE', 'no accel blocks received'
        else:
            level, text = 'OK', f'{c.windows} windows analysed'
        values = {'blocks': c.blocks, 'windows': c.windows, 'lost_blocks': c.lost_blocks,
                  'out_of_order_blocks': c.out_of_order_blocks, 'restarts': c.restarts,
                  'analysis_ms': self._analysis_ms, 'analysis_errors': self._analysis_errors,
                  'window_s': self._stream.window_s,
                  'overlap': self._stream.overlap, 'cpu_wake_latency': self._wake_latency()}
        values.update(self._errors.values())
        arr = DiagnosticArray(status=[make_status('bearing_monitor: envelope input',
                                                  'envelope_node', level, text, values)])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)


def main(args: list[str] | None = None) -> int:
    """Run the envelope-analysis node (``ros2 run bearing_monitor envelope_node``)."""
    return spin_node('envelope_node', EnvelopeNode, args)


if __name__ == '__main__':
    sys.exit(main())
