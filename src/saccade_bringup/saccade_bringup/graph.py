"""The saccade graph as separate node processes (no ros2cli or launch needed), and the one description of it.

:func:`simulated_graph` (sim, ptu_driver, learner, controller, state_publisher) and :func:`head_graph` (ptu_driver
on a real unit, stereo_camera or an external camera driver, learner, controller, the robot description)
list the nodes as :class:`NodeSpec` rows: each with its parameter file from ``config/``, the per-run
overrides (data paths, the values derived from the rig by :func:`rig_overrides`) and its namespace.
The launch files build their ``launch_ros`` nodes from these same rows, so the two ways to start a
graph cannot drift apart. :class:`Graph` starts the rows as ``python -m <module>`` processes, each in
its own process group; :meth:`Graph.stop` sends SIGINT to every group so each node shuts down
cleanly, then reaps them (SIGKILL after a grace period).

Every way the process that started a graph ends stops its nodes, as ``ros2 launch`` stops its own:
within :func:`saccade_bringup.stopping.signals_stop` SIGINT, SIGTERM and SIGHUP raise an exception in
the main thread and the ``finally`` or ``with`` that owns the graph stops it; an exception does the
same; a start that fails half-way stops the nodes it started. Should the process die without running
any of that (SIGKILL, a crash of the interpreter), each node gets SIGTERM from the kernel
(``PR_SET_PDEATHSIG``, asked for by the node itself when :data:`~saccade_ros.node.PARENT_VARIABLE`
names its parent: :func:`saccade_ros.node.init_ros`) and stops. The kernel sends it when the *thread*
that started the node ends: start and respawn nodes from a thread that lives as long as they should
(the main thread).
"""

from __future__ import annotations

import dataclasses
import importlib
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
from saccade_core.pty_links import namespaced_pty_link
from saccade_ros.node import PARENT_VARIABLE
from saccade_sim.rig import load_rig

__all__ = [
    "CAMERAS",
    "EXECUTABLES",
    "IMAGE_LINKS",
    "Graph",
    "NodeSpec",
    "config_dir",
    "default_workdir",
    "frame_prefix_for",
    "head_graph",
    "installed_executable",
    "namespaced",
    "normalise_namespace",
    "rig_overrides",
    "simulated_graph",
]

EXECUTABLES: dict[str, tuple[str, str]] = {
    "saccade_sim.sim_node": ("saccade_sim", "sim"),
    "saccade_ptu_driver.ptu_driver_node": ("saccade_ptu_driver", "ptu_driver"),
    "saccade_stereo_camera.stereo_camera_node": ("saccade_stereo_camera", "stereo_camera"),
    "saccade_learner.learner_node": ("saccade_learner", "learner"),
    "saccade_controller.controller_node": ("saccade_controller", "controller"),
    "saccade_description.state_publisher_node": ("saccade_description", "state_publisher"),
}
"""Node module -> ``(package, executable)`` as ``ros2 run`` and launch name it (``lib/<package>/<executable>``)."""

DESCRIPTION = "saccade_description.state_publisher_node"
"""The robot model's publisher (``robot_description``, ``/tf``, ``/tf_static`` from ``joint_states``, and the learned
camera frames from the model file): with a full ROS 2 install ``robot_state_publisher`` can publish the model, and
``state_publisher`` with ``publish_robot:=false`` the learned frames beside it."""

CAMERAS = ("stereo_camera", "external")
"""Where a real head's images come from: our ``stereo_camera`` node, or an external driver's topics (remapped)."""


def config_dir() -> Path:
    """The workspace's ``config/`` (:func:`saccade_core.config_paths.config_root`)."""
    return config_root()


def normalise_namespace(namespace: str) -> str:
    """``""``/``"/"`` -> ``""``; ``"head1"``, ``"/head1/"`` -> ``"/head1"``; ``ValueError`` quoting anything else."""
    namespaced_pty_link(namespace)  # ValueError for what is not a ROS namespace
    parts = [p for p in namespace.split("/") if p]
    return "/" + "/".join(parts) if parts else ""


