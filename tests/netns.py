"""Two "hosts" on this machine: network namespaces joined by a veth pair, DDS over UDP only (no shared memory).

:func:`two_hosts` makes a ``robot`` and a ``workstation`` namespace with addresses from a private
range used only inside them, optionally shapes the link with ``tc ... tbf``, and removes both
namespaces when the ``with`` block ends, also when it fails. It raises :class:`Unavailable` with the
reason when the machine cannot do it (not root, no ``ip netns``, a kernel that refuses ``tbf``), for
the caller to skip.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

__all__ = ["Hosts", "Unavailable", "two_hosts"]


class Unavailable(RuntimeError):
    """Network namespaces or traffic shaping cannot be used here (the reason is the message)."""


@dataclass(frozen=True)
class Hosts:
    robot: str  # namespace names
    workstation: str
    robot_address: str
    workstation_address: str

    def prefix(self, host: str) -> tuple[str, ...]:
        """The command prefix that runs a process on ``host`` ("robot" or "workstation")."""
        return ("ip", "netns", "exec", self.robot if host == "robot" else self.workstation)


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


def dds_env(env: dict[str, str]) -> dict[str, str]:
    """DDS over UDPv4 only (Fast DDS would otherwise use shared memory across the namespaces) and discovery on the subnet."""
    out = dict(env)
    out["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
    out["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    return out


@contextmanager
def two_hosts(rate: str | None = None, *, tag: int | None = None) -> Iterator[Hosts]:
    """A robot and a workstation namespace joined by a veth pair; ``rate`` (``"100mbit"``) shapes the robot's side."""
    if os.geteuid() != 0:
        raise Unavailable("network namespaces need root")
    if shutil.which("ip") is None:
        raise Unavailable("no `ip` command (iproute2)")
    n = (os.getpid() if tag is None else tag) % 10000
    subnet = 10 + n % 240
    hosts = Hosts(f"sacr{n}", f"sacw{n}", f"10.214.{subnet}.1", f"10.214.{subnet}.2")
    robot_if, ws_if = f"sacvr{n}", f"sacvw{n}"
    made: list[str] = []
    try:
        for ns in (hosts.robot, hosts.workstation):
            result = _ip("netns", "add", ns, check=False)
            if result.returncode != 0:
                raise Unavailable(f"`ip netns add` refused: {result.stderr.strip()}")
            made.append(ns)
        _ip("link", "add", robot_if, "type", "veth", "peer", "name", ws_if)
        _ip("link", "set", robot_if, "netns", hosts.robot)
        _ip("link", "set", ws_if, "netns", hosts.workstation)
        for ns, dev, address in ((hosts.robot, robot_if, hosts.robot_address), (hosts.workstation, ws_if, hosts.workstation_address)):
            _ip("-n", ns, "addr", "add", f"{address}/24", "dev", dev)
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "link", "set", dev, "up", "multicast", "on")
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)  # DDS discovery is multicast
        if rate is not None:
            for ns, dev in ((hosts.robot, robot_if), (hosts.workstation, ws_if)):
                shaped = subprocess.run(
                    ["ip", "netns", "exec", ns, "tc", "qdisc", "add", "dev", dev, "root", "tbf", "rate", rate, "burst", "256kbit", "latency", "50ms"],
                    capture_output=True,
                    text=True,
                    check=False,
                )
                if shaped.returncode != 0:
                    raise Unavailable(f"`tc qdisc add ... tbf rate {rate}` refused: {shaped.stderr.strip()}")
        yield hosts
    finally:
        for ns in made:  # deleting a namespace deletes its end of the veth pair, and so the pair
            _ip("netns", "del", ns, check=False)
