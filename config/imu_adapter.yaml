# imu_adapter parameters, for the node in any namespace (/**/imu_adapter): every one is a
# field of stages.imu.ImuSettings, which validates it (the bounds the parameter descriptors
# show); the bearing_* fields and shaft_speed_hz are the diagnosis node's fallback-rig
# parameters, judged by the same rule. docs/imu.md explains each choice.
/**/imu_adapter:
  ros__parameters:
    imu_topics: [imu]           # sensor_msgs/Imu topics, relative: -r __ns:=/robot1 applies
    axes: ['x', 'y', 'z']       # quoted: YAML reads a bare y as true -> imu_x, imu_y, imu_z
    block_samples: 256          # samples per topic in one bearing/accel block (64 ms at 4 kHz)
    sample_rate_hz: 0.0         # declared rate, Hz; 0 = take it from the header stamps
    rate_tolerance: 0.02        # a rate 2 % off (declared, in use, between topics) -> WARN
    gap_factor: 3.0             # a stamp step > 3 median steps is a gap: partial block dropped
    input_reliability: best_effort  # what IMU drivers publish; 'reliable' only for reliable ones
    input_depth: 1000           # Imu queue, messages (0.25 s at 4 kHz)
    data_timeout_s: 2.0         # no Imu message on a topic for this long -> STALE
    warn_hold_s: 3.0            # a gap, restart, dropped sample keeps WARN this long
    diagnostics_period_s: 1.0
    hardware_id: ''             # names the rig in /diagnostics; '' = from the namespace
    units: m/s^2                # sensor_msgs/Imu: m/s^2; 'g' only for a driver that sends g
    cpu_wake_latency_us: -1     # >= 0: hold a PM QoS request (docs/nodes.md), -1: off
    # the bearings the channels look at (published on bearing/rig), one entry per bearing;
    # by geometry instead of preset: bearing_n_balls, bearing_ball_diameter_m,
    # bearing_pitch_diameter_m (and bearing_contact_angle_deg), one entry per bearing each
    bearing_names: [bearing]
    bearing_presets: ['6206']
    bearing_channels: ['imu_x,imu_y,imu_z']
    shaft_speed_hz: 25.0        # Hz (1500 rpm)
