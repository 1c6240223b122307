"""The pan and tilt joint limits of a URDF robot description, in degrees.

A URDF names each joint ``<joint name="..." type="revolute">`` with ``<limit lower="..." upper="..."
velocity="..." effort="..."/>`` in radians (rad/s). :func:`joint_limits_deg` reads the two joints
the head's ``joint_names`` name (as in ``joint_states``) with the standard library's XML parser;
``ValueError`` names what is missing or not a range. Pure (no ROS).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["JointLimits", "joint_limits_deg"]


@dataclass(frozen=True)
class JointLimits:
    """One joint's range [deg] and, where the URDF gives it, its top speed [deg/s] (``nan`` otherwise)."""

    name: str
    lower: float
    upper: float
    velocity: float


def joint_limits_deg(urdf: str, joint_names: Sequence[str]) -> tuple[JointLimits, ...]:
    """The limits of each of ``joint_names`` in the URDF text ``urdf``, in that order, degrees.

    ``ValueError`` (quoting the joint) when the text is no XML robot, a joint is missing, has no
    ``<limit>`` with ``lower`` and ``upper`` (a ``continuous`` joint has none), or the range is empty.
    """
    try:
        root = ElementTree.fromstring(urdf)
    except ElementTree.ParseError as error:
        raise ValueError(f"the robot description is not XML: {error}") from error
    if root.tag != "robot":
        raise ValueError(f"the robot description's root element is <{root.tag}>, not <robot>")
    joints = {j.get("name"): j for j in root.iter("joint")}
    out = []
    for name in joint_names:
        joint = joints.get(name)
        if joint is None:
            raise ValueError(f"the robot description has no joint {name!r} (its joints: {sorted(n for n in joints if n)})")
        limit = joint.find("limit")
        if limit is None or limit.get("lower") is None or limit.get("upper") is None:
            raise ValueError(f"joint {name!r} ({joint.get('type')}) has no <limit lower=... upper=...> in the robot description")
        try:
            lower, upper = float(limit.get("lower", "")), float(limit.get("upper", ""))
            velocity = float(limit.get("velocity", "nan"))
        except ValueError as error:
            raise ValueError(f"joint {name!r}: limit values must be numbers, got {dict(limit.attrib)!r}") from error
        if not (math.isfinite(lower) and math.isfinite(upper) and lower < upper):
            raise ValueError(f"joint {name!r}: limit lower {lower!r} must be below upper {upper!r} rad")
        out.append(JointLimits(name, math.degrees(lower), math.degrees(upper), math.degrees(velocity)))
    return tuple(out)
