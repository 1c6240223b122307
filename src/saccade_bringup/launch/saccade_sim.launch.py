"""The simulated saccade graph for full ROS 2 installs: sim, ptu_driver, learner, controller, state_publisher.

    ros2 launch saccade_bringup saccade_sim.launch.py [scene:=lab] [workdir:=data] [lifelong_mode:=off]

The same graph as ``python -m saccade_bringup.bringup`` (which needs no launch), each node with its
parameter file from this package's ``config/`` and the overrides of
``saccade_bringup.graph.simulated_graph`` for the default rig (the PTU-D46-17.5: 60 deg/s, 0.05 s
settling; joint states at 20 Hz); the head's limits and step come from the unit through the driver.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    config = os.path.join(get_package_share_directory("saccade_bringup"), "config")
    workdir = LaunchConfiguration("workdir")
    port = PathJoinSubstitution([workdir, "ptu"])
    data = {"dataset": PathJoinSubstitution([workdir, "explore.samples"]),
            "model_path": PathJoinSubstitution([workdir, "forward.model"])}  # fmt: skip
    head = {"settle_time_s": 0.05}  # the limits and the step come from the driver (ptu/limits)
    return LaunchDescription([
        DeclareLaunchArgument("scene", default_value="lab", description="scene name (config/scenes) or YAML path"),
        DeclareLaunchArgument("workdir", default_value="data", description="sample set, model file and PTU pty link"),
        DeclareLaunchArgument("lifelong_mode", default_value="off", description="controller life-long mode: off, append, replace"),
        Node(package="saccade_sim", executable="sim", name="sim", output="screen",
             parameters=[os.path.join(config, "sim.yaml"), {"pty_link": port, "scene": LaunchConfiguration("scene")}]),
        Node(package="saccade_ptu_driver", executable="ptu_driver", name="ptu_driver", output="screen",
             parameters=[os.path.join(config, "ptu_driver.yaml"), {"port": port, "default_speed_deg_s": 60.0, "publish_rate_hz": 20.0}]),
        Node(package="saccade_learner", executable="learner", name="learner", output="screen",
             parameters=[os.path.join(config, "learner.yaml"), {**data, **head, "scene": LaunchConfiguration("scene")}]),
        Node(package="saccade_controller", executable="controller", name="controller", output="screen",
             parameters=[os.path.join(config, "controller.yaml"),
                         {"model_path": data["model_path"], **head, "lifelong_mode": LaunchConfiguration("lifelong_mode")}]),
        Node(package="saccade_description", executable="state_publisher", name="state_publisher", output="screen",
             parameters=[os.path.join(config, "state_publisher.yaml"), {"model_path": data["model_path"]}]),
    ])  # fmt: skip
