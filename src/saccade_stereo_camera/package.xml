<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>saccade_stereo_camera</name>
  <version>0.1.0</version>
  <description>Stereo frame sources (V4L2 pair, side-by-side device, video files, image folders), camera_info calibration files, image/numpy conversion and the stereo_camera node.</description>
  <maintainer email="saccade-dev@example.org">saccade developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>saccade_ros</exec_depend>
  <exec_depend>saccade_core</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
