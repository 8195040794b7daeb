<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>apf_dwa_planner</name>
  <version>0.1.0</version>
  <description>
    Improved artificial potential field path planner after Hu et al. (2019), "An Improved
    Artificial Potential Field Method Based on DWA and Path Optimization": a DWA-style candidate
    search that escapes local minima, followed by path shortening. A ROS 2 node plans from a
    start to goal poses around circular obstacles given as visualization markers and publishes
    the raw and the shortened path as nav_msgs/Path.
  </description>
  <maintainer email="maintainer@example.com">apf_dwa_planner maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- The exact distance transform of occupancy maps (scipy.ndimage), in the core. -->
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- Pillow reads and writes the PGM/PNG/BMP images of map_server maps (the map files that
       apf-dwa-plan reads); map_server's rules for the pixels (thresholds, negate, modes)
       are the package's. -->
  <exec_depend>python3-pil</exec_depend>
  <!-- The demo executable: its pictures and the installed config it looks up. -->
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- launch/planner.launch.py: its imports, and RViz, which it starts with rviz:=true. -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>rviz2</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-mypy</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <!-- test_layout.py builds the package with colcon. -->
  <test_depend>python3-colcon-common-extensions</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
