"""A peer that dies without a goodbye (SIGKILL) must neither stall the others nor linger as a ghost, over real DDS.

Faults the fault matrix found: with Fast DDS's shared memory a SIGKILLed image subscriber stalled
the sim's image stream to every subscriber for good (eProsima/Fast-DDS#5469); a SIGKILLed server
stayed "ready" for its clients for Fast DDS's 20 s lease, every request sent to it lost; and a server
respawned at once lost the requests of a running client until the dead one's lease was over. Our
nodes talk UDP, announce a 4 s lease (``saccade_ros.node.init_ros``) and offer their services once a
predecessor's lease is surely over (``saccade_ros.request_servers_ros``); our clients send a lost
request again (``saccade_ros.requests_ros``).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from node_helpers import Collector
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosclient import client_node, requests, spin_until
from rosproc import node_process, ros_env
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger

from saccade_bringup.graph import Graph, simulated_graph
from saccade_interfaces.srv import CenterFeature
from saccade_ros.requests_ros import Requests

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RELIABLE = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
# A plain rclpy subscriber (Fast DDS defaults: shared memory and UDP), as a user's viewer would be.
SUBSCRIBER = """
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
rclpy.init()
node = rclpy.create_node("viewer")
node.create_subscription(Image, "stereo/left/image_raw", lambda m: None, QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE))
print("subscribed", flush=True)
rclpy.spin(node)
"""


def test_a_killed_subscriber_stalls_no_one_and_a_killed_server_is_seen_gone_within_seconds(tmp_path: Path, ros_domain_id: int) -> None:
    link = tmp_path / "ptu"
    sim = ["-m", "saccade_sim.sim_node", "--ros-args", "-p", f"pty_link:={link}", "-p", "rate_hz:=15.0"]
    driver = ["-m", "saccade_ptu_driver.ptu_driver_node", "--ros-args", "-p", f"port:={link}"]
    env = {k: v for k, v in ros_env(ros_domain_id).items() if k != "FASTDDS_BUILTIN_TRANSPORTS"}
    with node_process(sim, ros_domain_id), node_process(driver, ros_domain_id) as driver_proc, client_node("crash_probe", ros_domain_id) as (node, executor):
        images = Collector()
        node.create_subscription(Image, "stereo/left/image_raw", images, RELIABLE)
        halt = node.create_client(Trigger, "ptu/halt")
        viewer = subprocess.Popen([sys.executable, "-c", SUBSCRIBER], env=env, start_new_session=True, stdout=subprocess.PIPE, text=True)
        try:
            assert viewer.stdout is not None and viewer.stdout.readline().strip() == "subscribed"
            assert spin_until(executor, lambda: len(images.messages) >= 15 and halt.service_is_ready(), 40.0), "no images or driver"
            spin_until(executor, lambda: False, 2.0)  # the viewer matched and receiving
            os.killpg(viewer.pid, signal.SIGKILL)
            viewer.wait()
            killed = time.monotonic()
            spin_until(executor, lambda: False, 6.0)
            after = [m for m in images.since(killed + 1.0)]
            assert len(after) >= 30, f"{len(after)} images in the 5 s after a subscriber was SIGKILLed (15 Hz expected)"
        finally:
            if viewer.poll() is None:
                os.killpg(viewer.pid, signal.SIGKILL)

        os.killpg(driver_proc.pid, signal.SIGKILL)
        driver_proc.wait()
        t0 = time.monotonic()
        assert spin_until(executor, lambda: not halt.service_is_ready(), 15.0)
        gone = time.monotonic() - t0
    assert gone < 8.0, f"the SIGKILLed driver's ptu/halt looked ready for {gone:.1f} s (4 s lease expected)"


def test_a_server_respawned_at_once_under_a_running_client_answers_from_its_ready_and_a_lost_request_is_sent_again(tmp_path: Path, ros_domain_id: int) -> None:
    """The controller SIGKILLed and started again at once (a supervisor's respawn) while a client runs, the sim streaming
    its images to it, the driver up: every request the client sends after the new controller's "ready" line is answered
    (it offers its service once the dead one's lease is over; without that wait the requests of the first 1-2.5 s after
    "ready" were lost), and one the client sends at once, to the dead controller, is answered through the retry of
    saccade_ros.requests_ros."""
    specs = [s for s in simulated_graph(tmp_path) if s.name in ("sim", "ptu_driver", "controller")]
    log = tmp_path / "logs" / "controller.log"
    with Graph(specs, env=ros_env(ros_domain_id), log_dir=tmp_path / "logs") as graph, client_node("respawn_probe", ros_domain_id) as (node, executor):
        centre = node.create_client(CenterFeature, "controller/center_feature")
        ask = requests(node, executor)
        first = ask.call(centre, CenterFeature.Request(random_feature=True), timeout=30.0)
        assert "no model loaded" in first.message, first.message  # an answer at once: the model is not there
        readies = log.read_text().count("ready:")
        graph.restart("controller")
        assert spin_until(executor, lambda: log.read_text().count("ready:") > readies, 60.0), "the new controller never got ready"
        calls = []
        for _ in range(12):  # one every 0.25 s for 3 s, each sent once
            calls.append(centre.call_async(CenterFeature.Request(random_feature=True)))
            spin_until(executor, lambda: False, 0.25)
        spin_until(executor, lambda: all(c.done() for c in calls), 10.0)
        assert [c.done() for c in calls] == [True] * 12, "requests sent after the new controller's ready line were lost"
        resent: list[str] = []
        graph.restart("controller")
        retried = Requests(node, executor, log=resent.append).call(centre, CenterFeature.Request(random_feature=True), timeout=30.0)
    assert "no model loaded" in retried.message and resent, (retried.message, resent)  # lost to the dead one, sent again
