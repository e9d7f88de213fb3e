<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ginko_lab</name>
  <version>0.1.0</version>
  <description>GINKO's offline lab as a pure Python library: runs and their parameters, relearning a bag, replay of a run, navigation tasks, the experiment's analysis, the report's figures and markdown, and the strategy ablation. scripts/ginko relearn, report and ablation are its command line; no module imports rclpy (the ablation's graph cells drive ginko_commander, imported only when they run).</description>
  <maintainer email="ginko@example.com">GINKO developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ginko_ros</exec_depend>
  <exec_depend>ginko_learner</exec_depend>
  <exec_depend>ginko_planner</exec_depend>
  <exec_depend>ginko_monitor</exec_depend>
  <exec_depend>ginko_sim</exec_depend>
  <exec_depend>ginko_bag</exec_depend>
  <exec_depend>ginko_commander</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