def frame_prefix_for(namespace: str) -> str:
    """The TF frame prefix of a head in ``namespace`` (``""`` in the root, ``"head1/"`` in ``/head1``): two heads in one
    TF tree keep their frames apart, as ``robot_state_publisher``'s ``frame_prefix`` does."""
    ns = normalise_namespace(namespace)
    return f"{ns.strip('/')}/" if ns else ""


def default_workdir(namespace: str) -> Path:
    """Where a head's data files go unless told (relative to the working directory): ``data`` in the root namespace,
    ``data/head1`` in ``/head1``, so two heads never share a sample set or a model."""
    return Path("data", *[p for p in normalise_namespace(namespace).split("/") if p])


def namespaced(namespace: str, name: str) -> str:
    """A relative topic, service or node name resolved in ``namespace`` (``"/head1"``, ``"stereo/x"`` -> ``"/head1/stereo/x"``)."""
    if name.startswith("/"):
        return name
    return f"{normalise_namespace(namespace)}/{name}"


@dataclass(frozen=True)
class NodeSpec:
    """One node process: its module, parameter file, ``-p name:=value`` overrides, remappings and namespace.

    ``params_file`` is the node's defaults (``config/<node>.yaml``, keyed ``/**``); ``-p`` overrides join that
    section, so they win over it; ``user_params_file`` comes last, and a section of it keyed by the node
    (``/**/controller:``) wins over both (rcl merges a node's sections in the order their keys first appear).
    ``module`` ``None``: a node of another package, run by its installed executable (:func:`installed_executable`).
    """

    name: str
    module: str | None
    params_file: Path | None = None
    overrides: Mapping[str, object] = field(default_factory=dict)  # JSON-able: str, float, int, bool, lists
    remaps: Mapping[str, str] = field(default_factory=dict)  # topic remappings, ``-r from:=to``
    prefix: Sequence[str] = ()  # a wrapper the command runs under, e.g. ``("ip", "netns", "exec", "robot")``
    namespace: str = ""  # ROS namespace, e.g. "/head1" ("": the root)
    user_params_file: Path | None = None
    executable: tuple[str, str] | None = None  # (package, executable); None: EXECUTABLES[module]

    @property
    def package_executable(self) -> tuple[str, str]:
        """``(package, executable)`` of the node: how ``ros2 run`` and a launch file start it."""
        if self.executable is not None:
            return self.executable
        if self.module is None or self.module not in EXECUTABLES:
            raise ValueError(f"node {self.name!r}: no executable known for module {self.module!r}; name one")
        return EXECUTABLES[self.module]

    def with_overrides(self, **changes: object) -> NodeSpec:
        """A copy with more ``-p`` overrides (these win)."""
        return dataclasses.replace(self, overrides={**self.overrides, **changes})

    def command(self) -> list[str]:
        """``python -m module --ros-args ...``; override values typed as YAML (a str stays a string)."""
        if self.module is not None:
            args = [*self.prefix, sys.executable, "-m", self.module, "--ros-args"]
        else:
            package, executable = self.package_executable
            path = installed_executable(package, executable)
            if path is None:
                raise FileNotFoundError(f"node {self.name!r}: {package}/{executable} is not installed under AMENT_PREFIX_PATH")
            args = [*self.prefix, str(path), "--ros-args"]
        if self.namespace:
            args += ["-r", f"__ns:={normalise_namespace(self.namespace)}"]
        if self.params_file is not None:
            args += ["--params-file", str(self.params_file)]
        for key, value in self.overrides.items():
            args += ["-p", f"{key}:={json.dumps(value)}"]  # JSON is YAML: "off" stays a string, 90.0 a double
        if self.user_params_file is not None:
            args += ["--params-file", str(self.user_params_file)]
        for source, target in self.remaps.items():
            args += ["-r", f"{source}:={target}"]
        return args


def installed_executable(package: str, executable: str) -> Path | None:
    """``<prefix>/lib/<package>/<executable>`` under the first prefix of ``AMENT_PREFIX_PATH`` that has it (as
    ``ros2 run`` finds it), else ``None``."""
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        path = Path(prefix) / "lib" / package / executable
        if path.is_file() and os.access(path, os.X_OK):
            return path
    return None


