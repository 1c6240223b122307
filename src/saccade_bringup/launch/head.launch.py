"""A real stereo pan-tilt head for full ROS 2 installs: ptu_driver, cameras, learner, controller, robot model.

    ros2 launch saccade_bringup head.launch.py [namespace:=head1] [port:=/dev/ttyUSB0] [baud:=9600]
        [camera:=stereo_camera | camera:=external left_image_topic:=/cam/left/image_raw right_image_topic:=...]
        [rig:=bumblebee_ptu_d46] [description:=true] [workdir:=data/head1] [respawn:=true] [respawn_delay:=2.0]
        [lifelong_mode:=off] [params_file:=my_head.yaml]

The nodes are the rows of ``saccade_bringup.graph.head_graph`` (the graph ``python -m saccade_bringup.bringup``
starts), so every value derived from the rig (the PTU's speed, the settling time) comes from the rig
file, and the head's limits and step from the unit through the driver. ``ros2 launch ... --show-args``
lists the arguments; docs/robot_bringup.md explains them.
"""

from pathlib import Path

from launch import LaunchDescription
from launch.actions import OpaqueFunction

from saccade_bringup.graph import default_workdir, head_graph
from saccade_bringup.launch_actions import argument, declare_arguments, flag, launch_nodes

ARGUMENTS = (
    ("namespace", "", "ROS namespace of the head's nodes and topics, e.g. head1 ('': the root)"),
    ("port", "/dev/ttyUSB0", "the PTU's serial device or a pyserial URL (socket://host:4000)"),
    ("baud", "9600", "the PTU's baud rate"),
    (
        "camera",
        "stereo_camera",
        "stereo_camera: our node (devices in config/stereo_camera.yaml or params_file); "
        "external: another driver's topics, left_image_topic and right_image_topic",
    ),
    ("left_image_topic", "", "camera:=external: the left images (sensor_msgs/Image), relative names in the namespace"),
    ("right_image_topic", "", "camera:=external: the right images"),
    ("rig", "bumblebee_ptu_d46", "the head's rig file (a name in config/rigs or a path): the PTU's speed and settling time, the robot model"),
    ("description", "true", "publish robot_description, /tf and /tf_static (saccade_description's state_publisher)"),
    ("frame_prefix", "auto", "before every TF frame of this head; auto: '<namespace>/' ('' in the root namespace)"),
    ("workdir", "", "sample set and model files; '': data/<namespace> (data in the root namespace)"),
    ("respawn", "false", "start a node again when it exits"),
    ("respawn_delay", "2.0", "seconds before a node is started again"),
    ("lifelong_mode", "off", "controller's life-long learning: off, append, replace"),
    ("params_file", "", "a parameter file given to every node last; its /**/<node>: sections win"),
)


def _nodes(context):  # type: ignore[no-untyped-def]
    namespace = argument(context, "namespace")
    workdir = argument(context, "workdir")
    prefix = argument(context, "frame_prefix")
    user = argument(context, "params_file")
    data = Path(workdir).absolute() if workdir else default_workdir(namespace).absolute()
    data.mkdir(parents=True, exist_ok=True)
    specs = head_graph(
        data,
        namespace=namespace,
        port=argument(context, "port"),
        baud=int(argument(context, "baud")),
        camera=argument(context, "camera"),
        left_image_topic=argument(context, "left_image_topic"),
        right_image_topic=argument(context, "right_image_topic"),
        rig=argument(context, "rig"),
        lifelong_mode=argument(context, "lifelong_mode"),
        description=flag(context, "description"),
        frame_prefix=None if prefix == "auto" else prefix,
        user_params_file=Path(user).absolute() if user else None,
    )
    return launch_nodes(specs, respawn=flag(context, "respawn"), respawn_delay=float(argument(context, "respawn_delay")))


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([*declare_arguments(ARGUMENTS), OpaqueFunction(function=_nodes)])
