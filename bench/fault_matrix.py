#!/usr/bin/env python3
"""Every fault of the robustness issue, injected into a live simulated graph: one line per case and a verdict.

    . tools/env.sh && python bench/fault_matrix.py [--only NAME ...] [--json PATH]

The graph (sim, ptu_driver, learner, controller as separate processes over DDS on a private domain)
explores 20 saccades and trains; then each case injects its fault as a broken wire, a broken camera
or a hostile peer on the domain would, and checks what a user needs: the request answered, the
node still up, nothing lost, no file reached outside the data directory, no wild PTU command. The
driver's line-noise cases run a second ptu_driver node on an emulated PTU-D46 (pty) that the
script garbles. Prints ``case | outcome | verdict`` per case and ``N passed, M failed``; exit status
1 when any case failed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image, JointState

from saccade_bringup.graph import Graph, NodeSpec, simulated_graph
from saccade_interfaces.action import Explore
from saccade_interfaces.srv import CenterFeature, Train
from saccade_model.samples import SampleSet
from saccade_ros.requests_ros import Requests
from saccade_sim.ptu_emulator import EmulatorConfig, PtuEmulator
from saccade_sim.rig import load_rig

LIMIT_DEG = 160.0  # no unit of config/rigs reaches beyond this: a published position past it is a wild state
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


@dataclass
class Live:
    """The running graph and the script's client node (its requests through :class:`~saccade_ros.requests_ros.Requests`:
    one lost to a restarting server is sent again, as every client of ours does)."""

    graph: Graph
    node: Node
    work: Path
    explore: ActionClient
    train: Any
    centre: Any
    states: list[JointState] = field(default_factory=list)
    resent: list[str] = field(default_factory=list)  # what the requests said when they sent a request again

    def __post_init__(self) -> None:
        self.requests = Requests(self.node, log=self.resent.append)

    def spin(self, seconds: float) -> None:
        self.requests.spin(seconds)

    def wait(self, future: Any, timeout: float, what: str) -> Any:
        """One request's answer, as it is (not sent again)."""
        return self.requests.wait(future, timeout, what)

    def ready(self, timeout: float = 60.0) -> bool:
        try:
            self.requests.wait_for(
                lambda: self.explore.server_is_ready() and self.train.service_is_ready() and self.centre.service_is_ready(), timeout, "the servers"
            )
        except TimeoutError:
            return False
        return True

    def run_explore(self, saccades: int, dataset: str = "", timeout: float = 90.0) -> Explore.Result:
        handle = self.requests.send_goal(self.explore, Explore.Goal(saccades=saccades, dataset=dataset), timeout=10.0)
        if not handle.accepted:
            raise RuntimeError("explore goal rejected")
        return self.requests.result(handle, timeout=timeout).result

    def call(self, client: Any, request: Any, timeout: float = 120.0) -> Any:
        return self.requests.call(client, request, timeout=timeout)

    def alive(self, *names: str) -> bool:
        failed = self.graph.failed()
        return not any(n in failed for n in names)


Case = Callable[[Live], tuple[str, bool]]
CASES: dict[str, Case] = {}


def case(name: str) -> Callable[[Case], Case]:
    def register(fn: Case) -> Case:
        CASES[name] = fn
        return fn

    return register


def _widest(states: list[JointState]) -> float:
    return max((abs(math.degrees(v)) for s in states for v in s.position), default=0.0)


@case("ptu/cmd flood (NaN, inf, 1e9 rad, wrong lengths)")
def _cmd_flood(live: Live) -> tuple[str, bool]:
    pub = live.node.create_publisher(JointState, "ptu/cmd", 10)
    live.states.clear()
    bad = [[math.nan, 0.0], [math.inf, -math.inf], [1e9, -1e9], [0.1], [0.1, 0.2, 0.3], []]
    for k in range(600):
        pub.publish(JointState(name=["ptu_pan", "ptu_tilt"][: len(bad[k % 6])] if k % 2 else [], position=bad[k % 6]))
        if k % 50 == 0:
            rclpy.spin_once(live.node, timeout_sec=0.0)
    live.spin(1.0)
    result = live.run_explore(2)
    widest = _widest(live.states)
    ok = result.success and widest <= LIMIT_DEG and live.alive("ptu_driver", "learner")
    return f"explore after the flood: {result.message[:70]!r}; widest state {widest:.1f} deg", ok


