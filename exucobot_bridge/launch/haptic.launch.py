"""The haptic loop on a real ROS 2 Jazzy install: mbs_sim + franka_bridge with config/haptic.yaml.

    ros2 launch exucobot_bridge haptic.launch.py [backend:=mock|panda|fr3] [model:=pendulum]

(The embedded venv has no launch wheels; `make demo` starts the same nodes with the same YAML.)
"""

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    params = f"{get_package_share_directory('exucobot_bridge')}/config/haptic.yaml"
    return LaunchDescription([
        DeclareLaunchArgument("backend", default_value="mock",
                              description="robot backend: mock | panda | fr3"),
        DeclareLaunchArgument("model", default_value="pendulum",
                              description="bundled model name, dotted module or .py path"),
        Node(package="exucobot_bridge", executable="franka_bridge", name="franka_bridge",
             parameters=[params, {"backend": LaunchConfiguration("backend")}], output="screen"),
        Node(package="exucobot_bridge", executable="mbs_sim", name="mbs_sim",
             parameters=[params, {"model": LaunchConfiguration("model")}], output="screen"),
    ])
