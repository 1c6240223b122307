"""Helpers of the node tests: collecting subscriptions, stamps, parameter and Trigger service calls, log lines."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue, SetParametersResult
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosclient import requests
from rosproc import ros_env
from std_srvs.srv import Trigger

__all__ = [
    "LATCHED",
    "Collector",
    "call",
    "get_parameters",
    "log_lines",
    "run_to_exit",
    "set_parameters",
    "stamp_ns",
    "trigger",
    "wait_for_path",
]

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Collector:
    """A subscription callback that keeps every message with its arrival time (``time.monotonic()``)."""

    def __init__(self) -> None:
        self.items: list[tuple[float, Any]] = []

    def __call__(self, msg: Any) -> None:
        self.items.append((time.monotonic(), msg))

    @property
    def messages(self) -> list[Any]:
        return [m for _, m in self.items]

    def since(self, t: float) -> list[Any]:
        """Messages that arrived after monotonic time ``t``."""
        return [m for arrived, m in self.items if arrived > t]

    @property
    def last(self) -> Any:
        return self.items[-1][1] if self.items else None


def stamp_ns(msg: Any) -> int:
    """A message header's stamp in nanoseconds."""
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def wait_for_path(path: Path, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not os.path.lexists(path):
        assert time.monotonic() < deadline, f"{path} did not appear within {timeout} s"
        time.sleep(0.02)


def call(node: Node, executor: SingleThreadedExecutor, srv_type: Any, name: str, request: Any, timeout: float = 15.0, attempts: int = 1) -> Any:
    """One service call (:func:`rosclient.requests`: sent again when the server it went to is gone). ``attempts > 1``
    also re-sends a request unanswered for ``timeout / attempts`` s (for idempotent services only)."""
    client = node.create_client(srv_type, name)
    try:
        return requests(node, executor).call(client, request, timeout=timeout / attempts, attempts=attempts, ready_timeout=timeout)
    except TimeoutError as error:
        raise AssertionError(f"{name}: {error}") from error
    finally:
        node.destroy_client(client)


def trigger(node: Node, executor: SingleThreadedExecutor, name: str, timeout: float = 15.0) -> Trigger.Response:
    return call(node, executor, Trigger, name, Trigger.Request(), timeout)


def _value(value: object) -> ParameterValue:
    if isinstance(value, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    if isinstance(value, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    if isinstance(value, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(value))


def set_parameters(node: Node, executor: SingleThreadedExecutor, target: str, **values: object) -> list[SetParametersResult]:
    request = SetParameters.Request(parameters=[Parameter(name=k, value=_value(v)) for k, v in values.items()])
    return list(call(node, executor, SetParameters, f"/{target}/set_parameters", request, attempts=3).results)


def get_parameters(node: Node, executor: SingleThreadedExecutor, target: str, names: Sequence[str]) -> dict[str, object]:
    response = call(node, executor, GetParameters, f"/{target}/get_parameters", GetParameters.Request(names=list(names)), attempts=3)
    out: dict[str, object] = {}
    for name, value in zip(names, response.values, strict=True):
        out[name] = {
            ParameterType.PARAMETER_BOOL: value.bool_value,
            ParameterType.PARAMETER_INTEGER: value.integer_value,
            ParameterType.PARAMETER_DOUBLE: value.double_value,
            ParameterType.PARAMETER_STRING: value.string_value,
            ParameterType.PARAMETER_STRING_ARRAY: list(value.string_array_value),
        }.get(value.type)
    return out


def log_lines(rosout: Collector, node_name: str) -> list[str]:
    """Messages of ``node_name`` seen on ``/rosout``."""
    return [m.msg for m in rosout.messages if isinstance(m, Log) and m.name == node_name]


def run_to_exit(args: Sequence[str], domain_id: int, timeout: float = 30.0) -> subprocess.CompletedProcess[str]:
    """Run ``python args...`` to its end (a node expected to refuse to start); output merged."""
    return subprocess.run([sys.executable, *args], env=ros_env(domain_id), capture_output=True, text=True, timeout=timeout, check=False)
