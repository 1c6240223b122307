"""The robot model: the generated URDF loads in the ROS URDF parser (urdf_parser_py), its kinematics are the rig's,
the xacro macro writes the same model, and the state publisher's own reading of a URDF agrees with the parser's."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xacro
from scipy.spatial.transform import Rotation
from urdf_parser_py.urdf import URDF

from saccade_description.frames import CAMERA_LINKS, OPTICAL_FRAMES
from saccade_description.robot_tree import RobotTree, UrdfError
from saccade_description.urdf import head_urdf
from saccade_sim.rig import load_rig

ROOT = Path(__file__).resolve().parents[2]
WIDE = str(ROOT / "tests" / "data" / "rigs" / "wide_baseline_752.yaml")  # rotated cameras, tilt axis ahead of the pan axis
XACRO = ROOT / "src" / "saccade_description" / "urdf" / "saccade_head.urdf.xacro"
STATES = [(0.0, 0.0), (35.0, -20.0), (-80.0, 28.0), (12.5, -45.0)]  # degrees


def _parser_pose(robot: URDF, link: str, positions: dict[str, float]) -> np.ndarray:
    """``(4, 4)`` pose of ``link`` in the root, from urdf_parser_py's joints (its own reading, not ours)."""
    by_child = {j.child: j for j in robot.joints}
    pose = np.eye(4)
    while link in by_child:
        joint = by_child[link]
        step = np.eye(4)
        step[:3, :3] = Rotation.from_euler("xyz", joint.origin.rpy).as_matrix()
        step[:3, 3] = joint.origin.xyz
        if joint.type == "revolute":
            motion = np.eye(4)
            motion[:3, :3] = Rotation.from_rotvec(np.asarray(joint.axis) * positions.get(joint.name, 0.0)).as_matrix()
            step = step @ motion
        pose = step @ pose
        link = joint.parent
    return pose


@pytest.mark.parametrize("rig_name", ["bumblebee_ptu_d46", WIDE])
def test_the_generated_model_loads_in_the_urdf_parser_with_the_rigs_kinematics(rig_name: str) -> None:
    rig = load_rig(rig_name)
    robot = URDF.from_xml_string(head_urdf(rig, prefix="left_head/", joint_names=("head_pan", "head_tilt")))
    assert robot.get_root() == "left_head/base_link"
    links = {link.name for link in robot.links}
    assert {f"left_head/{n}" for n in (*CAMERA_LINKS, *OPTICAL_FRAMES, "pan_link", "tilt_link", "camera_mount")} <= links
    joints = {j.name: j for j in robot.joints}
    pan, tilt = joints["head_pan"], joints["head_tilt"]
    assert (pan.type, tilt.type) == ("revolute", "revolute")
    assert (pan.limit.lower, pan.limit.upper) == pytest.approx(np.radians([rig.ptu.pan_min_deg, rig.ptu.pan_max_deg]))
    assert (tilt.limit.lower, tilt.limit.upper) == pytest.approx(np.radians([rig.ptu.tilt_min_deg, rig.ptu.tilt_max_deg]))
    assert pan.limit.velocity == pytest.approx(math.radians(rig.ptu.max_speed_deg_s))
    assert all(j.type == "fixed" for name, j in joints.items() if name not in ("head_pan", "head_tilt"))
    for pan_deg, tilt_deg in STATES:
        positions = {"head_pan": math.radians(pan_deg), "head_tilt": math.radians(tilt_deg)}
        for camera, frame in enumerate(OPTICAL_FRAMES):
            got = _parser_pose(robot, f"left_head/{frame}", positions)
            want = rig.camera_pose(camera, pan_deg, tilt_deg)  # the simulator's kinematics: the optical frame in the base
            assert np.allclose(got[:3, :3], want.rotation, atol=1e-7) and np.allclose(got[:3, 3], want.translation, atol=1e-9)


def test_positive_joint_positions_turn_the_cameras_left_and_up() -> None:
    """REP 103 as joint_states report it: positive pan turns the optical axis left (+y), positive tilt up (+z)."""
    tree = RobotTree.from_urdf(head_urdf(load_rig("bumblebee_ptu_d46")))
    axis = lambda pan, tilt: tree.pose(OPTICAL_FRAMES[0], {"ptu_pan": pan, "ptu_tilt": tilt})[:3, 2]
    assert axis(0.0, 0.0) == pytest.approx([1.0, 0.0, 0.0], abs=1e-6)
    assert axis(0.3, 0.0)[1] > 0.25 and axis(0.0, 0.3)[2] > 0.25


