"""Requests that survive a server's restart: the remedy for a client whose request went to a dead server.

The limitation, in rcl and DDS (not in our servers): a request that a client sends while it still
has a dead server's endpoints matched (a crash, a SIGKILL; until the server's DDS lease runs out on
the client's side: 4 s with our profile, 20 s by Fast DDS's default) is lost, and rcl says nothing:
the client's ``service_is_ready()`` / ``server_is_ready()`` is true meanwhile, whichever server is
there, and the future never completes (``tools/restart_race.py`` shows it with a plain rclpy pair).
Our servers do what a server can: a restarted node offers its services only once every client has
forgotten its predecessor (:mod:`saccade_ros.request_servers_ros`), so a request sent after the new
server's "ready" is answered. What is left is the client's part, and :class:`Requests` does it for
our own clients (the demo, the bench and fault scripts, the tests):

- wait until the server is ready;
- send, and watch the server's endpoints in the graph while waiting for the answer: when every
  server the request could have reached has left the graph and another one is there, the request is
  lost for sure: send it again, at once;
- send it again, too, when no answer came within the caller's ``timeout`` (a request lost some other
  way), up to ``attempts`` times in all; then raise ``TimeoutError`` naming the service.

An action goal is sent again with the same goal id, so a server that did take the first one refuses
the second as a duplicate; an action result is asked for again when its server is gone (a restarted
server answers ``STATUS_UNKNOWN``: the goal died with the old one). A user's own client does the same:
a timeout on every request and a retry, after waiting for the server to be ready again.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from rclpy.client import Client
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.task import Future

__all__ = ["Requests"]

_POLL_S = 0.05
_GRAPH_EVERY_S = 0.25  # how often the server endpoints are looked up in the graph while waiting


class Requests:
    """Service calls and action goals of ``node`` (spun by ``executor``, or by ``rclpy.spin_once`` on its context)."""

    def __init__(self, node: Node, executor: Executor | None = None, *, log: Callable[[str], None] | None = None) -> None:
        self.node, self.executor = node, executor
        self._log = log if log is not None else node.get_logger().warning

    def spin(self, seconds: float) -> None:
        """Spin the node for about ``seconds``."""
        deadline = time.monotonic() + seconds
        while True:
            left = deadline - time.monotonic()
            if self.executor is not None:
                self.executor.spin_once(timeout_sec=max(min(left, _POLL_S), 0.0))
            else:
                rclpy.spin_once(self.node, timeout_sec=max(min(left, _POLL_S), 0.0))
            if time.monotonic() >= deadline:
                return

    def wait_for(self, done: Callable[[], object], timeout: float, what: str) -> None:
        """Spin until ``done()`` is true; ``TimeoutError`` naming ``what`` after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                raise TimeoutError(f"{what} not within {timeout:.0f} s")
            self.spin(_POLL_S)

    def wait(self, future: Future, timeout: float, what: str) -> Any:
        """The result of ``future`` (no sending again: for one that cannot be lost, or is the caller's to retry)."""
        self.wait_for(future.done, timeout, f"an answer from {what}")
        return future.result()

    def _servers(self, service: str) -> set[bytes]:
        """The endpoints (GIDs) of the servers of ``service`` in the graph: its request readers."""
        topic = f"rq{self.node.resolve_service_name(service)}Request"
        return {bytes(info.endpoint_gid) for info in self.node.get_subscriptions_info_by_topic(topic, no_mangle=True)}

    def _answer(
        self,
        send: Callable[[], Future],
        service: str,
        ready: Callable[[], bool],
        *,
        timeout: float,
        attempts: int,
        forget: Callable[[Future], None],
        ready_timeout: float,
        resend: bool = True,
    ) -> Any:
        """Send until one of the requests is answered (see the module docstring); the answer. ``resend=False``: within
        ``timeout`` only when the server is gone (an action result, which may take long)."""
        pending: list[Future] = []
        try:
            for attempt in range(attempts):
                self.wait_for(ready, ready_timeout, f"{service} ready")
                sent_to = self._servers(service)
                pending.append(send())
                answered = self._first_answer(pending, service, sent_to, timeout)
                if answered is not None:
                    return answered.result()
                if not resend and self._servers(service) & sent_to:  # it timed out and its server is still there
                    break
                if attempt + 1 < attempts:
                    self._log(f"{service}: no answer within {timeout:.0f} s; sending the request again")
            raise TimeoutError(f"no answer from {service} to {len(pending)} request(s), {timeout:.0f} s each")
        finally:
            for future in pending:
                if not future.done():
                    forget(future)

    def _first_answer(self, pending: list[Future], service: str, sent_to: set[bytes], timeout: float) -> Future | None:
        """The first of ``pending`` answered within ``timeout`` s; ``None`` when none was, or when every server the last
        one could have reached has left the graph for another (it is lost: said, and returned at once)."""
        deadline, next_look = time.monotonic() + timeout, time.monotonic() + _GRAPH_EVERY_S
        while time.monotonic() < deadline:
            done = next((f for f in pending if f.done()), None)
            if done is not None:
                return done
            self.spin(_POLL_S)
            if time.monotonic() >= next_look:
                next_look = time.monotonic() + _GRAPH_EVERY_S
                now = self._servers(service)
                if now and not (now & sent_to):
                    self._log(f"{service}: the server the request went to is gone; sending it again to the new one")
                    return None
        return None

    def call(self, client: Client, request: Any, *, timeout: float, attempts: int = 3, ready_timeout: float = 60.0) -> Any:
        """``client``'s answer to ``request``: sent again when lost (see the module docstring); ``TimeoutError``
        when none of ``attempts`` requests is answered within ``timeout`` s. For requests that may be served twice."""
        return self._answer(
            lambda: client.call_async(request),
            client.srv_name,
            client.service_is_ready,
            timeout=timeout,
            attempts=attempts,
            forget=client.remove_pending_request,
            ready_timeout=ready_timeout,
        )

    def send_goal(
        self,
        action: ActionClient,
        goal: Any,
        *,
        feedback_callback: Callable[[Any], None] | None = None,
        timeout: float = 15.0,
        attempts: int = 3,
        ready_timeout: float = 60.0,
    ) -> ClientGoalHandle:
        """The goal handle of ``goal`` sent to ``action`` (accepted or not), sent again with the same goal id when lost."""
        goal_id = action._generate_random_uuid()  # noqa: SLF001

        def send() -> Future:
            sent: Future = action.send_goal_async(goal, feedback_callback=feedback_callback, goal_uuid=goal_id)
            return sent

        handle: ClientGoalHandle = self._answer(
            send,
            f"{action._action_name}/_action/send_goal",  # noqa: SLF001
            action.server_is_ready,
            timeout=timeout,
            attempts=attempts,
            forget=action._remove_pending_goal_request,  # noqa: SLF001
            ready_timeout=ready_timeout,
        )
        return handle

    def result(self, handle: ClientGoalHandle, *, timeout: float) -> Any:
        """The result response (``status``, ``result``) of an accepted goal within ``timeout`` s, asked for again when
        the server is gone (a restarted one answers ``STATUS_UNKNOWN``: the goal died with its server)."""
        action = handle._action_client  # noqa: SLF001
        return self._answer(
            handle.get_result_async,
            f"{action._action_name}/_action/get_result",  # noqa: SLF001
            action.server_is_ready,
            timeout=timeout,
            attempts=3,
            forget=action._remove_pending_result_request,  # noqa: SLF001
            ready_timeout=timeout,
            resend=False,
        )
