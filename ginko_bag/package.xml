<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ginko_bag</name>
  <version>0.1.0</version>
  <description>rosbag2-layout MCAP bags for GINKO runs: a recorder node, and pure Python writing, reading, repair and info (GINKO).</description>
  <maintainer email="ginko@example.com">GINKO developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ginko_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>
  <exec_depend>python3-foxglove-sdk</exec_depend>

  <test_depend>ginko_msgs</test_depend>
  <test_depend>visualization_msgs</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
