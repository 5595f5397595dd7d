<?xml version="1.0"?>
<package format="3">
  <name>probe_msgs</name>
  <version>0.0.1</version>
  <description>A stranger's message package (tests/test_strangers.py): built only for the test's stranger
    process, so the graph's recorder does not know its type.</description>
  <maintainer email="maintainers@soft-arm.dev">soft_arm maintainers</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
