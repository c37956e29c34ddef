<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>knit_cli</name>
  <version>0.1.0</version>
  <description>The knit command line: starts the knit twin node graph as supervised processes.</description>
  <maintainer email="knit-twin@example.com">knit twin team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>knit_bench</exec_depend>
  <exec_depend>knit_bridge</exec_depend>
  <exec_depend>knit_geometry</exec_depend>
  <exec_depend>knit_machine</exec_depend>
  <exec_depend>knit_sim</exec_depend>
  <exec_depend>knit_topology</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
