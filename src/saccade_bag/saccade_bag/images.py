"""Decoded bag messages to numpy (kept here for the bag tools; the functions live in :mod:`saccade_learner.message_images`)."""

from __future__ import annotations

from saccade_learner.message_images import IMAGE_TYPES, image_from_message, joint_positions_deg, stamp_seconds

__all__ = ["IMAGE_TYPES", "image_from_message", "joint_positions_deg", "stamp_seconds"]
