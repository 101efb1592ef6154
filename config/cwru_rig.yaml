# A CWRU-like rig: 6205 drive-end bearing geometry, 1797 rpm (29.95 Hz, 0 hp), 12 kHz
# sampling as in the Bearing Data Center recordings. The simulator models both bearings with
# the same preset; the CWRU fan-end bearing (6203) only matters for real recordings.
/**/simulator_node:
  ros__parameters:
    bearing: '6205'
    shaft_speed_hz: 29.95
    radial_load_n: 400.0
    sample_rate_hz: 12000.0
    block_samples: 1200
/**/diagnosis_node:
  ros__parameters:
    bearing_names: [front, rear]
    bearing_presets: ['6205', '6205']
    bearing_channels: ['s1,s2', 's3,s4']
    shaft_speed_hz: 29.95
