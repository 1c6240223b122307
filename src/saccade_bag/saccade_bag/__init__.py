"""rosbag2-compatible MCAP bags: record and replay ROS 2 topics, and learn the forward model straight from a bag.

Pure modules (no ROS imports): :mod:`~saccade_bag.schemas` (``ros2msg`` schemas from the installed
``.msg`` files), :mod:`~saccade_bag.writer` (chunked, compressed, indexed MCAP; splitting; rosbag2
directories with ``metadata.yaml``), :mod:`~saccade_bag.reader` (reading, with recovery of truncated
files), :mod:`~saccade_learner.bag_learning` (offline learning from an exploration bag). ROS nodes:
:mod:`~saccade_bag.record_node` (``record``) and :mod:`~saccade_bag.play_node` (``play``).
"""

__all__: list[str] = [
    "errors",
    "images",
    "mcap_scan",
    "play_node",
    "qos_ros",
    "reader",
    "record_node",
    "schemas",
    "writer",
]