@case("one ptu/cmd at 0.0001 rad/s, then explore")
def _slow_command(live: Live) -> tuple[str, bool]:
    pub = live.node.create_publisher(JointState, "ptu/cmd", 1)
    live.spin(0.5)
    pub.publish(JointState(name=["ptu_pan", "ptu_tilt"], position=[0.5, 0.2], velocity=[1e-4, 1e-4]))
    live.spin(0.5)
    t0 = time.monotonic()
    result = live.run_explore(2, timeout=60.0)
    took = time.monotonic() - t0
    return f"2 saccades in {took:.1f} s: {result.message[:60]!r}", result.success and took < 20.0


def _garbage_images(live: Live, seconds: float) -> int:
    """Publish broken stereo pairs (0x0, undecodable bytes, mismatched sizes, uniform) for ``seconds``."""
    pubs = [live.node.create_publisher(Image, f"stereo/{side}/image_raw", RELIABLE) for side in ("left", "right")]
    live.spin(0.5)
    kinds = [
        ((0, 0, b""), (0, 0, b"")),
        ((480, 640, b"\x01\x02"), (480, 640, b"\x01\x02")),
        ((480, 640, bytes(640 * 480)), (240, 320, bytes(320 * 240))),
        ((2, 2, bytes(4)), (2, 2, bytes(4))),
        ((480, 640, bytes([128]) * (640 * 480)), (480, 640, bytes([128]) * (640 * 480))),
    ]
    sent, deadline = 0, time.monotonic() + seconds
    while time.monotonic() < deadline:
        stamp = live.node.get_clock().now().to_msg()
        for pub, (h, w, data) in zip(pubs, kinds[sent % len(kinds)], strict=True):
            msg = Image(height=h, width=w, encoding="mono8", step=w, data=data)
            msg.header.stamp = stamp
            pub.publish(msg)
        sent += 1
        rclpy.spin_once(live.node, timeout_sec=0.01)
    return sent


@case("broken stereo pairs during center_feature")
def _garbage_centre(live: Live) -> tuple[str, bool]:
    future = live.centre.call_async(CenterFeature.Request(random_feature=True))
    sent = _garbage_images(live, 4.0)
    res = live.wait(future, 120.0, "controller/center_feature")
    after = live.call(live.centre, CenterFeature.Request(random_feature=True))
    ok = bool(res.message) and live.alive("controller") and bool(after.message)
    return f"{sent} broken pairs; answered {res.message[:60]!r}; next request {after.message[:40]!r}", ok


@case("broken stereo pairs during explore")
def _garbage_explore(live: Live) -> tuple[str, bool]:
    before = SampleSet.load(live.work / "explore.samples").n_saccades
    handle = live.wait(live.explore.send_goal_async(Explore.Goal(saccades=3)), 30.0, "learner/explore")
    future = handle.get_result_async()
    sent = _garbage_images(live, 3.0)
    result = live.wait(future, 90.0, "learner/explore result").result
    samples = SampleSet.load(live.work / "explore.samples")
    new = samples.n_saccades - before
    empty = sum(1 for r in samples.records[before:] if r.n_samples == 0)
    ok = live.alive("learner") and bool(result.message) and (not result.success or empty == 0)
    return f"{sent} broken pairs; {new} saccades stored ({empty} empty); {result.message[:60]!r}", ok


def _ghost_seconds(live: Live, client: Any, name: str, limit: float = 30.0) -> float:
    """Kill ``name`` (SIGKILL: no goodbye) and return how long ``client`` still sees its server as ready."""
    live.graph.kill(name)
    t0 = time.monotonic()
    ready = client.server_is_ready if isinstance(client, ActionClient) else client.service_is_ready
    while ready() and time.monotonic() - t0 < limit:
        rclpy.spin_once(live.node, timeout_sec=0.05)
    return time.monotonic() - t0


