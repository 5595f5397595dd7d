<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>soft_arm_study</name>
  <version>0.1.0</version>
  <description>Studies at scale: a declarative study file (axes over scenario fields), run on Dask distributed,
    resumable, with progress, a Parquet table, plots and a Markdown summary.</description>
  <maintainer email="maintainers@soft-arm.dev">soft_arm maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>soft_arm_bringup</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
