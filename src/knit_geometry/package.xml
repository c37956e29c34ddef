<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>knit_geometry</name>
  <version>0.1.0</version>
  <description>Rest-state geometry of any tying: bonding points, Catmull-Rom yarns, stitch bindings; the rest-state node.</description>
  <maintainer email="knit-twin@example.com">knit twin team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>knit_interfaces</exec_depend>
  <exec_depend>knit_ros</exec_depend>
  <exec_depend>knit_topology</exec_depend>
  <exec_depend>knit_spline</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-rerun-sdk-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
