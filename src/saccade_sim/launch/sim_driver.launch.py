"""Launch the simulated head and its PTU driver (full ROS 2 installs: needs launch and launch_ros).

    ros2 launch saccade_sim sim_driver.launch.py [config_dir:=/path/to/config] [pty_link:=auto]

Starts ``sim`` (PTU-D46 emulator on a pty + stereo renderer) and ``ptu_driver`` on that pty, each
with its parameter file from ``config_dir``; the driver may start before the pty exists and
then connects on its next retry (``reconnect_interval_s``). Parameter files come from ``config_dir`` (``sim.yaml``, ``ptu_driver.yaml``). The default
``config_dir`` is the repository's ``config/`` (found through this file's real path, which a
``colcon build --symlink-install`` keeps in the source tree), else ``share/saccade_sim/config``.
"""

from __future__ import annotations

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node

from saccade_core.config_paths import config_root


def _default_config_dir() -> str:
    return str(config_root())


def generate_launch_description() -> LaunchDescription:
    config_dir = LaunchConfiguration("config_dir")
    pty_link = LaunchConfiguration("pty_link")
    return LaunchDescription(
        [
            DeclareLaunchArgument("config_dir", default_value=_default_config_dir(), description="folder of sim.yaml and ptu_driver.yaml"),
            DeclareLaunchArgument(
                "pty_link", default_value="auto", description="the emulated PTU's port (a symlink); auto: one per namespace (saccade_core.pty_links)"
            ),
            Node(
                package="saccade_sim",
                executable="sim",
                name="sim",
                output="screen",
                parameters=[PathJoinSubstitution([config_dir, "sim.yaml"]), {"pty_link": pty_link}],
            ),
            Node(
                package="saccade_ptu_driver",
                executable="ptu_driver",
                name="ptu_driver",
                output="screen",
                parameters=[PathJoinSubstitution([config_dir, "ptu_driver.yaml"]), {"port": pty_link}],
            ),
        ]
    )
