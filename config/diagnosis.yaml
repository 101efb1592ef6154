# diagnosis_node parameters, for the node in any namespace (/**/diagnosis_node). declare_windows
# .. error_zones: core.stream.hysteresis.TrackerConfig; harmonics .. raw_max_hz:
# core.diagnosis.diagnose.DiagnosisConfig; the rest: stages.diagnosis.DiagnosisSettings.
/**/diagnosis_node:
  ros__parameters:
    declare_windows: 3          # a fault is declared after 3 consecutive windows show it
    clear_windows: 3            # ... and cleared after 3 that do not
    min_confidence: 0.5
    error_zones: [C, D]         # ISO 20816 zones turning a declared fault into ERROR
    data_timeout_s: 3.0         # no analysed window for this long -> STALE
    warn_hold_s: 3.0            # a refused message or incomplete window keeps WARN this long
    hardware_id: ''             # names the rig in /diagnostics; '' = from the namespace
    harmonics: 3
    line_ratio: 3.0
    detect_score: 3.2
    # raw_spectrum: also score raw-spectrum lines. Off for real machines, where raw lines
    # are not specific to bearings; a stream whose bearing/rig says signature 'spectrum'
    # (the simulator's paper model, paper Fig. 9) turns it on by itself.
    raw_spectrum: false
    raw_max_hz: 500.0
    cpu_wake_latency_us: -1     # >= 0: hold a PM QoS request (docs/nodes.md), -1: off
    # fallback rig until bearing/rig arrives
    bearing_names: [front, rear]
    bearing_presets: ['6206', '6206']
    bearing_channels: ['s1,s2', 's3,s4']
    shaft_speed_hz: 25.0
