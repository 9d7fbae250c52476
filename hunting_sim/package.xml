<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hunting_sim</name>
  <version>0.1.0</version>
  <description>Half-vehicle (HV3) and full-vehicle railway models with nonlinear wheel/rail conicity, Kalker creep, flange force and Maxwell yaw dampers; fixed-step closed-loop integration and the simulator node.</description>
  <maintainer email="maintainers@hunting-control.org">Hunting Control Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>hunting_msgs</exec_depend>
  <exec_depend>hunting_control</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
