"""The matching parameters of the learner and controller nodes (the head's: :mod:`saccade_ros.head_parameters_ros`)."""

from __future__ import annotations

from rclpy.node import Node

from saccade_ros.parameters import ParameterTable, floats

__all__ = ["MATCH_PARAMETERS", "match_ratio"]


MATCH_PARAMETERS: ParameterTable = (("ratio", 0.6, floats("matching: Lowe's ratio test on top of the mutual checks; 0 = the paper's checks alone", 0.0, 1.0)),)


def match_ratio(node: Node) -> float | None:
    """Lowe's ratio of the ``MATCH_PARAMETERS`` of ``node`` for ``saccade_model.matching.MatchOptions`` (0: None, none)."""
    ratio = float(node.get_parameter("ratio").value)
    return ratio if ratio > 0 else None
