"""Running a node process: the one ``main`` of the learner and controller nodes."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node

__all__ = ["spin_node"]


def spin_node(make: Callable[[], Node], name: str, args: Sequence[str] | None = None, threads: int = 4) -> int:
    """Create the node with ``make`` and spin it on a multi-threaded executor until Ctrl-C.

    Multi-threaded because a request (an action goal, a service call) blocks on the head while the
    subscriptions that feed the head must keep running. Exit status 2, with the reason on stderr,
    when a parameter is bad.
    """
    rclpy.init(args=args)
    try:
        try:
            node = make()
        except (ParameterException, ValueError) as error:
            print(f"{name}: bad parameter: {error}", file=sys.stderr, flush=True)
            return 2
        executor = MultiThreadedExecutor(num_threads=threads)
        executor.add_node(node)
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.shutdown()
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return 0
