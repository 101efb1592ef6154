<?xml version="1.0"?>
<!-- One rig: simulator, envelope-analysis, diagnosis and health nodes under one namespace.

  ros2 launch bearing_monitor rig.launch.xml namespace:=rig1 health_db:=/var/lib/bm/rig1.db
  ros2 launch bearing_monitor rig.launch.xml namespace:=press3 model:=paper \
      params_file:=/path/to/my_rig.yaml front_defect:=none

Every node reads its own config/<node>.yaml (the package defaults) and then
params_file (the rig: bearings, speed, sample rate; /** keys, so it applies in
any namespace). A real machine replaces the simulator by its sensor driver
(or imu_adapter) publishing <namespace>/bearing/accel and <namespace>/bearing/rig.
Checked by test/node/test_launch.py (no `ros2 launch` on PyPI).
-->
<launch>
  <arg name="namespace" default="rig1"
       description="rig namespace: every topic is NAMESPACE/bearing/..., hardware ids NAMESPACE/..."/>
  <arg name="model" default="contact" description="simulator model: contact | paper"/>
  <arg name="front_defect" default="outer_race"
       description="simulated front-bearing defect: none | outer_race | inner_race | ball"/>
  <arg name="params_file" default="$(find-pkg-share bearing_monitor)/config/paper_rig.yaml"
       description="the rig's parameters file (bearings, speed, sample rate)"/>
  <arg name="health_db" default=""
       description="the health node's trend database (SQLite; '' = in memory, no history kept)"/>

  <group>
    <push-ros-namespace namespace="$(var namespace)"/>
    <node pkg="bearing_monitor" exec="simulator_node" name="simulator_node" output="screen">
      <param from="$(find-pkg-share bearing_monitor)/config/simulator.yaml"/>
      <param from="$(var params_file)"/>
      <param name="model" value="$(var model)"/>
      <param name="front_defect" value="$(var front_defect)"/>
    </node>
    <node pkg="bearing_monitor" exec="envelope_node" name="envelope_node" output="screen">
      <param from="$(find-pkg-share bearing_monitor)/config/envelope.yaml"/>
      <param from="$(var params_file)"/>
    </node>
    <node pkg="bearing_monitor" exec="diagnosis_node" name="diagnosis_node" output="screen">
      <param from="$(find-pkg-share bearing_monitor)/config/diagnosis.yaml"/>
      <param from="$(var params_file)"/>
    </node>
    <node pkg="bearing_monitor" exec="health_node" name="health_node" output="screen">
      <param from="$(find-pkg-share bearing_monitor)/config/health.yaml"/>
      <param name="db_path" value="$(var health_db)"/>
    </node>
  </group>
</launch>
