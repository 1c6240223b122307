"""The ``learner`` node: exploratory saccades over the live graph, and training of the forward model.

Action ``learner/explore`` (saccade_interfaces/Explore): runs :func:`saccade_learner.explorer.explore`
through a :class:`~saccade_ros.head_ros.RosHead`, appending every saccade durably to the sample
set (resumed if it exists) and sending feedback per saccade; cancel stops after the current saccade.
A saccade that yields no motion vector (a covered or blind camera, frames without texture) is not
recorded: the feedback and the result count it (``saccades_empty``), its ``Saccade`` message has
``success`` false and says why, and ``max_empty_saccades`` of them in a row stop the run.
Service ``learner/train`` (saccade_interfaces/Train): fits the forward model on a sample set
(:func:`saccade_model.training.train_forward_model`) and writes the model file atomically.
Topics: ``saccades`` (saccade_interfaces/Saccade, one per saccade), ``learner/debug_image``
(sensor_msgs/Image bgr8: the motion vectors of the latest saccade, like the paper's Fig. 2).

Parameter ``observe`` (settable at run time, ``ros2 param set /learner observe true``): learn from
saccades someone else makes, e.g. a bag being played (``play``) or another node driving the PTU.
The node then segments ``joint_states``, ``ptu/cmd`` and the ``observe_left_topic`` /
``observe_right_topic`` images into saccades (:class:`~saccade_learner.observer_ros.RosObserver`,
the same rules as ``learn_from_bag --segmentation joint_states``) and appends them to ``dataset``
like explored ones; explore goals are refused meanwhile. Setting it back to false ends the stream:
the last saccade is completed, the sample set closed.
"""

from __future__ import annotations

import math
import os
import shutil
import threading
import warnings
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image

from saccade_core.saccade_record import SaccadeRecord
from saccade_interfaces.action import Explore
from saccade_interfaces.msg import Saccade
from saccade_interfaces.srv import Train
from saccade_learner.collector import SaccadeCollector
from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import ExplorationResult, ExplorationStep, explore
from saccade_learner.observer_ros import RawPair, RosObserver
from saccade_learner.segmentation import ObservedSaccade, SettleCriteria
from saccade_model.forward_model import ModelFileError
from saccade_model.guided import DEFAULT_GUIDED
from saccade_model.matching import FeatureExtractor, MatchOptions
from saccade_model.samples import (
    RepairedRecordWarning,
    SampleSet,
    SampleSetError,
    SampleSetMetadata,
    SampleSetWriter,
    TornRecordWarning,
)
from saccade_model.training import Plausibility, train_forward_model
from saccade_model.visualize import draw_vectors
from saccade_ros.endpoints import RELIABLE, EndpointTable, action, publishes, service, subscribes
from saccade_ros.head_parameters_ros import HEAD_PARAMETERS, log_outcome, ros_head
from saccade_ros.head_ros import HEAD_ENDPOINTS, HeadTimeout
from saccade_ros.images_ros import pair_image_msg
from saccade_ros.matching_params_ros import MATCH_PARAMETERS, match_ratio
from saccade_ros.messages import pan_tilt_rad
from saccade_ros.node import release_memory_soon, spin_node
from saccade_ros.parameters import ParameterTable, declare, floats, ints, text
from saccade_ros.request_servers_ros import RequestServers
from saccade_ros.saccade_msg_ros import saccade_msg
from saccade_ros.sandbox import PathRefused, request_path, writable_path

__all__ = ["ENDPOINTS", "LearnerNode", "PARAMETERS", "main"]

NODE_NAME = "learner"

