"""ROS 2 node ``sim``: the simulated stereo pan-tilt head.

Runs the PTU-D46 emulator (:class:`~saccade_sim.ptu_emulator.PtuEmulator`, built from the rig's
``ptu`` section) on a pseudo-terminal that ``ptu_driver`` opens like the unit's serial port
(``pty_link`` makes a stable symlink to it, by default one per namespace:
:mod:`saccade_core.pty_links`; the path is printed and published latched on ``sim/ptu_port``). At ``rate_hz`` it renders
the stereo pair for the emulated PTU's *actual*
position at that instant (mid-move too) and publishes ``stereo/left/image_raw``,
``stereo/right/image_raw`` (mono8; sensor-data QoS, but from a reliable writer by default:
see ``image_reliability``; also PNG or JPEG on ``.../image_raw/compressed`` while subscribed, see
:mod:`saccade_ros.image_transport_ros`) and ``stereo/{left,right}/camera_info``
(the rig's intrinsics), all with the same stamp; with ``capture_mode`` ``on_request`` a pair only
when asked on ``stereo/trigger`` (exposed at once, at the PTU's position then), with
``stream_and_request`` the stream and those (a triggered pair takes the place of the stream's next
one: the stream goes on one frame period after it); optionally the true position on
``sim/ground_truth_joint_states`` (radians). The noise of frame ``f`` is drawn from
``(seed, f)``. With ``render_unsubscribed`` false (the default) no frame is rendered while
nobody subscribes to either image topic, so an idle simulator costs little CPU. While the unit moves,
the view where its move ends is drawn ahead (:mod:`saccade_sim.rest_prepare`): the first pair
exposed there then costs only its sensor noise, and its pixels are the same.

``world`` (default ``clean``: the images above) adds what real cameras and rooms do
(:mod:`saccade_sim.world`: ``messy``, a phenomenon, a combination, a YAML path; ``world_overrides``
changes settings, e.g. ``"{compression: {quality: 60}, frame_drops: null}"``). A frame is then
exposed over a window ending at the tick (``exposure_s`` plus the rolling shutter's readout; a pair
asked for on the trigger over the window starting when it is asked, published when it ends), the
rendering following the emulated PTU's motion profile through it and the movers moving; its
images carry the camera's stamp (the true exposure start plus the stamp jitter), a lost image is
not published (a pair asked for on the trigger is exposed again a frame period later, as a camera
delivers its next frame), and the ground truth is stamped with the true exposure start. World time
(the movers', the drifts') is the seconds since the stamp latched on ``sim/world_epoch``
(``std_msgs/Header``, ``frame_id`` the world's name). ``sim/change_scene`` (``std_srvs/Trigger``)
applies the world's scene change (boxes moved, the light switched).

Run: ``ros2 run saccade_sim sim --ros-args --params-file config/sim.yaml``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import cv2
import yaml
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rclpy.timer import Timer
from sensor_msgs.msg import CameraInfo, JointState
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger

from saccade_core.pty_links import AUTO, resolve_pty_link
from saccade_ros.calibration import CameraCalibration
from saccade_ros.camera_info_ros import camera_info_from_calibration
from saccade_ros.endpoints import LATCHED, RELIABLE, EndpointTable, camera_endpoints, publishes
from saccade_ros.image_transport_ros import (
    CAPTURE_MODE_HELP,
    CAPTURE_MODES,
    COMPRESSED_FORMATS,
    TRIGGER_QOS,
    TRIGGER_TOPIC,
    CameraPublisher,
)
from saccade_ros.images_ros import IMAGE_RELIABILITY_HELP, image_publisher_qos
from saccade_ros.joint_states_ros import joint_state_message
from saccade_ros.node import spin_node
from saccade_ros.parameters import Choice, ParameterTable, choice, declare, floats, ints, text

from .config_io import ConfigError
from .exposure import WorldRenderer
from .ptu_emulator import PtuEmulator
from .ptu_unit import EmulatorConfig
from .render import Renderer
from .rest_prepare import RestPosePreparer
from .rig import Rig, load_rig
from .scene import Scene, load_scene
from .stream import FrameStream
from .world import WORLD_NAMES, WorldProfile, load_world, override_world

__all__ = ["ENDPOINTS", "NODE_NAME", "PARAMETERS", "SimNode", "emulator_config", "main", "rig_calibrations", "world_from_parameters"]

NODE_NAME = "sim"
_PLAN_HORIZON_S = 3600.0  # a plan that still moves this far ahead (a velocity command) rests nowhere to draw ahead


PARAMETERS: ParameterTable = (
    ("rig", "bumblebee_ptu_d46", text("rig: a name in config/rigs or a YAML path")),
    ("scene", "lab", text("scene: a name in config/scenes or a YAML path")),
    ("rate_hz", 15.0, floats("rate of the stereo pairs, Hz", 0.1, 60.0, read_only=False)),
    ("seed", 0, ints("sensor noise seed; frame f uses (seed, f)", 0, 2**31 - 1)),
    ("noise", True, text("add the rig's sensor noise")),
    (
        "pty_link",
        AUTO,
        text(
            "symlink created to the emulated PTU's pty; 'auto': one per namespace (/tmp/saccade_ptu, "
            "/tmp/saccade_ptu-head1 in /head1), what ptu_driver's port 'auto' opens; '': none, use sim/ptu_port"
        ),
    ),
    ("emulator_baud", 9600, ints("pace the emulator's line both ways like a serial line of this baud rate (0: unpaced)", 0, 115200)),
    ("reset_duration_s", 3.0, floats("how long the emulated unit's reset (R) takes, s", 0.1, 60.0)),
    (
        "left_frame_id",
        "left_camera_optical_frame",
        text("frame id of the left images and camera_info (the robot model's left optical frame, saccade_description)"),
    ),
    ("right_frame_id", "right_camera_optical_frame", text("frame id of the right images and camera_info")),
    ("publish_ground_truth", False, text("publish the emulated PTU's true position on sim/ground_truth_joint_states")),
    ("joint_names", ["ptu_pan", "ptu_tilt"], text("joint names of the ground-truth joint states [pan, tilt]")),
    ("image_reliability", "reliable", text(IMAGE_RELIABILITY_HELP)),
    ("render_unsubscribed", False, text("render and publish frames also while nobody subscribes to the images", read_only=False)),
    ("capture_mode", "stream_and_request", Choice(CAPTURE_MODE_HELP, CAPTURE_MODES)),
    ("compressed_format", "png", Choice("format on the .../compressed image topics (png: lossless; jpeg: about 4x smaller)", COMPRESSED_FORMATS)),
    ("jpeg_quality", 90, ints("JPEG quality of the compressed topics", 1, 100)),
    (
        "world",
        "clean",
        text(f"what real cameras and rooms add: one of {', '.join(WORLD_NAMES)}, a comma-separated combination, a name in config/worlds or a world YAML path"),
    ),
    ("world_overrides", "", text("settings over the world, a YAML mapping as a string, e.g. '{compression: {quality: 60}, frame_drops: null}' ('': none)")),
)

ENDPOINTS: EndpointTable = (
    *camera_endpoints("capture_mode on_request or stream_and_request"),
    publishes("sim/ptu_port", "std_msgs/msg/String", LATCHED, "the emulated PTU's pty path (what ptu_driver's port opens)"),
    publishes(
        "sim/ground_truth_joint_states",
        "sensor_msgs/msg/JointState",
        RELIABLE.format(depth=10),
        "the emulated PTU's true position at each frame, rad (evaluation only)",
        "publish_ground_truth true",
    ),
)
"""Topics, services and actions (``saccade_ros.endpoints``; docs/nodes.md is made from this and :data:`PARAMETERS`)."""


def world_from_parameters(world: str, overrides: str, rig: Rig, scene: Scene) -> WorldProfile:
    """The resolved world of the ``world`` and ``world_overrides`` parameters (``ConfigError`` naming a bad one)."""
    profile = load_world(world)
    if overrides.strip():
        try:
            mapping = yaml.safe_load(overrides)
        except yaml.YAMLError as error:
            raise ConfigError(f"world_overrides is not valid YAML: {error}") from error
        profile = override_world(profile, mapping)
    return load_world(profile, rig, scene)


def emulator_config(rig: Rig, *, baudrate: int | None = 9600, reset_duration: float = 3.0) -> EmulatorConfig:
    """The emulated PTU of ``rig`` (limits, steps, speed and acceleration from its ``ptu`` section)."""
    return EmulatorConfig.from_rig(rig, baudrate=baudrate, reset_duration=reset_duration)


def rig_calibrations(rig: Rig) -> tuple[CameraCalibration, CameraCalibration]:
    """``(left, right)`` calibrations of the rig's cameras (no rectification; the right ``Tx = -fx * baseline``)."""
    out = []
    for index, camera in enumerate(rig.cameras):
        k = camera.intrinsics
        tx = -k.fx * rig.baseline_m if index == 1 else 0.0
        out.append(CameraCalibration.from_pinhole(k.width, k.height, k.fx, k.fy, k.cx, k.cy, k.distortion, camera_name=f"{rig.name}_{camera.name}", tx=tx))
    return out[0], out[1]