@case("foreign model file (npz with a gain of shape (3,)), also at the controller's start")
def _foreign_model(live: Live) -> tuple[str, bool]:
    model = live.work / "forward.model"
    backup = live.work / "forward.model.bak"
    log = live.work / "logs" / "controller.log"
    shutil.copyfile(model, backup)
    live.call(live.centre, CenterFeature.Request(random_feature=True))  # the good model is loaded
    try:
        with open(model, "wb") as f:
            np.savez(f, gain=np.zeros(3))
        served = live.call(live.centre, CenterFeature.Request(random_feature=True))  # the loaded model goes on serving
        _ghost_seconds(live, live.centre, "controller")  # ... and a controller starting with only the foreign file
        live.graph.respawn("controller")
        if not live.ready(60.0):
            return "the controller did not come back with the foreign model file", False
        fresh = live.call(live.centre, CenterFeature.Request(random_feature=True))
    finally:
        shutil.copyfile(backup, model)
        os.utime(model, (time.time() + 1, time.time() + 1))
    logged = log.is_file() and "cannot load the model" in log.read_text(errors="replace")
    after = live.call(live.centre, CenterFeature.Request(random_feature=True))
    refused = fresh.status == CenterFeature.Response.STATUS_REFUSED
    ok = bool(served.message) and refused and logged and live.alive("controller") and after.status != CenterFeature.Response.STATUS_REFUSED
    return (f"while loaded: {served.message[:30]!r}; at start: {fresh.message[:50]!r}; logged {logged}; restored: {after.message[:30]!r}"), ok


@case("request paths outside the data directory, new directories, the model file, /etc/passwd, /dev/zero, a FIFO")
def _paths(live: Live) -> tuple[str, bool]:
    outside = Path(tempfile.mkdtemp()) / "new" / "x.samples"
    fifo = live.work / "pipe.samples"
    os.mkfifo(fifo)
    answers = []
    explore = live.run_explore(1, dataset=str(outside), timeout=30.0)
    answers.append(("explore outside", not explore.success and not outside.exists(), explore.message))
    for name, dataset in (("explore new dirs", "new/deeper/x.samples"), ("explore onto the model", "forward.model")):
        refused = live.run_explore(1, dataset=dataset, timeout=30.0)
        answers.append((name, not refused.success and refused.message.startswith("refused") and not (live.work / "new").exists(), refused.message))
    for name, path in (("passwd", "/etc/passwd"), ("zero", "/dev/zero"), ("fifo", str(fifo))):
        t0 = time.monotonic()
        res = live.call(live.train, Train.Request(prototypes=100, dataset=path), timeout=30.0)
        ok = not res.success and "root:" not in res.message and time.monotonic() - t0 < 10.0
        answers.append((name, ok, res.message))
    fifo.unlink()
    ok = all(a[1] for a in answers) and live.alive("learner")
    return "; ".join(f"{n}: {'refused' if good else 'NOT refused'}" for n, good, _ in answers), ok


@case("train prototypes=1 from the domain keeps the previous model")
def _retrain(live: Live) -> tuple[str, bool]:
    model = live.work / "forward.model"
    good = model.read_bytes()
    res = live.call(live.train, Train.Request(prototypes=1))
    previous = model.with_name(model.name + ".previous")
    kept = (not res.success and model.read_bytes() == good) or (previous.is_file() and previous.read_bytes() == good)
    if previous.is_file():  # put the good model back for the cases that follow
        shutil.copyfile(previous, model)
        os.utime(model, (time.time() + 2, time.time() + 2))
    return f"{'trained' if res.success else 'refused'}; previous model kept: {kept}", kept


def _killed_server(live: Live, name: str, client: Any, ask: Callable[[], tuple[bool, str]]) -> tuple[str, bool]:
    """SIGKILL ``name``, time how long ``client`` sees the dead server, restart it and ``ask`` it once: (ok, message)."""
    ghost = _ghost_seconds(live, client, name)
    live.graph.respawn(name)
    if not live.ready(60.0):
        return f"dead server seen for {ghost:.1f} s; the {name} did not come back within 60 s", False
    t0 = time.monotonic()
    ok, message = ask()
    return (
        f"dead server seen ready for {ghost:.1f} s; the first request after the restart answered in "
        f"{time.monotonic() - t0:.1f} s: {message[:40] if ok else message[-150:]!r}"
    ), ok and ghost < 8.0


