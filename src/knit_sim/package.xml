<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>knit_sim</name>
  <version>0.1.0</version>
  <description>Dynamic Material Splines mechanics (consistent mass, continuous energy, bindings); scenes and the DMS sim node.</description>
  <maintainer email="knit-twin@example.com">knit twin team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>knit_interfaces</exec_depend>
  <exec_depend>knit_ros</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>knit_spline</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>knit_geometry</test_depend>
  <test_depend>knit_topology</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
