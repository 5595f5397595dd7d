<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>soft_arm_estimation</name>
  <version>0.1.0</version>
  <description>State estimation of the arm from what a lab measures (Step 18), ROS-free cores: the shape fit of
    motion-capture markers with rates from a Kalman filter (the estimator a user tries first); the EKF on the
    discretised Cosserat model to come.</description>
  <maintainer email="maintainers@soft-arm.dev">soft_arm maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>soft_arm_common</exec_depend>
  <exec_depend>soft_arm_model</exec_depend>
  <exec_depend>soft_arm_sim</exec_depend>
  <exec_depend>soft_arm_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
