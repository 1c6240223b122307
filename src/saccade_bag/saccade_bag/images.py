"""Decoded bag messages to numpy (kept here for the bag tools; the functions live in :mod:`saccade_ros.messages`)."""

from __future__ import annotations

from saccade_ros.messages import IMAGE_TYPES, image_from_message, joint_positions_deg, stamp_seconds

__all__ = ["IMAGE_TYPES", "image_from_message", "joint_positions_deg", "stamp_seconds"]