@case("learner SIGKILLed: the dead server is seen gone, and the restarted one answers the first goal")
def _learner_restart(live: Live) -> tuple[str, bool]:
    def ask() -> tuple[bool, str]:
        result = live.run_explore(1, timeout=60.0)
        return bool(result.success), str(result.message)

    return _killed_server(live, "learner", live.explore, ask)


@case("controller SIGKILLed: the dead server is seen gone, and the restarted one answers the first request")
def _controller_restart(live: Live) -> tuple[str, bool]:
    def ask() -> tuple[bool, str]:
        res = live.call(live.centre, CenterFeature.Request(random_feature=True), timeout=60.0)
        return bool(res.message), str(res.message)

    return _killed_server(live, "controller", live.centre, ask)


def _respawned_under_old_client(live: Live, name: str) -> float:
    """SIGKILL ``name`` and start it again at once (a supervisor's respawn, the client never sees it gone); wait for the
    new one's "ready" line; the seconds from the kill to it."""
    log = live.work / "logs" / f"{name}.log"
    before = log.read_text(errors="replace").count("ready:")
    t0 = time.monotonic()
    live.graph.restart(name)
    while log.read_text(errors="replace").count("ready:") == before:
        if time.monotonic() - t0 > 60.0:
            raise TimeoutError(f"the restarted {name} did not log ready within 60 s")
        live.spin(0.1)
    return time.monotonic() - t0


def _old_client(live: Live, name: str, raw: Callable[[], tuple[bool, str]], remedy: Callable[[], tuple[bool, str]]) -> tuple[str, bool]:
    """Respawned at once under a client that never saw it gone: one plain request (no retry) sent right after the new
    server's "ready" line must be answered (the server's part); one sent at once after a second respawn, to the dead
    server, must be answered through the requests' retry (the client's part)."""
    ready_s = _respawned_under_old_client(live, name)
    raw_ok, raw_message = raw()
    live.resent.clear()
    live.graph.restart(name)
    t0 = time.monotonic()
    remedy_ok, remedy_message = remedy()
    took = time.monotonic() - t0
    why = "; ".join(line.split(": ", 1)[-1][:45] for line in live.resent)
    return (
        f"ready {ready_s:.1f} s after the kill; a plain request then: {'answered' if raw_ok else 'LOST'} "
        f"({raw_message[:40]!r}); one sent at once: {'answered' if remedy_ok else 'LOST'} in {took:.1f} s after "
        f"{len(live.resent)} resend(s) ({why})"
    ), raw_ok and remedy_ok


@case("learner SIGKILLed and respawned at once under an old client: the first goal after 'ready' and one sent at once")
def _learner_old_client(live: Live) -> tuple[str, bool]:
    def raw() -> tuple[bool, str]:  # answered: a result came (it may say the exploration failed)
        try:
            handle = live.wait(live.explore.send_goal_async(Explore.Goal(saccades=1)), 30.0, "learner/explore goal")
            result = live.wait(handle.get_result_async(), 60.0, "learner/explore result").result
        except TimeoutError as error:
            return False, str(error)
        return bool(result.message), str(result.message)

    def remedy() -> tuple[bool, str]:
        result = live.run_explore(1, timeout=60.0)
        return bool(result.message), str(result.message)

    return _old_client(live, "learner", raw, remedy)


@case("controller SIGKILLed and respawned at once under an old client: the first request after 'ready' and one sent at once")
def _controller_old_client(live: Live) -> tuple[str, bool]:
    def raw() -> tuple[bool, str]:
        try:
            res = live.wait(live.centre.call_async(CenterFeature.Request(random_feature=True)), 60.0, "controller/center_feature")
        except TimeoutError as error:
            return False, str(error)
        return bool(res.message), str(res.message)

    def remedy() -> tuple[bool, str]:
        res = live.call(live.centre, CenterFeature.Request(random_feature=True), timeout=60.0)
        return bool(res.message), str(res.message)

    return _old_client(live, "controller", raw, remedy)


