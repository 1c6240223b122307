"""``play``: republish a bag's messages on their topics with the recorded timing.

    play BAG [BAG ...] [--rate R] [--start-offset S] [--loop] [--topics T ...] [--exclude T ...]
         [--remap FROM:=TO ...] [--clock [HZ]] [--delay S] [--wait-for-subscribers S]
         [--decompress] [--recover]

Messages go out at their recorded (log-time) spacing divided by ``--rate``, starting ``--start-offset``
seconds into the bag, as the recorded CDR bytes (published raw: no re-serialisation). ``--clock``
publishes ``/clock`` (``rosgraph_msgs/Clock``, the bag's time) at HZ [40] so nodes run with
``use_sim_time:=true``. Each topic is published with the QoS its recorded publishers offered
(reliable/best effort, volatile/transient local). Topics whose message type is not installed, or
whose messages are not CDR with a ``ros2msg`` schema, are skipped with a warning. ``--decompress``
also republishes every ``sensor_msgs/CompressedImage`` topic ``X/compressed`` as a
``sensor_msgs/Image`` on ``X`` (as image_transport's republish does), so nodes that take raw images
can run from a bag of compressed ones. Reads bags of any rosbag2-compatible writer (ours, rosbag2,
rosbags) and, with ``--recover``, the intact part of a truncated one. A damaged chunk in the middle of
a bag is passed over, as ``python -m saccade_bag.reader recover`` does: ``play`` plays the rest and
prints each stretch it passed over (a warning when it is met, and the count at the end).
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock

from saccade_bag.qos_ros import adapted_qos, parse_offered_qos
from saccade_bag.reader import BagError, BagMessage, BagReader, DamagedBagWarning, TruncatedBagWarning
from saccade_bag.record_node import message_class
from saccade_core.validation import non_negative_number, optional, positive_number
from saccade_ros.node import StopSignals, init_ros

__all__ = ["PlayOptions", "Player", "main", "parse_remaps", "split_ros_args"]

COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"


@dataclass(frozen=True)
class PlayOptions:
    """How to play a bag."""

    rate: float = 1.0  # playback speed factor (2: twice as fast)
    start_offset: float = 0.0  # seconds into the bag
    loop: bool = False
    topics: tuple[str, ...] | None = None  # only these (None: all)
    exclude: tuple[str, ...] = ()
    remaps: tuple[tuple[str, str], ...] = ()  # (bag topic, published topic)
    clock_hz: float | None = None  # publish /clock at this rate (None: no clock)
    delay: float = 0.0  # seconds to wait after creating the publishers
    wait_for_subscribers: float = 0.0  # up to this many seconds until every publisher has a subscriber
    decompress: bool = False

    def __post_init__(self) -> None:
        positive_number("rate", self.rate)
        non_negative_number("start_offset", self.start_offset, unit="s")
        optional(positive_number, "clock_hz", self.clock_hz, unit="Hz")


def parse_remaps(items: Sequence[str]) -> tuple[tuple[str, str], ...]:
    """``["/a:=/b", ...]`` as ``(("/a", "/b"), ...)``; ``ValueError`` quoting a malformed item."""
    pairs = []
    for item in items:
        source, sep, target = item.partition(":=")
        if not sep or not source or not target:
            raise ValueError(f"remap {item!r} must look like FROM:=TO")
        pairs.append((source if source.startswith("/") else f"/{source}", target if target.startswith("/") else f"/{target}"))
    return tuple(pairs)


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """``(ours, ros)``: the arguments outside and inside ``--ros-args ... [--]`` sections.

    Unlike ``rclpy.utilities.remove_ros_args`` this keeps ``FROM:=TO`` words outside ``--ros-args``
    (rcl's deprecated remap syntax), which ``--remap`` takes as rosbag2's ``ros2 bag play`` does.
    """
    ours: list[str] = []
    ros: list[str] = []
    inside = False
    for arg in argv:
        if arg == "--ros-args":
            inside = True
            ros.append(arg)
        elif inside and arg == "--":
            inside = False
        else:
            (ros if inside else ours).append(arg)
    return ours, ros


def _image_from_compressed(data: bytes, msg_class: Any, image_class: Any) -> Any:
    """A ``sensor_msgs/Image`` (mono8 or bgr8) decoded from serialised ``CompressedImage`` bytes."""
    compressed = deserialize_message(data, msg_class)
    array = cv2.imdecode(np.frombuffer(bytes(compressed.data), np.uint8), cv2.IMREAD_UNCHANGED)
    if array is None or array.dtype != np.uint8 or array.ndim not in (2, 3):
        raise ValueError(f"cannot decode a {compressed.format!r} image of {len(compressed.data)} bytes")
    if array.ndim == 3 and array.shape[2] == 4:
        array = cv2.cvtColor(array, cv2.COLOR_BGRA2BGR)
    image = image_class()
    image.header = compressed.header
    image.height, image.width = int(array.shape[0]), int(array.shape[1])
    image.encoding = "mono8" if array.ndim == 2 else "bgr8"
    image.step = image.width * (1 if array.ndim == 2 else 3)
    image.data = np.ascontiguousarray(array).tobytes()
    return image


class Player(Node):
    """Publishes the messages of a :class:`~saccade_bag.reader.BagReader` with their recorded timing."""

    def __init__(self, reader: BagReader, options: PlayOptions, stop: threading.Event | None = None) -> None:
        super().__init__("player")
        self.reader = reader
        self.options = options
        self._stop = stop if stop is not None else threading.Event()
        self.published: dict[str, int] = {}
        self._outputs: dict[str, Any] = {}
        self._decompressors: dict[str, tuple[Any, Any, Any]] = {}  # bag topic -> (image publisher, CompressedImage, Image)
        remap = dict(options.remaps)
        for topic in reader.topics.values():
            if options.topics is not None and topic.name not in options.topics:
                continue
            if topic.name in options.exclude:
                continue
            if topic.message_encoding != "cdr" or topic.schema_encoding not in ("ros2msg", "ros2idl"):
                self.get_logger().warning(
                    f"skipping {topic.name}: {topic.message_encoding!r} messages with a {topic.schema_encoding!r} schema are not ROS 2 CDR"
                )
                continue
            try:
                cls = message_class(topic.type)
            except (ImportError, AttributeError, LookupError) as err:
                self.get_logger().warning(f"skipping {topic.name}: message type {topic.type!r} is not installed here ({err})")
                continue
            qos = adapted_qos(parse_offered_qos(topic.offered_qos_profiles))
            name = remap.get(topic.name, topic.name)
            self._outputs[topic.name] = self.create_publisher(cls, name, qos)
            self.published[name] = 0
            if options.decompress and topic.type == COMPRESSED_IMAGE and topic.name.endswith("/compressed"):
                base = remap.get(topic.name[: -len("/compressed")], topic.name[: -len("/compressed")])
                image_cls = message_class("sensor_msgs/msg/Image")
                self._decompressors[topic.name] = (self.create_publisher(image_cls, base, qos), cls, image_cls)
                self.published[base] = 0
        if not self._outputs:
            raise BagError(f"nothing to play: no playable topic among {sorted(reader.topics)}")
        self._clock_pub = self.create_publisher(Clock, "/clock", 10) if options.clock_hz is not None else None

    def _publish_clock(self, bag_ns: int) -> None:
        if self._clock_pub is not None:
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
            self._clock_pub.publish(msg)

    def _publish(self, message: BagMessage) -> None:
        pub = self._outputs.get(message.topic)
        if pub is None:
            return
        pub.publish(message.data)  # the recorded bytes, as they are
        self.published[pub.topic_name] = self.published.get(pub.topic_name, 0) + 1
        extra = self._decompressors.get(message.topic)
        if extra is not None:
            image_pub, compressed_cls, image_cls = extra
            try:
                image_pub.publish(_image_from_compressed(message.data, compressed_cls, image_cls))
                self.published[image_pub.topic_name] += 1
            except ValueError as err:
                self.get_logger().warning(f"{message.topic}: {err}")

    def wait_until_ready(self) -> None:
        """Honour ``delay`` and ``wait_for_subscribers`` before the first message."""
        deadline = time.monotonic() + self.options.wait_for_subscribers
        pubs = list(self._outputs.values()) + [p for p, _, _ in self._decompressors.values()]
        while time.monotonic() < deadline and self._alive() and not all(p.get_subscription_count() > 0 for p in pubs):
            time.sleep(0.02)
        if self.options.delay > 0:
            self._stop.wait(self.options.delay)

    def _alive(self) -> bool:
        return rclpy.ok() and not self._stop.is_set()

    def play(self) -> int:
        """Play the bag (and loop if asked); returns the number of messages published.

        Ends early, without error, when a stop is requested (SIGINT, SIGTERM: the ``stop`` event) or
        the context is shut down.
        """
        return self._play()

    def _play(self) -> int:
        total = 0
        first_ns = self.reader.start_ns + int(self.options.start_offset * 1e9)
        clock_period = None if self.options.clock_hz is None else 1.0 / self.options.clock_hz
        topics = list(self._outputs)
        while self._alive():
            wall0 = time.monotonic()
            next_clock = wall0
            before = total
            for message in self.reader.messages(topics, start_ns=first_ns):
                due = wall0 + (message.log_time_ns - first_ns) / 1e9 / self.options.rate
                while True:
                    now = time.monotonic()
                    if clock_period is not None and now >= next_clock:
                        self._publish_clock(first_ns + int((now - wall0) * self.options.rate * 1e9))
                        next_clock += clock_period
                    if now >= due:
                        break
                    wake = due if clock_period is None else min(due, next_clock)
                    if self._stop.wait(max(0.0, wake - now)):
                        return total
                if not self._alive():
                    return total
                self._publish(message)
                total += 1
            if total == before:
                self.get_logger().warning(f"no message to play after {self.options.start_offset:g} s into the bag")
                break
            if not self.options.loop:
                break
        return total


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface of ``play``."""
    parser = argparse.ArgumentParser(prog="play", description="Republish an MCAP bag's messages with their recorded timing.")
    parser.add_argument("bag", nargs="+", help="an .mcap file, split files, or a rosbag2 bag directory")
    parser.add_argument("-r", "--rate", type=float, default=1.0, help="playback speed factor [1]")
    parser.add_argument("--start-offset", type=float, default=0.0, help="start this many seconds into the bag [0]")
    parser.add_argument("-l", "--loop", action="store_true", help="play again and again")
    parser.add_argument("--topics", nargs="+", help="play only these topics")
    parser.add_argument("--exclude", nargs="+", default=[], help="do not play these topics")
    parser.add_argument("-m", "--remap", nargs="+", default=[], metavar="FROM:=TO", help="publish topic FROM on TO")
    parser.add_argument("--clock", nargs="?", type=float, const=40.0, default=None, metavar="HZ", help="publish /clock at HZ [40]")
    parser.add_argument("-d", "--delay", type=float, default=0.0, help="seconds to wait before the first message")
    parser.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S", help="wait up to S seconds for a subscriber on every topic")
    parser.add_argument("--decompress", action="store_true", help="also publish CompressedImage topics X/compressed as Image on X")
    parser.add_argument("--recover", action="store_true", help="play the intact part of a truncated bag")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``play``."""
    raw_args = list(sys.argv if argv is None else ["play", *argv])
    ours, ros_args = split_ros_args(raw_args)
    args = build_parser().parse_args(ours[1:])
    try:
        options = PlayOptions(
            rate=args.rate,
            start_offset=args.start_offset,
            loop=args.loop,
            topics=None if args.topics is None else tuple(t if t.startswith("/") else f"/{t}" for t in args.topics),
            exclude=tuple(t if t.startswith("/") else f"/{t}" for t in args.exclude),
            remaps=parse_remaps(args.remap),
            clock_hz=args.clock,
            delay=args.delay,
            wait_for_subscribers=args.wait_for_subscribers,
            decompress=args.decompress,
        )
        with warnings.catch_warnings():
            warnings.simplefilter("always", TruncatedBagWarning)
            warnings.showwarning = _show_warning
            reader = BagReader(args.bag, recover=args.recover)
    except (BagError, ValueError, OSError) as err:
        print(f"play: {err}", file=sys.stderr)
        return 2
    with StopSignals() as stop:
        init_ros([raw_args[0], *ros_args])
        return _play(reader, options, stop.event)


def _show_warning(message: Warning | str, category: type[Warning], *args: Any, **kwargs: Any) -> None:
    """A bag's warnings (truncated, damaged stretches passed over) as ``play``'s own lines, when they happen."""
    print(f"play: warning: {message}", file=sys.stderr, flush=True)


def _play(reader: BagReader, options: PlayOptions, stop: threading.Event) -> int:
    with warnings.catch_warnings():
        warnings.simplefilter("always", DamagedBagWarning)
        warnings.showwarning = _show_warning
        return _play_bag(reader, options, stop)


def _play_bag(reader: BagReader, options: PlayOptions, stop: threading.Event) -> int:
    player: Player | None = None
    try:
        player = Player(reader, options, stop)
        player.get_logger().info(
            f"playing {', '.join(map(str, reader.paths))}: {reader.message_count} messages, {reader.duration_s:.2f} s, "
            f"rate {options.rate:g}{', loop' if options.loop else ''}{', /clock' if options.clock_hz else ''}"
        )
        player.wait_until_ready()
        start = time.monotonic()
        total = player.play()
        counts = ", ".join(f"{t}: {n}" for t, n in sorted(player.published.items()))
        lost = f"; passed over {len(reader.skipped)} damaged stretch(es) of the bag" if reader.skipped else ""
        print(f"play: published {total} messages in {time.monotonic() - start:.2f} s ({counts}){lost}", flush=True)
        time.sleep(0.2)  # let the middleware deliver the last messages before the publishers go
    except BagError as err:
        print(f"play: {err}", file=sys.stderr)
        return 2
    except ExternalShutdownException:
        pass
    finally:
        if player is not None:
            player.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
