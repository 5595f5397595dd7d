<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>soft_arm_model</name>
  <version>0.1.0</version>
  <description>The planar Cosserat-rod model, ROS-free: rod parameters and their schema section, the grid, strains
    and internal forces (numpy and compiled), statics, the linearisation and the stability limit, the chambers'
    moments and forces, analytic references. Below soft_arm_sim and soft_arm_control.</description>
  <maintainer email="maintainers@soft-arm.dev">soft_arm maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>soft_arm_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
