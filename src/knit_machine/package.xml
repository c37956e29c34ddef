<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>knit_machine</name>
  <version>0.1.0</version>
  <description>The live machine twin: virtual knitting machine, AYAB serial codec and adapter, machine events to topology growth.</description>
  <maintainer email="knit-twin@example.com">knit twin team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>knit_interfaces</exec_depend>
  <exec_depend>knit_ros</exec_depend>
  <exec_depend>knit_topology</exec_depend>
  <exec_depend>knit_bridge</exec_depend>      <!-- replay.py reads bags with its reader -->
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>knit_geometry</test_depend>
  <test_depend>knit_sim</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
