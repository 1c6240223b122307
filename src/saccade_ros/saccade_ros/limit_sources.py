"""Where the live head's reachable states and step come from, and the one line that says so. Pure (no ROS).

The range, first found first: the driver's ``ptu/limits`` (the unit's own, read by our driver), the
URDF's joint limits (``urdf_path`` or the ``robot_description`` topic), the parameters
``pan_limits_deg``/``tilt_limits_deg`` (degrees). Parameters given beside one of the first two narrow
it. The step: ``resolution_deg`` when given, else the unit's (``ptu/limits``), else learned from the
``joint_states`` positions (:class:`saccade_ros.joint_steps.StepEstimator`); until it is learned the
head uses :func:`provisional_step`, a ten-thousandth of its smaller range, and judges settling
without it.
"""

from __future__ import annotations

from dataclasses import dataclass

from saccade_core.head import HeadLimits

__all__ = ["PROVISIONAL_STEP_FRACTION", "HeadRange", "assumption_line", "head_range", "provisional_step"]

PROVISIONAL_STEP_FRACTION = 1e-4  # of the smaller range side: the step until the positions show the unit's

Pair = tuple[float, float]


@dataclass(frozen=True)
class HeadRange:
    """Reachable ``pan``/``tilt`` ``(min, max)`` [deg] and what they came from (``origin``, in words)."""

    pan: Pair
    tilt: Pair
    origin: str

    def with_step(self, step: float) -> HeadLimits:
        """These ranges with the unit's step [deg]."""
        return HeadLimits(self.pan[0], self.pan[1], self.tilt[0], self.tilt[1], step)


def _narrowed(pan: Pair, tilt: Pair, origin: str, narrow_pan: Pair | None, narrow_tilt: Pair | None) -> HeadRange:
    new_pan = (max(pan[0], narrow_pan[0]), min(pan[1], narrow_pan[1])) if narrow_pan else pan
    new_tilt = (max(tilt[0], narrow_tilt[0]), min(tilt[1], narrow_tilt[1])) if narrow_tilt else tilt
    if not (new_pan[0] < new_pan[1] and new_tilt[0] < new_tilt[1]):
        raise ValueError(
            f"the narrowing pan {narrow_pan}, tilt {narrow_tilt} deg leaves nothing of {origin}: "
            f"pan [{pan[0]:.3f}, {pan[1]:.3f}], tilt [{tilt[0]:.3f}, {tilt[1]:.3f}] deg"
        )
    if narrow_pan or narrow_tilt:
        origin += " narrowed by the parameters pan_limits_deg/tilt_limits_deg"
    return HeadRange(new_pan, new_tilt, origin)


def head_range(unit: HeadLimits | None, urdf: tuple[Pair, Pair] | None, urdf_origin: str, narrow_pan: Pair | None, narrow_tilt: Pair | None) -> HeadRange:
    """The head's range from the first source there is (see the module docstring); ``ValueError`` naming every way to
    give one when there is none, ``ValueError`` when the parameters leave nothing of the unit's or the URDF's range."""
    if unit is not None:
        return _narrowed((unit.pan_min, unit.pan_max), (unit.tilt_min, unit.tilt_max), "ptu/limits", narrow_pan, narrow_tilt)
    if urdf is not None:
        return _narrowed(urdf[0], urdf[1], f"the URDF's joint limits ({urdf_origin})", narrow_pan, narrow_tilt)
    if narrow_pan is None or narrow_tilt is None:
        missing = " and ".join(n for n, v in (("pan_limits_deg", narrow_pan), ("tilt_limits_deg", narrow_tilt)) if v is None)
        raise ValueError(
            f"no head limits: the driver publishes no ptu/limits, there is no URDF (parameter urdf_path or topic "
            f"robot_description) and {missing} {'is' if ' and ' not in missing else 'are'} not set: give the "
            "range in degrees, e.g. pan_limits_deg:=[-90.0,90.0] tilt_limits_deg:=[-47.0,31.0]"
        )
    return HeadRange(narrow_pan, narrow_tilt, "the parameters pan_limits_deg/tilt_limits_deg")


def provisional_step(span: HeadRange) -> float:
    """The step used until the unit's is known [deg]: :data:`PROVISIONAL_STEP_FRACTION` of the smaller range side."""
    return PROVISIONAL_STEP_FRACTION * min(span.pan[1] - span.pan[0], span.tilt[1] - span.tilt[0])


def assumption_line(waited_s: float, span: HeadRange, step: str, motion_reports: bool) -> str:
    """The one line a node logs when the driver publishes no ``ptu/limits``: what is missing and what it assumes."""
    settle = "" if motion_reports else "; settling judged from joint_states alone (no ptu/moving, ptu/arrived)"
    return (
        f"no ptu/limits from the PTU driver within {waited_s:g} s of its first joint_states: using pan "
        f"[{span.pan[0]:g}, {span.pan[1]:g}] deg, tilt [{span.tilt[0]:g}, {span.tilt[1]:g}] deg from {span.origin}; "
        f"step: {step}{settle}"
    )
