"""The ROS adapters every saccade node shares (the core packages import no ROS; these modules are the seam).

``saccade_ros.node``: the node ``main`` (:func:`~saccade_ros.node.spin_node`) and a clean stop on SIGINT or
SIGTERM. ``saccade_ros.parameters``: parameter tables with descriptors, ranges and allowed values, refused
at run time with the range or the allowed values in the message. ``saccade_ros.endpoints``: each node's topics,
services and actions as a table (docs/nodes.md is made from these and the parameter tables).
"""

__all__ = [
    "calibration",
    "camera_info_ros",
    "endpoints",
    "head_parameters_ros",
    "head_ros",
    "image_transport_ros",
    "images_ros",
    "joint_states_ros",
    "limits_ros",
    "matching_params_ros",
    "messages",
    "node",
    "parameters",
    "saccade_msg_ros",
    "sandbox",
]
