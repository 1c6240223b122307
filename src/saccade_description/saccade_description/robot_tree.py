"""A URDF's kinematic tree and its transforms, as ``robot_state_publisher`` computes them (pure: no ROS).

:meth:`RobotTree.from_urdf` reads any URDF (joint types fixed, revolute, continuous, prismatic;
others are refused by name); :meth:`RobotTree.fixed_transforms` are what goes on ``/tf_static``,
:meth:`RobotTree.moving_transforms` what goes on ``/tf`` for given joint positions (radians,
metres). Each :class:`Transform` is the child frame's pose in its parent's: ``x_parent = R x_child
+ t``, the rotation as a unit quaternion ``(x, y, z, w)``, as ``geometry_msgs/Transform`` holds it.
The URDF conventions: a joint's ``origin`` ``xyz``/``rpy`` (``Rz(y) Ry(p) Rx(r)``) places the joint
frame in the parent link's; a revolute joint then turns by its position about ``axis``, a prismatic
one moves along it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from saccade_core.urdf import robot_element
from saccade_core.validation import reraised_as

__all__ = ["Joint", "RobotTree", "Transform", "UrdfError"]

FloatArray = npt.NDArray[np.float64]
_MOVING = ("revolute", "continuous", "prismatic")


class UrdfError(ValueError):
    """A URDF this module cannot use; the message names the element and the value."""


@dataclass(frozen=True)
class Transform:
    """One parent -> child transform: ``x_parent = rotation @ x_child + translation`` (metres)."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]  # (x, y, z, w), unit

    def matrix(self) -> FloatArray:
        """The ``(4, 4)`` homogeneous matrix."""
        out = np.eye(4)
        out[:3, :3] = Rotation.from_quat(self.quaternion).as_matrix()
        out[:3, 3] = self.translation
        return out


@dataclass(frozen=True)
class Joint:
    """One URDF joint: its frame in the parent link (``origin``, ``(4, 4)``), unit ``axis`` and limits (radians or metres)."""

    name: str
    kind: str
    parent: str
    child: str
    origin: FloatArray
    axis: FloatArray
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf

    def transform(self, position: float = 0.0) -> Transform:
        """The child link's pose in the parent's at joint ``position`` (ignored for a fixed joint)."""
        motion = np.eye(4)
        if self.kind in ("revolute", "continuous"):
            motion[:3, :3] = Rotation.from_rotvec(self.axis * float(position)).as_matrix()
        elif self.kind == "prismatic":
            motion[:3, 3] = self.axis * float(position)
        pose = self.origin @ motion
        return _transform(self.parent, self.child, pose)


def _transform(parent: str, child: str, pose: FloatArray) -> Transform:
    x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
    if w < 0:  # one of the two equal quaternions: w >= 0
        x, y, z, w = -x, -y, -z, -w
    t = pose[:3, 3]
    return Transform(parent, child, (float(t[0]), float(t[1]), float(t[2])), (float(x), float(y), float(z), float(w)))


def _floats(element: ET.Element | None, key: str, default: str, where: str) -> FloatArray:
    text = default if element is None else element.get(key, default)
    try:
        values = np.array([float(v) for v in text.split()], dtype=np.float64)
    except ValueError:
        raise UrdfError(f"{where}: {key}={text!r} is not three numbers") from None
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise UrdfError(f"{where}: {key}={text!r} is not three finite numbers")
    return values


def _limit(element: ET.Element | None, key: str, default: float, where: str) -> float:
    if element is None or element.get(key) is None:
        return default
    try:
        return float(element.get(key, ""))
    except ValueError:
        raise UrdfError(f"{where}: limit {key}={element.get(key)!r} is not a number") from None


