"""The simulated saccade graph as separate node processes (no ros2cli or launch needed).

:class:`Graph` starts ``sim``, ``ptu_driver``, ``learner`` and ``controller`` as ``python -m <module>``
processes, each with its parameter file from ``config/`` and per-run overrides (a private pty link,
data paths), each in its own process group; :meth:`Graph.stop` sends SIGINT to every group so each
node shuts down cleanly, then reaps them (SIGKILL after a grace period).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

from saccade_core.config_paths import config_root
from saccade_sim.rig import load_rig

__all__ = ["IMAGE_LINKS", "Graph", "NodeSpec", "config_dir", "simulated_graph"]


def config_dir() -> Path:
    """The workspace's ``config/`` (:func:`saccade_core.config_paths.config_root`)."""
    return config_root()


@dataclass(frozen=True)
class NodeSpec:
    """One node process: its module, parameter file and ``-p name:=value`` overrides."""

    name: str
    module: str
    params_file: Path | None = None
    overrides: Mapping[str, object] = field(default_factory=dict)  # JSON-able: str, float, int, bool, lists
    remaps: Mapping[str, str] = field(default_factory=dict)  # topic remappings, ``-r from:=to``
    prefix: Sequence[str] = ()  # a wrapper the command runs under, e.g. ``("ip", "netns", "exec", "robot")``

    def command(self) -> list[str]:
        """``python -m module --ros-args ...``; override values typed as YAML (a str stays a string)."""
        args = [*self.prefix, sys.executable, "-m", self.module, "--ros-args"]
        if self.params_file is not None:
            args += ["--params-file", str(self.params_file)]
        for key, value in self.overrides.items():
            args += ["-p", f"{key}:={json.dumps(value)}"]  # JSON is YAML: "off" stays a string, 90.0 a double
        for source, target in self.remaps.items():
            args += ["-r", f"{source}:={target}"]
        return args


IMAGE_LINKS: dict[str, dict[str, dict[str, object]]] = {
    "raw": {"sim": {"capture_mode": "stream"}, "head": {"capture_trigger": False}},
    "stream_triggered": {"sim": {"capture_mode": "stream_and_request"}, "head": {"capture_trigger": True}},
    "triggered": {},  # the parameter files' defaults: sim on_request, learner/controller capture_trigger
    "triggered_png": {"sim": {"capture_mode": "on_request", "compressed_format": "png"},
                      "head": {"capture_trigger": True, "image_transport": "compressed"}},
    "triggered_jpeg": {"sim": {"capture_mode": "on_request", "compressed_format": "jpeg"},
                       "head": {"capture_trigger": True, "image_transport": "compressed"}},
}  # fmt: skip
"""How the images reach the learner and controller (``simulated_graph(image_link=...)``): one pair per capture asked
on ``stereo/trigger`` (``triggered``, the parameter files' and the default: the graph's own nodes ask for every pair
they use, and a resting graph renders and sends nothing: 2 % of a core for the sim instead of 7 %, 2 % each for the
learner and the controller instead of 4-5 %, measured with ``bench/bench_graph.py``); the stream plus a pair at once
on request (for a viewer that wants the live picture); the raw stream only; the requested pairs as PNG or JPEG."""


