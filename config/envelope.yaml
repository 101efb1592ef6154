# envelope_node parameters. window_s / overlap: bearing_monitor.core.streaming.StreamConfig;
# the others: bearing_monitor.core.analysis.AnalysisConfig (same names, same validation).
envelope_node:
  ros__parameters:
    window_s: 1.0               # analysis window, s (>= 0.5 s: the analysis needs 2 Hz bins)
    overlap: 0.5                # fraction shared by consecutive windows -> a window every 0.5 s
    band_selection: negentropy  # negentropy | kurtosis | fixed
    fixed_band_hz: [0.0, 0.0]   # (low, high) Hz for band_selection: fixed; [0, 0] = none
    prewhiten: true
    kurtogram_max_level: 4
    min_bandwidth_hz: 500.0
    envelope_max_hz: 1000.0
    envelope_segment_s: 1.0
    spectrum_segment_s: 1.0
    taper_fraction: 0.02
    iso_group: 2
    iso_support: rigid
    qos_depth: 100
    cpu_wake_latency_us: -1     # >= 0: hold a PM QoS request (docs/nodes.md), -1: off
