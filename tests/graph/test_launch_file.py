"""The launch files (for full ROS 2 installs; launch_ros is not on the package registry): what they start exists.

They cannot be launched here, so they are read as Python: each declares an ``ARGUMENTS`` table and
reads every argument of it (and no other) in its one ``OpaqueFunction``, which hands them to
``saccade_bringup.graph`` (the rows the process bring-up starts). The rows are then checked as the
launch would start them: every ``lib/<package>/<executable>`` installed (the robot description's
publisher may be absent: the launch then logs a line and goes on), every parameter file present,
every override a parameter the node declares.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

from saccade_bringup.graph import head_graph, simulated_graph

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ROOT / "src/saccade_bringup/launch"
INSTALL = ROOT / "install"


def _arguments(path: Path) -> tuple[list[str], set[str], set[str]]:
    """The declared argument names, the ones read with ``argument``/``flag``, and the graph functions called."""
    tree = ast.parse(path.read_text())
    table = next(n.value for n in tree.body if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "ARGUMENTS")
    assert isinstance(table, ast.Tuple)
    declared = [row.elts[0].value for row in table.elts if isinstance(row, ast.Tuple) and isinstance(row.elts[0], ast.Constant)]
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]
    read = {c.args[1].value for c in calls if c.func.id in ("argument", "flag") and isinstance(c.args[1], ast.Constant)}  # type: ignore[attr-defined]
    return declared, read, {c.func.id for c in calls}  # type: ignore[attr-defined]


@pytest.mark.parametrize(("name", "graph"), [("head.launch.py", "head_graph"), ("saccade_sim.launch.py", "simulated_graph")])
def test_each_launch_argument_is_declared_once_and_read_into_the_shared_graph(name: str, graph: str) -> None:
    declared, read, called = _arguments(LAUNCH / name)
    assert len(declared) == len(set(declared)), declared
    assert set(declared) == read, set(declared) ^ read
    assert {graph, "launch_nodes"} <= called and "namespace" in declared
    assert (INSTALL / "saccade_bringup/share/saccade_bringup/launch" / name).is_file(), "run tools/setup.sh"


def _check_rows(specs: list, allow_missing: set[str]) -> None:  # type: ignore[type-arg]
    for spec in specs:
        package, executable = spec.package_executable
        exe = INSTALL / package / "lib" / package / executable
        if spec.name in allow_missing and not exe.exists():
            continue
        assert exe.is_file(), exe
        if spec.params_file is not None:
            assert spec.params_file.is_file(), spec.params_file
        if spec.module is not None:
            declared = {row[0] for row in importlib.import_module(spec.module).PARAMETERS}
            assert set(spec.overrides) <= declared, (spec.name, set(spec.overrides) - declared)


def test_the_head_graph_rows_are_installed_nodes_with_declared_parameters(tmp_path: Path) -> None:
    specs = head_graph(tmp_path, namespace="head1", port="/dev/ttyUSB3", baud=19200)
    assert [s.name for s in specs] == ["ptu_driver", "stereo_camera", "learner", "controller", "state_publisher"]
    _check_rows(specs, {"state_publisher"})
    rows = {s.name: s for s in specs}
    assert all(s.namespace == "/head1" for s in specs)
    assert rows["ptu_driver"].overrides["port"] == "/dev/ttyUSB3" and rows["ptu_driver"].overrides["baud"] == 19200
    # the camera frames and the model's frames carry the namespace's prefix: two heads share one TF tree
    assert rows["stereo_camera"].overrides["left_frame_id"] == "head1/left_camera_optical_frame"
    assert rows["learner"].overrides["base_frame_id"] == rows["controller"].overrides["base_frame_id"] == "head1/base_link"
    assert rows["state_publisher"].overrides == {"rig": "bumblebee_ptu_d46", "frame_prefix": "head1/", "model_path": str(tmp_path / "forward.model")}
    assert rows["learner"].overrides["dataset"] == str(tmp_path / "explore.samples")


def test_an_external_camera_driver_is_remapped_into_the_learner_and_the_controller(tmp_path: Path) -> None:
    specs = head_graph(tmp_path, camera="external", left_image_topic="/cam/left/image_color", right_image_topic="cam_r/image", description=False)
    assert [s.name for s in specs] == ["ptu_driver", "learner", "controller"]
    for spec in specs[1:]:
        assert spec.remaps == {"stereo/left/image_raw": "/cam/left/image_color", "stereo/right/image_raw": "cam_r/image"}
    with pytest.raises(ValueError, match="needs left_image_topic and right_image_topic"):
        head_graph(tmp_path, camera="external", left_image_topic="/cam/left")
    with pytest.raises(ValueError, match="camera must be one of .* got 'usb'"):
        head_graph(tmp_path, camera="usb")
    with pytest.raises(ValueError, match="not a ROS namespace: 'head-1'"):
        head_graph(tmp_path, namespace="head-1")


def test_the_rig_gives_the_ptu_speed_and_settling_time_to_both_graphs(tmp_path: Path) -> None:
    """Nothing derived from the rig is written into a launch file: both launch files take it from the graph."""
    from saccade_sim.rig import load_rig

    for rig in ("bumblebee_ptu_d46", "bumblebee_ptu_d46_17"):
        ptu = load_rig(rig).ptu
        for specs in (simulated_graph(tmp_path, rig=rig), head_graph(tmp_path, rig=rig)):
            rows = {s.name: s for s in specs}
            assert rows["ptu_driver"].overrides["default_speed_deg_s"] == ptu.max_speed_deg_s
            assert rows["learner"].overrides["settle_time_s"] == rows["controller"].overrides["settle_time_s"] == ptu.settle_time_s
    _check_rows(simulated_graph(tmp_path, namespace="/robot/head2"), set())
    for name in ("head.launch.py", "saccade_sim.launch.py"):
        text = (LAUNCH / name).read_text()
        assert "settle_time_s" not in text and "default_speed_deg_s" not in text, name