IMAGE_LINKS: dict[str, dict[str, dict[str, object]]] = {
    "raw": {"sim": {"capture_mode": "stream"}, "head": {"capture_trigger": False}},
    "stream_triggered": {"sim": {"capture_mode": "stream_and_request"}, "head": {"capture_trigger": True}},
    "triggered": {},  # the parameter files' defaults: sim on_request, learner/controller capture_trigger
    "triggered_png": {"sim": {"capture_mode": "on_request", "compressed_format": "png"}, "head": {"capture_trigger": True, "image_transport": "compressed"}},
    "triggered_jpeg": {"sim": {"capture_mode": "on_request", "compressed_format": "jpeg"}, "head": {"capture_trigger": True, "image_transport": "compressed"}},
}
"""How the images reach the learner and controller (``simulated_graph(image_link=...)``): one pair per capture asked
on ``stereo/trigger`` (``triggered``, the parameter files' and the default: the graph's own nodes ask for every pair
they use, and a resting graph renders and sends nothing: 2 % of a core for the sim instead of 7 %, 2 % each for the
learner and the controller instead of 4-5 %, measured with ``bench/bench_graph.py``); the stream plus a pair at once
on request (for a viewer that wants the live picture); the raw stream only; the requested pairs as PNG or JPEG."""


def rig_overrides(rig: str, *, ptu_speed_deg_s: float | None = None) -> dict[str, dict[str, object]]:
    """The parameters a graph derives from the rig file, per node: the driver runs the unit at ``ptu_speed_deg_s``
    (default: the rig's top speed), the learner and the controller wait the rig's settling time after a move.
    The head's limits and step are not here: the driver reads them from the unit (``ptu/limits``)."""
    spec = load_rig(rig).ptu
    speed = float(spec.max_speed_deg_s if ptu_speed_deg_s is None else ptu_speed_deg_s)
    settle = {"settle_time_s": float(spec.settle_time_s)}
    return {"ptu_driver": {"default_speed_deg_s": speed}, "learner": dict(settle), "controller": dict(settle)}


def _frame_ids(module: str, prefix: str) -> dict[str, object]:
    """The ``*frame_id`` parameters of a node module's table, each with ``prefix`` before its default."""
    if not prefix:
        return {}
    table = importlib.import_module(module).PARAMETERS
    return {name: f"{prefix}{default}" for name, default, _ in table if name.endswith("frame_id") and isinstance(default, str) and default}


def _head_params(
    workdir: Path, rig: str, *, ptu_speed_deg_s: float | None, lifelong_mode: str, joint_state_rate_hz: float | None
) -> dict[str, dict[str, object]]:
    """The overrides both graphs give the driver, the learner and the controller."""
    derived = rig_overrides(rig, ptu_speed_deg_s=ptu_speed_deg_s)
    if joint_state_rate_hz is not None:
        derived["ptu_driver"]["publish_rate_hz"] = float(joint_state_rate_hz)
    derived["learner"].update({"dataset": str(workdir / "explore.samples"), "model_path": str(workdir / "forward.model")})
    derived["controller"].update({"model_path": str(workdir / "forward.model"), "lifelong_mode": lifelong_mode})
    return derived


