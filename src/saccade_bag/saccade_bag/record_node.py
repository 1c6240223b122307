"""``record``: write ROS 2 topics to a rosbag2-compatible MCAP bag.

    record [-o OUT] [TOPIC ...] [--all] [--compression zstd|lz4|none] [--split-size MB]
           [--split-duration S] [--rosbag2] [--duration S] [--discovery-period S] [--queue N]

Subscribes with ``raw=True`` and writes the CDR bytes exactly as received (re-serialising can add
padding that other readers reject). Each topic is stored as ``ros2 bag record`` (Jazzy) stores it:
its schema, the publishers' QoS and the type hash the publishers announce (``topic_type_hash``;
where they announce none, the installed type's). Relative topic names resolve in the recorder's
namespace, :data:`DEFAULT_TOPICS` included. Topic types are discovered from the graph
(``get_topic_names_and_types``) and re-checked every ``--discovery-period`` seconds, so publishers
that start late are recorded from their first message on. A topic whose type cannot be imported or
has no installed ``.msg`` definition is skipped with a warning. Ctrl-C (SIGINT) or SIGTERM stops
the recording with the file finished (summary, indexes, footer); a recorder killed hard leaves a
truncated file whose intact part ``python -m saccade_bag.reader recover`` rescues (all but the last
chunk: at most 1 MiB or 1 s of messages).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from collections.abc import Sequence
from datetime import datetime
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from saccade_bag.qos_ros import adapted_qos, parse_offered_qos, qos_to_yaml
from saccade_bag.schemas import SchemaError, installed_type_hash, normalise_type, stringify_type_hash
from saccade_bag.writer import BagWriter
from saccade_ros.node import StopSignals, init_ros

__all__ = ["DEFAULT_TOPICS", "RecorderNode", "main", "message_class"]

DEFAULT_TOPICS = (
    "stereo/left/image_raw",
    "stereo/right/image_raw",
    "stereo/left/camera_info",
    "stereo/right/camera_info",
    "joint_states",
    "ptu/cmd",
    "ptu/limits",
    "ptu/moving",
    "ptu/arrived",
    "saccades",
)
"""Recorded when no topic is named: one head's topics, relative, so resolved in the recorder's namespace
(``record --ros-args -r __ns:=/head1`` records ``/head1/joint_states``, ...); the driver's latched ``ptu/*`` topics
are recorded transient-local, so a replay latches them again."""


def message_class(type_name: str) -> Any:
    """The Python message class of ``pkg/msg/Type``; ``ImportError``/``AttributeError`` if not installed."""
    package, _, name = normalise_type(type_name).split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class RecorderNode(Node):
    """Subscribes (raw) to the wanted topics as their publishers appear and writes every message to ``writer``."""

    def __init__(
        self,
        writer: BagWriter,
        topics: Sequence[str] | None,
        *,
        discovery_period: float = 0.5,
        queue: int = 100,
        exclude_hidden: bool = True,
    ) -> None:
        super().__init__("recorder")
        self.writer = writer
        self.queue = int(queue)
        self.exclude_hidden = exclude_hidden
        self.wanted = None if topics is None else {self._absolute(t) for t in topics}
        self.counts: dict[str, int] = {}
        self._recorded: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._started = time.monotonic()
        self._missing_reported = False
        self.discover()
        self.create_timer(discovery_period, self.discover)
        self.create_timer(0.25, self._flush_if_due)

    def _absolute(self, topic: str) -> str:
        if topic.startswith("/"):
            return topic
        namespace = self.get_namespace().rstrip("/")
        return f"{namespace}/{topic}"

    def _now_ns(self) -> int:
        return int(self.get_clock().now().nanoseconds)

    def _flush_if_due(self) -> None:
        self.writer.flush_if_due(self._now_ns())

    def _wants(self, topic: str) -> bool:
        if self.wanted is not None:
            return topic in self.wanted
        if topic.startswith("/_") or "/_" in topic:
            return not self.exclude_hidden
        return True

    def discover(self) -> None:
        """Subscribe to every wanted topic that has a publisher now (called periodically)."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self._skipped or not self._wants(topic):
                continue
            self._subscribe(topic, types)
        if self.wanted is not None and not self._missing_reported and time.monotonic() - self._started > 2.0:
            missing = sorted(self.wanted - set(self._recorded) - self._skipped)
            if missing:
                self.get_logger().info(f"no publisher yet for {missing}; they are recorded as soon as they appear")
            self._missing_reported = True

    def _type_hash(self, topic: str, msg_type: str, publishers: Sequence[Any]) -> str | None:
        """The type hash every publisher announces (as rosbag2's recorder takes it); ``""`` when they disagree (warned);
        ``None`` when none announces one (the writer then takes the installed type's)."""
        hashes = {stringify_type_hash(p.topic_type_hash.version, p.topic_type_hash.value) for p in publishers} - {""}
        if len(hashes) > 1:
            self.get_logger().warning(f"{topic}: its publishers announce different type hashes {sorted(hashes)}; recording none")
            return ""
        if not hashes:
            return None
        announced = hashes.pop()
        installed = installed_type_hash(msg_type)
        if installed and installed != announced:
            self.get_logger().warning(
                f"{topic}: the publishers' {msg_type} ({announced}) is not the installed one ({installed}) "
                "whose definition the bag stores: readers that check hashes will refuse it"
            )
        return announced

    def _subscribe(self, topic: str, types: Sequence[str]) -> None:
        if len(types) != 1:
            self.get_logger().warning(f"skipping {topic}: published with several types {list(types)}")
            self._skipped.add(topic)
            return
        msg_type = types[0]
        try:
            cls = message_class(msg_type)
        except SchemaError as err:
            self.get_logger().warning(f"skipping {topic}: {err}; only message types (pkg/msg/Type) can be recorded")
            self._skipped.add(topic)
            return
        except (ImportError, AttributeError) as err:
            self.get_logger().warning(f"skipping {topic}: message type {msg_type} is not installed here ({err})")
            self._skipped.add(topic)
            return
        publishers = self.get_publishers_info_by_topic(topic)
        if not publishers:  # a topic only subscribed to (so far, or as far as discovery has got): asked again next time
            return
        profiles = [p.qos_profile for p in publishers]
        try:
            self.writer.add_topic(
                topic, msg_type, offered_qos_profiles=qos_to_yaml(profiles), type_description_hash=self._type_hash(topic, msg_type, publishers)
            )
        except SchemaError as err:
            self.get_logger().warning(f"skipping {topic}: {err}")
            self._skipped.add(topic)
            return
        qos = adapted_qos(parse_offered_qos(qos_to_yaml(profiles)), depth=self.queue)
        self.counts[topic] = 0

        def on_message(data: bytes, info: Any) -> None:  # two parameters: rclpy passes the message info
            received = self._now_ns()
            sent = info.get("source_timestamp") if isinstance(info, dict) else None
            self.writer.write(topic, data, received, publish_time_ns=sent or received, sequence=self.counts[topic])
            self.counts[topic] += 1

        self._recorded[topic] = self.create_subscription(cls, topic, on_message, qos, raw=True)  # type: ignore[arg-type]  # rclpy passes the info to a two-parameter callback; its hints know one
        self.get_logger().info(f"recording {topic} ({normalise_type(msg_type)}, {qos.reliability.name.lower()}, {qos.durability.name.lower()})")


