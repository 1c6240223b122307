"""The live head with a driver that publishes only joint_states, over real DDS: the range from a latched
robot_description topic or refused with what to give, the step learned from the positions, one line in the log."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest
import rclpy
from rcl_interfaces.msg import Log
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from saccade_ros.head_ros import RosHead
from saccade_ros.node import QueuedTaskAwareExecutor

pytestmark = pytest.mark.ros
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
STEP = 0.0514  # deg: the unit's half step, only the stand-in knows it
URDF = (
    '<robot name="h"><link name="a"/><link name="b"/><link name="c"/>'
    '<joint name="ptu_pan" type="revolute"><parent link="a"/><child link="b"/><limit lower="-2.0" upper="2.5" velocity="1"/></joint>'
    '<joint name="ptu_tilt" type="revolute"><parent link="b"/><child link="c"/><limit lower="-0.7" upper="0.4" velocity="1"/></joint>'
    "</robot>"
)


@pytest.fixture
def graph(ros_domain_id: int) -> Iterator[tuple[Node, Node, list[Log]]]:
    """A stand-in driver node (10 Hz joint_states walking over whole steps) and a head node, spun in one context."""
    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    executor = QueuedTaskAwareExecutor(num_threads=4, context=context)
    driver, head = (rclpy.create_node(n, context=context) for n in ("stand_in_driver", "head"))
    logs: list[Log] = []
    head.create_subscription(Log, "/rosout", logs.append, 100)
    pub = driver.create_publisher(JointState, "joint_states", 10)
    rng, ticks = np.random.default_rng(4), iter(range(10**6))
    steps = [0, 0]

    def tick() -> None:
        if next(ticks) % 3 == 0:  # a move to a whole step, then at rest there for two more samples
            steps[:] = int(rng.integers(-250, 250)), int(rng.integers(-48, 48))
        pub.publish(JointState(name=["ptu_pan", "ptu_tilt"], position=[math.radians(s * STEP) for s in steps]))

    driver.create_timer(0.1, tick)
    for node in (driver, head):
        executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    try:
        yield driver, head, logs
    finally:
        executor.shutdown()
        for node in (driver, head):
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_the_range_from_robot_description_and_the_step_from_the_positions(graph: tuple[Node, Node, list[Log]]) -> None:
    driver, head_node, logs = graph
    driver.create_publisher(String, "robot_description", LATCHED).publish(String(data=URDF))
    head = RosHead(head_node, limits_timeout=0.5, narrow_tilt=(-30.0, 20.0))
    limits = head.limits
    assert (limits.pan_min, limits.pan_max) == pytest.approx((math.degrees(-2.0), math.degrees(2.5)))
    assert (limits.tilt_min, limits.tilt_max) == (-30.0, 20.0)  # the parameter narrows the URDF's
    deadline = time.monotonic() + 10.0
    while head.limits.resolution != pytest.approx(STEP, rel=1e-9):
        assert time.monotonic() < deadline, head.limits
        time.sleep(0.1)
    time.sleep(0.3)
    lines = [m.msg for m in logs if m.name == "head"]
    assumed = [line for line in lines if line.startswith("no ptu/limits")]
    assert len(assumed) == 1 and "from the URDF's joint limits (topic robot_description) narrowed by the parameters" in assumed[0]
    assert any(line.startswith("PTU step learned from the joint_states positions: pan 0.0514 deg") for line in lines), lines


def test_without_any_range_the_head_says_what_to_give(graph: tuple[Node, Node, list[Log]]) -> None:
    _, head_node, _ = graph
    head = RosHead(head_node, limits_timeout=0.3)
    with pytest.raises(
        ValueError,
        match="no head limits: the driver publishes no ptu/limits, there is no URDF .* pan_limits_deg "
        "and tilt_limits_deg are not set: give the range in degrees",
    ):
        head.limits  # noqa: B018
    with pytest.raises(ValueError, match="outside the limits|no head limits"):
        head.move_to(1.0, 1.0)  # nothing is commanded