PARAMETERS: ParameterTable = (
    *HEAD_PARAMETERS,
    *MATCH_PARAMETERS,
    (
        "guided_matching",
        True,
        text(
            "matching: look at each saccade a second time where its own geometry says the partners are (on each "
            "pair's stereo curve, where the saccade's fitted map predicts), unique among those candidates by "
            "Lowe's 0.8; false: the whole-image unique matches alone"
        ),
    ),
    ("dataset", "data/explore.samples", text("sample set the explore action appends to (relative: to the working directory)")),
    ("model_path", "data/forward.model", text("where learner/train writes the model file")),
    (
        "data_dir",
        "",
        text(
            "the only directory an explore goal's or a train request's dataset may name (files inside it; an "
            "explore goal: a '.samples' file in it or in a directory that exists in it, not the model's "
            "files, not one another writer appends to); empty: the directory of 'dataset'",
            read_only=True,
        ),
    ),
    ("max_dataset_mb", 4096.0, floats("largest sample set a train request may name, MB", 1.0, 1e6)),
    ("rig", "", text("rig name recorded in the sample set's metadata")),
    ("scene", "", text("scene name recorded in the sample set's metadata")),
    ("n_candidates", 50, ints("exploration: random candidate states per saccade (eq. 5)", 1, 10000)),
    (
        "box_side_deg",
        0.0,
        floats(
            "exploration: side of the candidate box around the current state, deg; 0: the field of view, learned from the motion vectors (the paper: 50)",
            0.0,
            360.0,
        ),
    ),
    ("bandwidth_deg", 1.0, floats("exploration: kernel width of the visited-state density (eq. 4), deg", 0.01, 90.0)),
    ("random_seed", 0, ints("seed of the exploration planner and of K-means", 0, 2**31 - 1)),
    (
        "max_empty_saccades",
        5,
        ints(
            "exploration: this many saccades in a row that yield no motion vector (views without "
            "features: a covered or blind camera, a surface without texture) stop the run; none "
            "of them is recorded",
            1,
            100000,
        ),
    ),
    (
        "pipeline_depth",
        1,
        ints(
            "exploration: saccades whose SIFT and matching may still run while the head makes the next "
            "move (the planner sees a saccade's motion vectors depth + 1 saccades later); 2 hides "
            "SIFT behind moves shorter than it (a fast unit on a busy computer)",
            1,
            8,
        ),
    ),
    ("heldout_fraction", 0.1, floats("train: fraction of the last saccades held out for the RMS check", 0.0, 0.9)),
    (
        "max_heldout_median_deg",
        0.2,
        floats("train: a model whose median held-out error exceeds this is refused (the previous one kept), deg", 0.001, 30.0, read_only=False),
    ),
    ("max_heldout_p90_deg", 1.8, floats("train: a model whose 90th-percentile held-out error exceeds this is refused, deg", 0.001, 90.0, read_only=False)),
    (
        "observe",
        False,
        text(
            "learn from saccades someone else makes (a played bag, another node): segment joint_states, "
            "ptu/cmd and the observe_*_topic images into saccades and append them to dataset",
            read_only=False,
        ),
    ),
    ("observe_left_topic", "stereo/left/image_raw", text("observe: left images (sensor_msgs/Image; .../compressed: CompressedImage)")),
    ("observe_right_topic", "stereo/right/image_raw", text("observe: right images (same type as the left ones)")),
    ("observe_settle_s", 0.1, floats("observe: the joints must rest this long before a stereo pair is a view, s", 0.0, 10.0)),
    ("observe_tolerance_deg", 1e-3, floats("observe: joint states within this of a run's first one count as resting, deg", 0.0, 10.0)),
)

ENDPOINTS: EndpointTable = (
    *HEAD_ENDPOINTS,
    publishes("saccades", "saccade_interfaces/msg/Saccade", RELIABLE.format(depth=10), "every exploratory (or observed) saccade, its motion vectors included"),
    publishes(
        "learner/debug_image",
        "sensor_msgs/msg/Image",
        RELIABLE.format(depth=1),
        "the matched motion vectors of the latest saccade drawn on its left image (the paper's Fig. 2)",
    ),
    action("learner/explore", "saccade_interfaces/action/Explore", "explore N saccades, appending to dataset; feedback per saccade"),
    service(
        "learner/train",
        "saccade_interfaces/srv/Train",
        "prototypes and the forward model from the sample set, written to model_path; held-out and training RMS",
    ),
    subscribes("joint_states", "sensor_msgs/msg/JointState", RELIABLE.format(depth=50), "observe: the states to segment", "observe true"),
    subscribes("ptu/cmd", "sensor_msgs/msg/JointState", RELIABLE.format(depth=50), "observe: the targets someone else commands", "observe true"),
    subscribes("stereo/left/image_raw", "sensor_msgs/msg/Image", RELIABLE.format(depth=20), "observe: observe_left_topic", "observe true"),
    subscribes("stereo/right/image_raw", "sensor_msgs/msg/Image", RELIABLE.format(depth=20), "observe: observe_right_topic", "observe true"),
)
"""Topics, services and actions (``saccade_ros.endpoints``; docs/nodes.md is made from this and :data:`PARAMETERS`)."""