@pytest.mark.parametrize("rig_name", ["bumblebee_ptu_d46", WIDE])
def test_the_xacro_macro_writes_the_same_model(rig_name: str, tmp_path: Path) -> None:
    rig = load_rig(rig_name)
    rig_file = ROOT / "config" / "rigs" / f"{rig_name}.yaml" if not rig_name.endswith(".yaml") else Path(rig_name)
    top = tmp_path / "head.urdf.xacro"
    top.write_text(
        f'<robot name="{rig.name}" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:include filename="{XACRO}"/>'
        f'<xacro:saccade_head rig_file="{rig_file}" prefix="h/"/></robot>'
    )
    from_xacro = URDF.from_xml_string(xacro.process_file(str(top)).toxml())
    ours = URDF.from_xml_string(head_urdf(rig, prefix="h/"))
    assert sorted(link.name for link in from_xacro.links) == sorted(link.name for link in ours.links)
    theirs = {j.name: j for j in from_xacro.joints}
    assert sorted(theirs) == sorted(j.name for j in ours.joints)
    for joint in ours.joints:
        other = theirs[joint.name]
        assert (other.type, other.parent, other.child) == (joint.type, joint.parent, joint.child)
        assert np.allclose(other.origin.xyz, joint.origin.xyz, atol=1e-8) and np.allclose(other.origin.rpy, joint.origin.rpy, atol=1e-8)
        if joint.type == "revolute":
            assert np.allclose(other.axis, joint.axis)
            assert (other.limit.lower, other.limit.upper, other.limit.velocity) == pytest.approx(
                (joint.limit.lower, joint.limit.upper, joint.limit.velocity), abs=1e-8
            )
    visuals = lambda robot: {link.name: [(type(v.geometry).__name__, np.round(v.origin.xyz, 8).tolist()) for v in link.visuals] for link in robot.links}
    assert visuals(from_xacro) == visuals(ours)


def test_our_reading_of_a_urdf_agrees_with_the_parsers() -> None:
    text = head_urdf(load_rig(WIDE))
    tree, robot = RobotTree.from_urdf(text), URDF.from_xml_string(text)
    assert tree.root == robot.get_root() and [j.name for j in tree.moving_joints] == ["ptu_pan", "ptu_tilt"]
    positions = {"ptu_pan": 0.7, "ptu_tilt": -0.3}
    for link in tree.links:
        assert np.allclose(tree.pose(link, positions), _parser_pose(robot, link, positions), atol=1e-12), link
    # the transforms published on /tf_static and /tf compose to the same poses
    fixed, moving = tree.fixed_transforms(), tree.moving_transforms(positions)
    assert len(fixed) + len(moving) == len(robot.joints) and {t.child for t in moving} == {"pan_link", "tilt_link"}
    assert all(abs(np.linalg.norm(t.quaternion) - 1.0) < 1e-12 and t.quaternion[3] >= 0 for t in fixed + moving)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='floating'><parent link='a'/><child link='b'/></joint></robot>",
            "'floating' is not supported",
        ),
        ("<robot name='r'><link name='a'/><joint name='j' type='fixed'><parent link='a'/><child link='c'/></joint></robot>", "link 'c'"),
        ("<robot name='r'><link name='a'/><link name='b'/></robot>", "exactly one root link"),
        (
            "<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='revolute'><parent link='a'/><child link='b'/>"
            "<axis xyz='0 0 nan'/></joint></robot>",
            "xyz='0 0 nan'",
        ),
        ("<robt/>", "root element must be <robot>"),
        ("<robot", "not valid XML"),
    ],
)
def test_a_urdf_we_cannot_use_is_refused_by_name(text: str, message: str) -> None:
    with pytest.raises(UrdfError, match=message):
        RobotTree.from_urdf(text)


def test_the_command_writes_a_model_and_refuses_a_bad_prefix(tmp_path: Path) -> None:
    out = tmp_path / "head.urdf"
    done = subprocess.run(
        [sys.executable, "-m", "saccade_description.urdf", WIDE, "--prefix", "right_head/", "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert URDF.from_xml_string(out.read_text()).get_root() == "right_head/base_link"
    bad = subprocess.run([sys.executable, "-m", "saccade_description.urdf", "--prefix", "/abs"], capture_output=True, text=True, timeout=60, check=False)
    assert bad.returncode == 2 and "'/abs'" in bad.stderr