@case("a flipped byte in the last record's length field, then explore (the learner resumes)")
def _last_record(live: Live) -> tuple[str, bool]:
    path = live.work / "explore.samples"
    before = SampleSet.load(path)
    data = bytearray(path.read_bytes())
    last = data.rindex(b"SREC")
    data[last + 5] ^= 0x20
    path.write_bytes(bytes(data))
    result = live.run_explore(1, timeout=60.0)
    after = SampleSet.load(path, strict=True)  # mended on resume: it reads clean
    kept = after.n_saccades == before.n_saccades + 1 and after.records[before.n_saccades - 1].n_samples == before.records[-1].n_samples
    said = "length field is damaged" in result.message and "rewritten" in result.message
    return (f"{before.n_saccades} -> {after.n_saccades} saccades; the answer says so: {said}; {result.message[:50]!r}"), result.success and kept and said


def _blank_images(live: Live, seconds: float) -> int:
    """Publish textureless stereo pairs (uniform grey mono8, all-zero yuv422) for ``seconds``; how many."""
    pubs = [live.node.create_publisher(Image, f"stereo/{side}/image_raw", RELIABLE) for side in ("left", "right")]
    live.spin(0.5)
    kinds = [("mono8", 1, 128), ("yuv422", 2, 0)]
    sent, deadline = 0, time.monotonic() + seconds
    while time.monotonic() < deadline:
        encoding, depth, value = kinds[sent % 2]
        stamp = live.node.get_clock().now().to_msg()
        for pub in pubs:
            msg = Image(height=480, width=640, encoding=encoding, step=640 * depth, data=bytes([value]) * (640 * 480 * depth))
            msg.header.stamp = stamp
            pub.publish(msg)
        sent += 1
        live.spin(0.02)
    return sent


@case("textureless frames (uniform grey, all-zero yuv422) during an explore")
def _textureless(live: Live) -> tuple[str, bool]:
    before = SampleSet.load(live.work / "explore.samples").n_saccades
    handle = live.requests.send_goal(live.explore, Explore.Goal(saccades=6), timeout=10.0)
    future = handle.get_result_async()
    sent = _blank_images(live, 8.0)
    result = live.wait(future, 120.0, "learner/explore result").result
    samples = SampleSet.load(live.work / "explore.samples")
    new = samples.records[before:]
    empty_stored = sum(1 for r in new if r.n_samples == 0)
    ok = (
        live.alive("learner")
        and result.saccades_empty >= 1
        and empty_stored == 0
        and len(new) == result.saccades_done
        and "no motion vectors" in result.message
    )
    return (
        f"{sent} blank pairs; {result.saccades_done} saccades recorded, {result.saccades_empty} without motion vectors "
        f"(reported, {empty_stored} stored); {result.message[:60]!r}"
    ), ok


