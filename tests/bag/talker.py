"""Test publisher for the bag tests: images, joint states and Saccade records with contents derived from their index.

Message ``i`` of every topic has header stamp ``(1000 + i) s + i ns``; its image on the ``k``-th image
topic is ``expected_image(i + 100000 k)``
(seeded noise, 640x480 mono8 by default), its joint state ``expected_joint_positions(i)`` and its
Saccade the fields of ``expected_saccade_fields(i)``, so a test can rebuild what was published from
the stamp alone. Waits (up to 30 s) until every publisher has a subscriber, then publishes ``--count``
ticks at ``--rate`` Hz (0: until stopped), then lingers ``--linger`` seconds and exits.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import Image, JointState

from saccade_interfaces.msg import MotionVector, Saccade


def expected_image(i: int, width: int = 640, height: int = 480) -> np.ndarray:
    """The image published at index ``i``."""
    return np.random.default_rng(i).integers(0, 256, (height, width), dtype=np.uint8)


def expected_joint_positions(i: int) -> list[float]:
    """The joint positions [rad] published at index ``i``."""
    return [0.001 * i, -0.002 * i]


def expected_saccade_fields(i: int) -> dict[str, object]:
    """Fields of the Saccade published at index ``i``."""
    return {"start_pan": 0.01 * i, "target_tilt": -0.5 + i, "n_vectors": i % 4, "message": f"saccade {i}"}


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--images", nargs="*", default=["/stereo/left/image_raw"])
    parser.add_argument("--joint-states", default="/joint_states", help="'' for none")
    parser.add_argument("--saccades", default="/saccades", help="'' for none")
    parser.add_argument("--unknown", default="", help="also publish an action feedback message (no .msg schema) here")
    parser.add_argument("--count", type=int, default=20)
    parser.add_argument("--rate", type=float, default=20.0)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--linger", type=float, default=1.0)
    parser.add_argument("--no-wait", action="store_true", help="publish at once, without waiting for subscribers")
    args = parser.parse_args(remove_ros_args(sys.argv)[1:])
    rclpy.init()
    node = rclpy.create_node("bag_test_talker")
    try:
        pubs: list[tuple[str, object]] = [(f"image{k}", node.create_publisher(Image, topic, 10)) for k, topic in enumerate(args.images)]
        if args.joint_states:
            pubs.append(("joint_states", node.create_publisher(JointState, args.joint_states, 10)))
        if args.saccades:
            pubs.append(("saccades", node.create_publisher(Saccade, args.saccades, 10)))
        unknown = None
        if args.unknown:
            from saccade_interfaces.action import Explore

            unknown = node.create_publisher(Explore.Impl.FeedbackMessage, args.unknown, 10)
        deadline = time.monotonic() + 30.0
        while rclpy.ok() and not args.no_wait and time.monotonic() < deadline and not all(p.get_subscription_count() > 0 for _, p in pubs):  # type: ignore[attr-defined]
            time.sleep(0.05)
        print("talker: publishing", flush=True)
        period = 1.0 / args.rate
        start = time.monotonic()
        i = 0
        while rclpy.ok() and (args.count == 0 or i < args.count):
            sec, nanosec = 1000 + i, i
            for kind, pub in pubs:
                if kind == "joint_states":
                    msg: object = JointState(name=["ptu_pan", "ptu_tilt"], position=expected_joint_positions(i))
                elif kind == "saccades":
                    f = expected_saccade_fields(i)
                    msg = Saccade(
                        start_pan=float(f["start_pan"]),
                        target_tilt=float(f["target_tilt"]),
                        message=str(f["message"]),  # type: ignore[arg-type]
                        motion_vectors=[MotionVector(left_before_x=float(k), right_after_y=float(i)) for k in range(int(f["n_vectors"]))],  # type: ignore[call-overload]
                    )
                else:  # image k of tick i: expected_image(i + 100000 k), so a stereo pair is two different images
                    k = int(kind[len("image") :])
                    data = expected_image(i + 100_000 * k, args.width, args.height).tobytes()
                    msg = Image(height=args.height, width=args.width, encoding="mono8", step=args.width, data=data)
                msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec  # type: ignore[attr-defined]
                msg.header.frame_id = kind  # type: ignore[attr-defined]
                pub.publish(msg)  # type: ignore[attr-defined]
            if unknown is not None:
                unknown.publish(Explore.Impl.FeedbackMessage())
            i += 1
            delay = start + i * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        print(f"talker: done {i}", flush=True)
        time.sleep(args.linger)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
