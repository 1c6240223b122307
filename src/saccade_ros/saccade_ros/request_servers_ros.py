"""A node's request servers (services, action servers), offered once no client can still hold a dead predecessor's.

A node restarted after a crash (SIGKILL, a supervisor's respawn) meets clients that still have the
dead node's endpoints matched, until its DDS lease runs out on their side (4 s with
:data:`saccade_ros.node.PARTICIPANT_PROFILE`). While a client holds such a ghost, its
``service_is_ready()`` / ``server_is_ready()`` is true whatever the new server's state, and the
requests it sends are lost: the new server never takes them, also after it logged "ready" (measured
with the controller SIGKILLed and restarted at once under a running client, a request every 0.25 s:
every request of the first 1.0-2.5 s after the new server's start lost, none once the dead one's lease
had ended; ``tools/restart_race.py`` shows the same with a plain rclpy pair). The new node does not
even see that client in the graph meanwhile, so it cannot tell a restart from a first start.

:class:`RequestServers` therefore creates the servers only when the lease of any predecessor has
surely run out: :func:`~saccade_ros.node.lease_duration_s` plus :data:`LEASE_MARGIN_S` after this
process started (a predecessor died before it did), 5.5 s with our profile; a node whose start-up
takes longer than that offers them at once. A request a client sends *before* that, to the ghost, is
still lost: clients must time out and send again (:mod:`saccade_ros.requests_ros`).

Only a predecessor that died without a goodbye leaves ghosts (one that exits cleanly tells every peer
that it is gone). So each node leaves a presence file (:func:`presence_path`: per DDS domain and fully
qualified node name, under the temporary directory) while it runs and removes it when its process
exits normally; a node that finds no such file at its start had no crashed predecessor on this host
and offers its servers at once. A file left behind (SIGKILL, a power cut) means the wait above.
"""

from __future__ import annotations

import atexit
import os
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path

from rclpy.node import Node

from saccade_ros.node import lease_duration_s

__all__ = ["LEASE_MARGIN_S", "RequestServers", "presence_path", "process_age_s"]

LEASE_MARGIN_S = 1.5
"""Added to the lease: a peer checks its leases on a timer, late on a busy machine (ghosts measured gone 3.3-4.0 s after
a kill with a 4 s lease on a quiet one; with 0.5 s a request sent after "ready" was still lost at a load of 13 on 2
cores)."""


def process_age_s() -> float:
    """Seconds since this process started (Linux: ``/proc/self/stat``); 0 where that is unknown."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        return max(time.clock_gettime(time.CLOCK_BOOTTIME) - ticks / os.sysconf("SC_CLK_TCK"), 0.0)
    except (OSError, ValueError, IndexError, AttributeError):
        return 0.0


def presence_path(fully_qualified_name: str, domain_id: str | None = None) -> Path:
    """The presence file of the node ``fully_qualified_name`` (e.g. ``/head1/controller``) in DDS domain ``domain_id``
    (default: ``ROS_DOMAIN_ID``, 0 when unset) on this host."""
    domain = (os.environ.get("ROS_DOMAIN_ID", "") if domain_id is None else domain_id) or "0"
    name = fully_qualified_name.strip("/").replace("/", "~")
    return Path(tempfile.gettempdir()) / "saccade_servers" / f"domain{domain}~{name}.pid"


def _arrive(path: Path) -> bool:
    """Leave this process' presence file at ``path``; whether a predecessor's was there (it did not exit cleanly, or
    it still runs). A file that cannot be written or read counts as a predecessor's (the safe side)."""
    try:
        found = path.exists()
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"{os.getpid()}\n")
    except OSError:
        return True
    atexit.register(_leave, path, os.getpid())
    return found


def _leave(path: Path, pid: int) -> None:
    """Remove the presence file at process exit, if it is still this process' (a same-named successor's stays)."""
    try:
        if path.read_text().strip() == str(pid):
            path.unlink()
    except OSError:
        pass  # gone already, or not ours to remove


class RequestServers:
    """Creates ``makers`` (name -> a function creating that service or action server on ``node``) when it is safe:
    at once when no predecessor of the node died without a goodbye (module docstring) or this process started one
    lease (plus :data:`LEASE_MARGIN_S`) ago, else from a timer then.

    ``on_ready`` runs once they exist (the node's "ready" line). :attr:`servers` holds what the makers returned.
    """

    def __init__(
        self, node: Node, makers: Mapping[str, Callable[[], object]], *, on_ready: Callable[[], None] | None = None, lease_s: float | None = None
    ) -> None:
        self.node, self._makers, self._on_ready = node, dict(makers), on_ready
        self.servers: dict[str, object] = {}
        self.presence = presence_path(node.get_fully_qualified_name())
        crashed = _arrive(self.presence)
        wait = (lease_duration_s() if lease_s is None else lease_s) + LEASE_MARGIN_S - process_age_s()
        if not crashed or wait <= 0:
            self._create()
            return
        node.get_logger().info(
            f"offering {', '.join(self._makers)} in {wait:.1f} s, when the DDS lease of a predecessor that did not exit cleanly "
            f"({self.presence} was left behind) has surely run out on every client"
        )
        self._timer = node.create_timer(wait, self._create)

    @property
    def ready(self) -> bool:
        """Whether the servers exist."""
        return bool(self.servers)

    def _create(self) -> None:
        if self.servers:
            return
        timer = getattr(self, "_timer", None)
        if timer is not None:
            self.node.destroy_timer(timer)
        self.servers = {name: make() for name, make in self._makers.items()}
        if self._on_ready is not None:
            self._on_ready()
