# simulator_node parameters (ros2 run bearing_monitor simulator_node --ros-args --params-file ...)
# for the node in any namespace (/**/simulator_node). Every field of
# core.physics.simulator_config.SimulatorConfig and nodes.simulator_node.SimulatorSettings is a
# parameter of the same name; those not listed keep the dataclass default. SI units.
/**/simulator_node:
  ros__parameters:
    model: contact              # contact | paper (read-only)
    bearing: '6206'             # preset for both bearings (read-only)
    shaft_speed_hz: 25.0        # 1500 rpm
    radial_load_n: 600.0
    radial_clearance_m: 1.0e-05
    front_defect: outer_race    # none | outer_race | inner_race | ball
    front_defect_length_m: 0.002
    front_defect_depth_m: 0.0015
    front_defect_angle_rad: 0.0
    rear_defect: none
    slip_percent: 1.5
    noise_std_m_s2: 0.1
    seed: 0
    sample_rate_hz: 10000.0     # read-only
    block_samples: 1000         # samples per channel per bearing/accel block (read-only)
    speedup: 1.0                # simulated seconds per wall-clock second
    publish_clock: false        # true: simulated time on /clock (one simulator per graph!)
    hardware_id: ''             # names the rig in /diagnostics; '' = from the namespace
    qos_depth: 0                # 0: one second of blocks
    cpu_wake_latency_us: -1     # >= 0: hold a PM QoS request (docs/nodes.md), -1: off
