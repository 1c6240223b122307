"""The ROS adapters every saccade node shares (the core packages import no ROS; these modules are the seam).

``saccade_ros.node``: the node ``main`` (:func:`~saccade_ros.node.spin_node`) and a clean stop on SIGINT,
SIGTERM or SIGHUP. ``saccade_ros.parameters``: parameter tables with descriptors, ranges and allowed values, refused
at run time with the range or the allowed values in the message. ``saccade_ros.endpoints``: each node's topics,
services and actions as a table (docs/nodes.md is made from these and the parameter tables).
``saccade_ros.request_servers_ros``: a node's services and action servers, offered once a crashed predecessor is
forgotten; ``saccade_ros.requests_ros``: requests sent again when they went to a dead server (docs/faults.md).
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
    "request_servers_ros",
    "requests_ros",
    "saccade_msg_ros",
    "sandbox",
]
