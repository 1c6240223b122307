"""QoS at the ROS boundary of the bag tools: rosbag2's ``offered_qos_profiles`` YAML and the adapted QoS.

Like rosbag2, the recorder subscribes with a QoS every recorded publisher can serve (reliable only
if all publishers are reliable, transient-local only if all are), stores the publishers' offered
profiles with the topic (rosbag2 metadata format 9: a YAML list, policies by name; format 8's integers are read too), and the player
publishes with the same adapted QoS, so latched topics stay latched and best-effort ones stay cheap.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import yaml
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["adapted_qos", "parse_offered_qos", "qos_to_yaml"]

_ENUMS: Mapping[str, Any] = {
    "history": HistoryPolicy,
    "reliability": ReliabilityPolicy,
    "durability": DurabilityPolicy,
    "liveliness": LivelinessPolicy,
}


def _time(duration: Duration) -> dict[str, int]:
    ns = int(duration.nanoseconds)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_to_yaml(profiles: Iterable[QoSProfile]) -> str:
    """rosbag2's ``offered_qos_profiles`` text (format 9: policies by name, as Jazzy writes it) for the publishers'
    ``profiles``; ``""`` for none."""
    docs = [
        {
            "history": p.history.name.lower(),
            "depth": int(p.depth),
            "reliability": p.reliability.name.lower(),
            "durability": p.durability.name.lower(),
            "deadline": _time(p.deadline),
            "lifespan": _time(p.lifespan),
            "liveliness": p.liveliness.name.lower(),
            "liveliness_lease_duration": _time(p.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(p.avoid_ros_namespace_conventions),
        }
        for p in profiles
    ]
    return yaml.safe_dump(docs, sort_keys=False).strip() if docs else ""


def _policy(enum: Any, value: Any) -> Any:
    if isinstance(value, str):
        return enum[value.upper()]
    return enum(int(value))


def parse_offered_qos(text: str | Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The recorded profiles as dicts of rclpy policies (format 8 integers or format 9 names); bad entries are skipped."""
    try:
        docs = yaml.safe_load(text) if isinstance(text, str) else list(text)
    except yaml.YAMLError:
        return []
    if not isinstance(docs, list):
        return []
    profiles = []
    for doc in docs:
        if not isinstance(doc, Mapping):
            continue
        try:
            profile = {key: _policy(enum, doc[key]) for key, enum in _ENUMS.items() if key in doc}
        except (KeyError, ValueError, TypeError):
            continue
        profile["depth"] = int(doc.get("depth", 0) or 0)
        profiles.append(profile)
    return profiles


def adapted_qos(offered: Sequence[Mapping[str, Any]], depth: int = 10) -> QoSProfile:
    """A QoS compatible with every offered profile (dicts as :func:`parse_offered_qos` returns; empty: reliable, volatile)."""
    reliable = all(p.get("reliability", ReliabilityPolicy.RELIABLE) == ReliabilityPolicy.RELIABLE for p in offered)
    latched = bool(offered) and all(p.get("durability") == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(int(depth), max((int(p.get("depth", 0)) for p in offered), default=0)),
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
