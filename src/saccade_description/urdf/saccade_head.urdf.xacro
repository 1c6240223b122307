<?xml version="1.0"?>
<!-- The stereo pan-tilt head as a xacro macro, from a rig file (config/rigs/*.yaml): the same model as
     `python -m saccade_description.urdf RIG` (frames and conventions: saccade_description/frames.py, docs/robot.md).
     Include it in a robot's xacro and attach the head with a fixed joint to <prefix>base_link:
       <xacro:include filename="$(find saccade_description)/urdf/saccade_head.urdf.xacro"/>
       <xacro:saccade_head prefix="head/" rig_file="$(find saccade_bringup)/config/rigs/bumblebee_ptu_d46.yaml"/>
       <joint name="head_mount" type="fixed"><parent link="torso"/><child link="head/base_link"/>
         <origin xyz="0.1 0 0.4" rpy="0 0 0"/></joint> -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="saccade_head" params="rig_file prefix:='' pan_joint:=ptu_pan tilt_joint:=ptu_tilt">
    <xacro:property name="rig" value="${xacro.load_yaml(rig_file)}"/>
    <xacro:property name="ptu" value="${rig['ptu']}"/>
    <xacro:property name="axis" value="${rig['tilt_axis_m']}"/>
    <xacro:property name="left" value="${rig['cameras']['left']['position_m']}"/>
    <xacro:property name="right" value="${rig['cameras']['right']['position_m']}"/>
    <xacro:property name="mid" value="${[(left[0] + right[0]) / 2.0, (left[1] + right[1]) / 2.0, (left[2] + right[2]) / 2.0]}"/>
    <xacro:property name="baseline" value="${math.sqrt((left[0] - right[0]) ** 2 + (left[1] - right[1]) ** 2 + (left[2] - right[2]) ** 2)}"/>
    <xacro:property name="h" value="${max(axis[2], 0.02)}"/>
    <xacro:property name="post" value="${max(mid[2] - 0.02, 0.005)}"/>
    <xacro:property name="speed" value="${math.radians(ptu['max_speed_deg_s'])}"/>

    <material name="${prefix}body"><color rgba="0.15 0.15 0.17 1"/></material>
    <material name="${prefix}moving"><color rgba="0.35 0.35 0.38 1"/></material>
    <material name="${prefix}camera"><color rgba="0.75 0.6 0.2 1"/></material>
    <material name="${prefix}lens"><color rgba="0.05 0.05 0.05 1"/></material>

    <link name="${prefix}base_link">
      <visual>
        <origin xyz="0 0 ${0.3 * h}" rpy="0 0 0"/>
        <geometry><cylinder radius="0.035" length="${0.6 * h}"/></geometry>
        <material name="${prefix}body"/>
      </visual>
    </link>
    <link name="${prefix}pan_link">
      <visual>
        <origin xyz="0 0 ${0.775 * h}" rpy="0 0 0"/>
        <geometry><box size="0.06 0.06 ${0.35 * h}"/></geometry>
        <material name="${prefix}moving"/>
      </visual>
    </link>
    <link name="${prefix}tilt_link">
      <visual>
        <origin xyz="0 0 0" rpy="${math.pi / 2} 0 0"/>
        <geometry><cylinder radius="0.012" length="0.08"/></geometry>
        <material name="${prefix}moving"/>
      </visual>
      <visual>
        <origin xyz="0 0 ${post / 2}" rpy="0 0 0"/>
        <geometry><box size="0.03 0.03 ${post}"/></geometry>
        <material name="${prefix}moving"/>
      </visual>
    </link>
    <link name="${prefix}camera_mount">
      <visual>
        <origin xyz="-0.01 0 0" rpy="0 0 0"/>
        <geometry><box size="0.035 ${baseline + 0.05} 0.035"/></geometry>
        <material name="${prefix}camera"/>
      </visual>
    </link>

    <!-- positive pan turns left (REP 103), positive tilt turns up: as joint_states report them -->
    <joint name="${pan_joint}" type="revolute">
      <parent link="${prefix}base_link"/>
      <child link="${prefix}pan_link"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <axis xyz="0 0 1"/>
      <limit lower="${math.radians(ptu['pan_limits_deg'][0])}" upper="${math.radians(ptu['pan_limits_deg'][1])}" effort="0" velocity="${speed}"/>
    </joint>
    <joint name="${tilt_joint}" type="revolute">
      <parent link="${prefix}pan_link"/>
      <child link="${prefix}tilt_link"/>
      <origin xyz="${axis[0]} ${axis[1]} ${axis[2]}" rpy="0 0 0"/>
      <axis xyz="0 -1 0"/>
      <limit lower="${math.radians(ptu['tilt_limits_deg'][0])}" upper="${math.radians(ptu['tilt_limits_deg'][1])}" effort="0" velocity="${speed}"/>
    </joint>
    <joint name="${prefix}camera_mount_joint" type="fixed">
      <parent link="${prefix}tilt_link"/>
      <child link="${prefix}camera_mount"/>
      <origin xyz="${mid[0]} ${mid[1]} ${mid[2]}" rpy="0 0 0"/>
    </joint>
    <xacro:saccade_head_camera prefix="${prefix}" side="left" rig="${rig}" mid="${mid}"/>
    <xacro:saccade_head_camera prefix="${prefix}" side="right" rig="${rig}" mid="${mid}"/>
  </xacro:macro>

  <!-- one camera: its link at the optical centre (x along the optical axis; the rig's roll, pitch positive up, yaw
       positive left), and its optical frame (z forward, x right, y down) -->
  <xacro:macro name="saccade_head_camera" params="prefix side rig mid">
    <xacro:property name="camera" value="${rig['cameras'][side]}"/>
    <xacro:property name="p" value="${camera['position_m']}"/>
    <xacro:property name="angles" value="${camera['rotation_deg'] if 'rotation_deg' in camera else dict()}"/>
    <link name="${prefix}${side}_camera_link">
      <visual>
        <origin xyz="0.01 0 0" rpy="0 ${math.pi / 2} 0"/>
        <geometry><cylinder radius="0.012" length="0.02"/></geometry>
        <material name="${prefix}lens"/>
      </visual>
    </link>
    <link name="${prefix}${side}_camera_optical_frame"/>
    <joint name="${prefix}${side}_camera_link_joint" type="fixed">
      <parent link="${prefix}camera_mount"/>
      <child link="${prefix}${side}_camera_link"/>
      <origin xyz="${p[0] - mid[0]} ${p[1] - mid[1]} ${p[2] - mid[2]}"
              rpy="${math.radians(angles.get('roll', 0.0))} ${-math.radians(angles.get('pitch', 0.0))} ${math.radians(angles.get('yaw', 0.0))}"/>
    </joint>
    <joint name="${prefix}${side}_camera_optical_frame_joint" type="fixed">
      <parent link="${prefix}${side}_camera_link"/>
      <child link="${prefix}${side}_camera_optical_frame"/>
      <origin xyz="0 0 0" rpy="${-math.pi / 2} 0 ${-math.pi / 2}"/>
    </joint>
  </xacro:macro>
</robot>
