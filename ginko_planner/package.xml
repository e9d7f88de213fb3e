<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ginko_planner</name>
  <version>0.1.0</version>
  <description>Orthogonal-Qualitative Backprojection (OQB) planner, plan service and navigation action server of GINKO.</description>
  <maintainer email="ginko@example.com">GINKO developers</maintainer>
  <license>Apache-2.0</license>

  <!-- the compiled OQB search (src/oqb_native.c); without it the planner runs it in Python -->
  <build_depend>python3-dev</build_depend>

  <exec_depend>ginko_ros</exec_depend>
  <exec_depend>ginko_msgs</exec_depend>
  <exec_depend>ginko_learner</exec_depend>
  <exec_depend>ginko_monitor</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