@case("a bag with a damaged chunk in the middle: play and bag_learning read past it")
def _damaged_bag(live: Live) -> tuple[str, bool]:
    bag = live.work / "damaged.mcap"
    data = bytearray((Path(__file__).resolve().parents[1] / "bags" / "sim_explore_small.mcap").read_bytes())
    data[len(data) // 2 : len(data) // 2 + 64] = bytes(64)
    bag.write_bytes(bytes(data))
    outcomes, ok = [], True
    for extra in ([], ["--recover"]):
        played = _exit(["-m", "saccade_bag.play_node", str(bag), "--rate", "20", "--topics", "/joint_states", *extra])
        learned = _exit(["-m", "saccade_learner.bag_learning", str(bag), "-o", str(live.work / f"bag{len(extra)}.samples"), *extra])
        count = SampleSet.load(live.work / f"bag{len(extra)}.samples").n_saccades if learned.returncode == 0 else 0
        ok = ok and played.returncode == 0 and "passed over 1 damaged" in played.stdout and learned.returncode == 0 and count > 0
        ok = ok and "passed over 1 damaged" in learned.stdout
        outcomes.append(f"play{' --recover' * bool(extra)}: exit {played.returncode}; bag_learning: exit {learned.returncode}, {count} saccades")
    return "; ".join(outcomes), ok


@case("SIGTERM to bringup: every node it started stops")
def _bringup_sigterm(live: Live) -> tuple[str, bool]:
    work = live.work / "bringup"
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 50))
    proc = subprocess.Popen(
        [sys.executable, "-m", "saccade_bringup.bringup", "--workdir", str(work)],
        env=env,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )

    def nodes() -> list[int]:
        found = []
        for entry in Path("/proc").iterdir():
            try:
                if entry.name.isdigit() and int(entry.name) != proc.pid and str(work) in (entry / "cmdline").read_text(errors="replace"):
                    found.append(int(entry.name))
            except OSError:
                continue
        return found

    try:
        deadline = time.monotonic() + 60.0
        while not all(
            (work / "logs" / f"{n}.log").is_file() and "ready" in (work / "logs" / f"{n}.log").read_text(errors="replace") for n in ("learner", "controller")
        ):
            if time.monotonic() > deadline:
                return f"bringup's nodes did not come up; {nodes()}", False
            time.sleep(0.2)
        started = len(nodes())
        t0 = time.monotonic()
        os.kill(proc.pid, signal.SIGTERM)  # bringup alone, as kill, systemd or timeout do
        code = proc.wait(timeout=30)
        while nodes() and time.monotonic() - t0 < 20.0:
            time.sleep(0.1)
        left = nodes()
        return f"{started} nodes; bringup exit {code}; {len(left)} left {time.monotonic() - t0:.1f} s after the SIGTERM", started == len(
            simulated_graph(work)
        ) and code == 0 and not left
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        for pid in nodes():
            os.kill(pid, signal.SIGKILL)


@case("ptu_driver SIGKILLed and restarted: the next moves happen")
def _driver_restart(live: Live) -> tuple[str, bool]:
    live.graph.restart("ptu_driver")
    t0 = time.monotonic()
    result = live.run_explore(2, timeout=90.0)
    return f"2 saccades {time.monotonic() - t0:.1f} s after the restart: {result.message[:50]!r}", result.success


@case("sim SIGKILLed and restarted (pty and cameras gone): exploration resumes")
def _sim_restart(live: Live) -> tuple[str, bool]:
    live.graph.restart("sim")
    live.spin(3.0)
    t0 = time.monotonic()
    result = live.run_explore(2, timeout=120.0)
    if not result.success:  # the first goal may meet the driver still reconnecting: a user tries again
        result = live.run_explore(2, timeout=120.0)
    return f"2 saccades {time.monotonic() - t0:.1f} s after the restart: {result.message[:50]!r}", result.success


def _exit(args: list[str], timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, timeout=timeout, env=dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 50))
    )


@case("sim pty_link naming a regular file")
def _pty_link(live: Live) -> tuple[str, bool]:
    victim = live.work / "precious.txt"
    victim.write_text("keep me\n")
    done = _exit(["-m", "saccade_sim.sim_node", "--ros-args", "-p", f"pty_link:={victim}"])
    ok = done.returncode == 2 and victim.read_text() == "keep me\n" and not victim.is_symlink()
    return f"exit {done.returncode}: {done.stderr.strip().splitlines()[-1][:70] if done.stderr.strip() else ''!r}", ok


