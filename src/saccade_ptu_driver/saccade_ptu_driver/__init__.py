"""PTU-D46 serial protocol, transport-agnostic driver and ROS 2 driver node."""

from .driver import PtuDriver
from .errors import (
    PtuCommandError,
    PtuConnectionError,
    PtuError,
    PtuLimitError,
    PtuProtocolError,
    PtuTimeout,
)
from .link import PtuLink
from .state import AxisInfo, PtuLimits, PtuResolution, PtuState, PtuStats
from .transport import LineReader, SerialTransport, Transport

__all__: list[str] = [
    "AxisInfo",
    "LineReader",
    "PtuCommandError",
    "PtuConnectionError",
    "PtuDriver",
    "PtuError",
    "PtuLimitError",
    "PtuLimits",
    "PtuLink",
    "PtuProtocolError",
    "PtuResolution",
    "PtuState",
    "PtuStats",
    "PtuTimeout",
    "SerialTransport",
    "Transport",
    "driver",
    "errors",
    "joint_state_ros",
    "link",
    "protocol",
    "ptu_driver_node",
    "state",
    "supervisor",
    "tracking",
    "transport",
]