def _finish(nodes: list[NodeSpec], overrides: Mapping[str, Mapping[str, object]] | None, namespace: str, user_params_file: Path | None) -> list[NodeSpec]:
    extra = overrides or {}
    unknown = set(extra) - {n.name for n in nodes}
    if unknown:
        raise ValueError(f"overrides name unknown nodes {sorted(unknown)}; the nodes are {[n.name for n in nodes]}")
    ns = normalise_namespace(namespace)
    return [dataclasses.replace(n, overrides={**n.overrides, **extra.get(n.name, {})}, namespace=ns, user_params_file=user_params_file) for n in nodes]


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
    namespace: str = "",
    pty_link: str | None = None,
    user_params_file: Path | None = None,
) -> list[NodeSpec]:
    """sim + ptu_driver + learner + controller + state_publisher on a private pty, data under ``workdir``, in ``namespace``.

    ``pan_limits_deg``/``tilt_limits_deg`` narrow the states the learner and the controller use
    (default: the parameter files', the whole unit). The driver runs the unit at ``ptu_speed_deg_s``
    (default: the rig's top speed) and publishes ``joint_states`` at ``joint_state_rate_hz`` (the
    parameter file's 10 Hz leaves room on a real unit's 9600-baud line; 20 Hz halves the time to see
    that a move ended); the learner and the controller wait the rig's settling time after a move and take the
    limits and the step from the driver (``ptu/limits``, read from the unit): :func:`rig_overrides`.
    ``pty_link``: the emulated PTU's link (default ``workdir/ptu``; ``"auto"``: the namespace's, see
    :mod:`saccade_core.pty_links`). ``image_link``: a key of :data:`IMAGE_LINKS`.
    ``overrides`` maps a node name to more ``-p`` parameter overrides for it; ``user_params_file`` is given
    to every node last (its ``/**/<node>:`` sections win).
    """
    if image_link not in IMAGE_LINKS:
        raise ValueError(f"image_link must be one of {sorted(IMAGE_LINKS)}, got {image_link!r}")
    link_params = IMAGE_LINKS[image_link]
    cfg = config_dir()
    link = str(workdir / "ptu") if pty_link is None else pty_link
    params = _head_params(workdir, rig, ptu_speed_deg_s=ptu_speed_deg_s, lifelong_mode=lifelong_mode, joint_state_rate_hz=joint_state_rate_hz)
    head: dict[str, object] = {**link_params.get("head", {})}
    if pan_limits_deg is not None:
        head["pan_limits_deg"] = [float(v) for v in pan_limits_deg]
    if tilt_limits_deg is not None:
        head["tilt_limits_deg"] = [float(v) for v in tilt_limits_deg]
    prefix = frame_prefix_for(namespace)
    frames = _frame_ids("saccade_sim.sim_node", prefix)
    head.update(_frame_ids("saccade_learner.learner_node", prefix))  # the saccades' base frame
    nodes = [
        NodeSpec("sim", "saccade_sim.sim_node", cfg / "sim.yaml", {"pty_link": link, "scene": scene, "rig": rig, **frames, **link_params.get("sim", {})}),
        NodeSpec("ptu_driver", "saccade_ptu_driver.ptu_driver_node", cfg / "ptu_driver.yaml", {"port": link, **params["ptu_driver"]}),
        NodeSpec("learner", "saccade_learner.learner_node", cfg / "learner.yaml", {**params["learner"], **head, "scene": scene, "rig": rig}),
        NodeSpec("controller", "saccade_controller.controller_node", cfg / "controller.yaml", {**params["controller"], **head}),
        _description(cfg, rig, prefix, params["controller"]["model_path"]),
    ]
    return _finish(nodes, overrides, namespace, user_params_file)


