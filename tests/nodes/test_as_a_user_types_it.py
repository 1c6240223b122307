"""The nodes as a user with the upstream ROS 2 tools drives them: YAML-typed values, run-time checks, Ctrl-C.

``ros2 launch`` and ``ros2 param set`` parse values as YAML (``off`` arrives as ``False``); every
enumerated parameter refuses a bad value when it is set, naming the allowed values; SIGINT to the
whole process group, twice (terminal and launch), stops every node cleanly with exit status 0.
"""

from __future__ import annotations

import ast
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from node_helpers import call, set_parameters
from rosclient import client_node, spin_until
from rosproc import ros_env

from saccade_controller import controller_node
from saccade_interfaces.srv import Train
from saccade_learner import learner_node
from saccade_model.samples import SaccadeRecord, SampleSet, SampleSetMetadata, SampleSetWriter
from saccade_ptu_driver import ptu_driver_node
from saccade_ros.parameters import Choice
from saccade_sim import sim_node
from saccade_sim.ptu_emulator import EmulatorConfig, PtuEmulator
from saccade_stereo_camera import stereo_camera_node

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[2]
TABLES = {
    "controller": controller_node.PARAMETERS,
    "learner": learner_node.PARAMETERS,
    "ptu_driver": ptu_driver_node.PARAMETERS,
    "sim": sim_node.PARAMETERS,
    "stereo_camera": stereo_camera_node.PARAMETERS,
}


def _launch_arguments() -> dict[str, dict[str, str]]:
    """Each launch file's arguments with their defaults: its ``ARGUMENTS`` table (read as Python)."""
    out = {}
    for path in sorted((REPO / "src" / "saccade_bringup" / "launch").glob("*.launch.py")):
        tree = ast.parse(path.read_text())
        table = next(n.value for n in tree.body if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "ARGUMENTS")
        out[path.name] = {row[0]: row[1] for row in ast.literal_eval(table)}
    return out


def test_every_launch_default_and_documented_choice_survives_yaml_typing() -> None:
    """What ``ros2 launch`` and ``ros2 param set`` do to a value: ``yaml.safe_load`` (``off`` -> False). A launch argument
    named like a node parameter must be accepted as typed, and read as YAML."""
    arguments = _launch_arguments()
    assert arguments["head.launch.py"]["lifelong_mode"] == arguments["saccade_sim.launch.py"]["lifelong_mode"] == "off"
    checked = 0
    for defaults in arguments.values():
        for argument, default in defaults.items():
            for node, table in TABLES.items():
                row = next((r for r in table if r[0] == argument), None)
                if row is None:
                    continue
                checked += 1
                _, declared, spec = row
                if isinstance(spec, Choice):
                    assert spec.resolve(argument, default) == spec.resolve(argument, yaml.safe_load(default)), (node, argument)
                elif not isinstance(declared, str):
                    assert isinstance(yaml.safe_load(default), type(declared)), (node, argument, default)
    assert checked >= 6  # lifelong_mode, rig, scene, port, baud at least
    for node, table in TABLES.items():
        for name, default, spec in table:
            if isinstance(spec, Choice):
                for allowed in spec.allowed:  # each documented value, typed at a shell
                    assert spec.resolve(name, yaml.safe_load(allowed)) == allowed, (node, name, allowed)
                assert spec.resolve(name, default) == default


def _pinhole_saccades(n: int, per: int = 60, focal: float = 460.0) -> list[SaccadeRecord]:
    """Saccades of an ideal pinhole head rotating about its optical centre: enough to train a model on."""
    rng = np.random.default_rng(0)
    records = []
    for _ in range(n):
        s0 = rng.uniform(-30, 30, 2)
        s1 = s0 + rng.uniform(-15, 15, 2)
        p0 = rng.uniform([-250, -180], [250, 180], (per, 2))
        rays = np.column_stack([p0, np.full(per, focal)])
        turn = np.radians(s1 - s0)
        # small rotations: pan about the vertical (features move right for positive pan), tilt about the horizontal
        x = rays[:, 0] + focal * np.tan(turn[0])
        y = rays[:, 1] + focal * np.tan(turn[1])
        p1 = np.column_stack([x, y])
        records.append(SaccadeRecord(start=s0, end=s1, points=np.hstack([p0, p0 - [8.0, 0.0], p1, p1 - [8.0, 0.0]])))
    return records


