"""An in-test rclpy node (own context and domain) for talking to node processes over real DDS.

Requests go through :class:`saccade_ros.requests_ros.Requests` (:func:`requests`): one sent to a server
that has died or is restarting is sent again, as every client of ours does.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from saccade_ros.requests_ros import Requests

__all__ = ["client_node", "requests", "spin_until"]


@contextmanager
def client_node(name: str, domain_id: int) -> Iterator[tuple[Node, SingleThreadedExecutor]]:
    """A node in a fresh rclpy context on ``domain_id`` (loopback discovery only)."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def spin_until(executor: SingleThreadedExecutor, done: Callable[[], Any], timeout: float) -> bool:
    """Spin until ``done()`` is truthy or ``timeout`` seconds pass; return whether it became true."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if done():
            return True
        executor.spin_once(timeout_sec=0.05)
    return bool(done())


def requests(node: Node, executor: SingleThreadedExecutor) -> Requests:
    """Service calls, action goals and results of ``node`` over ``executor``, sent again when lost (a server's restart)."""
    return Requests(node, executor)
