"""The head's URDF, generated from a rig file (pure: no ROS). Also a command::

    python -m saccade_description.urdf bumblebee_ptu_d46 [--prefix left_head/] [--joint-names ptu_pan ptu_tilt] [-o head.urdf]

The kinematics are the rig's (:mod:`saccade_sim.rig`): ``base_link`` on the pan axis at the unit's
mounting plate; the pan joint about ``z`` (positive pan turns left, REP 103, as ``joint_states``
report it); the tilt joint about ``-y`` through ``tilt_axis_m`` (positive tilt turns the cameras
up); each camera's optical centre at its ``position_m`` in the tilt frame, turned by its
``rotation_deg`` (roll about the forward axis, pitch positive up, yaw positive left); the optical
frames OpenCV's (z forward, x right, y down). Frame names: :mod:`saccade_description.frames`.
Joint limits and velocity come from the rig's PTU section (radians); the effort is not modelled (0).
The visual geometry (boxes and cylinders sized from the rig) is enough for RViz to show a head.
The xacro macro ``urdf/saccade_head.urdf.xacro`` writes the same model from the same rig file.
"""

from __future__ import annotations

import argparse
import math
import sys
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from saccade_core.units import radians
from saccade_description.frames import BASE_LINK, CAMERA_LINKS, CAMERA_MOUNT, DEFAULT_JOINT_NAMES, OPTICAL_FRAMES, PAN_LINK, TILT_LINK, check_prefix
from saccade_sim.rig import Rig, load_rig

__all__ = ["OPTICAL_RPY", "camera_link_rpy", "head_urdf", "main"]

OPTICAL_RPY = (-math.pi / 2.0, 0.0, -math.pi / 2.0)  # camera link (x forward) -> optical frame (z forward, x right, y down)
_COLOURS = {"body": (0.15, 0.15, 0.17, 1.0), "moving": (0.35, 0.35, 0.38, 1.0), "camera": (0.75, 0.6, 0.2, 1.0), "lens": (0.05, 0.05, 0.05, 1.0)}


def camera_link_rpy(roll_deg: float, pitch_deg: float, yaw_deg: float) -> tuple[float, float, float]:
    """URDF ``rpy`` (radians, ``Rz(y) Ry(p) Rx(r)``) of a camera link mounted with the rig's angles: the rig turns a camera
    by ``Rz(yaw) Ry(-pitch) Rx(roll)`` (pitch positive up, while ``+y`` rotation tips ``x`` down)."""
    return radians(roll_deg), -radians(pitch_deg), radians(yaw_deg)


def _num(value: float) -> str:
    text = f"{float(value):.9g}"
    return "0" if text in ("-0", "0") else text


def _triple(values: Sequence[float]) -> str:
    return " ".join(_num(v) for v in values)


class _Builder:
    """Writes links and joints into one ``<robot>`` element."""

    def __init__(self, name: str, prefix: str) -> None:
        self.prefix = prefix
        self.robot = ET.Element("robot", name=name)
        for colour, rgba in _COLOURS.items():
            ET.SubElement(ET.SubElement(self.robot, "material", name=f"{prefix}{colour}"), "color", rgba=_triple(rgba))

    def link(self, name: str, *visuals: tuple[str, Sequence[float], Sequence[float], Sequence[float], str]) -> None:
        """A link with visuals ``(shape, size, xyz, rpy, colour)``: shape ``box`` (size x y z) or ``cylinder`` (radius, length)."""
        link = ET.SubElement(self.robot, "link", name=self.prefix + name)
        for shape, size, xyz, rpy, colour in visuals:
            visual = ET.SubElement(link, "visual")
            ET.SubElement(visual, "origin", xyz=_triple(xyz), rpy=_triple(rpy))
            geometry = ET.SubElement(visual, "geometry")
            if shape == "box":
                ET.SubElement(geometry, "box", size=_triple(size))
            else:
                ET.SubElement(geometry, "cylinder", radius=_num(size[0]), length=_num(size[1]))
            ET.SubElement(visual, "material", name=self.prefix + colour)

    def joint(
        self,
        name: str,
        kind: str,
        parent: str,
        child: str,
        xyz: Sequence[float],
        rpy: Sequence[float] = (0.0, 0.0, 0.0),
        axis: Sequence[float] | None = None,
        limits: tuple[float, float, float] | None = None,
    ) -> None:
        """A joint; ``limits`` ``(lower, upper, velocity)`` in radians and rad/s for a revolute one."""
        joint = ET.SubElement(self.robot, "joint", name=name, type=kind)
        ET.SubElement(joint, "parent", link=self.prefix + parent)
        ET.SubElement(joint, "child", link=self.prefix + child)
        ET.SubElement(joint, "origin", xyz=_triple(xyz), rpy=_triple(rpy))
        if axis is not None:
            ET.SubElement(joint, "axis", xyz=_triple(axis))
        if limits is not None:
            ET.SubElement(joint, "limit", lower=_num(limits[0]), upper=_num(limits[1]), effort="0", velocity=_num(limits[2]))

    def text(self) -> str:
        ET.indent(self.robot, "  ")
        return '<?xml version="1.0"?>\n' + ET.tostring(self.robot, encoding="unicode") + "\n"


