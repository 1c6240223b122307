"""The live head counts the settling from when the driver measured the head at its target (its stamp), over real DDS.

A stand-in driver node publishes ``joint_states`` at 50 Hz, stamped ``age`` seconds before it
publishes them (as the ptu_driver stamps the middle of its position query) and, to play a robot
whose clock runs ahead, ``skew`` seconds off the test's clock. The head must return from
``move_to`` a settle time after the measurement when the clocks agree (earlier than a settle time
after the message arrived), and never before a settle time after the arrival when it cannot trust
the driver's clock. A driver that also publishes ``ptu/arrived`` (the move's end, which its motion
profile places before the sample that finds it done) moves the start back to that end, for the move it
belongs to only: an end published for an earlier move must not shorten a later one.
"""

from __future__ import annotations

import math
import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Header

from saccade_interfaces.msg import HeadLimits
from saccade_ros.head_ros import RosHead
from saccade_ros.node import QueuedTaskAwareExecutor

pytestmark = pytest.mark.ros
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
SETTLE = 0.3  # s: long beside the scheduling noise of a loaded machine
AGE = 0.04  # s between the stand-in driver's measurement and its message
EARLY = 0.03  # s by which the move's end the stand-in reports precedes its first measurement at the target


class StandInDriver:
    """Jumps to a commanded target 0.2 s after the command; remembers when it was first measured there."""

    def __init__(self, node, skew: float, ends: str = "none") -> None:  # type: ignore[no-untyped-def]
        self.node, self.skew, self.ends = node, skew, ends  # ends: "none", "every" move, the "first" move only
        self.position, self.target, self.commanded = (0.0, 0.0), (0.0, 0.0), math.inf
        self.first_at_target: float | None = None
        self.ended_at: float | None = None  # the end it reported for the latest move (monotonic)
        self.moves = 0
        self.joints = node.create_publisher(JointState, "joint_states", 10)
        self.arrived = node.create_publisher(Header, "ptu/arrived", LATCHED)
        node.create_publisher(Bool, "ptu/moving", LATCHED).publish(Bool(data=False))
        node.create_publisher(HeadLimits, "ptu/limits", LATCHED).publish(
            HeadLimits(
                pan_min=-1.5,
                pan_max=1.5,
                tilt_min=-0.5,
                tilt_max=0.5,
                pan_resolution=math.radians(0.0129),
                tilt_resolution=math.radians(0.0129),
                pan_speed_max=1.0,
                tilt_speed_max=1.0,
            )
        )
        node.create_subscription(JointState, "ptu/cmd", self._on_command, 1)
        node.create_timer(0.02, self._tick)

    def _on_command(self, msg: JointState) -> None:
        target = (msg.position[0], msg.position[1])
        if target == self.target:  # the head sent it again (a delivery slower than its patience): the same move
            return
        self.target, self.commanded, self.first_at_target, self.ended_at = target, time.monotonic(), None, None
        self.moves += 1

    def _tick(self) -> None:
        if time.monotonic() >= self.commanded + 0.2:
            self.position = self.target
        msg = JointState(name=["ptu_pan", "ptu_tilt"], position=list(self.position))
        measured = time.monotonic() - AGE
        msg.header.stamp = (self.node.get_clock().now() + Duration(seconds=self.skew - AGE)).to_msg()
        first = self.position == self.target and self.first_at_target is None and math.isfinite(self.commanded)
        if first:
            self.first_at_target = measured  # when the first message at the target says it was measured
        self.joints.publish(msg)
        if first and (self.ends == "every" or (self.ends == "first" and self.moves == 1)):
            self.ended_at = measured - EARLY
            self.arrived.publish(Header(stamp=(self.node.get_clock().now() + Duration(seconds=self.skew - AGE - EARLY)).to_msg()))


@pytest.mark.parametrize(
    ("skew", "ends"),
    [(0.0, "none"), (0.5, "none"), (0.0, "every"), (0.5, "every"), (0.0, "first")],
    ids=["same clock", "driver clock 0.5 s ahead", "move ends reported", "move ends, clock ahead", "an earlier move's end"],
)
def test_settling_counts_from_the_measurement_and_never_before_it(skew: float, ends: str, ros_domain_id: int) -> None:
    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    executor = QueuedTaskAwareExecutor(num_threads=4, context=context)  # as the nodes spin: rclpy#1452 stalls callbacks under load
    driver_node = rclpy.create_node("stand_in_driver", context=context)
    head_node = rclpy.create_node("head", context=context)
    executor.add_node(driver_node)
    executor.add_node(head_node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        driver = StandInDriver(driver_node, skew, ends)
        head = RosHead(head_node, settle_time=SETTLE, move_timeout=10.0)
        assert head.limits.pan_max == pytest.approx(math.degrees(1.5))
        time.sleep(0.5)  # joint states flowing: the head has seen their lags
        elapsed = []
        for pan in (10.0, -5.0, 3.0, 7.0, -2.0):
            head.move_to(pan, 2.0)
            returned = time.monotonic()
            assert driver.first_at_target is not None
            start = driver.ended_at if driver.ended_at is not None else driver.first_at_target  # this move's end, if reported
            elapsed.append(returned - start)
        # a late delivery only adds to a move, so the least of them shows what the head does with a prompt one
        if skew == 0.0:  # the stamp is trusted: settled a settle time after the measurement, AGE before the message
            assert all(e >= SETTLE - 0.002 for e in elapsed), elapsed
            assert min(elapsed) <= SETTLE + AGE / 2, elapsed
        else:  # a clock it cannot trust: never sooner than a settle time after the message was sent
            assert all(e >= SETTLE + AGE - 0.002 for e in elapsed), elapsed
            assert min(elapsed) <= SETTLE + AGE + 0.05, elapsed
    finally:
        executor.shutdown()
        head_node.destroy_node()
        driver_node.destroy_node()
        rclpy.try_shutdown(context=context)
