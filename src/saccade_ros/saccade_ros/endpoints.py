"""Endpoint tables: the topics, services and actions of a node, declared once beside its ``PARAMETERS`` table.

Each node module lists its endpoints as an ``ENDPOINTS`` tuple of :class:`Endpoint` rows (the head's
shared ones come from :data:`saccade_ros.head_ros.HEAD_ENDPOINTS`, a camera's from
:func:`camera_endpoints`). ``tools/gen_node_reference.py`` writes ``docs/nodes.md`` from these tables
and the parameter tables, and a test compares each table with what the running node really
publishes, subscribes and serves. Relative names resolve in the node's namespace. Pure: no ROS.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

__all__ = [
    "KINDS",
    "LATCHED",
    "RELIABLE",
    "SENSOR",
    "Endpoint",
    "EndpointTable",
    "action",
    "camera_endpoints",
    "publishes",
    "service",
    "subscribes",
]

KINDS = ("publishes", "subscribes", "service", "action")

LATCHED = "reliable, transient local (latched), keep last 1"
RELIABLE = "reliable, volatile, keep last {depth}"
SENSOR = "keep last 5, volatile; reliable writer (image_reliability: best_effort for a sensor-data writer)"


@dataclass(frozen=True)
class Endpoint:
    """One topic, service or action of a node: ``kind`` (one of :data:`KINDS`), name, interface type, QoS (topics),
    what it carries, and ``when``: the parameter setting it exists under (``""``: always)."""

    kind: str
    name: str
    type: str
    description: str
    qos: str = ""
    when: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if self.type.count("/") != 2:
            raise ValueError(f"type must be 'package/msg|srv|action/Name', got {self.type!r}")


EndpointTable = Sequence[Endpoint]


def publishes(name: str, type_: str, qos: str, description: str, when: str = "") -> Endpoint:
    """A published topic."""
    return Endpoint("publishes", name, type_, description, qos, when)


def subscribes(name: str, type_: str, qos: str, description: str, when: str = "") -> Endpoint:
    """A subscribed topic."""
    return Endpoint("subscribes", name, type_, description, qos, when)


def service(name: str, type_: str, description: str) -> Endpoint:
    """A service the node serves."""
    return Endpoint("service", name, type_, description)


def action(name: str, type_: str, description: str) -> Endpoint:
    """An action the node serves."""
    return Endpoint("action", name, type_, description)


def camera_endpoints(trigger_when: str) -> tuple[Endpoint, ...]:
    """A stereo camera's topics (:class:`saccade_ros.image_transport_ros.CameraPublisher` per side, camera_info,
    the capture requests it answers ``trigger_when``)."""
    rows: list[Endpoint] = []
    for side in ("left", "right"):
        rows += [
            publishes(f"stereo/{side}/image_raw", "sensor_msgs/msg/Image", SENSOR, f"the {side} image of each pair (both with one stamp)"),
            publishes(
                f"stereo/{side}/image_raw/compressed",
                "sensor_msgs/msg/CompressedImage",
                SENSOR,
                f"the {side} image, PNG or JPEG (compressed_format), encoded only while subscribed",
            ),
            publishes(
                f"stereo/{side}/camera_info",
                "sensor_msgs/msg/CameraInfo",
                RELIABLE.format(depth=10),
                f"the {side} camera's calibration, with each image's stamp",
            ),
        ]
    rows.append(
        subscribes(
            "stereo/trigger", "std_msgs/msg/Header", RELIABLE.format(depth=1), "a request for one pair, exposed at or after the request's stamp", trigger_when
        )
    )
    return tuple(rows)
