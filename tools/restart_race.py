#!/usr/bin/env python3
"""A plain rclpy service server SIGKILLed and restarted under a client that stays up: are its requests answered?

    . tools/env.sh && python tools/restart_race.py [--trials 3] [--wait-gone] [--service-delay S] [--stream-kb 300]

Nothing of the saccade packages: one ``std_srvs/Trigger`` server (a child process, plain rclpy) and
one client (this process). Both load a Fast DDS profile with a 4 s lease (``--lease``; as
``saccade_ros`` nodes do) and the server talks UDP only (``--server-transport``), as our nodes do;
the client also streams a camera-sized message to the server (``--stream-kb``; 0: none), as a
camera does to our learner. Each trial SIGKILLs the server and starts a new one at once (a
supervisor's respawn: the client keeps the dead server's endpoints until its lease runs out), waits
until the new server printed READY (its service exists) and the client's ``service_is_ready()`` is
true, then calls every 0.25 s for ``--seconds``. Each call is ``+`` (answered) or ``-`` (lost). The
server prints every request it takes, so a loss is placed: the new server never took the request.

``--wait-gone``: start the new server only after the client saw the dead one gone (the lease ran
out). ``--service-delay S``: the new server creates its service S s after its participant (a server
that waits out its predecessor's lease, as ``saccade_ros.request_servers_ros`` does).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import rclpy
from rclpy.client import Client
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger

SERVER = r"""
import sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger
rclpy.init()
node = rclpy.create_node("race_server")
node.create_subscription(Image, "race_stream", lambda m: None, QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE))
time.sleep(float(sys.argv[1]))  # the participant is up; the service comes this much later
def answer(request, response):
    print("TOOK", flush=True)
    response.success = True
    return response
node.create_service(Trigger, "race", answer)
print("READY", flush=True)
rclpy.spin(node)
"""

PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
  <participant profile_name="race" is_default_profile="true"><rtps><builtin><discovery_config>
    <leaseDuration><sec>{lease}</sec></leaseDuration><leaseAnnouncement><sec>1</sec></leaseAnnouncement>
  </discovery_config></builtin></rtps></participant>
</profiles></dds>
"""


class Server:
    """The server process and the lines it printed."""

    def __init__(self, env: dict[str, str], delay: float) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-c", SERVER, str(delay)], env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        self.lines: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.strip())

    def saw(self, word: str) -> int:
        return sum(1 for line in list(self.lines) if line == word)

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait()


def spin_until(node: Node, done: Callable[[], object], timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if done():
            return True
        rclpy.spin_once(node, timeout_sec=0.02)
    return bool(done())


def trial(node: Node, client: Client, env: dict[str, str], server: Server, args: argparse.Namespace) -> tuple[Server, int, int, str]:
    """One restart; the new server, the calls lost and made, and the line to print."""
    server.kill()
    t0 = time.monotonic()
    if args.wait_gone:
        spin_until(node, lambda: not client.service_is_ready(), 60.0)
    fresh = Server(env, args.service_delay)
    spin_until(node, lambda: client.service_is_ready() and fresh.saw("READY"), 60.0)
    ready = time.monotonic() - t0
    calls: list[tuple[float, Future]] = []
    while time.monotonic() - t0 < ready + args.seconds:
        calls.append((time.monotonic() - t0, client.call_async(Trigger.Request())))
        spin_until(node, lambda: False, 0.25)
    spin_until(node, lambda: all(f.done() for _, f in calls), 3.0)
    lost = [t for t, f in calls if not f.done()]
    for _, future in calls:
        if not future.done():
            client.remove_pending_request(future)
    pattern = " ".join(f"{t:.1f}{'+' if f.done() else '-'}" for t, f in calls)
    line = (
        f"READY {ready:.1f} s after the kill; {len(lost)} of {len(calls)} calls lost (the server took "
        f"{fresh.saw('TOOK')}); calls at s after the kill: {pattern}"
    )
    return fresh, len(lost), len(calls), line


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=3)
    p.add_argument("--seconds", type=float, default=5.0, help="how long to call after the new server's READY, s")
    p.add_argument("--wait-gone", action="store_true", help="start the new server only once the client saw the dead one gone")
    p.add_argument("--service-delay", type=float, default=0.0, help="the new server creates its service this long after its participant, s")
    p.add_argument("--stream-kb", type=int, default=300, help="the client streams a message of this size to the server [300]")
    p.add_argument("--stream-hz", type=float, default=30.0)
    p.add_argument("--lease", type=int, default=4, help="DDS lease of both participants, s [4]")
    p.add_argument("--server-transport", default="UDPv4", help="FASTDDS_BUILTIN_TRANSPORTS of the server [UDPv4]")
    p.add_argument("--domain", type=int, default=60 + os.getpid() % 40)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        profile = Path(tmp) / "lease.xml"
        profile.write_text(PROFILE.format(lease=args.lease))
        os.environ.update(ROS_DOMAIN_ID=str(args.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", FASTRTPS_DEFAULT_PROFILES_FILE=str(profile))
        env = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS=args.server_transport) if args.server_transport else dict(os.environ)
        rclpy.init()
        node = rclpy.create_node("race_client")
        client = node.create_client(Trigger, "race")
        if args.stream_kb > 0:
            stream = node.create_publisher(Image, "race_stream", QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE))
            size = args.stream_kb * 1024
            frame = Image(height=1, width=size, encoding="mono8", step=size, data=bytes(size))
            node.create_timer(1.0 / args.stream_hz, lambda: stream.publish(frame))
        server = Server(env, 0.0)
        lost = made = trials_lost = 0
        try:
            spin_until(node, lambda: client.service_is_ready() and server.saw("READY"), 30.0)
            first = client.call_async(Trigger.Request())
            if not spin_until(node, first.done, 10.0):
                print("the first server never answered", file=sys.stderr)
                return 2
            for k in range(args.trials):
                server, n_lost, n_made, line = trial(node, client, env, server, args)
                lost, made, trials_lost = lost + n_lost, made + n_made, trials_lost + bool(n_lost)
                print(f"trial {k + 1}: {line}", flush=True)
        finally:
            server.kill()
            node.destroy_node()
            rclpy.try_shutdown()
    print(
        f"{lost} of {made} calls sent after the new server's READY lost, in {trials_lost} of {args.trials} restarts "
        f"({'after the dead server was seen gone' if args.wait_gone else 'respawned at once'}; service delay "
        f"{args.service_delay:g} s; stream {args.stream_kb} kB at {args.stream_hz:g} Hz; lease {args.lease} s)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
