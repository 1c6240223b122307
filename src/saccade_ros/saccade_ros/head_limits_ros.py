"""The live head's limits and step from whatever the PTU driver and the robot offer (:mod:`saccade_ros.limit_sources`).

:class:`HeadLimitsSource` follows the driver's latched ``ptu/limits`` (``saccade_interfaces/HeadLimits``)
and the latched ``robot_description`` (``std_msgs/String``, a URDF, as ``robot_state_publisher`` serves
it) or reads the URDF file ``urdf_path``, and learns each axis' step from the ``joint_states``
positions the head feeds it (:class:`saccade_ros.joint_steps.StepEstimator`). The range is settled
once ``ptu/limits`` arrives, or ``limits_timeout`` s after the driver's first ``joint_states``
without it: then the node logs one line naming what is missing and what it assumes
(:func:`saccade_ros.limit_sources.assumption_line`), and one more when the step has been learned.
Shares the head's condition variable: every method but the callbacks is called with it held.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from pathlib import Path

from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from saccade_core.head import HeadLimits
from saccade_interfaces.msg import HeadLimits as HeadLimitsMsg
from saccade_ros.joint_steps import StepEstimator
from saccade_ros.limit_sources import HeadRange, assumption_line, head_range, provisional_step
from saccade_ros.limits_ros import head_limits_from_message
from saccade_ros.urdf_limits import joint_limits_deg

__all__ = ["HeadLimitsSource"]

_LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
Pair = tuple[float, float]


class HeadLimitsSource:
    """See the module docstring. ``narrow_pan``/``narrow_tilt`` [deg]: the parameters' ranges (``None``: not given);
    ``resolution`` [deg]: the step given (``None``: the unit's or learned)."""

    def __init__(
        self,
        node: Node,
        cond: threading.Condition,
        *,
        narrow_pan: Pair | None,
        narrow_tilt: Pair | None,
        resolution: float | None,
        joint_names: Sequence[str],
        urdf_path: str = "",
        limits_timeout: float = 5.0,
        callback_group: CallbackGroup | None = None,
    ) -> None:
        self._node, self._cond = node, cond
        self._narrow = (narrow_pan, narrow_tilt)
        self._resolution = resolution
        self._names = tuple(joint_names)
        self.limits_timeout = float(limits_timeout)
        self._unit: HeadLimits | None = None
        self._urdf: tuple[Pair, Pair] | None = None
        self._urdf_origin = ""
        if urdf_path:
            try:
                text = Path(urdf_path).expanduser().read_text(encoding="utf-8")
            except OSError as error:
                raise ValueError(f"urdf_path {urdf_path!r} cannot be read: {error}") from error
            self._set_urdf(text, f"urdf_path {urdf_path}")
        self._steps = (StepEstimator(), StepEstimator())
        self._logged_step: float | None = None  # the learned step last logged
        self._grid_warned = False
        self._range: HeadRange | None = None
        self.first_state: float | None = None  # monotonic time of the driver's first joint_states
        self.motion_reports = False  # whether the driver publishes ptu/moving or ptu/arrived (the head tells)
        node.create_subscription(HeadLimitsMsg, "ptu/limits", self._on_limits, _LATCHED, callback_group=callback_group)
        if not urdf_path:
            node.create_subscription(String, "robot_description", self._on_description, _LATCHED, callback_group=callback_group)

    # --- callbacks ----------------------------------------------------------------------------

    def _set_urdf(self, text: str, origin: str) -> None:
        limits = joint_limits_deg(text, self._names)  # ValueError naming the joint
        self._urdf = ((limits[0].lower, limits[0].upper), (limits[1].lower, limits[1].upper))
        self._urdf_origin = origin

    def _on_description(self, msg: String) -> None:
        try:
            with self._cond:
                self._set_urdf(msg.data, "topic robot_description")
                self._cond.notify_all()
        except ValueError as error:
            self._node.get_logger().warning(f"robot_description ignored: {error}")

    def _on_limits(self, msg: HeadLimitsMsg) -> None:
        try:
            unit = head_limits_from_message(msg)
        except ValueError as error:
            self._node.get_logger().warning(f"ptu/limits ignored: {error}")
            return
        with self._cond:
            self._unit = unit
            self._cond.notify_all()

    def observe(self, position: Sequence[float], now: float) -> None:
        """A measured state ``(pan, tilt)`` [deg] at monotonic ``now`` (the cond held): the step learns from it."""
        if self.first_state is None:
            self.first_state = now
        for estimator, value in zip(self._steps, position, strict=True):
            estimator.add(value)
        if not self._grid_warned and self._given_step() is None and not all(e.quantised for e in self._steps):
            self._grid_warned = True
            self._node.get_logger().warning(
                "the joint_states positions lie on no grid of PTU steps (an interpolating or "
                "noisy driver): the step cannot be learned from them; give resolution_deg"
            )
        learned = self.learned_step
        if (
            self._range is not None
            and self._given_step() is None
            and learned is not None
            and not (self._logged_step is not None and math.isclose(learned, self._logged_step, rel_tol=1e-6))
        ):
            again = "" if self._logged_step is None else f" (revised from {self._logged_step:.6g} deg)"
            self._logged_step = learned
            axes = ", ".join(f"{n} {e.step:.6g} deg" for n, e in zip(("pan", "tilt"), self._steps, strict=True) if e.step)
            self._node.get_logger().info(f"PTU step learned from the joint_states positions: {axes}{again}")

    # --- what the head asks -------------------------------------------------------------------

    @property
    def learned_step(self) -> float | None:
        """The coarser axis' step learned from the positions [deg] (one axis' if only one has moved), or ``None``."""
        steps = [e.step for e in self._steps if e.step is not None]
        return max(steps) if steps else None

    def _given_step(self) -> float | None:
        if self._resolution is not None:
            return self._resolution
        return self._unit.resolution if self._unit is not None else None

    @property
    def step(self) -> float | None:
        """The unit's step [deg]: given, from ``ptu/limits``, or learned; ``None`` while none is known."""
        given = self._given_step()
        return given if given is not None else self.learned_step

    def ready(self, now: float) -> bool:
        """Whether the range can be settled now: ``ptu/limits`` came, or the wait for it after the first joint state is over."""
        return self._unit is not None or (self.first_state is not None and now >= self.first_state + self.limits_timeout)

    def deadline(self) -> float:
        """Monotonic time at which :meth:`ready` turns true without ``ptu/limits`` (``inf`` before the first joint state)."""
        return self.first_state + self.limits_timeout if self.first_state is not None else math.inf

    def limits(self) -> HeadLimits:
        """The head's limits now (call once :meth:`ready`): the range settled at the first call (``ValueError`` naming
        what to give when there is none), with the step known now or :func:`provisional_step`."""
        if self._range is None:
            self._range = head_range(self._unit, self._urdf, self._urdf_origin, *self._narrow)
            if self._unit is None:
                self._node.get_logger().info(assumption_line(self.limits_timeout, self._range, self._step_words(), self.motion_reports))
                self._logged_step = self.learned_step
        step = self.step
        return self._range.with_step(step if step is not None else provisional_step(self._range))

    def _step_words(self) -> str:
        if self._resolution is not None:
            return f"{self._resolution:g} deg from the parameter resolution_deg"
        learned = self.learned_step
        if learned is not None:
            return f"learned from the joint_states positions ({learned:.6g} deg)"
        assert self._range is not None
        return (
            f"to be learned from the joint_states positions once the head has moved ({provisional_step(self._range):.3g} "
            "deg until then; give resolution_deg if the driver's positions are not whole steps)"
        )
