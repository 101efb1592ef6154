# The paper's test rig: two 6206 bearings, 1500 rpm, 600 N radial load (Tables 1-2 of
# ../shared/reference/paper.md). Load after the node files to select this rig.
/**/simulator_node:
  ros__parameters:
    bearing: '6206'
    shaft_speed_hz: 25.0
    radial_load_n: 600.0
    sample_rate_hz: 10000.0
/**/diagnosis_node:
  ros__parameters:
    bearing_names: [front, rear]
    bearing_presets: ['6206', '6206']
    bearing_channels: ['s1,s2', 's3,s4']
    shaft_speed_hz: 25.0
