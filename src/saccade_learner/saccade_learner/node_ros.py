"""Running a node process: the one ``main`` of the sim, learner and controller nodes."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node

__all__ = ["QueuedTaskAwareExecutor", "spin_node"]


class QueuedTaskAwareExecutor(MultiThreadedExecutor):
    """A :class:`~rclpy.executors.MultiThreadedExecutor` that does not spin on callbacks already queued.

    rclpy's executor yields an in-progress task again until a pool thread has *started* it; a task
    that is queued but not yet started comes straight back, is submitted again (and skipped by the
    task), and the wait never blocks: with 30 image messages/s an idle learner or controller burned
    10-75 % of a core, varying from run to run (ros2/rclpy#1452, fixed in later releases by #1547).
    Here the spinning thread yields the processor for a millisecond instead, so the pool thread can
    take the task.
    """

    def wait_for_ready_callbacks(self, *args: Any, **kwargs: Any) -> Any:
        while True:
            ready = super().wait_for_ready_callbacks(*args, **kwargs)
            handler = ready[0]
            queued = getattr(self, "_futures", ())
            if not (any(f is handler for f in queued) and not handler.done() and not handler.executing()):
                return ready
            time.sleep(0.001)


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
        executor: Executor = QueuedTaskAwareExecutor(num_threads=threads) if threads > 1 else SingleThreadedExecutor()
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