def _joint(element: ET.Element) -> Joint:
    name, kind = element.get("name", ""), element.get("type", "")
    where = f"joint {name!r}"
    if kind not in ("fixed", *_MOVING):
        raise UrdfError(f"{where}: type {kind!r} is not supported (fixed, revolute, continuous, prismatic); use robot_state_publisher for this model")
    if element.find("mimic") is not None:
        raise UrdfError(f"{where}: mimic joints are not supported; use robot_state_publisher for this model")
    parent, child = element.find("parent"), element.find("child")
    if parent is None or child is None or not parent.get("link") or not child.get("link"):
        raise UrdfError(f"{where}: needs <parent link=...> and <child link=...>")
    origin_element = element.find("origin")
    origin = np.eye(4)
    origin[:3, :3] = Rotation.from_euler("xyz", _floats(origin_element, "rpy", "0 0 0", where)).as_matrix()
    origin[:3, 3] = _floats(origin_element, "xyz", "0 0 0", where)
    axis = _floats(element.find("axis"), "xyz", "1 0 0", where)
    if kind != "fixed":
        norm = float(np.linalg.norm(axis))
        if norm < 1e-9:
            raise UrdfError(f"{where}: axis {axis.tolist()} has no direction")
        axis = axis / norm
    limit = element.find("limit")
    lower = _limit(limit, "lower", -math.inf if kind != "revolute" else 0.0, where)
    upper = _limit(limit, "upper", math.inf if kind != "revolute" else 0.0, where)
    return Joint(name, kind, str(parent.get("link")), str(child.get("link")), origin, axis, lower, upper, _limit(limit, "velocity", math.inf, where))


class RobotTree:
    """The links and joints of one URDF (see the module docstring)."""

    def __init__(self, name: str, links: list[str], joints: list[Joint]) -> None:
        self.name = name
        self.links = links
        self.joints = joints
        self._by_child = {j.child: j for j in joints}
        self._by_name = {j.name: j for j in joints}
        roots = [link for link in links if link not in self._by_child]
        if len(roots) != 1:
            raise UrdfError(f"robot {name!r} must have exactly one root link, has {roots}")
        self.root = roots[0]

    @classmethod
    def from_urdf(cls, text: str) -> RobotTree:
        """Parse URDF ``text``; :class:`UrdfError` naming what is wrong."""
        with reraised_as(UrdfError):
            robot = robot_element(text)
        links = [str(link.get("name", "")) for link in robot.findall("link")]
        joints = [_joint(j) for j in robot.findall("joint")]
        if len(set(links)) != len(links) or "" in links:
            raise UrdfError(f"link names must be unique and non-empty, got {links}")
        known = set(links)
        for joint in joints:
            for end in (joint.parent, joint.child):
                if end not in known:
                    raise UrdfError(f"joint {joint.name!r} names link {end!r}, which the robot does not have")
        children = [j.child for j in joints]
        if len(set(children)) != len(children):
            raise UrdfError("a link is the child of two joints")
        return cls(str(robot.get("name", "")), links, joints)

    def joint(self, name: str) -> Joint:
        """The joint ``name``; ``KeyError`` listing the joints otherwise."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"no joint {name!r} in robot {self.name!r}; its joints: {sorted(self._by_name)}") from None

    @property
    def moving_joints(self) -> list[Joint]:
        """The joints that ``joint_states`` move, in the file's order."""
        return [j for j in self.joints if j.kind in _MOVING]

    def fixed_transforms(self) -> list[Transform]:
        """Every fixed joint's transform (``/tf_static``)."""
        return [j.transform() for j in self.joints if j.kind == "fixed"]

    def moving_transforms(self, positions: Mapping[str, float]) -> list[Transform]:
        """The transforms of the moving joints named in ``positions`` (radians or metres; ``/tf``); others are left out."""
        return [j.transform(positions[j.name]) for j in self.moving_joints if j.name in positions]

    def pose(self, frame: str, positions: Mapping[str, float] | None = None) -> FloatArray:
        """``(4, 4)`` pose of link ``frame`` in the root link at ``positions`` (joints not named: 0)."""
        if frame not in self.links:
            raise KeyError(f"no link {frame!r} in robot {self.name!r}")
        positions = positions or {}
        pose = np.eye(4)
        while frame != self.root:
            joint = self._by_child[frame]
            pose = joint.transform(positions.get(joint.name, 0.0)).matrix() @ pose
            frame = joint.parent
        return pose
