"""The launch files' one translation: :class:`~saccade_bringup.graph.NodeSpec` rows into ``launch_ros`` nodes.

Needs ``launch`` and ``launch_ros`` (a full ROS 2 install); imported only by the launch files in
``share/saccade_bringup/launch``. Each row keeps what the process bring-up gives it: the parameter
file, then the overrides, then the user's file (later sources win: launch_ros writes the overrides
to a file keyed by the node's full name), the remappings and the namespace (relative, so that a
``PushRosNamespace`` around an included launch file still applies). String values stay strings, as the process
bring-up passes them (launch_ros reads a plain string as YAML).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from launch.actions import DeclareLaunchArgument, LogInfo
from launch.launch_context import LaunchContext
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from saccade_bringup.graph import NodeSpec, installed_executable

__all__ = ["argument", "declare_arguments", "flag", "launch_nodes"]

ArgumentTable = Sequence[tuple[str, str, str]]
"""Launch arguments as ``(name, default, description)`` rows."""


def declare_arguments(table: ArgumentTable) -> list[DeclareLaunchArgument]:
    """One ``DeclareLaunchArgument`` per row (``ros2 launch ... --show-args`` lists them)."""
    return [DeclareLaunchArgument(name, default_value=default, description=text) for name, default, text in table]


def argument(context: LaunchContext, name: str) -> str:
    """The value of launch argument ``name`` as typed (a string)."""
    return str(LaunchConfiguration(name).perform(context))


def flag(context: LaunchContext, name: str) -> bool:
    """A true/false launch argument; ``ValueError`` quoting anything else."""
    value = argument(context, name).strip().lower()
    if value not in ("true", "false"):
        raise ValueError(f"launch argument {name} must be true or false, got {value!r}")
    return value == "true"


def launch_nodes(
    specs: Sequence[NodeSpec],
    *,
    respawn: bool = False,
    respawn_delay: float = 2.0,
    available: Callable[[str, str], Any] = installed_executable,
) -> list[Any]:
    """A ``launch_ros`` ``Node`` per row (``output="screen"``); a row whose executable is not installed becomes a
    log line saying so, and is left out (the robot description's publisher, when its package is absent)."""
    actions: list[Any] = []
    for spec in specs:
        package, executable = spec.package_executable
        if spec.module is None and available(package, executable) is None:
            actions.append(
                LogInfo(
                    msg=f"saccade_bringup: {package}/{executable} is not installed: no {spec.name} "
                    f"(set description:=false, or start robot_state_publisher with the URDF)"
                )
            )
            continue
        files: list[Path] = [spec.params_file] if spec.params_file is not None else []
        user = [str(spec.user_params_file)] if spec.user_params_file is not None else []
        # a string stays a string, as the process bring-up passes it (launch_ros would read "off" as YAML: False)
        overrides = {k: ParameterValue(v, value_type=str) if isinstance(v, str) else v for k, v in spec.overrides.items()}
        actions.append(
            Node(
                package=package,
                executable=executable,
                name=spec.name,
                namespace=spec.namespace.lstrip("/") or None,
                output="screen",
                parameters=[*(str(f) for f in files), overrides, *user],
                remappings=list(spec.remaps.items()),
                respawn=respawn,
                respawn_delay=float(respawn_delay),
            )
        )
    return actions