def simulated_graph(
    workdir: Path,
    *,
    scene: str = "lab",
    rig: str = "bumblebee_ptu_d46",
    ptu_speed_deg_s: float | None = None,
    joint_state_rate_hz: float = 20.0,
    lifelong_mode: str = "off",
    pan_limits_deg: tuple[float, float] | None = None,
    tilt_limits_deg: tuple[float, float] | None = None,
    overrides: Mapping[str, Mapping[str, object]] | None = None,
    image_link: str = "triggered",
) -> list[NodeSpec]:
    """sim + ptu_driver + learner + controller on a private pty, data under ``workdir``.

    ``pan_limits_deg``/``tilt_limits_deg`` narrow the states the learner and the controller use
    (default: the parameter files', the whole unit). The driver runs the unit at ``ptu_speed_deg_s``
    (default: the rig's top speed) and publishes ``joint_states`` at ``joint_state_rate_hz`` (the
    parameter file's 10 Hz leaves room on a real unit's 9600-baud line; 20 Hz halves the time to see
    that a move ended); the learner and the controller wait the rig's settling time after a move and take the
    limits and the step from the driver (``ptu/limits``, read from the unit).
    ``image_link``: a key of :data:`IMAGE_LINKS`.
    ``overrides`` maps a node name to more ``-p`` parameter overrides for it.
    """
    if image_link not in IMAGE_LINKS:
        raise ValueError(f"image_link must be one of {sorted(IMAGE_LINKS)}, got {image_link!r}")
    link_params = IMAGE_LINKS[image_link]
    spec = load_rig(rig).ptu
    cfg = config_dir()
    link = workdir / "ptu"
    head: dict[str, object] = {"settle_time_s": float(spec.settle_time_s), **link_params.get("head", {})}  # limits, step: ptu/limits
    if pan_limits_deg is not None:
        head["pan_limits_deg"] = [float(v) for v in pan_limits_deg]
    if tilt_limits_deg is not None:
        head["tilt_limits_deg"] = [float(v) for v in tilt_limits_deg]
    data = {"dataset": str(workdir / "explore.samples"), "model_path": str(workdir / "forward.model"), **head}
    nodes = [
        NodeSpec("sim", "saccade_sim.sim_node", cfg / "sim.yaml", {"pty_link": str(link), "scene": scene, "rig": rig,
                                                                  **link_params.get("sim", {})}),
        NodeSpec("ptu_driver", "saccade_ptu_driver.ptu_driver_node", cfg / "ptu_driver.yaml",
                 {"port": str(link), "publish_rate_hz": float(joint_state_rate_hz),
                  "default_speed_deg_s": float(spec.max_speed_deg_s if ptu_speed_deg_s is None else ptu_speed_deg_s)}),
        NodeSpec("learner", "saccade_learner.learner_node", cfg / "learner.yaml", {**data, "scene": scene, "rig": rig}),
        NodeSpec("controller", "saccade_controller.controller_node", cfg / "controller.yaml",
                 {"model_path": data["model_path"], "lifelong_mode": lifelong_mode, **head}),
    ]  # fmt: skip
    extra = overrides or {}
    unknown = set(extra) - {n.name for n in nodes}
    if unknown:
        raise ValueError(f"overrides name unknown nodes {sorted(unknown)}; the nodes are {[n.name for n in nodes]}")
    return [NodeSpec(n.name, n.module, n.params_file, {**n.overrides, **extra.get(n.name, {})}) for n in nodes]


class Graph:
    """Node processes started together and stopped together (a context manager)."""

    def __init__(self, nodes: Sequence[NodeSpec], *, env: Mapping[str, str] | None = None, log_dir: Path | None = None) -> None:
        self.nodes = list(nodes)
        self.env = dict(os.environ if env is None else env)  # the whole environment: the ROS wheels need it intact
        self.log_dir = log_dir
        self.processes: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, *, stagger: float = 0.5) -> None:
        """Start every node (``stagger`` seconds apart, so the sim's pty exists before the driver opens it)."""
        for spec in self.nodes:
            self._spawn(spec)
            time.sleep(stagger)

    def _spawn(self, spec: NodeSpec) -> None:
        out = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            out = open(self.log_dir / f"{spec.name}.log", "ab")  # noqa: SIM115 (owned by the process)
        self.processes[spec.name] = subprocess.Popen(spec.command(), env=self.env, start_new_session=True,
                                                     stdout=out, stderr=subprocess.STDOUT if out else None)  # fmt: skip

    def kill(self, name: str, *, sig: int = signal.SIGKILL, timeout: float = 10.0) -> int:
        """Stop node ``name`` (SIGKILL by default: as a crash) and reap it; its exit status."""
        if name not in self.processes:
            raise ValueError(f"no node {name!r} in the graph; its nodes are {sorted(self.processes)}")
        p = self.processes[name]
        if p.poll() is None:
            os.killpg(p.pid, sig)
            try:
                p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        return int(p.returncode)

    def respawn(self, name: str) -> None:
        """Start node ``name`` again (after :meth:`kill` or its own exit; its log is appended to)."""
        specs = {spec.name: spec for spec in self.nodes}
        if name not in specs:
            raise ValueError(f"no node {name!r} in the graph; its nodes are {sorted(specs)}")
        if name in self.processes and self.processes[name].poll() is None:
            raise ValueError(f"node {name!r} is still running (pid {self.processes[name].pid})")
        self._spawn(specs[name])

    def restart(self, name: str, *, sig: int = signal.SIGKILL) -> int:
        """:meth:`kill` then :meth:`respawn`; the exit status of the stopped process."""
        code = self.kill(name, sig=sig)
        self.respawn(name)
        return code

    def failed(self) -> dict[str, int]:
        """Nodes that have exited, with their exit status."""
        return {name: p.returncode for name, p in self.processes.items() if p.poll() is not None}

    def stop(self, timeout: float = 10.0) -> dict[str, int]:
        """SIGINT every process group, wait up to ``timeout`` s, SIGKILL what remains; exit statuses."""
        for p in self.processes.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        deadline = time.monotonic() + timeout
        for p in self.processes.values():
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        return {name: int(p.returncode) for name, p in self.processes.items()}

    def __enter__(self) -> Graph:
        self.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()