def _default_output(rosbag2: bool) -> str:
    stamp = datetime.now().strftime("%Y_%m_%d-%H_%M_%S")
    return f"rosbag2_{stamp}" if rosbag2 else f"rosbag2_{stamp}.mcap"


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface of ``record``."""
    parser = argparse.ArgumentParser(prog="record", description="Record ROS 2 topics to an MCAP bag (rosbag2-compatible).")
    parser.add_argument("topics", nargs="*", help=f"topics to record (default: {' '.join(DEFAULT_TOPICS)})")
    parser.add_argument("-a", "--all", action="store_true", help="record every topic (hidden ones excluded)")
    parser.add_argument("-o", "--output", help="output .mcap file, or directory with --rosbag2 (default: rosbag2_<date>[.mcap])")
    parser.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd", help="chunk compression [zstd]")
    parser.add_argument("--chunk-size", type=float, default=1.0, help="chunk size in MiB [1]")
    parser.add_argument("--split-size", type=float, help="start a new file after this many MB (1e6 bytes)")
    parser.add_argument("--split-duration", type=float, help="start a new file after this many seconds")
    parser.add_argument("--rosbag2", action="store_true", help="write a rosbag2 bag directory with metadata.yaml")
    parser.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    parser.add_argument("--discovery-period", type=float, default=0.5, help="seconds between graph checks for new publishers [0.5]")
    parser.add_argument("--queue", type=int, default=100, help="subscription queue depth [100]")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``record``."""
    raw_args = list(sys.argv if argv is None else ["record", *argv])
    args = build_parser().parse_args(remove_ros_args(raw_args)[1:])
    topics = None if args.all else (args.topics or list(DEFAULT_TOPICS))
    output = args.output or _default_output(args.rosbag2)
    try:
        writer = BagWriter(
            output,
            compression=args.compression,
            chunk_size=max(1, int(args.chunk_size * (1 << 20))),
            split_size=None if args.split_size is None else int(args.split_size * 1e6),
            split_duration=args.split_duration,
            rosbag2_dir=args.rosbag2,
        )
    except (OSError, ValueError) as err:
        print(f"record: {err}", file=sys.stderr)
        return 2
    with StopSignals() as stop:
        init_ros(raw_args)
        return _record(writer, topics, args, output, stop)


def _record(writer: BagWriter, topics: list[str] | None, args: argparse.Namespace, output: str, stop: StopSignals) -> int:
    node: RecorderNode | None = None
    try:
        node = RecorderNode(writer, topics, discovery_period=args.discovery_period, queue=args.queue)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        deadline = None if args.duration is None else time.monotonic() + args.duration
        node.get_logger().info(f"writing {output}")
        while rclpy.ok() and not stop.is_set() and (deadline is None or time.monotonic() < deadline):
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    finally:
        summary = writer.close()
        counts = ", ".join(f"{t}: {n}" for t, n in sorted(summary.message_counts.items()))
        print(
            f"record: wrote {summary.message_count} messages, {summary.bytes_written / 1e6:.2f} MB, "
            f"{summary.duration_s:.2f} s to {', '.join(map(str, summary.paths))} ({counts})",
            flush=True,
        )
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
