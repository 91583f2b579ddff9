"""The haptic loop on a real ROS 2 Jazzy install: mbs_sim + franka_bridge with config/haptic.yaml,
optionally the recorder and a replay of a recorded push.

    ros2 launch exucobot_bridge haptic.launch.py [backend:=mock|panda|fr3] [model:=pendulum]
        [record:=runs/x/session.mcap] [replay:=exucobot_bridge/data/user_push.mcap]

(The embedded venv has no launch wheels; `make demo` starts the same nodes with the same YAML.)
"""

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node


def _given(name: str) -> IfCondition:
    return IfCondition(PythonExpression(["'", LaunchConfiguration(name), "' != ''"]))


def generate_launch_description() -> LaunchDescription:
    params = f"{get_package_share_directory('exucobot_bridge')}/config/haptic.yaml"
    return LaunchDescription([
        DeclareLaunchArgument("backend", default_value="mock",
                              description="robot backend: mock | panda | fr3"),
        DeclareLaunchArgument("model", default_value="pendulum",
                              description="bundled model name, dotted module or .py path"),
        DeclareLaunchArgument("record", default_value="",
                              description="record every topic into this MCAP ('' = no)"),
        DeclareLaunchArgument("replay", default_value="",
                              description="replay this recording's wrench into the mock ('' = no)"),
        Node(package="exucobot_bridge", executable="recorder", name="recorder",
             parameters=[{"output": LaunchConfiguration("record")}], output="screen",
             condition=_given("record")),
        Node(package="exucobot_bridge", executable="franka_bridge", name="franka_bridge",
             parameters=[params, {"backend": LaunchConfiguration("backend")}], output="screen"),
        # mbs_sim streams once the bridge (and the recorder, when recording) subscribed to its
        # references: the recording then holds the session from its first sample
        Node(package="exucobot_bridge", executable="mbs_sim", name="mbs_sim",
             parameters=[params, {"model": LaunchConfiguration("model"),
                                  "wait_for_subscribers": PythonExpression(
                                      ["2 if '", LaunchConfiguration("record"), "' else 1"])}],
             output="screen"),
        Node(package="exucobot_bridge", executable="effort_replay", name="effort_replay",
             parameters=[{"input": LaunchConfiguration("replay"),
                          "start_after_topic": "/exucobot/reference", "delay_s": 1.0}],
             output="screen", condition=_given("replay")),
    ])
