"""The names of the head's frames and joints (REP 103/105), one place for the generator, the publisher and the tests.

Tree (``<prefix>`` before every frame, e.g. ``left_head/`` for two heads in one graph)::

    base_link                      on the pan axis at the unit's mounting plate, x forward, y left, z up
    └─ pan_link                    joint ptu_pan (revolute about z; positive turns left)
       └─ tilt_link                joint ptu_tilt (revolute about -y at the rig's tilt_axis_m; positive turns up)
          ├─ camera_mount          fixed: midway between the optical centres, axes of tilt_link
          │  ├─ left_camera_link   fixed: at the left optical centre, x along the optical axis, y left, z up
          │  │  └─ left_camera_optical_frame    fixed: z forward, x right, y down (OpenCV, the images' frame)
          │  └─ right_camera_link
          │     └─ right_camera_optical_frame
          ├─ learned/left_camera_optical_frame    the self-calibrated cameras (the forward model's head geometry)
          └─ learned/right_camera_optical_frame
"""

from __future__ import annotations

import re

__all__ = [
    "BASE_LINK",
    "CAMERA_LINKS",
    "CAMERA_MOUNT",
    "DEFAULT_JOINT_NAMES",
    "LEARNED_OPTICAL_FRAMES",
    "OPTICAL_FRAMES",
    "PAN_LINK",
    "TILT_LINK",
    "check_prefix",
    "prefixed",
]

BASE_LINK = "base_link"
PAN_LINK = "pan_link"
TILT_LINK = "tilt_link"
CAMERA_MOUNT = "camera_mount"
CAMERA_LINKS = ("left_camera_link", "right_camera_link")
OPTICAL_FRAMES = ("left_camera_optical_frame", "right_camera_optical_frame")  # the images' and camera_info's frame ids
LEARNED_OPTICAL_FRAMES = ("learned/left_camera_optical_frame", "learned/right_camera_optical_frame")
DEFAULT_JOINT_NAMES = ("ptu_pan", "ptu_tilt")  # as the PTU driver names them in joint_states

_PREFIX = re.compile(r"^([A-Za-z0-9_][A-Za-z0-9_./-]*)?$")


def check_prefix(prefix: str) -> str:
    """``prefix`` if it can begin a tf2 frame id (empty, or letters, digits, ``_ . / -`` not starting with ``/``, ``.`` or
    ``-``; ``left_head/`` reads best); ``ValueError`` quoting it otherwise."""
    if not isinstance(prefix, str) or not _PREFIX.match(prefix):
        raise ValueError(
            f"frame prefix must be empty or letters, digits, '_', '.', '/', '-' not starting with '/', '.' or '-' (e.g. 'left_head/'), got {prefix!r}"
        )
    return prefix


def prefixed(prefix: str, name: str) -> str:
    """``prefix + name`` (the prefix checked)."""
    return check_prefix(prefix) + name
