<?xml version="1.0"?>
<!-- The head alone (the robot_description of robot_state_publisher in a full ROS 2 install):
       xacro head.urdf.xacro [rig_file:=/path/to/rig.yaml] [prefix:=left_head/] -->
<robot name="saccade_head" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="rig_file" default="$(find saccade_bringup)/config/rigs/bumblebee_ptu_d46.yaml"/>
  <xacro:arg name="prefix" default=""/>
  <xacro:arg name="pan_joint" default="ptu_pan"/>
  <xacro:arg name="tilt_joint" default="ptu_tilt"/>
  <xacro:include filename="$(find saccade_description)/urdf/saccade_head.urdf.xacro"/>
  <xacro:saccade_head rig_file="$(arg rig_file)" prefix="$(arg prefix)" pan_joint="$(arg pan_joint)" tilt_joint="$(arg tilt_joint)"/>
</robot>
