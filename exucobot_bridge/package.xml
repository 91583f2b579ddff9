<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>exucobot_bridge</name>
  <version>0.1.0</version>
  <description>exuCobot bridge: the Exudyn multibody simulation node (mbs_sim), the Franka robot bridge with its 1 kHz trajectory core (franka_bridge, mock_panda), recording and replay.</description>
  <maintainer email="dev@exucobot.org">exuCobot developers</maintainer>
  <license>BSD-3-Clause</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>exucobot_interfaces</depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <!-- not in rosdep: pip install exudyn ruckig mcap (versions pinned in the workspace pyproject.toml) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