def head_urdf(rig: Rig, *, prefix: str = "", joint_names: Sequence[str] = DEFAULT_JOINT_NAMES, robot_name: str | None = None) -> str:
    """The URDF (XML text) of ``rig``'s head; every link name begins with ``prefix`` (e.g. ``"left_head/"``), the two
    moving joints are named ``joint_names`` (``(pan, tilt)``, as in ``joint_states``), the fixed ones ``<prefix><child>_joint``.
    """
    check_prefix(prefix)
    if len(joint_names) != 2 or not all(isinstance(n, str) and n for n in joint_names) or joint_names[0] == joint_names[1]:
        raise ValueError(f"joint_names must be two different non-empty names (pan, tilt), got {list(joint_names)!r}")
    ptu = rig.ptu
    tilt_axis = [float(v) for v in rig.tilt_axis_m]
    centres = [[float(v) for v in cam.position_m] for cam in rig.cameras]
    mid = [(a + b) / 2.0 for a, b in zip(*centres)]
    baseline = rig.baseline_m
    height = max(tilt_axis[2], 0.02)  # the unit's body reaches up to the tilt axis
    b = _Builder(robot_name or rig.name, prefix)
    b.link(BASE_LINK, ("cylinder", (0.035, 0.6 * height), (0.0, 0.0, 0.3 * height), (0.0, 0.0, 0.0), "body"))
    b.link(PAN_LINK, ("box", (0.06, 0.06, 0.35 * height), (0.0, 0.0, 0.6 * height + 0.175 * height), (0.0, 0.0, 0.0), "moving"))
    b.link(
        TILT_LINK,
        ("cylinder", (0.012, 0.08), (0.0, 0.0, 0.0), (math.pi / 2.0, 0.0, 0.0), "moving"),
        ("box", (0.03, 0.03, max(mid[2] - 0.02, 0.005)), (0.0, 0.0, max(mid[2] - 0.02, 0.005) / 2.0), (0.0, 0.0, 0.0), "moving"),
    )
    b.link(CAMERA_MOUNT, ("box", (0.035, baseline + 0.05, 0.035), (-0.01, 0.0, 0.0), (0.0, 0.0, 0.0), "camera"))
    pan_limits = (radians(ptu.pan_min_deg), radians(ptu.pan_max_deg), radians(ptu.max_speed_deg_s))
    tilt_limits = (radians(ptu.tilt_min_deg), radians(ptu.tilt_max_deg), radians(ptu.max_speed_deg_s))
    b.joint(joint_names[0], "revolute", BASE_LINK, PAN_LINK, (0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), limits=pan_limits)
    b.joint(joint_names[1], "revolute", PAN_LINK, TILT_LINK, tilt_axis, axis=(0.0, -1.0, 0.0), limits=tilt_limits)
    b.joint(f"{prefix}{CAMERA_MOUNT}_joint", "fixed", TILT_LINK, CAMERA_MOUNT, mid)
    for cam, centre, link, optical in zip(rig.cameras, centres, CAMERA_LINKS, OPTICAL_FRAMES):
        b.link(link, ("cylinder", (0.012, 0.02), (0.01, 0.0, 0.0), (0.0, math.pi / 2.0, 0.0), "lens"))
        b.link(optical)
        rpy = camera_link_rpy(cam.roll_deg, cam.pitch_deg, cam.yaw_deg)
        b.joint(f"{prefix}{link}_joint", "fixed", CAMERA_MOUNT, link, [c - m for c, m in zip(centre, mid)], rpy)
        b.joint(f"{prefix}{optical}_joint", "fixed", link, optical, (0.0, 0.0, 0.0), OPTICAL_RPY)
    return b.text()


def main(argv: Sequence[str] | None = None) -> int:
    """The command (see the module docstring)."""
    parser = argparse.ArgumentParser(prog="python -m saccade_description.urdf", description="Write the head's URDF from a rig file.")
    parser.add_argument("rig", nargs="?", default="bumblebee_ptu_d46", help="rig name (config/rigs) or YAML path [bumblebee_ptu_d46]")
    parser.add_argument("--prefix", default="", help="frame prefix, e.g. left_head/ (two heads in one graph) ['']")
    parser.add_argument(
        "--joint-names", nargs=2, default=list(DEFAULT_JOINT_NAMES), metavar=("PAN", "TILT"), help="the joints' names in joint_states [ptu_pan ptu_tilt]"
    )
    parser.add_argument("-o", "--output", type=Path, default=None, help="write here instead of standard output")
    args = parser.parse_args(argv)
    try:
        text = head_urdf(load_rig(args.rig), prefix=args.prefix, joint_names=args.joint_names)
    except (ValueError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if args.output is None:
        sys.stdout.write(text)
    else:
        args.output.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