class LearnerNode(Node):  # one class past ~300 lines: a method per callback of one node's many topics, services and parameters,
    # each short; the work itself is in the modules it calls
    """See the module docstring. A thin adapter with one short method per ROS callback (the explore goal and its
    execution, ``learner/train``, parameter changes, observing on and off): the exploration is
    :func:`~saccade_learner.explorer.explore`, the training :func:`saccade_model.training.train_forward_model`, the observing
    :class:`_Observation`; what stays here is their wiring to topics, services and files."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__(NODE_NAME, **kwargs)  # type: ignore[arg-type]
        declare(self, PARAMETERS)
        p = self.get_parameter
        self.head = ros_head(self)
        self.match_options = MatchOptions(ratio=match_ratio(self))
        self.guided = DEFAULT_GUIDED if bool(self.get_parameter("guided_matching").value) else None
        self._planner: ExplorationPlanner | None = None  # made at the first goal: the unit's limits are known then
        self._busy = threading.Lock()
        self._stopping = False  # set by close(): an exploration in progress ends
        self._saccades = self.create_publisher(Saccade, "saccades", 10)
        self._debug = self.create_publisher(Image, "learner/debug_image", 1)
        self._observing: _Observation | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(0.2, self._append_observed, callback_group=MutuallyExclusiveCallbackGroup())
        if p("observe").value:
            self._start_observing()
        # offered once no client can still hold a crashed predecessor's endpoints (saccade_ros.request_servers_ros)
        self._servers = RequestServers(
            self,
            {
                "learner/explore": lambda: ActionServer(
                    self,
                    Explore,
                    "learner/explore",
                    self._execute,
                    goal_callback=self._on_goal,
                    cancel_callback=lambda _: CancelResponse.ACCEPT,
                    callback_group=MutuallyExclusiveCallbackGroup(),
                ),
                "learner/train": lambda: self.create_service(Train, "learner/train", self._on_train, callback_group=MutuallyExclusiveCallbackGroup()),
            },
            on_ready=lambda: self.get_logger().info(
                f"ready: learner/explore appends to {self._path('dataset')}, learner/train writes {self._path('model_path')}"
            ),
        )

    def _path(self, name: str, override: str = "", *, read: bool = False) -> Path:
        """The parameter's path, or ``override`` from a request: then only inside ``data_dir`` (:class:`PathRefused`)."""
        configured = Path(os.path.expanduser(str(self.get_parameter(name).value))).absolute()
        if not override:
            return configured
        limit = int(float(self.get_parameter("max_dataset_mb").value) * 1e6)
        return request_path(self._data_dir(), override, read=read, max_bytes=limit)

    def _data_dir(self) -> str:
        return str(self.get_parameter("data_dir").value) or str(self._path("dataset").parent)

    def _explore_path(self, requested: str) -> Path:
        """Where an explore goal appends: ``dataset``, or the sample set the goal names, a file in the data directory (or a
        directory that exists in it) whose name ends in ``.samples``, not the model's files, not one another writer is
        appending to (:class:`PathRefused` naming the rule)."""
        model = self._path("model_path")
        path = (
            writable_path(self._data_dir(), requested, suffix=".samples", reserved=(model, model.with_name(model.name + ".previous")))
            if requested
            else self._path("dataset")
        )
        try:
            SampleSetWriter.check_appendable(path)
        except SampleSetError as error:
            raise PathRefused(str(error)) from error
        return path

    # --- explore --------------------------------------------------------------------------------

    def _on_goal(self, goal: Explore.Goal) -> GoalResponse:
        if self._observing is not None:
            self.get_logger().warning("refusing an explore goal: observing (set 'observe' to false first)")
            return GoalResponse.REJECT
        if self._busy.locked():
            self.get_logger().warning("refusing an explore goal: a run is in progress")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _execute(self, goal_handle: ServerGoalHandle) -> Explore.Result:
        goal: Explore.Goal = goal_handle.request
        result = Explore.Result(dataset=goal.dataset)
        try:
            path = self._explore_path(goal.dataset)
        except PathRefused as error:
            result.message = f"refused: {error}"
            self.get_logger().warning(f"explore goal {result.message}")
            goal_handle.abort()
            return result
        result.dataset = str(path)
        progress = _Progress()  # also when the run fails: what it appended
        with self._busy:
            try:
                run = self._explore_into(path, goal_handle, progress)
            except (HeadTimeout, SampleSetError, ValueError, OSError) as error:
                result.saccades_done, result.saccades_empty, result.samples = progress.done, progress.empty, progress.samples
                result.rejected = progress.rejected
                why = f" (no joint_states for {self.head.silence_s:.1f} s: is the PTU driver running?)" if self.head.silence_s > 2.0 else ""
                result.message = f"exploration failed after {progress.done} saccades (saved in {path}): {error}{why}"
                self.get_logger().error(result.message)
                goal_handle.abort()
                return result
        result.saccades_done, result.saccades_empty, result.samples = run.n_saccades, run.n_empty, progress.samples
        result.rejected = progress.rejected
        counts = self.head.image_counts
        images = (
            f"images since start: {counts['left']} left + {counts['right']} right in {counts['pairs']} pairs, "
            f"{counts['missing']} stream frames missing, {counts['asked_again']} captures asked again"
        )
        matched = progress.samples - progress.before + progress.rejected
        share = (
            f" ({progress.rejected} of the {matched} matches of this run not explained by their saccade, {progress.rejected / matched:.1%}: not kept)"
            if matched
            else ""
        )
        result.success, result.message = run.success, f"{run.message}; {progress.samples} motion vectors in {path}{share}; {images}"
        result.message += "".join(f"; {note}" for note in progress.notes)
        log_outcome(self.get_logger(), run.success, f"explore: {run.message}", "warning")
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.succeed()
        release_memory_soon()  # the exploration's SIFT buffers, while the head rests
        return result

    def _explore_into(self, path: Path, goal_handle: ServerGoalHandle, progress: _Progress) -> ExplorationResult:
        """The exploration of one goal, appended to the sample set at ``path`` (resumed if it exists)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        resume = path.exists()
        with _file_notes(self.get_logger(), progress.notes):
            existing = SampleSet.load(path) if resume else None
        visited = existing.states if existing is not None else None
        progress.samples = progress.before = existing.n_samples if existing is not None else 0
        if existing is not None and existing.n_samples:  # the exploration box follows the motion already seen
            self.planner.observe(existing.inputs, existing.outputs, self.head.image_size)
        p = self.get_parameter
        metadata = SampleSetMetadata(rig=str(p("rig").value), scene=str(p("scene").value), seed=int(p("random_seed").value))

        def report(step: ExplorationStep, done: int, empty: int, samples: int) -> None:
            self._publish_saccade(step)
            pan, tilt = pan_tilt_rad(step.motion.state_after.as_array())
            goal_handle.publish_feedback(
                Explore.Feedback(
                    saccades_done=done,
                    saccades_empty=empty,
                    samples=samples,
                    last_saccade_samples=len(step.motion),
                    last_saccade_rejected=step.record.n_rejected,
                    pan=pan,
                    tilt=tilt,
                )
            )

        def on_saccade(step: ExplorationStep) -> None:
            # the messages are built and sent on their own thread, in order, while the head makes the next
            # move: building a Saccade message of some 300 motion vectors takes a millisecond or two
            progress.samples += len(step.motion)
            progress.rejected += step.record.n_rejected
            progress.done += step.recorded
            progress.empty += not step.recorded
            if not step.recorded:
                self.get_logger().warning(
                    f"explore: a saccade to ({step.target.pan:.2f}, {step.target.tilt:.2f}) deg yielded no motion vectors, not recorded: {step.empty_reason}"
                )
            reporter.submit(report, step, progress.done, progress.empty, progress.samples).add_done_callback(self._report_failed)

        with _file_notes(self.get_logger(), progress.notes):
            writer = SampleSetWriter(path, None if resume else metadata, resume=resume)
        with writer, ThreadPoolExecutor(1, thread_name_prefix="learner_report") as reporter:
            return explore(
                self.head,
                int(goal_handle.request.saccades),
                self.planner,
                writer=writer,
                match_options=self.match_options,
                guided=self.guided,
                visited=visited,
                on_saccade=on_saccade,
                depth=int(p("pipeline_depth").value),
                max_empty=int(p("max_empty_saccades").value),
                should_stop=lambda: goal_handle.is_cancel_requested or self._stopping,
            )

    def _report_failed(self, future: Future[None]) -> None:
        """Log a saccade's report that failed (its record is in the sample set all the same)."""
        error = future.exception()
        if error is not None:
            self.get_logger().error(f"publishing a saccade's message or feedback failed: {type(error).__name__}: {error}")

    def _publish_saccade(self, step: ExplorationStep) -> None:
        size = step.motion.image_size
        message = (
            f"{len(step.motion)} motion vectors ({step.record.n_rejected} not explained)"
            if step.recorded
            else f"no motion vectors, not recorded: {step.empty_reason}"
        )
        self._saccades.publish(
            saccade_msg(
                step.record,
                size,
                start_stamp=step.before.stamp,
                end_stamp=step.after.stamp,
                command_stamp=step.command_stamp,
                success=step.recorded,
                message=message,
                frame_id=str(self.get_parameter("base_frame_id").value),
            )
        )
        if self._debug.get_subscription_count() > 0:
            picture = draw_vectors(step.after_pair.left, step.motion.left_before, step.motion.left_after)
            self._debug.publish(pair_image_msg(picture, "bgr8", step.after_pair))  # the after image's stamp and frame

    # --- observe --------------------------------------------------------------------------------

    def _on_set_parameters(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name != "observe":
                continue
            want = bool(parameter.value)
            if want and self._observing is None:
                if self._busy.locked():
                    return SetParametersResult(successful=False, reason="an exploration run is in progress")
                try:
                    self._start_observing()
                except (SampleSetError, ValueError, OSError) as error:
                    return SetParametersResult(successful=False, reason=f"cannot observe: {error}")
            elif not want and self._observing is not None:
                self._stop_observing()
        return SetParametersResult(successful=True)

    @property
    def planner(self) -> ExplorationPlanner:
        """The exploration planner within the head's limits (waits for the driver's ``ptu/limits`` once)."""
        if self._planner is None:
            p = self.get_parameter
            self._planner = ExplorationPlanner(
                self.head.limits,
                n_candidates=p("n_candidates").value,
                box_side=float(p("box_side_deg").value) or "auto",
                bandwidth=p("bandwidth_deg").value,
                random_state=p("random_seed").value,
            )
        return self._planner

    def _start_observing(self) -> None:
        p = self.get_parameter
        path = self._path("dataset")
        path.parent.mkdir(parents=True, exist_ok=True)
        resume = path.exists()
        if resume:
            with _file_notes(self.get_logger(), []):
                SampleSet.load(path)  # refuse a broken sample set now, not at the first saccade
        metadata = SampleSetMetadata(rig=str(p("rig").value), scene=str(p("scene").value), seed=int(p("random_seed").value), extra={"source": "observed"})

        def open_writer(size: tuple[int, int] | None) -> SampleSetWriter:
            return SampleSetWriter(path, None if resume else replace(metadata, image_size=size), resume=resume)

        criteria = SettleCriteria(tolerance_deg=float(p("observe_tolerance_deg").value), settle_s=float(p("observe_settle_s").value))
        self._observing = _Observation(self, path, criteria, open_writer, self._publish_observed)
        self.get_logger().info(
            f"observing: saccades seen on joint_states, ptu/cmd, {p('observe_left_topic').value} and {p('observe_right_topic').value} are appended to {path}"
        )

    def _stop_observing(self) -> None:
        observation, self._observing = self._observing, None
        if observation is None:
            return
        n = observation.close()
        seen = observation.observer.segmenter
        empty = observation.collector.n_empty
        self.get_logger().info(
            f"observing stopped: {n} saccades appended to {observation.path} ({seen.n_joint_states} joint states, "
            f"{seen.n_pairs} stereo pairs and {seen.n_views} settled views seen"
            f"{f'; {empty} saccades without motion vectors not recorded' if empty else ''})"
        )

    def _append_observed(self) -> None:
        observation = self._observing
        if observation is not None:
            observation.collector.append_done()

    def _publish_observed(self, record: SaccadeRecord, start_stamp: float, image_size: tuple[int, int]) -> None:
        recorded = record.n_samples > 0  # one without motion vectors is not recorded
        message = f"observed: {record.n_samples} motion vectors" if recorded else "observed: no motion vectors, not recorded"
        self._saccades.publish(
            saccade_msg(
                record,
                image_size,
                start_stamp=start_stamp,
                end_stamp=record.stamp,
                success=recorded,
                message=message,
                frame_id=str(self.get_parameter("base_frame_id").value),
            )
        )

    def close(self) -> None:
        """When the node stops: end an exploration in progress (every saccade made is kept) and an observation."""
        self._stopping = True
        self.head.close()
        self._stop_observing()

    # --- train ----------------------------------------------------------------------------------

    def _on_train(self, request: Train.Request, response: Train.Response) -> Train.Response:
        try:
            dataset = self._path("dataset", request.dataset, read=True)
        except FileNotFoundError:
            response.success, response.message = False, f"no sample set {request.dataset!r} in the data directory: explore first"
            return response
        except PathRefused as error:
            response.success, response.message = False, f"refused: {error}"
            self.get_logger().warning(f"train request {response.message}")
            return response
        model_path = self._path("model_path")
        if not self._busy.acquire(blocking=False):
            response.success, response.message = False, "refused: an exploration run is in progress"
            return response
        try:
            _check_train_request(request)
            notes: list[str] = []
            with _file_notes(self.get_logger(), notes):
                samples = SampleSet.load(dataset)
            trained = train_forward_model(
                samples,
                n_prototypes=int(request.prototypes),
                n_neighbours=int(request.neighbours),
                kernel_scale=float(request.kernel_scale),
                heldout_fraction=float(self.get_parameter("heldout_fraction").value),
                random_state=int(self.get_parameter("random_seed").value),
                plausibility=Plausibility(
                    max_median_error_deg=float(self.get_parameter("max_heldout_median_deg").value),
                    max_p90_error_deg=float(self.get_parameter("max_heldout_p90_deg").value),
                ),
            )
            response.samples, response.rejected_fraction = trained.n_samples, trained.rejected_fraction
            response.train_rms, response.heldout_rms = trained.train_rms, trained.heldout_rms
            if not trained.plausible:  # a model that cannot centre is never written: the controller keeps the one it has
                raise _Refused(trained.message + (f"; {model_path} left as it was" if model_path.exists() else "; no model written"))
            kept = _keep_previous(model_path)
            written = trained.model.save(model_path)
        except _Refused as refused:
            response.success, response.message = False, str(refused)
        except FileNotFoundError:
            response.success, response.message = False, f"no sample set at {dataset}: explore first or name one in 'dataset'"
        except (SampleSetError, ModelFileError, ValueError, OSError) as error:
            response.success, response.message = False, f"training failed: {error}"
        else:
            response.model_path = str(written)
            response.success, response.message = True, trained.message + (f"; the previous model kept as {kept}" if kept else "")
            response.message += "".join(f"; {note}" for note in notes)
        finally:
            self._busy.release()
            release_memory_soon()  # the training's temporaries (K-means, trees) back to the system
        log_outcome(self.get_logger(), response.success, response.message, "error")
        return response


@dataclass
class _Progress:
    """What an explore goal has appended so far (its feedback, and its result when it fails)."""

    samples: int = 0  # motion vectors in the sample set
    before: int = 0  # of them, there before this goal
    done: int = 0  # saccades recorded
    empty: int = 0  # saccades that yielded no motion vectors
    rejected: int = 0  # matches of this goal not explained by their saccade (not kept)
    notes: list[str] = field(default_factory=list)  # what reading or resuming the sample set found


class _Refused(Exception):
    """A trained model that the held-out check refused (its message says why)."""


class _Observation:
    """One observe run: the observer feeding the collector, views' features shared between consecutive saccades."""

    def __init__(
        self,
        node: LearnerNode,
        path: Path,
        criteria: SettleCriteria,
        open_writer: Callable[[tuple[int, int] | None], SampleSetWriter],
        publish: Callable[[SaccadeRecord, float, tuple[int, int]], None],
    ) -> None:
        p = node.get_parameter
        self.path, self._publish = path, publish
        self.collector = SaccadeCollector(
            FeatureExtractor(), node.match_options, open_writer=open_writer, on_saccade=self._appended, keep_records=False, guided=node.guided
        )
        self._starts: deque[float] = deque()  # start stamps of the saccades handed to the collector, in order
        self._logger = node.get_logger()
        self.observer = RosObserver(
            node,
            self._on_saccade,
            criteria=criteria,
            joint_names=list(p("joint_names").value),
            left_topic=str(p("observe_left_topic").value),
            right_topic=str(p("observe_right_topic").value),
        )

    def _appended(self, index: int, record: SaccadeRecord) -> None:
        assert self.collector.image_size is not None  # set by the views of this record
        self._publish(record, self._starts.popleft(), self.collector.image_size)

    def _on_saccade(self, saccade: ObservedSaccade[RawPair]) -> None:
        self._starts.append(saccade.before.stamp)
        try:
            self.collector.observed(saccade, RawPair.decode)
        except ValueError as error:
            self._starts.pop()
            self._logger.warning(f"observe: saccade ending at {saccade.after.stamp:.3f} s skipped: {error}")

    def close(self) -> int:
        """Finish the stream, append every saccade, close the sample set; returns how many were appended."""
        try:
            self.observer.finish()
            self.collector.finish()
        finally:
            self.collector.close()
        return self.collector.n_records


@contextmanager
def _file_notes(logger: Any, notes: list[str]) -> Iterator[None]:
    """What reading or resuming a sample set said (a torn last record dropped, a damaged frame field kept or mended):
    each warning is logged and kept in ``notes`` for the answer; other warnings pass on."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    for warning in caught:
        if issubclass(warning.category, (TornRecordWarning, RepairedRecordWarning)):
            notes.append(str(warning.message))
            logger.warning(str(warning.message))
        else:
            warnings.warn_explicit(warning.message, warning.category, warning.filename, warning.lineno)


def _keep_previous(model_path: Path) -> Path | None:
    """Keep the model a train request is about to replace (anyone on the domain may call train): copied to
    ``<model_path>.previous``, one generation; returns that path, or ``None`` when there was none."""
    if not model_path.is_file():
        return None
    previous = model_path.with_name(model_path.name + ".previous")
    shutil.copyfile(model_path, previous)
    return previous


def _check_train_request(request: Train.Request) -> None:
    """Refuse train requests whose numbers have no meaning, naming the value (``ValueError``)."""
    if int(request.neighbours) < 1:
        raise ValueError(f"neighbours must be at least 1 (D, the prototypes each prediction is made from), got {request.neighbours}")
    if not (math.isfinite(request.kernel_scale) and request.kernel_scale > 0):
        raise ValueError(f"kernel_scale must be a positive number (r of eq. 8, relative to the neighbours' distances), got {request.kernel_scale}")


def main(args: Sequence[str] | None = None) -> int:
    """Entry point: spin the node (multi-threaded: a request blocks on the head) until Ctrl-C."""
    return spin_node(LearnerNode, NODE_NAME, args)


if __name__ == "__main__":
    raise SystemExit(main())
