"""The ``controller`` node: centring saccades planned on the learned forward model, over the live graph.

Service ``controller/center_feature`` (saccade_interfaces/CenterFeature): the feature at a pixel of
the left image (image coordinates; optionally its right match), or a randomly chosen visible stereo
correspondence the head can reach (``random_feature``: a pick whose centring lies beyond the head's limits
is drawn again, :func:`saccade_controller.centring.reachable_random_target`), is centred by :func:`saccade_controller.centring.centre_feature`
through a :class:`~saccade_ros.head_ros.RosHead`, in a closed loop: corrective saccades while
the re-detected error is above ``tolerance_deg`` (at most ``max_saccades``), success only within
``success_deg``; the response lists every saccade. Topic ``look_at``
(geometry_msgs/PointStamped, a pixel of the left image) does the same, and so does a click on the left
image in rqt_image_view (geometry_msgs/Point on ``look_at_click_topic``, ``stereo/left/image_raw_mouse_left``).
Every saccade is published on ``saccades`` (saccade_interfaces/Saccade) and drawn on
``controller/debug_image`` (the image after the last saccade, stamped with its stamp and camera frame: the
target's start, predicted and re-detected positions and the image centre). Life-long learning (paper sec. 7):
parameter ``lifelong_mode`` off/append/replace; the model file is saved atomically every
``save_every`` learned saccades. The model file is reloaded when it changes on disk (e.g. after
``learner/train``). Requests are refused with a clear message when no model is loaded, the pixel is
outside the image or not finite, or a saccade is in progress.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from geometry_msgs.msg import Point, PointStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import Image

from saccade_controller.baselines import GeometricBaseline
from saccade_controller.centring import (
    CentringOptions,
    CentringResult,
    CentringStatus,
    SaccadeStep,
    centre_feature,
    reachable_random_target,
)
from saccade_controller.lifelong import LifelongLearner
from saccade_controller.planning import ModelPlanner, Planner
from saccade_controller.redetection import RedetectionOptions
from saccade_controller.search import SearchOptions
from saccade_controller.targets import CentringTarget, nearest_target
from saccade_core.pixels import to_centred, to_image
from saccade_core.saccade_record import KIND_CENTER, SaccadeRecord
from saccade_core.units import focal_from_pixels_per_degree
from saccade_interfaces.msg import CentringSaccade, Saccade
from saccade_interfaces.srv import CenterFeature
from saccade_model.forward_model import ForwardModel, ModelFileError
from saccade_model.matching import FeatureExtractor, MatchOptions
from saccade_model.visualize import draw_centring
from saccade_ros.endpoints import RELIABLE, EndpointTable, publishes, service, subscribes
from saccade_ros.head_parameters_ros import HEAD_PARAMETERS, log_outcome, ros_head
from saccade_ros.head_ros import HEAD_ENDPOINTS, HeadTimeout
from saccade_ros.images_ros import pair_image_msg
from saccade_ros.matching_params_ros import MATCH_PARAMETERS, match_ratio
from saccade_ros.messages import pan_tilt_rad
from saccade_ros.node import release_memory_soon, spin_node
from saccade_ros.parameters import Choice, ParameterTable, choice, declare, floats, ints, text
from saccade_ros.request_servers_ros import RequestServers
from saccade_ros.saccade_msg_ros import saccade_msg, set_states_deg

__all__ = ["ControllerNode", "ENDPOINTS", "PARAMETERS", "main"]

NODE_NAME = "controller"

_MODEL_POLL_S = 2.0  # how often the model file is checked for a newer one while idle

PARAMETERS: ParameterTable = (
    *HEAD_PARAMETERS,
    *MATCH_PARAMETERS,
    ("model_path", "data/forward.model", text("forward-model file (written by learner/train); reloaded when it changes")),
    (
        "lifelong_mode",
        "off",
        Choice("life-long learning from the re-detected centring saccades", ("off", "append", "replace"), aliases={False: "off"}, read_only=False),
    ),  # a shell's `off` is YAML for false
    ("lifelong_all_vectors", False, text("learn from every motion vector of a centring saccade, not only the target's", read_only=False)),
    ("save_every", 10, ints("save the model file after this many learned saccades (0: never)", 0, 100000, read_only=False)),
    ("pick_radius_px", 10.0, floats("a requested pixel must lie this close to a stereo correspondence, px", 0.5, 200.0)),
    (
        "random_still_check",
        True,
        text(
            "random_feature: look twice from the same state and pick only a correspondence that kept still (not on something moving on its own)",
            read_only=False,
        ),
    ),
    ("redetect_radius_px", 0.0, floats("re-detection searches this far from the expected positions, px; 0: a twentieth of the image width", 0.0, 1000.0)),
    (
        "redetect_scope",
        "window",
        Choice(
            "'window': SIFT of a window around each expected position, judged against the "
            "target's distinctiveness before the saccade (the whole pair where the model is "
            "unsure); 'image': SIFT of the whole pair, the nearest descriptor of the whole image; "
            "'radius': the nearest among the features within the radius",
            ("window", "image", "radius"),
        ),
    ),
    ("max_error_px", 5.0, floats("a search whose predicted centring error stays above this has diverged, px", 0.1, 1000.0)),
    ("tolerance_deg", 0.1, floats("stop correcting once the re-detected error is within this, deg", 0.001, 10.0, read_only=False)),
    ("success_deg", 0.6, floats("a request succeeds only when its final error is within this, deg", 0.001, 30.0, read_only=False)),
    ("max_saccades", 3, ints("saccades per request: the first one and the corrections", 1, 20, read_only=False)),
    (
        "relooks",
        4,
        ints(
            "fresh pairs looked at after a saccade whose target was not re-detected, before the request is "
            "LOST (a passer-by, a flicker, a dropped frame); 0: one look",
            0,
            10,
            read_only=False,
        ),
    ),
    (
        "relook_after_s",
        0.75,
        floats(
            "each further look is at the first pair stamped at least this long after the look before it, s "
            "(someone walking past or pausing in front hides a point for up to a few seconds); 0: the next pair",
            0.0,
            5.0,
            read_only=False,
        ),
    ),
    ("random_seed", 0, ints("seed for the choice of random features", 0, 2**31 - 1)),
    (
        "look_at_click_topic",
        "stereo/left/image_raw_mouse_left",
        text("geometry_msgs/Point clicks on the left image to look at, as rqt_image_view publishes them ('' for none)"),
    ),
    (
        "planner",
        "learned",
        Choice(
            "'learned': search the forward model (the paper); 'geometric': the no-learning pinhole "
            "baseline with nominal_focal_length_px and the axis directions the model learned (for "
            "comparison)",
            ("learned", "geometric"),
            read_only=False,
        ),
    ),
    (
        "nominal_focal_length_px",
        0.0,
        floats("focal length the geometric baseline assumes, px; 0: the model's learned pixels per degree", 0.0, 100000.0, read_only=False),
    ),
)

ENDPOINTS: EndpointTable = (
    *HEAD_ENDPOINTS,
    publishes(
        "saccades", "saccade_interfaces/msg/Saccade", RELIABLE.format(depth=10), "every centring saccade, with its target, predicted and achieved errors"
    ),
    publishes(
        "controller/debug_image", "sensor_msgs/msg/Image", RELIABLE.format(depth=1), "the target before and after the latest request, drawn on the left image"
    ),
    service(
        "controller/center_feature",
        "saccade_interfaces/srv/CenterFeature",
        "centre a feature (a left pixel, optionally the right one, or a random visible one) closed-loop; every saccade in the response",
    ),
    subscribes(
        "look_at",
        "geometry_msgs/msg/PointStamped",
        RELIABLE.format(depth=1),
        "a pixel of the left image to centre (x, y in image pixels: a click in an image view)",
    ),
    subscribes(
        "stereo/left/image_raw_mouse_left",
        "geometry_msgs/msg/Point",
        RELIABLE.format(depth=1),
        "rqt_image_view's clicks on the left image: look there (the topic is the look_at_click_topic parameter)",
    ),
)
"""Topics, services and actions (``saccade_ros.endpoints``; docs/nodes.md is made from this and :data:`PARAMETERS`)."""


class ControllerNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__(NODE_NAME, **kwargs)  # type: ignore[arg-type]
        declare(self, PARAMETERS)
        p = self.get_parameter
        self.head = ros_head(self)
        self.match_options = MatchOptions(ratio=match_ratio(self))
        self.extractor = FeatureExtractor()
        self.search = SearchOptions(max_error=float(p("max_error_px").value))
        radius = float(p("redetect_radius_px").value)
        self.redetection = RedetectionOptions(radius=radius if radius > 0 else None, match_options=self.match_options, scope=choice(self, "redetect_scope"))  # type: ignore[arg-type]
        self.rng = np.random.default_rng(int(p("random_seed").value))
        self.model: ForwardModel | None = None
        self._model_mtime: float | None = None
        self._learned_since_save = 0
        self._busy = threading.Lock()
        self.lifelong: LifelongLearner | None = None
        self._load_model_if_changed()
        self._saccades = self.create_publisher(Saccade, "saccades", 10)
        self._debug = self.create_publisher(Image, "controller/debug_image", 1)
        group = MutuallyExclusiveCallbackGroup()
        self.create_subscription(PointStamped, "look_at", self._on_look_at, 1, callback_group=group)
        click_topic = str(p("look_at_click_topic").value)
        if click_topic:  # rqt_image_view: a left click on <image topic> publishes <image topic>_mouse_left (pixels)
            self.create_subscription(Point, click_topic, self._on_click, 1, callback_group=group)
        # a model trained (or replaced) while idle is loaded and its search compiled before the next request
        self.create_timer(_MODEL_POLL_S, self._load_model_if_changed, callback_group=group)
        # offered once no client can still hold a crashed predecessor's endpoints (saccade_ros.request_servers_ros)
        self._servers = RequestServers(
            self,
            {
                "controller/center_feature": lambda: self.create_service(CenterFeature, "controller/center_feature", self._on_center, callback_group=group),
            },
            on_ready=lambda: self.get_logger().info(f"ready: model {self._model_path()} ({'loaded' if self.model else 'not found yet'})"),
        )

    # --- the model ------------------------------------------------------------------------------

    def _model_path(self) -> Path:
        return Path(os.path.expanduser(str(self.get_parameter("model_path").value))).absolute()

    def _load_model_if_changed(self) -> None:
        path = self._model_path()
        try:
            mtime = path.stat().st_mtime
        except FileNotFoundError:
            return
        if mtime == self._model_mtime:
            return
        try:
            self.model = ForwardModel.load(path)
        except ModelFileError as error:
            self.get_logger().error(f"cannot load the model: {error}")
            return
        self._model_mtime = mtime
        self.lifelong = LifelongLearner(self.model, "off", match_options=self.match_options)
        self.get_logger().info(f"loaded {path}: {self.model.n_prototypes_} prototypes")
        threading.Thread(target=self._warm_up, args=(self.model,), name="warm_up", daemon=True).start()

    def _warm_up(self, model: ForwardModel) -> None:
        """Compile the search and the model's compiled path in the background (a request meanwhile waits for it)."""
        try:
            seconds = ModelPlanner(model, self.search).warm_up()
        except (ValueError, ArithmeticError) as error:  # a model the search cannot use: the request will say so
            self.get_logger().warning(f"warming up the search failed: {error}")
            return
        self.get_logger().info(f"search compiled and ready ({seconds:.1f} s)")
        release_memory_soon()  # the compiler's pages and the compilation's temporaries

    def _learn(self, result: CentringResult, before: object) -> None:
        mode = choice(self, "lifelong_mode")
        if self.lifelong is None or self.model is None or mode == "off":
            return
        self.lifelong.mode = mode  # type: ignore[assignment]
        self.lifelong.use_all_vectors = bool(self.get_parameter("lifelong_all_vectors").value)
        # an observation the model did not see coming to within the success bound moved on its own: not learned
        self.lifelong.max_surprise_px = float(self.get_parameter("success_deg").value) * self.model.pixels_per_degree
        if self.lifelong.observe(result, before).size == 0:  # type: ignore[arg-type]
            return
        self._learned_since_save += 1
        every = int(self.get_parameter("save_every").value)
        if every and self._learned_since_save >= every:
            self.model.save(self._model_path())
            self._model_mtime = self._model_path().stat().st_mtime
            self._learned_since_save = 0
            self.get_logger().info(f"life-long ({mode}): saved {self.model.n_prototypes_} prototypes to {self._model_path()}")

    # --- requests -------------------------------------------------------------------------------

    def _on_look_at(self, msg: PointStamped) -> None:
        self._look_at(msg.point.x, msg.point.y)

    def _on_click(self, msg: Point) -> None:
        self._look_at(msg.x, msg.y)

    def _look_at(self, x: float, y: float) -> None:
        request = CenterFeature.Request()
        request.left_pixel.x, request.left_pixel.y = x, y
        response = self._on_center(request, CenterFeature.Response())
        log_outcome(self.get_logger(), response.success, f"look_at: {response.message}", "warning")

    def _on_center(self, request: CenterFeature.Request, response: CenterFeature.Response) -> CenterFeature.Response:
        response.achieved_error = response.predicted_error = response.achieved_error_deg = float("nan")
        response.target_offset_px = float("nan")
        response.status = CenterFeature.Response.STATUS_REFUSED
        if not self._busy.acquire(blocking=False):
            response.message = "refused: a saccade is already in progress"
            return response
        try:
            self._load_model_if_changed()
            if self.model is None:
                response.message = f"refused: no model loaded (expected {self._model_path()}; call learner/train first)"
                return response
            self._centre(request, response)
        except (ValueError, HeadTimeout, OSError) as error:
            response.success, response.message = False, f"refused: {error}"
            response.status = CenterFeature.Response.STATUS_REFUSED
        finally:
            self._busy.release()
            release_memory_soon()  # the request's SIFT of the whole pair: its buffers back to the system
        log_outcome(self.get_logger(), response.success, response.message, "warning")
        return response

    def _centre(self, request: CenterFeature.Request, response: CenterFeature.Response) -> None:
        assert self.model is not None
        pixels = [request.left_pixel.x, request.left_pixel.y, request.right_pixel.x, request.right_pixel.y]
        if not request.random_feature and not all(math.isfinite(v) for v in pixels[: 4 if request.has_right_pixel else 2]):
            raise ValueError(
                f"pixel coordinates must be finite, got left ({pixels[0]}, {pixels[1]})"
                + (f", right ({pixels[2]}, {pixels[3]})" if request.has_right_pixel else "")
            )
        pair = self.head.capture()
        size = pair.image_size
        before = self.extractor.stereo(pair)
        refused = 0
        if request.random_feature:  # one the head can reach: a pick whose centring lies beyond its limits is drawn again
            # and one that keeps still: a second look from the same state leaves out what moves on its own
            again = self.head.capture() if self.get_parameter("random_still_check").value else None
            target, refused = reachable_random_target(
                before, self._planner(), self.head.limits, random_state=self.rng, match_options=self.match_options, again=again, extractor=self.extractor
            )
        else:
            for name, (x, y) in (("left", pixels[:2]), ("right", pixels[2:])):
                if (name == "left" or request.has_right_pixel) and not (0 <= x <= size[0] - 1 and 0 <= y <= size[1] - 1):
                    raise ValueError(f"{name} pixel ({x}, {y}) lies outside the {size[0]}x{size[1]} image")
            target = nearest_target(
                before,
                to_centred(pixels[:2], size),
                to_centred(pixels[2:], size) if request.has_right_pixel else None,
                radius=float(self.get_parameter("pick_radius_px").value),
                match_options=self.match_options,
                image_coordinates=True,
            )
        _fill_target(response, target, None if request.random_feature else (pixels, request.has_right_pixel), size)
        p = self.get_parameter
        options = CentringOptions(
            tolerance_deg=float(p("tolerance_deg").value),
            success_deg=float(p("success_deg").value),
            max_saccades=int(p("max_saccades").value),
            relooks=int(p("relooks").value),
            relook_after_s=float(p("relook_after_s").value),
        )
        result = centre_feature(
            self.head,
            self._planner(),
            target,
            search=self.search,
            redetection=self.redetection,
            extractor=self.extractor,
            options=options,
            verify=request.verify,
            execute=request.execute,
        )
        _fill_response(response, result, request, size)
        if not request.random_feature:
            response.message += (
                f" (target: the correspondence at left ({response.target_left_pixel.x:.1f}, "
                f"{response.target_left_pixel.y:.1f}) px, {response.target_offset_px:.1f} px from the request)"
            )
        if refused:
            response.message += f" (random feature: {refused} earlier pick{'s' * (refused > 1)} out of reach or not still, drawn again)"
        self._publish(result, size, pair.stamp, before)
        if any(step.found is not None and step.found.found for step in result.saccades):
            self._learn(result, before)

    def _planner(self) -> Planner:
        assert self.model is not None
        if choice(self, "planner") == "learned":
            return ModelPlanner(self.model, self.search)
        focal = float(self.get_parameter("nominal_focal_length_px").value)
        focal = focal if focal > 0 else focal_from_pixels_per_degree(self.model.pixels_per_degree)
        geometry = self.model.geometry_  # which way the axes turn, as the model learned it (a driver may invert the pan)
        signs = geometry.command_signs if geometry is not None else (1.0, 1.0)
        return GeometricBaseline(focal, self.head.limits, signs).planner()

    def close(self) -> None:
        """When the node stops: a request in progress ends at once (its move or capture raises)."""
        self.head.close()

    def _publish(self, result: CentringResult, size: tuple[int, int], start_stamp: float, before: object) -> None:
        """One ``Saccade`` message per saccade of the request, and the debug picture of the last one."""
        for step in result.saccades:
            if step.reached is None:
                continue
            found = step.found is not None and step.found.found
            after = np.concatenate([step.found.left, step.found.right]) if found else np.full(4, np.nan)  # type: ignore[union-attr]
            points = np.concatenate([step.left, step.right, after])[None, :]
            record = SaccadeRecord(
                start=step.start.as_array(), end=step.reached.as_array(), target=step.goal, points=points if found else np.empty((0, 8)), kind=KIND_CENTER
            )
            self._saccades.publish(
                saccade_msg(
                    record,
                    size,
                    start_stamp=start_stamp,
                    end_stamp=step.after_stamp,
                    command_stamp=step.command_stamp,
                    predicted_error=step.predicted_error,
                    achieved_error=step.achieved_error,
                    success=found,
                    message=step.found.message if step.found is not None else "not verified",
                    frame_id=str(self.get_parameter("base_frame_id").value),
                )
            )
            start_stamp = step.after_stamp
        last = result.last
        if self._debug.get_subscription_count() > 0 and last is not None and last.after is not None and last.predicted_left is not None:
            pair = self.head.capture()
            picture = draw_centring(pair.left, last.left, last.predicted_left, result.left)  # the last saccade's start, prediction, outcome
            self._debug.publish(pair_image_msg(picture, "bgr8", pair))  # the shown image's stamp and camera frame