def head_graph(
    workdir: Path,
    *,
    namespace: str = "",
    port: str = "/dev/ttyUSB0",
    baud: int = 9600,
    camera: str = "stereo_camera",
    left_image_topic: str = "",
    right_image_topic: str = "",
    rig: str = "bumblebee_ptu_d46",
    lifelong_mode: str = "off",
    description: bool = True,
    frame_prefix: str | None = None,
    ptu_speed_deg_s: float | None = None,
    overrides: Mapping[str, Mapping[str, object]] | None = None,
    user_params_file: Path | None = None,
) -> list[NodeSpec]:
    """A real head: ptu_driver on ``port`` at ``baud``, the cameras, learner and controller (data under ``workdir``),
    and with ``description`` the robot model's publisher (:data:`DESCRIPTION`, parameters ``rig`` and
    ``frame_prefix``), all in ``namespace``.

    ``camera`` ``"stereo_camera"``: our node publishes ``stereo/{left,right}/image_raw`` (its parameter file
    says which devices); ``"external"``: another driver does, and the learner and the controller subscribe
    to ``left_image_topic``/``right_image_topic`` instead (relative names resolve in ``namespace``).
    ``frame_prefix`` (default :func:`frame_prefix_for` the namespace) goes before the camera frames and the
    model's frames, so two heads share one TF tree. The rig's top speed and settling time:
    :func:`rig_overrides`; the limits and the step come from the unit.
    """
    if camera not in CAMERAS:
        raise ValueError(f"camera must be one of {CAMERAS}, got {camera!r}")
    if not port:
        raise ValueError("port must name the PTU's serial device or a pyserial URL (e.g. /dev/ttyUSB0), got ''")
    if int(baud) != baud or not 300 <= baud <= 115200:
        raise ValueError(f"baud must be an integer within [300, 115200], got {baud!r}")
    images = {side: topic for side, topic in (("left", left_image_topic), ("right", right_image_topic)) if topic}
    if camera == "external" and len(images) != 2:
        raise ValueError(f"camera 'external' needs left_image_topic and right_image_topic, got {left_image_topic!r}, {right_image_topic!r}")
    if camera == "stereo_camera" and images:
        raise ValueError(f"left_image_topic/right_image_topic name an external driver's topics: set camera 'external' (got {images})")
    prefix = frame_prefix_for(namespace) if frame_prefix is None else frame_prefix
    cfg = config_dir()
    params = _head_params(workdir, rig, ptu_speed_deg_s=ptu_speed_deg_s, lifelong_mode=lifelong_mode, joint_state_rate_hz=None)
    remaps = {f"stereo/{side}/image_raw": topic for side, topic in images.items()}
    nodes = [NodeSpec("ptu_driver", "saccade_ptu_driver.ptu_driver_node", cfg / "ptu_driver.yaml", {"port": port, "baud": int(baud), **params["ptu_driver"]})]
    if camera == "stereo_camera":
        module = "saccade_stereo_camera.stereo_camera_node"
        nodes.append(NodeSpec("stereo_camera", module, cfg / "stereo_camera.yaml", _frame_ids(module, prefix)))
    base = _frame_ids("saccade_learner.learner_node", prefix)
    nodes += [
        NodeSpec("learner", "saccade_learner.learner_node", cfg / "learner.yaml", {**params["learner"], **base, "rig": rig}, remaps),
        NodeSpec("controller", "saccade_controller.controller_node", cfg / "controller.yaml", {**params["controller"], **base}, remaps),
    ]
    if description:
        nodes.append(_description(cfg, rig, prefix, params["controller"]["model_path"]))
    return _finish(nodes, overrides, namespace, user_params_file)


def _description(cfg: Path, rig: str, prefix: str, model_path: object) -> NodeSpec:
    """The robot model's publisher of a head (:data:`DESCRIPTION`): its rig, frame prefix and the controller's model file
    (for the learned camera frames)."""
    return NodeSpec("state_publisher", DESCRIPTION, cfg / "state_publisher.yaml", {"rig": rig, "frame_prefix": prefix, "model_path": model_path})


class Graph:
    """Node processes started together and stopped together (a context manager)."""

    def __init__(self, nodes: Sequence[NodeSpec], *, env: Mapping[str, str] | None = None, log_dir: Path | None = None) -> None:
        self.nodes = list(nodes)
        self.env = dict(os.environ if env is None else env)  # the whole environment: the ROS wheels need it intact
        self.log_dir = log_dir
        self.processes: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, *, stagger: float = 0.5) -> None:
        """Start every node (``stagger`` seconds apart, so the sim's pty exists before the driver opens it); whatever
        ends the start half-way (an exception, a stop signal) stops the nodes already started."""
        try:
            for spec in self.nodes:
                self._spawn(spec)
                time.sleep(stagger)
        except BaseException:
            self.stop()
            raise

    def _spawn(self, spec: NodeSpec) -> None:
        out = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            out = open(self.log_dir / f"{spec.name}.log", "ab")  # noqa: SIM115
        env = {**self.env, PARENT_VARIABLE: str(os.getpid())}  # the node stops when this process ends, however it ends
        try:
            self.processes[spec.name] = subprocess.Popen(spec.command(), env=env, start_new_session=True, stdout=out, stderr=subprocess.STDOUT if out else None)
        finally:
            if out is not None:
                out.close()  # the child has its own descriptor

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
