<?xml version="1.0"?>
<!-- Several rigs side by side, one namespace each (rig1 .. rig4): nothing but the
namespace (and a params file) differs between them. /diagnostics is shared and
tells the rigs apart by node name (/rig1/diagnosis_node: front bearing) and
hardware id (rig1/front). Add or remove <include> lines for more or fewer rigs.

  ros2 launch bearing_monitor fleet.launch.xml
  ros2 launch bearing_monitor fleet.launch.xml params_file:=/path/to/rigs.yaml

Checked by test/node/test_launch.py.
-->
<launch>
  <arg name="params_file" default="$(find-pkg-share bearing_monitor)/config/paper_rig.yaml"
       description="parameters file every rig reads after the package defaults"/>
  <arg name="model" default="contact" description="simulator model of every rig"/>

  <include file="$(find-pkg-share bearing_monitor)/launch/rig.launch.xml">
    <arg name="namespace" value="rig1"/>
    <arg name="model" value="$(var model)"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="front_defect" value="outer_race"/>
  </include>
  <include file="$(find-pkg-share bearing_monitor)/launch/rig.launch.xml">
    <arg name="namespace" value="rig2"/>
    <arg name="model" value="$(var model)"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="front_defect" value="none"/>
  </include>
  <include file="$(find-pkg-share bearing_monitor)/launch/rig.launch.xml">
    <arg name="namespace" value="rig3"/>
    <arg name="model" value="$(var model)"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="front_defect" value="inner_race"/>
  </include>
  <include file="$(find-pkg-share bearing_monitor)/launch/rig.launch.xml">
    <arg name="namespace" value="rig4"/>
    <arg name="model" value="$(var model)"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="front_defect" value="none"/>
  </include>
</launch>
