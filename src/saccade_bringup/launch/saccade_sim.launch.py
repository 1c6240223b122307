"""The simulated saccade graph for full ROS 2 installs: sim, ptu_driver, learner, controller, state_publisher.

    ros2 launch saccade_bringup saccade_sim.launch.py [namespace:=head1] [scene:=lab] [rig:=bumblebee_ptu_d46]
        [workdir:=data] [lifelong_mode:=off] [params_file:=my.yaml] [respawn:=false]

The same graph as ``python -m saccade_bringup.bringup`` (which needs no launch): the rows of
``saccade_bringup.graph.simulated_graph``, each node with its parameter file and the overrides that
graph derives from the rig (the PTU's top speed, its settling time; joint states at 20 Hz); the
head's limits and step come from the unit through the driver. The emulated PTU's pty is linked from
``<workdir>/ptu``, so two simulated heads in two namespaces (and so two workdirs) never share it.
"""

from pathlib import Path

from launch import LaunchDescription
from launch.actions import OpaqueFunction

from saccade_bringup.graph import default_workdir, simulated_graph
from saccade_bringup.launch_actions import argument, declare_arguments, flag, launch_nodes

ARGUMENTS = (
    ("namespace", "", "ROS namespace of the head's nodes and topics, e.g. head1 ('': the root)"),
    ("scene", "lab", "scene name (config/scenes) or YAML path"),
    ("rig", "bumblebee_ptu_d46", "rig name (config/rigs) or YAML path"),
    ("workdir", "", "sample set, model file and PTU pty link; '': data/<namespace> (data in the root namespace)"),
    ("lifelong_mode", "off", "controller life-long mode: off, append, replace"),
    ("params_file", "", "a parameter file given to every node last; its /**/<node>: sections win"),
    ("respawn", "false", "start a node again when it exits"),
    ("respawn_delay", "2.0", "seconds before a node is started again"),
)


def _nodes(context):  # type: ignore[no-untyped-def]
    namespace = argument(context, "namespace")
    workdir = argument(context, "workdir")
    user = argument(context, "params_file")
    data = Path(workdir).absolute() if workdir else default_workdir(namespace).absolute()
    data.mkdir(parents=True, exist_ok=True)
    specs = simulated_graph(
        data,
        namespace=namespace,
        scene=argument(context, "scene"),
        rig=argument(context, "rig"),
        lifelong_mode=argument(context, "lifelong_mode"),
        user_params_file=Path(user).absolute() if user else None,
    )
    return launch_nodes(specs, respawn=flag(context, "respawn"), respawn_delay=float(argument(context, "respawn_delay")))


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([*declare_arguments(ARGUMENTS), OpaqueFunction(function=_nodes)])
