"""The shared head types validate themselves at the boundary (saccade_core, no ROS)."""

from __future__ import annotations

import math

import pytest

from saccade_core.head import HeadError, HeadLimits, HeadTimeout


def test_limits_refuse_what_is_no_range_and_name_it() -> None:
    limits = HeadLimits(-90.0, 90.0, -47.0, 31.0, 0.0129)
    assert limits.contains(0.0, 31.0) and not limits.contains(0.0, 31.5) and limits.clip(100.0, -50.0) == (90.0, -47.0)
    assert HeadLimits(-10.0, 10.0, 5.0, 5.0, 0.05).clip(0.0, 9.0) == (0.0, 5.0)  # a fixed axis is one state
    for bad, words in (
        ((10.0, -10.0, -5.0, 5.0, 0.01), "pan_min <= pan_max"),
        ((-10.0, 10.0, -5.0, 5.0, 0.0), "resolution must be > 0 deg per step"),
        ((-10.0, math.nan, -5.0, 5.0, 0.01), "finite"),
        ((-10.0, 10.0, -5.0, math.inf, 0.01), "finite"),
    ):
        with pytest.raises(ValueError, match=words) as error:
            HeadLimits(*bad)
        assert "HeadLimits(pan_min=" in str(error.value)  # the values are in the message


def test_head_errors_are_what_callers_already_catch() -> None:
    assert issubclass(HeadTimeout, TimeoutError) and issubclass(HeadError, ValueError)
    from saccade_ros.head_ros import HeadError as LiveHeadError

    assert LiveHeadError is HeadError  # the live head raises the shared types
