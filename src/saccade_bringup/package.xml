<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>saccade_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the simulated (or real) saccade graph: launch file, one-command process bring-up, end-to-end demo.</description>
  <maintainer email="saccade-dev@example.org">saccade developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>saccade_core</exec_depend>
  <exec_depend>saccade_interfaces</exec_depend>
  <exec_depend>saccade_sim</exec_depend>
  <exec_depend>saccade_ptu_driver</exec_depend>
  <exec_depend>saccade_stereo_camera</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>saccade_learner</exec_depend>
  <exec_depend>saccade_model</exec_depend>
  <exec_depend>saccade_controller</exec_depend>
  <exec_depend>saccade_description</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>saccade_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
