"""``saccade_interfaces/HeadLimits`` (``ptu/limits``: radians) <-> the core's degrees.

The driver builds the message from what the unit reported (:func:`limits_message`); every head that
drives the unit reads it back as :class:`~saccade_core.head.HeadLimits` (:func:`head_limits_from_message`).
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time

from saccade_core.head import HeadLimits
from saccade_core.units import degrees, radians
from saccade_interfaces.msg import HeadLimits as HeadLimitsMsg

__all__ = ["head_limits_from_message", "limits_message"]


def limits_message(
    pan_deg: tuple[float, float],
    tilt_deg: tuple[float, float],
    resolution_deg: tuple[float, float],
    speed_max_deg: tuple[float, float],
    stamp: Time | None = None,
) -> HeadLimitsMsg:
    """The ``ptu/limits`` message of ranges ``(min, max)``, steps ``(pan, tilt)`` and speed bounds ``(pan, tilt)``, degrees."""
    r = radians
    msg = HeadLimitsMsg(
        pan_min=r(pan_deg[0]),
        pan_max=r(pan_deg[1]),
        tilt_min=r(tilt_deg[0]),
        tilt_max=r(tilt_deg[1]),
        pan_resolution=r(resolution_deg[0]),
        tilt_resolution=r(resolution_deg[1]),
        pan_speed_max=r(speed_max_deg[0]),
        tilt_speed_max=r(speed_max_deg[1]),
    )
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def head_limits_from_message(msg: HeadLimitsMsg) -> HeadLimits:
    """The head's limits in degrees (the coarser axis's step as the resolution); ``ValueError`` quoting the values when the
    message holds no range of states."""
    values = [msg.pan_min, msg.pan_max, msg.tilt_min, msg.tilt_max, msg.pan_resolution, msg.tilt_resolution]
    if not (
        all(math.isfinite(v) for v in values)
        and msg.pan_min < msg.pan_max
        and msg.tilt_min < msg.tilt_max
        and msg.pan_resolution > 0
        and msg.tilt_resolution > 0
    ):
        raise ValueError(f"not a range of states: {values}")
    d = degrees
    return HeadLimits(d(msg.pan_min), d(msg.pan_max), d(msg.tilt_min), d(msg.tilt_max), d(max(msg.pan_resolution, msg.tilt_resolution)))
