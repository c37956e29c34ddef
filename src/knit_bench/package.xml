<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>knit_bench</name>
  <version>0.1.0</version>
  <description>knit bench: work-precision, cost scaling, effect cost and edit latency of the knit twin.</description>
  <maintainer email="knit-twin@example.com">knit twin team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>knit_sim</exec_depend>
  <exec_depend>knit_geometry</exec_depend>
  <exec_depend>knit_topology</exec_depend>
  <exec_depend>knit_ros</exec_depend>
  <exec_depend>knit_interfaces</exec_depend>
  <exec_depend>knit_bridge</exec_depend>
  <exec_depend>knit_machine</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
