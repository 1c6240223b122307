"""A stand-in for a third-party PTU driver of flir_ptu's shape (its ROS 2 branch), for tests and the bench.

    python -m flir_standin --ros-args -p port:=/tmp/x/ptu -p hz:=10 -p invert_pan:=true -p default_velocity:=1.0

It speaks the PTU-D46 protocol over the serial line (pyserial, the emulator's real pty) as flir_ptu
does: at start ``ft `` ``ed `` ``ci `` (each reply read as 20 bytes, whatever comes), then the
resolutions ``pr tr``, limits ``pn px tn tx`` and speed bounds ``pl pu tl tu``; every command flushes
the input and reads one reply line. At ``hz`` it queries ``pp tp ps ts`` and publishes
``joint_states`` (positions = steps * resolution, velocity = the commanded speeds, pan negated when
``invert_pan``), stamped after the queries. ``ptu/cmd`` (depth 1) takes ``position[0]`` as pan and
``position[1]`` as tilt whatever the names (``invert_pan`` negates the pan), truncates to whole steps,
refuses targets outside the unit's limits, sends ``pp<n> tp<n>``, then the speeds (``velocity`` or
``default_velocity``, rad/s). Nothing else: no ptu/limits, ptu/moving, ptu/arrived, no services.
One thread, as ``rclcpp::spin``: a command waits for the query in progress and the other way round.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping
from pathlib import Path

import rclpy
import serial
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState

from saccade_bringup.graph import NodeSpec, simulated_graph
from saccade_sim.rig import load_rig

HERE = Path(__file__).resolve().parent


def _open(port: str, baud: int, patience: float = 30.0) -> serial.SerialBase:
    """The serial port, tried again while it does not exist yet (as a launch file's respawn would): the simulator may
    still be starting."""
    deadline = time.monotonic() + patience
    while True:
        try:
            return serial.serial_for_url(port, baudrate=baud, timeout=0.2)
        except serial.SerialException:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


class FlirStandIn(Node):
    """See the module docstring."""

    def __init__(self) -> None:
        super().__init__("ptu_driver")
        declare = self.declare_parameter
        self.prefix = str(declare("joint_name_prefix", "ptu_").value)
        self.invert_pan = bool(declare("invert_pan", False).value)
        self.default_velocity = float(declare("default_velocity", 0.5).value)
        hz = int(declare("hz", 10).value)
        self.link = _open(str(declare("port", "/dev/ttyUSB0").value), int(declare("baud", 9600).value))
        for setup in ("ft ", "ed ", "ci "):  # terse, no echo, independent speed control; replies read as 20 bytes
            self.link.write(setup.encode())
            self.link.read(20)
        self.link.timeout = 4.0
        self.res = {axis: math.radians(self._number(f"{axis}r") / 3600.0) for axis in "pt"}  # rad per position
        self.bounds = {f"{axis}{q}": int(self._number(f"{axis}{q}")) for axis in "pt" for q in "nxlu"}
        self.get_logger().info(f"FLIR stand-in: resolution {self.res} rad, bounds {self.bounds} positions")
        self.pub = self.create_publisher(JointState, "joint_states", 1)
        self.create_subscription(JointState, "ptu/cmd", self._on_cmd, 1)
        self.create_timer(1.0 / hz, self._tick)

    def _send(self, command: str) -> str:
        self.link.reset_input_buffer()
        self.link.write(command.encode())
        return self.link.readline().decode("latin-1").strip()

    def _number(self, query: str) -> float:
        reply = self._send(f"{query} ")
        if not reply.startswith("*"):
            raise RuntimeError(f"error getting {query!r}: {reply!r}")
        return float(reply[1:].split()[0])

    def _tick(self) -> None:
        pan, tilt = (self._number(f"{a}p") * self.res[a] for a in "pt")
        pan_speed, tilt_speed = (self._number(f"{a}s") * self.res[a] for a in "pt")
        if self.invert_pan:
            pan, pan_speed = -pan, -pan_speed
        msg = JointState(name=[f"{self.prefix}pan", f"{self.prefix}tilt"], position=[pan, tilt], velocity=[pan_speed, tilt_speed])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)

    def _on_cmd(self, msg: JointState) -> None:
        if len(msg.position) != 2:
            self.get_logger().error("JointState command to PTU has wrong number of position elements.")
            return
        pan, tilt = msg.position
        speeds = list(msg.velocity) if len(msg.velocity) == 2 else [self.default_velocity] * 2
        if self.invert_pan:
            pan = -pan
        for axis, target in (("p", pan), ("t", tilt)):
            count = int(target / self.res[axis])  # toward zero, as static_cast<int>
            if not self.bounds[f"{axis}n"] <= count <= self.bounds[f"{axis}x"]:
                self.get_logger().error(f"Pan Tilt Value out of Range: {axis} {target} ({count})")
                continue
            if not self._send(f"{axis}p{count} ").startswith("*"):
                self.get_logger().error("Error setting pan-tilt pos")
        for axis, speed in zip("pt", speeds, strict=True):
            count = int(speed / self.res[axis])
            if abs(count) < self.bounds[f"{axis}l"] or abs(count) > self.bounds[f"{axis}u"]:
                self.get_logger().error(f"Pan Tilt Speed Value out of Range: {axis} {speed} ({count})")
                continue
            self._send(f"{axis}s{count} ")


def standin_graph(
    workdir: Path, *, invert_pan: bool = False, hz: int = 10, rig: str = "bumblebee_ptu_d46", overrides: Mapping[str, Mapping[str, object]] | None = None
) -> list[NodeSpec]:
    """:func:`saccade_bringup.graph.simulated_graph` with this stand-in in place of our ``ptu_driver``, running the unit at
    the rig's top speed as ours does there (the module must be importable: put this folder on ``PYTHONPATH``), and
    without our robot model's publisher (a lab with flir_ptu publishes its own robot model, or none)."""
    speed = math.radians(load_rig(rig).ptu.max_speed_deg_s)
    out = []
    for spec in simulated_graph(workdir, rig=rig, overrides=overrides):
        if spec.name == "state_publisher":
            continue
        if spec.name == "ptu_driver":
            spec = NodeSpec("ptu_driver", "flir_standin", None, {"port": str(workdir / "ptu"), "hz": hz, "invert_pan": invert_pan, "default_velocity": speed})
        out.append(spec)
    return out


def main() -> None:
    rclpy.init(args=sys.argv)
    node = FlirStandIn()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
