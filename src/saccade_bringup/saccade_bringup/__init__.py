"""Bring-up of the saccade graph: process management, the one-command bring-up and the end-to-end demo."""

__all__ = [
    "bringup",
    "demo",
    "graph",
    "offline_demo",
]