@case("malformed params YAML and an unknown parameter")
def _bad_params(live: Live) -> tuple[str, bool]:
    bad = live.work / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    planner: [unclosed\n")
    first = _exit(["-m", "saccade_controller.controller_node", "--ros-args", "--params-file", str(bad)])
    unknown = _exit(["-m", "saccade_controller.controller_node", "--ros-args", "-p", "plannr:=learned"])
    ok = first.returncode == 2 and unknown.returncode == 2 and "plannr" in unknown.stderr + unknown.stdout
    return f"malformed: exit {first.returncode}; unknown name: exit {unknown.returncode}", ok


@case("sample set with a flipped byte in the middle: salvage")
def _salvage(live: Live) -> tuple[str, bool]:
    source = live.work / "explore.samples"
    damaged, out = live.work / "damaged.samples", live.work / "salvaged.samples"
    data = bytearray(source.read_bytes())
    data[len(data) // 2] ^= 0xFF
    damaged.write_bytes(bytes(data))
    total = SampleSet.load(source).n_saccades
    done = _exit(["-m", "saccade_model.salvage", str(damaged), str(out)])
    kept = SampleSet.load(out).n_saccades if out.exists() else 0
    return f"exit {done.returncode}; kept {kept} of {total} saccades", done.returncode == 3 and kept >= total - 1


@case("PTU line noise: '! Illegal command' and '* 99999999' replies")
def _line_noise(live: Live) -> tuple[str, bool]:
    link = live.work / "noisy_ptu"
    emulator = PtuEmulator(EmulatorConfig.from_rig(load_rig("bumblebee_ptu_d46"), baudrate=9600), link_path=link)
    emulator.start()
    env = dict(live.graph.env, ROS_DOMAIN_ID=str(200 + os.getpid() % 30))
    spec = NodeSpec("noisy_driver", "saccade_ptu_driver.ptu_driver_node", None, {"port": str(link), "publish_rate_hz": 20.0})
    proc = subprocess.Popen(spec.command(), env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("noise_probe", context=context)
    states: list[JointState] = []
    node.create_subscription(JointState, "joint_states", states.append, 50)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin(seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)

    try:
        spin(8.0)
        if not states:
            return "the driver never published joint_states", False
        for _ in range(10):
            emulator.inject(b"! Illegal command\r\n")
            spin(0.1)
            emulator.inject(b"* 99999999\r\n")
            spin(0.1)
        states.clear()
        spin(3.0)
        rate = len(states) / 3.0
        widest = _widest(states)
        return f"joint_states at {rate:.1f}/s after the noise; widest {widest:.1f} deg", rate >= 5.0 and widest <= LIMIT_DEG
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=10)
        emulator.stop()


@case("Ctrl-C in the middle of an exploration: every node stops within 2 s")
def _sigint(live: Live) -> tuple[str, bool]:
    progress: list[Any] = []
    live.explore.send_goal_async(Explore.Goal(saccades=30), feedback_callback=lambda m: progress.append(m))
    deadline = time.monotonic() + 30.0
    while len(progress) < 2 and time.monotonic() < deadline:
        rclpy.spin_once(live.node, timeout_sec=0.05)
    t0 = time.monotonic()
    codes = live.graph.stop(timeout=10.0)
    took = time.monotonic() - t0
    return f"exit statuses {codes} in {took:.2f} s", all(c == 0 for c in codes.values()) and took < 2.0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", nargs="+", help="run only the cases whose names contain one of these words")
    p.add_argument("--json", type=Path, help="write the matrix here")
    a = p.parse_args()
    chosen = {n: f for n, f in CASES.items() if not a.only or any(w in n for w in a.only)}
    os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 50)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    rows: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        graph = Graph(simulated_graph(work), log_dir=work / "logs")
        rclpy.init()
        node = rclpy.create_node("fault_matrix")
        node.create_subscription(JointState, "joint_states", lambda m: live.states.append(m), 50)
        live = Live(
            graph,
            node,
            work,
            ActionClient(node, Explore, "learner/explore"),
            node.create_client(Train, "learner/train"),
            node.create_client(CenterFeature, "controller/center_feature"),
        )
        try:
            with graph:
                if not live.ready():
                    print(f"the graph did not come up; exited: {graph.failed()}", file=sys.stderr)
                    return 2
                setup = live.run_explore(20, timeout=120.0)
                trained = live.call(live.train, Train.Request(prototypes=16000))
                print(f"set-up: {setup.message[:70]}; {trained.message[:70]}", flush=True)
                for name, fn in chosen.items():
                    t0 = time.monotonic()
                    try:
                        outcome, ok = fn(live)
                    except Exception as error:  # noqa: BLE001
                        outcome, ok = f"raised {type(error).__name__}: {error}", False
                        traceback.print_exc()
                    rows.append({"case": name, "outcome": outcome, "passed": ok, "seconds": round(time.monotonic() - t0, 1)})
                    print(f"{name} | {outcome} | {'pass' if ok else 'FAIL'}", flush=True)
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
    passed = sum(bool(r["passed"]) for r in rows)
    print(f"{passed} passed, {len(rows) - passed} failed")
    if a.json is not None:
        a.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0 if passed == len(rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