def _fill_target(response: CenterFeature.Response, target: CentringTarget, requested: tuple[list[float], bool] | None, size: tuple[int, int]) -> None:
    """The target taken (image pixels) and, for a named pixel, how far it lies from the request (px)."""
    left, right = to_image(target.left, size), to_image(target.right, size)
    response.target_left_pixel.x, response.target_left_pixel.y = float(left[0]), float(left[1])
    response.target_right_pixel.x, response.target_right_pixel.y = float(right[0]), float(right[1])
    if requested is None:
        response.target_offset_px = float("nan")
        return
    pixels, with_right = requested
    offset = math.hypot(left[0] - pixels[0], left[1] - pixels[1])
    if with_right:
        offset = max(offset, math.hypot(right[0] - pixels[2], right[1] - pixels[3]))
    response.target_offset_px = float(offset)


def _fill_response(response: CenterFeature.Response, result: CentringResult, request: CenterFeature.Request, size: tuple[int, int]) -> None:
    """The service response of a centring result (degrees to radians here)."""
    plans = [s.plan for s in result.saccades] or ([result.first_plan] if result.first_plan is not None else [])
    searches = [pl.search for pl in plans if pl.search is not None]
    response.iterations = int(sum(s.nit for s in searches))
    response.evaluations = int(sum(s.nfev for s in searches))
    goal = result.goal
    if goal is not None:
        response.target_pan, response.target_tilt = pan_tilt_rad(goal)
    response.predicted_error, response.achieved_error = float(result.predicted_error), float(result.achieved_error)
    response.achieved_error_deg = float(result.achieved_error_deg)
    response.status = int(result.status)
    response.saccades = [_saccade_item(step) for step in result.saccades]
    wanted = CentringStatus.CENTRED if request.verify else (CentringStatus.MOVED if request.execute else CentringStatus.PLANNED)
    response.success, response.message = result.status == wanted, result.message


def _saccade_item(step: SaccadeStep) -> CentringSaccade:
    item = CentringSaccade()
    set_states_deg(item, step.start.as_array(), step.goal, None if step.reached is None else step.reached.as_array())
    item.predicted_error, item.achieved_error = float(step.predicted_error), float(step.achieved_error)
    item.redetected = bool(step.found is not None and step.found.found)
    item.partial = bool(step.plan.partial)
    item.message = step.found.message if step.found is not None else step.plan.message
    item.search_s, item.move_s = float(step.search_seconds), float(step.move_seconds)
    item.capture_s, item.detect_s = float(step.capture_seconds), float(step.detect_seconds)
    return item


def main(args: Sequence[str] | None = None) -> int:
    """Entry point: spin the node (multi-threaded: a request blocks on the head) until Ctrl-C."""
    return spin_node(ControllerNode, NODE_NAME, args)


if __name__ == "__main__":
    raise SystemExit(main())
