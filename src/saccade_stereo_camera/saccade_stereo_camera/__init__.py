"""Stereo frame sources, camera_info calibration files and the stereo_camera node.

Pure modules (no ROS): :mod:`.sources` (frame sources behind the :class:`~.sources.StereoSource`
protocol) and :mod:`.calibration` (camera_info YAML files in the ROS ``camera_calibration``
format). ROS adapters: :mod:`.camera_info_ros` and the node
:mod:`.stereo_camera_node`. Importing the package imports none of them.
"""

from __future__ import annotations

__all__: list[str] = [
    "sources",
    "stereo_camera_node",
]
