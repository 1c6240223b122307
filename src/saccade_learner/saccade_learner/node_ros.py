"""Running a node process: the one ``main`` of the sim, learner and controller nodes."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node

__all__ = ["spin_node"]


def spin_node(
    make: Callable[[], Node],
    name: str,
    args: Sequence[str] | None = None,
    threads: int = 4,
    errors: tuple[type[Exception], ...] = (),
) -> int:
    """Create the node with ``make`` and spin it until Ctrl-C; a ``close()`` of the node runs at the end.

    ``threads`` > 1: a multi-threaded executor, for nodes whose requests (an action goal, a service
    call) block on the head while the subscriptions that feed the head must keep running. Exit
    status 2, with the reason on stderr, when a parameter (or one of ``errors``, e.g. a bad
    configuration file) is bad.
    """
    rclpy.init(args=args)
    try:
        try:
            node = make()
        except (ParameterException, ValueError, *errors) as error:
            print(f"{name}: bad parameter: {error}", file=sys.stderr, flush=True)
            return 2
        except KeyboardInterrupt:
            return 0
        executor: Executor = MultiThreadedExecutor(num_threads=threads) if threads > 1 else SingleThreadedExecutor()
        executor.add_node(node)
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.shutdown()
            close = getattr(node, "close", None)
            if callable(close):
                close()
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return 0