class SimNode(Node):
    """The ``sim`` node (see the module docstring)."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__(NODE_NAME, **kwargs)  # type: ignore[arg-type]
        declare(self, PARAMETERS)
        get = self._value
        names = get("joint_names")
        if not (isinstance(names, list) and len(names) == 2 and len(set(names)) == 2):
            raise ValueError(f"joint_names must be two distinct names [pan, tilt], got {names!r}")
        self.joint_names: list[str] = list(names)
        self.rig = load_rig(str(get("rig")))
        scene = load_scene(str(get("scene")))
        self.seed = int(get("seed"))  # type: ignore[call-overload]
        self.noise = bool(get("noise"))
        self.frame_ids = (str(get("left_frame_id")), str(get("right_frame_id")))
        self.calibrations = rig_calibrations(self.rig)
        baud = int(get("emulator_baud"))  # type: ignore[call-overload]
        link = resolve_pty_link(str(get("pty_link")), self.get_namespace())
        self.renderer = Renderer(self.rig, scene)  # seconds: builds the scene's textures
        self.world = world_from_parameters(str(get("world")), str(get("world_overrides")), self.rig, scene)
        config = emulator_config(self.rig, baudrate=baud or None, reset_duration=float(get("reset_duration_s")))  # type: ignore[arg-type]
        self._started = False  # the rest pose is drawn ahead once the publishers exist
        self._preparer = RestPosePreparer(self._rest_pose, self._prepare)  # draws where a move ends while it moves
        self.emulator = PtuEmulator(config, link_path=Path(link) if link else None, on_command=self._preparer.notify)
        pty = self.emulator.start()
        self.port = self.emulator.port
        self.frame = 0
        self._render_unsubscribed = bool(get("render_unsubscribed"))

        image_qos = image_publisher_qos(str(get("image_reliability")))
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._port_pub = self.create_publisher(String, "sim/ptu_port", latched)
        self._cameras = tuple(
            CameraPublisher(
                self,
                f"stereo/{side}/image_raw",
                image_qos,
                compressed_format=choice(self, "compressed_format"),
                jpeg_quality=int(get("jpeg_quality")),  # type: ignore[call-overload]
                always=self._render_unsubscribed,
            )
            for side in ("left", "right")
        )
        mode = choice(self, "capture_mode")
        self._stream = mode in ("stream", "stream_and_request")
        if mode != "stream":
            self.create_subscription(Header, TRIGGER_TOPIC, self._on_trigger, TRIGGER_QOS)
        self._info_pubs = tuple(self.create_publisher(CameraInfo, f"stereo/{side}/camera_info", 10) for side in ("left", "right"))
        self._truth_pub = self.create_publisher(JointState, "sim/ground_truth_joint_states", 10) if get("publish_ground_truth") else None
        self._port_pub.publish(String(data=self.port))
        self._exposer: WorldRenderer | None = None
        if not self.world.is_clean:
            self._start_world(latched)
        self._timer = self.create_timer(1.0 / float(get("rate_hz")), self._tick)  # type: ignore[arg-type]
        self._ticking = self._stream or self._truth_pub is not None  # else a frame period has nothing to publish
        if not self._ticking:
            self._timer.cancel()
        self.add_post_set_parameters_callback(self._on_parameters_set)  # after every check passed
        self._started = True
        print(f"sim: emulated PTU-D46 on {pty}" + (f" (linked from {link})" if link else ""), flush=True)
        self.get_logger().info(
            f"rig {self.rig.name!r}, scene {str(get('scene'))!r}, {self.rig.image_size[0]}x{self.rig.image_size[1]} "
            f"at {float(get('rate_hz')):g} Hz; PTU port {self.port!r}"  # type: ignore[arg-type]
        )

    def _start_world(self, latched: QoSProfile) -> None:
        """The world's exposures, stream and scene changes; its epoch published latched."""
        self._exposer = WorldRenderer(self.renderer, self.world, self.seed)
        self._frames = FrameStream(self.world.frame_drops, self.world.stamp_jitter, self.seed)
        self._epoch_s = self.emulator.now()  # world time 0 on the emulator's clock
        self._epoch_ns = self.get_clock().now().nanoseconds  # and on the ROS clock
        readout = self.world.rolling_shutter.readout_s if self.world.rolling_shutter is not None else 0.0
        self._lead_s = self.world.exposure_s + readout  # a frame is complete when published
        self._one_shots: list[Timer] = []  # pending one-shot timers (a triggered pair exposed again, or published)
        epoch = self.create_publisher(Header, "sim/world_epoch", latched)
        epoch.publish(Header(stamp=Time(nanoseconds=self._epoch_ns).to_msg(), frame_id=self.world.name))
        self.create_service(Trigger, "sim/change_scene", self._on_change_scene)
        self.get_logger().info(f"world {self.world.name!r}: {', '.join(self.world.active)}")

    def _value(self, name: str) -> object:
        return self.get_parameter(name).value

    def _on_parameters_set(self, parameters: Sequence[Parameter]) -> None:
        for p in parameters:
            if p.name == "rate_hz":
                self._timer.timer_period_ns = int(1e9 / float(p.value))
                if self._ticking:
                    self._timer.reset()
            elif p.name == "render_unsubscribed":
                self._render_unsubscribed = bool(p.value)
                for camera in self._cameras:
                    camera.always = self._render_unsubscribed

    def _wanted(self) -> bool:
        return any(camera.wanted for camera in self._cameras)

    def _rest_pose(self) -> tuple[float, float] | None:
        """Where the unit's current plan comes to rest (degrees), if it does and someone wants images."""
        if not (self._started and self._wanted()):
            return None
        rest = self.emulator.state_at(self.emulator.now() + _PLAN_HORIZON_S)
        return None if rest.moving or rest.resetting else (rest.pan, rest.tilt)

    def _prepare(self, pan: float, tilt: float) -> None:
        """Draw the view at ``(pan, tilt)`` ahead of its first exposure (:mod:`saccade_sim.rest_prepare`)."""
        (self._exposer.renderer if self._exposer is not None else self.renderer).prepare(pan, tilt)

    def _on_trigger(self, _request: Header) -> None:
        """A pair asked for on ``stereo/trigger``: exposed now. Streaming, it takes the place of the stream's next
        pair, which follows one frame period after it (a sensor exposes one frame at a time). In a world, the
        exposure starts now and the pair is published once its window (exposure and readout) has passed."""
        self._expose(triggered=True)
        if self._stream:
            self._timer.reset()

    def _on_change_scene(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        change = self._exposer.change_scene() if self._exposer is not None else None
        response.success = change is not None
        if change is None:
            response.message = f"world {self.world.name!r} has no scene_change"
        else:
            moved = ", ".join(f"{name} by ({dx:+.2f}, {dy:+.2f}) m, {turn:+.0f} deg" for name, (dx, dy), turn in change.moved) or "nothing"
            response.message = f"moved {moved}; light x{change.light_factor:g}"
        return response

    def _tick(self) -> None:
        """A frame period: the ground truth, and the stream's pair when streaming."""
        self._expose(images=self._stream)

    def _expose(self, *, images: bool = True, triggered: bool = False) -> None:
        """The ground truth now and (when ``images`` and wanted) the pair rendered at it, all with one stamp."""
        if self._exposer is not None:
            self._expose_world(images, triggered)
            return
        truth = self.emulator.state()
        stamp = self.get_clock().now().to_msg()
        if self._truth_pub is not None:
            self._truth_pub.publish(joint_state_message(self.joint_names, (truth.pan, truth.tilt), (truth.pan_velocity, truth.tilt_velocity), stamp))
        if not (images and self._wanted()):
            return
        pair = self.renderer.render_pair(truth.pan, truth.tilt, seed=self.seed, frame=self.frame, noise=self.noise)
        self.frame += 1
        for image, calibration, frame_id, camera, info_pub in zip(pair, self.calibrations, self.frame_ids, self._cameras, self._info_pubs, strict=True):
            camera.publish(image, "mono8", stamp, frame_id)
            info_pub.publish(camera_info_from_calibration(calibration, stamp, frame_id))

    def _expose_world(self, images: bool, triggered: bool) -> None:
        """A frame of the world exposed over the window ending now (see the module docstring)."""
        assert self._exposer is not None
        now = self.emulator.now()
        start = now - self._epoch_s - (0.0 if triggered else self._lead_s)  # world time: a triggered window begins now
        truth = self.emulator.state_at(self._epoch_s + start)
        if self._truth_pub is not None:
            self._truth_pub.publish(
                joint_state_message(self.joint_names, (truth.pan, truth.tilt), (truth.pan_velocity, truth.tilt_velocity), self._ros_stamp(start))
            )
        if not (images and self._wanted()):
            return
        frame = self.frame
        self.frame += 1
        lost = [self._frames.dropped(frame, camera) for camera in (0, 1)]
        if triggered and any(lost):  # the camera delivers its next frame
            self._retry(1.0 / self.rig.imaging.frame_rate_hz)
            return
        if all(lost):
            return

        def trajectory(when: float) -> tuple[float, float]:
            state = self.emulator.state_at(self._epoch_s + when)
            return state.pan, state.tilt

        pair, exposure = self._exposer.render_pair(trajectory, start, frame, noise=self.noise)  # the motion plan is known ahead

        def publish() -> None:
            for index, (image, calibration, frame_id, camera, info_pub) in enumerate(
                zip(pair, self.calibrations, self.frame_ids, self._cameras, self._info_pubs, strict=True)
            ):
                if lost[index]:
                    continue
                stamp = self._ros_stamp(self._frames.stamp(exposure.cameras[index].start_s, frame, index))
                camera.publish(image, "mono8", stamp, frame_id)
                info_pub.publish(camera_info_from_calibration(calibration, stamp, frame_id))

        wait = now + self._lead_s - self.emulator.now() if triggered else 0.0
        if wait > 0.0:  # drawn before the window has passed: a camera delivers a frame once it is read out
            self._after(wait, publish)
        else:
            publish()

    def _retry(self, delay_s: float) -> None:
        """Expose a triggered pair again after ``delay_s``."""
        self._after(delay_s, lambda: self._expose(triggered=True))

    def _after(self, delay_s: float, action: Callable[[], None]) -> None:
        """Run ``action`` once, ``delay_s`` from now (a one-shot timer)."""

        def fire() -> None:
            timer.cancel()
            self.destroy_timer(timer)
            self._one_shots.remove(timer)
            action()

        timer = self.create_timer(delay_s, fire)
        self._one_shots.append(timer)

    def _ros_stamp(self, world_s: float) -> object:
        """The ROS time (message) of world time ``world_s``."""
        return Time(nanoseconds=self._epoch_ns + round(world_s * 1e9)).to_msg()

    def close(self) -> None:
        """Stop the emulator (its pty vanishes, the symlink is removed) and the drawing ahead."""
        self.emulator.stop()
        self._preparer.stop()


def main(args: Sequence[str] | None = None) -> int:
    """Entry point: spin until Ctrl-C; exit status 2 on bad parameters or rig/scene files.

    OpenCV runs single-threaded in this process: the renderer draws the two cameras on two threads
    itself, and OpenCV's own threads on its many small per-tile calls cost CPU without saving time
    (measured: 27.7 -> 25.5 ms of CPU a pair, the same 15 ms wall; the same pixels)."""
    cv2.setNumThreads(1)
    return spin_node(SimNode, NODE_NAME, args, threads=1, errors=(ConfigError,))


if __name__ == "__main__":
    raise SystemExit(main())
