<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>soft_arm_bringup</name>
  <version>0.1.0</version>
  <description>Scenarios, launcher, launch files, bag recorder, replay and offline analysis for the soft_arm graph.</description>
  <maintainer email="maintainers@soft-arm.dev">soft_arm maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>domain_coordinator</exec_depend>
  <exec_depend>soft_arm_msgs</exec_depend>
  <exec_depend>soft_arm_common</exec_depend>
  <exec_depend>soft_arm_model</exec_depend>
  <exec_depend>soft_arm_sim</exec_depend>
  <exec_depend>soft_arm_control</exec_depend>
  <exec_depend>soft_arm_estimation</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
