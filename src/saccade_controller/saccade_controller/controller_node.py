"""The ``controller`` node: centring saccades planned on the learned forward model, over the live graph.

Service ``controller/center_feature`` (saccade_interfaces/CenterFeature): the feature at a pixel of
the left image (image coordinates; optionally its right match), or a randomly chosen visible stereo
correspondence (``random_feature``), is centred by :func:`saccade_controller.centring.centre_feature`
through a :class:`~saccade_learner.head_ros.RosHead`. Topic ``look_at``
(geometry_msgs/PointStamped, a pixel of the left image: e.g. an image viewer's click) does the same.
Every saccade is published on ``saccades`` (saccade_interfaces/Saccade) and drawn on
``controller/debug_image`` (predicted vs re-detected positions). Life-long learning (paper sec. 7):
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
from geometry_msgs.msg import PointStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import Image

from saccade_controller.baselines import GeometricBaseline
from saccade_controller.centring import (CentringResult, CentringStatus, RedetectionOptions, SearchOptions, centre_feature,
                                         nearest_target, random_target, saccade_to)  # fmt: skip
from saccade_controller.lifelong import LifelongLearner
from saccade_interfaces.msg import Saccade
from saccade_interfaces.srv import CenterFeature
from saccade_learner.forward_model import ForwardModel, ModelFileError
from saccade_learner.head_ros import HeadTimeout
from saccade_learner.matching import FeatureExtractor
from saccade_learner.node_ros import spin_node
from saccade_learner.params_ros import HEAD_PARAMETERS, MATCH_PARAMETERS, floats, ints, log_outcome, match_options, ros_head, text
from saccade_learner.pixels import to_centred
from saccade_learner.saccade_msg_ros import saccade_msg
from saccade_learner.samples import KIND_CENTER, SaccadeRecord
from saccade_learner.visualize import draw_vectors
from saccade_stereo_camera.image_conversion_ros import image_to_msg

__all__ = ["ControllerNode", "PARAMETERS", "main"]

NODE_NAME = "controller"

PARAMETERS = (
    *HEAD_PARAMETERS,
    *MATCH_PARAMETERS,
    ("model_path", "data/forward.model", text("forward-model file (written by learner/train); reloaded when it changes")),
    ("lifelong_mode", "off", text("life-long learning from verified centring saccades: off, append or replace", read_only=False)),
    ("lifelong_all_vectors", False, text("learn from every motion vector of a centring saccade, not only the target's",
                                         read_only=False)),  # fmt: skip
    ("save_every", 10, ints("save the model file after this many learned saccades (0: never)", 0, 100000, read_only=False)),
    ("pick_radius_px", 10.0, floats("a requested pixel must lie this close to a stereo correspondence, px", 0.5, 200.0)),
    ("redetect_radius_px", 30.0, floats("re-detection searches this far from the predicted positions, px", 1.0, 300.0)),
    ("max_error_px", 5.0, floats("a search whose predicted centring error stays above this has diverged, px", 0.1, 1000.0)),
    ("random_seed", 0, ints("seed for the choice of random features", 0, 2**31 - 1)),
    ("planner", "learned", text("'learned': search the forward model (the paper); 'geometric': the no-learning pinhole "
                                "baseline with nominal_focal_length_px (for comparison)", read_only=False)),
    ("nominal_focal_length_px", 460.0, floats("focal length the geometric baseline assumes, px", 10.0, 10000.0)),
)  # fmt: skip


class ControllerNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__(NODE_NAME, **kwargs)  # type: ignore[arg-type]
        self.declare_parameters("", PARAMETERS)
        p = self.get_parameter
        self.head = ros_head(self)
        self.match_options = match_options(self)
        self.extractor = FeatureExtractor()
        self.search = SearchOptions(max_error=float(p("max_error_px").value))
        self.redetection = RedetectionOptions(radius=float(p("redetect_radius_px").value), match_options=self.match_options)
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
        self.create_service(CenterFeature, "controller/center_feature", self._on_center, callback_group=group)
        self.create_subscription(PointStamped, "look_at", self._on_look_at, 1, callback_group=group)
        self.get_logger().info(f"ready: model {self._model_path()} ({'loaded' if self.model else 'not found yet'})")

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

    def _learn(self, result: CentringResult, before: object) -> None:
        mode = str(self.get_parameter("lifelong_mode").value)
        if self.lifelong is None or self.model is None or mode == "off":
            return
        if mode not in ("append", "replace"):
            self.get_logger().error(f"lifelong_mode must be off, append or replace, got {mode!r}: not learning")
            return
        self.lifelong.mode = mode  # type: ignore[assignment]
        self.lifelong.use_all_vectors = bool(self.get_parameter("lifelong_all_vectors").value)
        if self.lifelong.observe(result, before, result.after).size == 0:  # type: ignore[arg-type]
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
        request = CenterFeature.Request()
        request.left_pixel.x, request.left_pixel.y = msg.point.x, msg.point.y
        response = self._on_center(request, CenterFeature.Response())
        log_outcome(self.get_logger(), response.success, f"look_at: {response.message}", "warning")

    def _on_center(self, request: CenterFeature.Request, response: CenterFeature.Response) -> CenterFeature.Response:
        response.achieved_error = response.predicted_error = float("nan")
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
        finally:
            self._busy.release()
        log_outcome(self.get_logger(), response.success, response.message, "warning")
        return response

    def _centre(self, request: CenterFeature.Request, response: CenterFeature.Response) -> None:
        assert self.model is not None
        pixels = [request.left_pixel.x, request.left_pixel.y, request.right_pixel.x, request.right_pixel.y]
        if not request.random_feature and not all(math.isfinite(v) for v in pixels[: 4 if request.has_right_pixel else 2]):
            raise ValueError(f"pixel coordinates must be finite, got left ({pixels[0]}, {pixels[1]})"
                             + (f", right ({pixels[2]}, {pixels[3]})" if request.has_right_pixel else ""))  # fmt: skip
        pair = self.head.capture()
        size = pair.image_size
        before = self.extractor.stereo(pair)
        if request.random_feature:
            target = random_target(before, self.rng, match_options=self.match_options)
        else:
            for name, (x, y) in (("left", pixels[:2]), ("right", pixels[2:])):
                if (name == "left" or request.has_right_pixel) and not (0 <= x <= size[0] - 1 and 0 <= y <= size[1] - 1):
                    raise ValueError(f"{name} pixel ({x}, {y}) lies outside the {size[0]}x{size[1]} image")
            target = nearest_target(before, to_centred(pixels[:2], size),
                                    to_centred(pixels[2:], size) if request.has_right_pixel else None,
                                    radius=float(self.get_parameter("pick_radius_px").value),
                                    match_options=self.match_options)  # fmt: skip
        planner = str(self.get_parameter("planner").value)
        if planner == "geometric":
            baseline = GeometricBaseline(float(self.get_parameter("nominal_focal_length_px").value), self.head.limits)
            goal = baseline.target(target.state.as_array(), target.left, target.right)
            result = saccade_to(self.head, target, goal, model=self.model, redetection=self.redetection,
                                extractor=self.extractor, verify=request.verify)  # fmt: skip
        elif planner == "learned":
            result = centre_feature(self.head, self.model, target, search=self.search, redetection=self.redetection,
                                    extractor=self.extractor, verify=request.verify, execute=request.execute)  # fmt: skip
        else:
            raise ValueError(f"planner must be 'learned' or 'geometric', got {planner!r}")
        if result.search is not None:
            response.iterations, response.evaluations = int(result.search.nit), int(result.search.nfev)
        if result.goal is not None:
            response.target_pan, response.target_tilt = math.radians(result.goal[0]), math.radians(result.goal[1])
        response.predicted_error, response.achieved_error = float(result.predicted_error), float(result.achieved_error)
        wanted = CentringStatus.CENTRED if request.verify else (CentringStatus.MOVED if request.execute else CentringStatus.PLANNED)
        response.success, response.message = result.status == wanted, result.message
        if result.reached is not None:
            self._publish(result, size, pair.stamp)
        if result.status == CentringStatus.CENTRED:
            self._learn(result, before)

    def _publish(self, result: CentringResult, size: tuple[int, int], start_stamp: float) -> None:
        t = result.target
        assert result.reached is not None
        after_left = result.left if result.left is not None else np.full(2, np.nan)
        after_right = result.right if result.right is not None else np.full(2, np.nan)
        points = np.concatenate([t.left, t.right, after_left, after_right])[None, :]
        found = np.all(np.isfinite(points))
        record = SaccadeRecord(start=t.state.as_array(), end=result.reached.as_array(), target=result.goal,
                               points=points if found else np.empty((0, 8)), kind=KIND_CENTER)  # fmt: skip
        end = result.after.stamp if result.after is not None else float("nan")
        self._saccades.publish(saccade_msg(record, size, start_stamp=start_stamp, end_stamp=end,
                                           predicted_error=result.predicted_error, achieved_error=result.achieved_error,
                                           success=result.success, message=result.message))  # fmt: skip
        if self._debug.get_subscription_count() > 0 and result.after is not None and result.predicted_left is not None:
            image = self.head.capture().left
            picture = draw_vectors(image, t.left[None, :], after_left[None, :] if found else t.left[None, :],
                                   predicted=result.predicted_left[None, :])  # fmt: skip
            self._debug.publish(image_to_msg(picture, "bgr8", frame_id="stereo_left_optical"))


def main(args: Sequence[str] | None = None) -> int:
    """Entry point: spin the node (multi-threaded: a request blocks on the head) until Ctrl-C."""
    return spin_node(ControllerNode, NODE_NAME, args)


if __name__ == "__main__":
    raise SystemExit(main())
