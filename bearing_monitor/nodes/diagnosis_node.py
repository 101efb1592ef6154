"""Diagnosis node: per-window analysis -> per-bearing decision with hysteresis -> /diagnostics.

Subscribes to the four per-window topics of the envelope node
(``/bearing/spectrum``, ``/bearing/envelope_spectrum``, ``/bearing/band``,
``/bearing/window_status``), joins them on ``window_seq``, rebuilds the
analysis and diagnoses each bearing of ``/bearing/rig`` on its own channels
(the ``bearing_*`` and ``shaft_speed_hz`` parameters are the fallback until a
rig description arrives). Publishes ``/bearing/fault_frequency`` once per
window and ``/diagnostics`` every ``diagnostics_period_s`` (steady clock): one
status per bearing, STALE when no window arrived for ``data_timeout_s``.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float32MultiArray, String

from bearing_monitor import msgs
from bearing_monitor.core.analysis import DiagnosisConfig
from bearing_monitor.core.streaming import (BearingDecision, HysteresisTracker, RigInfo,
                                            TrackerConfig, channels_from_topics,
                                            diagnose_window)
from bearing_monitor.errors import InputError
from bearing_monitor.nodes.common import (LEVEL_RANK, InputErrors, accepted, config_from_changes,
                                          declare, declare_config, declare_wake_latency, guarded,
                                          make_status, rejected, spin_node)

TRACKER_RANGES = {'declare_windows': (1, 100), 'clear_windows': (1, 100),
                  'min_confidence': (0.0, 1.0)}
#: Descriptor ranges of DiagnosisConfig fields (the dataclass still validates).
DIAGNOSIS_RANGES = {'harmonics': (1, 20), 'min_lines': (1, 20), 'tolerance_bins': (0, 10),
                    'line_ratio': (1.0, 1000.0), 'detect_score': (0.0, 1000.0),
                    'slip': (0.0, 0.5), 'raw_max_hz': (1.0, 1.0e6)}
#: Windows kept waiting for their missing parts before they count as incomplete.
MAX_PENDING = 8
_PARTS = ('spectrum', 'envelope', 'band', 'status')


class DiagnosisNode(Node):
    """ROS 2 node turning per-window analyses into per-bearing diagnostics."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('diagnosis_node', **kwargs)
        self._tracker_cfg: TrackerConfig = declare_config(self, TrackerConfig,
                                                          ranges=TRACKER_RANGES)
        self._diag_cfg: DiagnosisConfig = declare_config(self, DiagnosisConfig,
                                                         ranges=DIAGNOSIS_RANGES)
        self._timeout_s = float(declare(
            self, 'data_timeout_s', 3.0,
            'A bearing is STALE when no analysed window arrived for this long, s '
            '(must exceed the window hop)', value_range=(0.1, 3600.0)))
        names = declare(self, 'bearing_names', ['front', 'rear'],
                        'Fallback bearing names (until /bearing/rig arrives)')
        presets = declare(self, 'bearing_presets', ['6206', '6206'],
                          'Fallback bearing presets, one per bearing_names entry')
        chans = declare(self, 'bearing_channels', ['s1,s2', 's3,s4'],
                        'Fallback comma-separated channels, one entry per bearing')
        shaft = declare(self, 'shaft_speed_hz', 25.0,
                        'Fallback shaft speed, Hz (until /bearing/rig gives one)',
                        value_range=(0.01, 1000.0))
        depth = int(declare(self, 'qos_depth', 100, 'History depth of the subscriptions',
                            read_only=True, value_range=(1, 100_000)))
        period = float(declare(self, 'diagnostics_period_s', 1.0,
                               'Period of /diagnostics, s', read_only=True,
                               value_range=(0.05, 60.0)))
        self._wake_latency = declare_wake_latency(self)
        self._fallback = self._fallback_rig(names, presets, chans, shaft)
        self._rig: RigInfo | None = None
        self._tracker = HysteresisTracker(self._tracker_cfg)
        self._errors = InputErrors(self)
        self._pending: dict[int, dict[str, Any]] = {}
        self._incomplete = 0
        self._windows = 0
        self._decisions: dict[str, BearingDecision] = {}
        self._last_window: dict[str, float] = {}
        self._reported_bad = 0
        self._latency_ms = math.nan
        qos = msgs.accel_qos(depth)
        self._fault_pub = self.create_publisher(Float32MultiArray, msgs.FAULT_FREQUENCY_TOPIC,
                                                qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, msgs.DIAGNOSTICS_TOPIC, 10)
        subs = ((Float32MultiArray, msgs.SPECTRUM_TOPIC, 'spectrum'),
                (Float32MultiArray, msgs.ENVELOPE_TOPIC, 'envelope'),
                (Float32MultiArray, msgs.BAND_TOPIC, 'band'),
                (String, msgs.WINDOW_STATUS_TOPIC, 'status'))
        for mtype, topic, part in subs:
            self.create_subscription(mtype, topic, guarded(
                self, self._errors, topic, lambda m, p=part, t=topic: self._on_part(p, t, m)),
                qos)
        self.create_subscription(String, msgs.RIG_TOPIC,
                                 guarded(self, self._errors, msgs.RIG_TOPIC, self._on_rig),
                                 msgs.latched_qos())
        self.add_on_set_parameters_callback(self._on_set)
        self._started = time.monotonic()
        self.create_timer(period, self.publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ---------------------------------------------------------- parameters
    @staticmethod
    def _fallback_rig(names: Any, presets: Any, chans: Any, shaft: float) -> RigInfo:
        names, presets, chans = list(names), list(presets), list(chans)
        if not len(names) == len(presets) == len(chans):
            msg = (f'bearing_names, bearing_presets and bearing_channels must have the same '
                   f'length (got {len(names)}, {len(presets)}, {len(chans)})')
            raise InputError(msg)
        return RigInfo(bearings={n: {'preset': p, 'channels': c}
                                 for n, p, c in zip(names, presets, chans)},
                       shaft_hz=float(shaft), source='diagnosis_node parameters')

    def _on_set(self, params: list) -> Any:
        try:
            tracker, rest = config_from_changes(self._tracker_cfg, params)
            diag, rest = config_from_changes(self._diag_cfg, rest)
            values = {p.name: p.value for p in rest}
            fallback = self._fallback
            keys = ('bearing_names', 'bearing_presets', 'bearing_channels', 'shaft_speed_hz')
            if any(k in values for k in keys):
                current = {k: self.get_parameter(k).value for k in keys}
                current.update({k: values[k] for k in keys if k in values})
                fallback = self._fallback_rig(*(current[k] for k in keys))
        except (ValueError, TypeError) as exc:
            return rejected(str(exc))
        if tracker != self._tracker_cfg:
            self._tracker = HysteresisTracker(tracker)
        self._tracker_cfg, self._diag_cfg, self._fallback = tracker, diag, fallback
        if 'data_timeout_s' in values:
            self._timeout_s = float(values['data_timeout_s'])
        return accepted()

    @property
    def rig(self) -> RigInfo:
        """The rig description in use (``/bearing/rig`` or the fallback parameters)."""
        return self._rig if self._rig is not None else self._fallback

    @property
    def errors(self) -> InputErrors:
        """Counter of malformed input messages."""
        return self._errors

    @property
    def decisions(self) -> dict[str, BearingDecision]:
        """Latest decision per bearing."""
        return dict(self._decisions)

    # ------------------------------------------------------------- inputs
    def _on_rig(self, msg: String) -> None:
        rig = msgs.msg_to_rig(msg)
        if self._rig is not None and rig.bearings != self._rig.bearings:
            self._tracker.reset()
            self._decisions.clear()
        self._rig = rig

    def _on_part(self, part: str, topic: str, msg: Any) -> None:
        if part == 'status':
            value = msgs.msg_to_json(msg, topic)
            seq = value.get('window_seq')
            if isinstance(seq, bool) or not isinstance(seq, int) or seq < 0:
                err = f'{topic}: window_seq must be an integer >= 0 (got {seq!r})'
                raise InputError(err)
        elif part == 'band':
            value = msgs.msg_to_band(msg)
            seq = value.window_seq
        else:
            value = msgs.msg_to_spectrum(msg, topic)
            seq = value.window_seq
        entry = self._pending.setdefault(seq, {})
        entry[part] = value
        if len(entry) == len(_PARTS):
            del self._pending[seq]
            self._process(seq, entry)
        while len(self._pending) > MAX_PENDING:
            self._pending.pop(min(self._pending))
            self._incomplete += 1

    def _process(self, seq: int, parts: dict[str, Any]) -> None:
        status = parts['status']
        analysis = channels_from_topics(status, parts['spectrum'], parts['envelope'],
                                        parts['band'])
        rig = self.rig
        results = diagnose_window(analysis, rig, config=self._diag_cfg,
                                  shaft_hz=self._fallback.shaft_hz)
        stamp = int(status.get('stamp_ns', 0))
        now = time.monotonic()
        rows = []
        for bearing, bw in results.items():
            dec = self._tracker.update(bearing, bw.diagnosis, expected=bw.expected,
                                       note=bw.note, window_seq=seq, stamp_ns=stamp)
            self._decisions[bearing] = dec
            self._last_window[bearing] = now
            rows.append((bearing, [
                dec.frequency_hz if dec.frequency_hz is not None else math.nan,
                dec.expected_hz if dec.expected_hz is not None else math.nan,
                dec.confidence, LEVEL_RANK[dec.level]]))
        self._windows += 1
        if rows:
            self._fault_pub.publish(msgs.fault_frequency_to_msg(
                [r[1] for r in rows], bearing_names=[r[0] for r in rows], window_seq=seq,
                stamp_ns=stamp))
        self._latency_ms = (self.get_clock().now().nanoseconds - stamp) / 1e6

    # -------------------------------------------------------- diagnostics
    def statuses(self) -> list:
        """The DiagnosticStatus list /diagnostics carries now (one per bearing + input)."""
        now = time.monotonic()
        out = []
        for bearing, spec in self.rig.bearings.items():
            hw = f'{bearing}:{spec["preset"]}'
            name = f'bearing_monitor: {bearing} bearing'
            last = self._last_window.get(bearing)
            dec = self._decisions.get(bearing)
            quiet = now - (last if last is not None else self._started)
            values: dict[str, Any] = {'preset': spec['preset'],
                                      'channels': list(spec['channels'])}
            if dec is not None:
                values.update({
                    'fault': dec.fault, 'found_hz': dec.frequency_hz or math.nan,
                    'expected_hz': dec.expected_hz or math.nan, 'confidence': dec.confidence,
                    'candidate': dec.candidate, 'streak': dec.streak,
                    'severity_zone': dec.iso_zone, 'velocity_rms_mm_s': dec.velocity_rms_mm_s,
                    'band_hz': list(dec.band_hz), 'sensor_status': dec.sensor_status,
                    'window_seq': dec.window_seq})
            if dec is None or quiet > self._timeout_s:
                text = (f'no data for {quiet:.1f} s' if last is not None
                        else 'waiting for data')
                out.append(make_status(name, hw, 'STALE', text, values))
            else:
                out.append(make_status(name, hw, dec.level, dec.message, values))
        new_bad = self._errors.total - self._reported_bad
        self._reported_bad = self._errors.total
        values = {'windows': self._windows, 'incomplete_windows': self._incomplete,
                  'latency_ms': self._latency_ms,
                  'rig_source': self.rig.source, 'data_timeout_s': self._timeout_s,
                  'cpu_wake_latency': self._wake_latency()}
        values.update(self._errors.values())
        level = 'WARN' if new_bad else 'OK'
        text = (f'{self._errors.total} malformed messages' if self._errors.total
                else f'{self._windows} windows diagnosed')
        out.append(make_status('bearing_monitor: diagnosis input', 'diagnosis_node', level,
                               text, values))
        return out

    def publish_diagnostics(self) -> None:
        """Publish the /diagnostics array now."""
        arr = DiagnosticArray(status=self.statuses())
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)


def main(args: list[str] | None = None) -> int:
    """Run the diagnosis node (``ros2 run bearing_monitor diagnosis_node``)."""
    return spin_node('diagnosis_node', DiagnosisNode, args)


if __name__ == '__main__':
    sys.exit(main())