def _start(args: list[str], domain_id: int) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, *args], env=ros_env(domain_id), start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _stop_like_a_terminal(proc: subprocess.Popen[str], timeout: float = 15.0) -> tuple[int, str]:
    """SIGINT to the whole process group twice, as a terminal's Ctrl-C and ros2 launch send it; the exit status and stderr."""
    os.killpg(proc.pid, signal.SIGINT)
    time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate()
        return -9, err
    return proc.returncode, err


def test_bad_enumerated_values_are_refused_when_set_and_good_ones_taken(tmp_path: Path, ros_domain_id: int) -> None:
    proc = _start(["-m", "saccade_controller.controller_node", "--ros-args", "-p", f"model_path:={tmp_path / 'none.model'}"], ros_domain_id)
    try:
        with client_node("param_test", ros_domain_id) as (node, executor):
            assert spin_until(executor, lambda: "controller" in node.get_node_names(), 20.0)
            for name, bad, words in (
                ("lifelong_mode", "banana", "lifelong_mode must be one of off, append, replace; got 'banana'"),
                ("lifelong_mode", True, "quote the value"),
                ("planner", "banana", "one of learned, geometric"),
            ):
                result = set_parameters(node, executor, "controller", **{name: bad})[0]
                assert not result.successful and words in result.reason, result.reason
            for name, good in (("lifelong_mode", "append"), ("lifelong_mode", False), ("planner", "geometric")):
                result = set_parameters(node, executor, "controller", **{name: good})[0]  # False: `off` typed at a shell
                assert result.successful, (name, good, result.reason)
    finally:
        code, err = _stop_like_a_terminal(proc)
    assert code == 0 and "Traceback" not in err, err


def test_train_refuses_numbers_without_meaning_and_says_when_it_caps(tmp_path: Path, ros_domain_id: int) -> None:
    dataset = tmp_path / "explore.samples"
    with SampleSetWriter(dataset, SampleSetMetadata()) as writer:
        for record in _pinhole_saccades(12):
            writer.append(record)
    proc = _start(
        ["-m", "saccade_learner.learner_node", "--ros-args", "-p", f"dataset:={dataset}", "-p", f"model_path:={tmp_path / 'forward.model'}"], ros_domain_id
    )
    try:
        with client_node("train_test", ros_domain_id) as (node, executor):
            for request, words in (
                (Train.Request(kernel_scale=-1.0), "kernel_scale must be a positive number"),
                (Train.Request(kernel_scale=float("nan")), "kernel_scale must be a positive number"),
                (Train.Request(neighbours=0), "neighbours must be at least 1"),
            ):
                answer = call(node, executor, Train, "learner/train", request, timeout=60.0)
                assert not answer.success and words in answer.message, answer.message
            # paths from the network stay inside the data directory (here: the dataset's), name regular files,
            # and no answer quotes a file's contents
            os.mkfifo(tmp_path / "pipe.samples")
            for path, words in (
                ("/etc/passwd", "lies outside the data directory"),
                ("/proc/self/environ", "outside the data"),
                ("../escape.samples", "outside the data directory"),
                ("pipe.samples", "not a regular file"),
                ("missing.samples", "no sample set 'missing.samples' in the data directory"),
            ):
                answer = call(node, executor, Train, "learner/train", Train.Request(dataset=path), timeout=20.0)
                assert not answer.success and words in answer.message, answer.message
                assert "root:x" not in answer.message and "ROS_DOMA" not in answer.message
            answer = call(node, executor, Train, "learner/train", Train.Request(prototypes=16000), timeout=120.0)
            assert answer.success, answer.message
            held_out = SampleSet.load(dataset).subset(slice(0, 11)).n_samples  # the last saccade is held out
            assert f"(asked for 16000: capped at half the {held_out} training motion vectors)" in answer.message, answer.message
            first = (tmp_path / "forward.model").read_bytes()
            # a bad retrain loses nothing: refused by the held-out check (the model file as it was), or, when the check
            # passes it, written with the one it replaces kept beside it
            again = call(node, executor, Train, "learner/train", Train.Request(prototypes=1), timeout=120.0)
            if again.success:
                assert "the previous model kept as" in again.message, again.message
                assert (tmp_path / "forward.model.previous").read_bytes() == first
            else:
                assert again.message.startswith("refused") and "left as it was" in again.message, again.message
                assert (tmp_path / "forward.model").read_bytes() == first
    finally:
        code, err = _stop_like_a_terminal(proc)
    assert code == 0 and "Traceback" not in err, err


