"""The matching parameters of the learner and controller nodes (the head's: :mod:`saccade_ros.head_parameters_ros`)."""

from __future__ import annotations

from rclpy.node import Node

from saccade_learner.matching import MatchOptions
from saccade_ros.parameters import ParameterTable, floats

__all__ = ["MATCH_PARAMETERS", "match_options"]


MATCH_PARAMETERS: ParameterTable = (
    ("ratio", 0.6, floats("matching: Lowe's ratio test on top of the mutual checks; 0 = the paper's checks alone", 0.0, 1.0)),
)  # fmt: skip


def match_options(node: Node) -> MatchOptions:
    """The :class:`MatchOptions` given by the ``MATCH_PARAMETERS`` of ``node`` (ratio 0: none)."""
    ratio = float(node.get_parameter("ratio").value)
    return MatchOptions(ratio=ratio if ratio > 0 else None)
