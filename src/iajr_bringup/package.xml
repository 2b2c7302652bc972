<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>iajr_bringup</name>
  <version>0.1.0</version>
  <description>IAJR hardware bring-up: IR range-finder calibration (thesis 5.2), bench spinner identification (thesis 6.1), CSV run recorder and run plots; the same against the simulator, the emulated Due and the real robot.</description>
  <maintainer email="iajr@example.org">iajr developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>iajr_msgs</exec_depend>
  <exec_depend>iajr_sim</exec_depend>
  <exec_depend>iajr_control</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
