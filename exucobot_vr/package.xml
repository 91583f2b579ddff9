<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>exucobot_vr</name>
  <version>0.1.0</version>
  <description>exuCobot VR sync: a mirrored Exudyn scene driven by MbsState, the VR tracking chain and rendering.</description>
  <maintainer email="dev@exucobot.org">exuCobot developers</maintainer>
  <license>BSD-3-Clause</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>exucobot_interfaces</depend>
  <depend>exucobot_bridge</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-websockets</exec_depend>

  <!-- pip, not in rosdep: exudyn, openvr, mcap-ros2-support (pins in the workspace pyproject) -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pil</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
