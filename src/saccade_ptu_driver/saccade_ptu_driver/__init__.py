"""PTU-D46 serial protocol, transport-agnostic driver and ROS 2 driver node."""

__all__: list[str] = []