@pytest.mark.parametrize("name", ["sim", "ptu_driver", "learner", "controller", "stereo_camera"])
def test_ctrl_c_twice_on_the_process_group_stops_cleanly(name: str, tmp_path: Path, ros_domain_id: int) -> None:
    link = tmp_path / "work" / "ptu"  # a directory that does not exist yet: the sim makes it
    args = {
        "sim": ["-m", "saccade_sim.sim_node", "--ros-args", "-p", f"pty_link:={link}"],
        "ptu_driver": ["-m", "saccade_ptu_driver.ptu_driver_node", "--ros-args", "-p", f"port:={link}"],
        "learner": ["-m", "saccade_learner.learner_node", "--ros-args", "-p", f"dataset:={tmp_path / 'x.samples'}"],
        "controller": ["-m", "saccade_controller.controller_node", "--ros-args", "-p", f"model_path:={tmp_path / 'x.model'}"],
        "stereo_camera": [
            "-m",
            "saccade_stereo_camera.stereo_camera_node",
            "--ros-args",
            "-p",
            "source:=image_folders",
            "-p",
            f"left:={tmp_path}",
            "-p",
            f"right:={tmp_path}",
        ],
    }[name]
    unit = None
    if name == "ptu_driver":
        link.parent.mkdir()
        unit = PtuEmulator(EmulatorConfig(baudrate=None), link_path=link)
        unit.start()
    proc = _start(args, ros_domain_id)
    try:
        with client_node("stop_test", ros_domain_id) as (node, executor):
            up = spin_until(executor, lambda: name in node.get_node_names(), 30.0)
        if name == "sim":
            deadline = time.monotonic() + 20.0
            while not link.is_symlink() and time.monotonic() < deadline:
                time.sleep(0.1)
            assert link.is_symlink(), "the sim made no pty link in a directory that did not exist"
        code, err = _stop_like_a_terminal(proc)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        if unit is not None:
            unit.stop()
    assert up, f"{name} did not come up: {err}"
    assert code == 0, f"{name} exited {code}: {err}"
    assert "Traceback" not in err and "KeyboardInterrupt" not in err and "was never" not in err, err
    if name == "sim":
        assert not link.exists()  # its own link removed when it stopped


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_stop_a_node_cleanly(sig: signal.Signals, tmp_path: Path, ros_domain_id: int) -> None:
    """What systemd, kill, ros2 launch (SIGTERM) and a closed terminal (SIGHUP) send: a clean stop, exit status 0."""
    proc = _start(["-m", "saccade_learner.learner_node", "--ros-args", "-p", f"dataset:={tmp_path / 'x.samples'}"], ros_domain_id)
    try:
        with client_node("signal_test", ros_domain_id) as (node, executor):
            up = spin_until(executor, lambda: "learner" in node.get_node_names(), 30.0)
        os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=15.0)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert up and proc.returncode == 0 and "Traceback" not in err, (proc.returncode, err)
