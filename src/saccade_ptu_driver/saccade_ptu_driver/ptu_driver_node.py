"""ROS 2 node ``ptu_driver``: a PTU-D46 on a serial port or pyserial URL (flir_ptu-compatible, mended).

Publishes ``joint_states`` (sensor_msgs/JointState, radians, velocity from measured positions;
stamped when the position was measured: the middle of the query's exchange) at
``publish_rate_hz`` (``rest_rate_hz``, if set, once the unit has rested for a second), ``ptu/moving``
(std_msgs/Bool, latched: transient local; ``False`` = motion done) whenever it changes, ``ptu/arrived`` (std_msgs/Header, latched: stamped when the latest move
ended, sent when it is found done: the end the unit's motion profile predicts when the sample after
it finds every axis at its target, else that sample's time) and ``/diagnostics`` (connection, error
counters, limits; ERROR while disconnected, WARN while exchanges fail and for ``error_warn_s`` after
the last error, then OK again with the count of what the link recovered from). Subscribes
``ptu/cmd`` (sensor_msgs/JointState: ``position`` [pan, tilt] rad or by joint name, optional
``velocity`` rad/s; depth 1, the newest command wins). Services ``ptu/halt`` and ``ptu/reset``
(std_srvs/Trigger). Out-of-limit targets are clamped or rejected (``limits_mode``) with a logged
reason; a vanished port is reopened every ``reconnect_interval_s`` while the node keeps running.

All serial I/O happens in one thread of the node's own (:class:`~.supervisor.PtuSupervisor`);
the executor only takes commands and serves the services. Run:
``ros2 run saccade_ptu_driver ptu_driver --ros-args --params-file config/ptu_driver.yaml`` or
``python -m saccade_ptu_driver.ptu_driver_node --ros-args -p port:=socket://host:4000``.
"""

from __future__ import annotations

import logging
import math
import threading
import time
import traceback
from collections.abc import Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Header
from std_srvs.srv import Trigger

from saccade_core.pty_links import AUTO, resolve_pty_link
from saccade_interfaces.msg import HeadLimits
from saccade_ros.endpoints import LATCHED, RELIABLE, EndpointTable, publishes, service, subscribes
from saccade_ros.limits_ros import limits_message
from saccade_ros.node import spin_node
from saccade_ros.parameters import Choice, ParameterTable, declare, floats, ints, text
from saccade_ros.request_servers_ros import RequestServers

from .driver import PtuDriver
from .joint_state_ros import command_from_joint_state, joint_state_from_state
from .supervisor import LimitMode, PtuSupervisor, SupervisorSnapshot

__all__ = ["ENDPOINTS", "NODE_NAME", "PARAMETERS", "PtuDriverNode", "main"]

_COMMAND_DEPTH = 10  # ptu/cmd messages queued between callbacks (see where it is used)
_REST_AFTER_S = 1.0  # the unit counts as resting (rest_rate_hz) this long after it was last seen moving
NODE_NAME = "ptu_driver"


# Every parameter of the node, in one place: (name, default, descriptor). Read-only ones take
# effect at start-up; the others may also be changed while it runs.
PARAMETERS: ParameterTable = (
    (
        "port",
        AUTO,
        text(
            "serial device, pty path or pyserial URL (e.g. /dev/ttyUSB0, socket://host:4000); 'auto': the "
            "simulator's pty link in this namespace (/tmp/saccade_ptu, /tmp/saccade_ptu-head1 in /head1)"
        ),
    ),
    ("baud", 9600, ints("serial baud rate (the PTU-D46's default is 9600)", 300, 115200)),
    ("timeout_s", 1.0, floats("longest wait for one reply, s", 0.05, 30.0)),
    ("reset_timeout_s", 30.0, floats("longest wait for a reset (R) to finish, s", 1.0, 120.0)),
    ("joint_names", ["ptu_pan", "ptu_tilt"], text("names of the pan and tilt joints in joint_states and ptu/cmd")),
    ("publish_rate_hz", 10.0, floats("rate of joint_states (each sample is one position query)", 0.5, 50.0, read_only=False)),
    (
        "rest_rate_hz",
        0.0,
        floats(
            "rate of joint_states once the unit has rested for 1 s (a command wakes the driver at once); 0: publish_rate_hz "
            "always. Lower, it saves every joint_states subscriber's CPU on a resting head; a TF lookup at a newer stamp "
            "waits up to one rest period",
            0.0,
            50.0,
            read_only=False,
        ),
    ),
    ("default_speed_deg_s", 30.0, floats("speed set at every connection, deg/s (0: keep the unit's); must lie within the unit's bounds", 0.0, 1000.0)),
    (
        "limits_mode",
        "clamp",
        Choice("out-of-limit targets/speeds: 'clamp' onto the limit or 'reject' the whole command", tuple(m.value for m in LimitMode), read_only=False),
    ),
    ("invert_pan", False, text("the unit's pan direction is opposite to ours (REP 103)")),
    ("invert_tilt", False, text("the unit's tilt direction is opposite to ours")),
    ("settle_s", 0.1, floats("an axis reporting the same position this long counts as stopped, s", 0.01, 5.0)),
    ("reconnect_interval_s", 1.0, floats("pause between attempts to reopen a lost port, s", 0.1, 60.0, read_only=False)),
    ("diagnostics_period_s", 1.0, floats("period of /diagnostics, s", 0.1, 60.0, read_only=False)),
    (
        "error_warn_s",
        10.0,
        floats(
            "after a link error or fault, /diagnostics reads WARN this long; a link that has worked since then reads OK, with the count of past faults, s",
            0.0,
            86400.0,
            read_only=False,
        ),
    ),
)

ENDPOINTS: EndpointTable = (
    publishes(
        "joint_states",
        "sensor_msgs/msg/JointState",
        RELIABLE.format(depth=10),
        "pan and tilt, rad (REP 103), velocity from measured positions; stamped when measured; at publish_rate_hz (rest_rate_hz at rest, if set)",
    ),
    publishes("ptu/moving", "std_msgs/msg/Bool", LATCHED, "whether the unit moves (false: motion done), on each change"),
    publishes("ptu/arrived", "std_msgs/msg/Header", LATCHED, "stamped when the latest move ended"),
    publishes("ptu/limits", "saccade_interfaces/msg/HeadLimits", LATCHED, "the unit's limits and step, read from it (PN/PX/TN/TX, PR/TR)"),
    publishes(
        "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", RELIABLE.format(depth=10), "connection, error counters, limits; every diagnostics_period_s"
    ),
    subscribes(
        "ptu/cmd",
        "sensor_msgs/msg/JointState",
        RELIABLE.format(depth=10),
        "targets [pan, tilt] rad (or by joint name), optional velocity rad/s; the newest valid command wins",
    ),
    service("ptu/halt", "std_srvs/srv/Trigger", "stop both axes now"),
    service("ptu/reset", "std_srvs/srv/Trigger", "reset (recalibrate) the unit"),
)
"""Topics, services and actions (``saccade_ros.endpoints``; docs/nodes.md is made from this and :data:`PARAMETERS`)."""


def _rest_period(rate_hz: float) -> float | None:
    """The period of ``rest_rate_hz`` (None for 0: no rest rate)."""
    return 1.0 / rate_hz if rate_hz > 0 else None


def _limits_mode(value: object) -> LimitMode:
    try:
        return LimitMode(value)
    except ValueError:
        raise ValueError(f"limits_mode must be one of {[m.value for m in LimitMode]}, got {value!r}") from None


def _joint_names(value: object) -> tuple[str, str]:
    names = list(value) if isinstance(value, (list, tuple)) else []
    if len(names) != 2 or len(set(names)) != 2 or not all(isinstance(n, str) and n for n in names):
        raise ValueError(f"joint_names must be two distinct non-empty names [pan, tilt], got {value!r}")
    return names[0], names[1]


class PtuDriverNode(Node):
    """The ``ptu_driver`` node (see the module docstring). ``ValueError``/``ParameterException`` on bad parameters."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__(NODE_NAME, **kwargs)  # type: ignore[arg-type]
        declare(self, PARAMETERS)  # out-of-range numbers and unknown limits modes are refused here
        get = self._value
        self.joint_names = _joint_names(get("joint_names"))
        port = resolve_pty_link(str(get("port")), self.get_namespace())
        if not port:
            raise ValueError("port must name a device, pty or pyserial URL, got ''")
        default_speed = float(get("default_speed_deg_s"))  # type: ignore[arg-type]
        driver = PtuDriver(
            port,
            timeout=float(get("timeout_s")),  # type: ignore[arg-type]
            baudrate=int(get("baud")),  # type: ignore[call-overload]
            reset_timeout=float(get("reset_timeout_s")),  # type: ignore[arg-type]
            invert_pan=bool(get("invert_pan")),
            invert_tilt=bool(get("invert_tilt")),
            default_speed=default_speed if default_speed > 0 else None,
            settle=float(get("settle_s")),  # type: ignore[arg-type]
            connect=False,
        )
        self.supervisor = PtuSupervisor(
            driver,
            mode=_limits_mode(get("limits_mode")),
            reconnect_interval=float(get("reconnect_interval_s")),  # type: ignore[arg-type]
            report=self._report,
        )
        self._period = 1.0 / float(get("publish_rate_hz"))  # type: ignore[arg-type]
        self._rest_period = _rest_period(float(get("rest_rate_hz")))  # type: ignore[arg-type]
        self._active_until = -math.inf  # time.monotonic() until which the unit counts as active (moving, or just stopped)
        self._diag_period = float(get("diagnostics_period_s"))  # type: ignore[arg-type]
        self.add_post_set_parameters_callback(self._on_parameters_set)  # after every check passed

        latched = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._joint_pub = self.create_publisher(JointState, "joint_states", 10)
        self._moving_pub = self.create_publisher(Bool, "ptu/moving", latched)
        self._arrived_pub = self.create_publisher(Header, "ptu/arrived", latched)
        self._limits_pub = self.create_publisher(HeadLimits, "ptu/limits", latched)
        self._published_limits: object = None  # the PtuLimits last published (a new object after each connection)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # Latest *valid* command wins: a reader queue of one would let a stream of malformed commands (NaN at 20 Hz)
        # overwrite a good one before the callback sees it; the supervisor's slot keeps only the latest valid one.
        command_qos = QoSProfile(depth=_COMMAND_DEPTH, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(JointState, "ptu/cmd", self._on_command, command_qos)
        # offered once no client can still hold a crashed predecessor's endpoints (saccade_ros.request_servers_ros)
        self._servers = RequestServers(
            self,
            {
                "ptu/halt": lambda: self.create_service(Trigger, "ptu/halt", self._on_halt),
                "ptu/reset": lambda: self.create_service(Trigger, "ptu/reset", self._on_reset),
            },
        )

        self._moving: bool | None = None
        self._io_faults = 0  # exceptions the supervisor did not handle, each followed by a reconnection
        self._last_fault = ""
        self._last_fault_at = -math.inf  # time.monotonic() of the last I/O fault
        self._stop = threading.Event()
        self._io = threading.Thread(target=self._io_loop, name="ptu_driver io", daemon=True)
        self._io.start()
        self.get_logger().info(
            f"driving the PTU at {port!r} ({get('baud')} baud), joints {list(self.joint_names)}, "
            f"{1.0 / self._period:g} Hz, limits mode {self.supervisor.mode.value!r}"
        )

    def _value(self, name: str) -> object:
        return self.get_parameter(name).value

    # -- parameters ---------------------------------------------------------------------------
    def _on_parameters_set(self, parameters: Sequence[Parameter]) -> None:
        """Apply run-time changes once every check passed (ranges, read-only flags, allowed values)."""
        for p in parameters:
            if p.name == "limits_mode":
                self.supervisor.mode = _limits_mode(p.value)
            elif p.name == "publish_rate_hz":
                self._period = 1.0 / float(p.value)
            elif p.name == "rest_rate_hz":
                self._rest_period = _rest_period(float(p.value))
                self.supervisor.wake.set()  # the new rate from now, not after the old period
            elif p.name == "reconnect_interval_s":
                self.supervisor.reconnect_interval = float(p.value)
            elif p.name == "diagnostics_period_s":
                self._diag_period = float(p.value)

    # -- callbacks (executor thread) ----------------------------------------------------------
    def _report(self, level: int, message: str) -> None:
        logger = self.get_logger()
        if level >= logging.ERROR:
            logger.error(message)
        elif level >= logging.WARNING:
            logger.warning(message)
        else:
            logger.info(message)

    def _on_command(self, msg: JointState) -> None:
        try:
            command = command_from_joint_state(msg, self.joint_names)
        except ValueError as error:
            self.get_logger().warning(f"ptu/cmd ignored: {error}")
            return
        if not self.supervisor.driver.connected:
            self.get_logger().warning(f"ptu/cmd dropped: the PTU at {self.supervisor.driver.description!r} is not connected")
            return
        self.supervisor.submit(command)

    def _on_halt(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.supervisor.halt()
        return response

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.get_logger().info("ptu/reset: recalibrating (the axes run to their limits and home)")
        response.success, response.message = self.supervisor.reset()
        return response

    # -- the I/O thread -----------------------------------------------------------------------
    def _io_loop(self) -> None:
        next_diagnostics = 0.0
        while not self._stop.is_set():
            started = time.monotonic()
            snapshot = self._step()
            try:
                self._publish(snapshot, diagnostics=started >= next_diagnostics)
            except RCLError:  # the context ended under us (shutdown): nothing left to publish to
                if self._stop.is_set() or not self.context.ok():
                    return
                raise
            if started >= next_diagnostics:
                next_diagnostics = started + self._diag_period
            period = self._loop_period(snapshot, started)
            self.supervisor.wake.wait(max(self.supervisor.next_due(started, period) - time.monotonic(), 0.0))
            self.supervisor.wake.clear()

    def _loop_period(self, snapshot: SupervisorSnapshot, now: float) -> float:
        """The I/O loop's period: ``publish_rate_hz``'s while the unit moves, is not connected or stopped less than
        ``_REST_AFTER_S`` ago; ``rest_rate_hz``'s (if set and slower) after that."""
        if not snapshot.connected or snapshot.state is None or snapshot.state.moving:
            self._active_until = now + _REST_AFTER_S
        if self._rest_period is None or now < self._active_until:
            return self._period
        return max(self._period, self._rest_period)

    def _publish(self, snapshot: SupervisorSnapshot, *, diagnostics: bool) -> None:
        if snapshot.connected and snapshot.limits is not None and snapshot.limits is not self._published_limits:
            self._limits_pub.publish(self._limits_message(snapshot))
            self._published_limits = snapshot.limits
        if snapshot.state is not None:
            self._joint_pub.publish(joint_state_from_state(snapshot.state, self.joint_names, self._measured_at(snapshot.state.stamp)))
            if snapshot.state.moving != self._moving:
                self._moving = snapshot.state.moving
                if snapshot.state.arrived is not None:  # a move's end: settling counts from here, not from the sample
                    self._arrived_pub.publish(Header(stamp=self._measured_at(snapshot.state.arrived)))
                self._moving_pub.publish(Bool(data=self._moving))
        if diagnostics:
            self._diag_pub.publish(self._diagnostics(snapshot))

    def _measured_at(self, monotonic_stamp: float) -> Time:
        """The ROS time of a ``time.monotonic()`` instant a moment ago (a sample's measurement time)."""
        now = self.get_clock().now()
        age_ns = max(int((time.monotonic() - monotonic_stamp) * 1e9), 0)
        return (now - Duration(nanoseconds=age_ns)).to_msg()

    def _step(self) -> SupervisorSnapshot:
        """One supervisor step. A fault it does not handle itself (a bug, or a fault no one foresaw) must not end
        the I/O thread, which would leave a process that publishes nothing (a zombie): it is logged with its
        traceback, counted in the diagnostics, the port is closed, and the next steps reconnect."""
        try:
            return self.supervisor.step()
        except Exception as error:  # noqa: BLE001
            self._io_faults += 1
            self._last_fault, self._last_fault_at = f"{type(error).__name__}: {error}", time.monotonic()
            self.get_logger().error(f"PTU I/O fault {self._io_faults} (reconnecting): {self._last_fault}\n{traceback.format_exc()}")
            try:
                self.supervisor.driver.close()
            except OSError as close_error:
                self.get_logger().warning(f"closing the port after the fault failed: {close_error}")
            return self.supervisor.snapshot()

    def _limits_message(self, s: SupervisorSnapshot) -> HeadLimits:
        """The unit's limits, step and speed bounds (read from it at connection) in radians."""
        assert s.limits is not None
        lim, res = s.limits, self.supervisor.driver.resolution
        return limits_message(
            (lim.pan_min, lim.pan_max),
            (lim.tilt_min, lim.tilt_max),
            (res.pan, res.tilt),
            (lim.pan_speed_max, lim.tilt_speed_max),
            self.get_clock().now().to_msg(),
        )

    def _diagnostics(self, s: SupervisorSnapshot) -> DiagnosticArray:
        status = DiagnosticStatus(name=f"{self.get_name()}: PTU-D46", hardware_id=s.port)
        status.level, status.message = self._condition(s)
        values: dict[str, object] = {
            "connected": s.connected,
            "port": s.port,
            "limits_mode": self.supervisor.mode.value,
            "disconnects": s.disconnects,
            "commands_sent": s.commands_sent,
            "commands_clamped": s.commands_clamped,
            "commands_rejected": s.commands_rejected,
            "commands_failed": s.commands_failed,
            "io_faults": self._io_faults,
            "last_io_fault": self._last_fault,
            "last_error": s.last_error,
            "last_error_age_s": f"{time.monotonic() - s.last_error_at:.1f}" if math.isfinite(s.last_error_at) else "",
            "error_count": s.stats.error_count,
            "communication_errors": s.stats.communication_errors,
            **{
                k: getattr(s.stats, k)
                for k in (
                    "exchanges",
                    "unit_errors",
                    "timeouts",
                    "protocol_errors",
                    "connection_errors",
                    "reconnects",
                    "ignored_lines",
                    "stale_lines",
                    "limit_events_pan",
                    "limit_events_tilt",
                )
            },
        }
        if s.limits is not None:
            lim = s.limits
            values.update(
                pan_min_deg=lim.pan_min,
                pan_max_deg=lim.pan_max,
                tilt_min_deg=lim.tilt_min,
                tilt_max_deg=lim.tilt_max,
                pan_speed_max_deg_s=lim.pan_speed_max,
                tilt_speed_max_deg_s=lim.tilt_speed_max,
            )
        if s.state is not None:
            values.update(pan_deg=s.state.pan, tilt_deg=s.state.tilt, moving=s.state.moving)
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        return array

    def _condition(self, s: SupervisorSnapshot) -> tuple[bytes, str]:
        """The level and message of ``/diagnostics``: ERROR while disconnected; WARN while exchanges fail or for
        ``error_warn_s`` after the last error or fault; OK otherwise, with what the link has recovered from."""
        if not s.connected:
            return DiagnosticStatus.ERROR, f"disconnected: {s.last_error or 'not connected yet'}"
        now = time.monotonic()
        warn_s = float(self._value("error_warn_s"))  # type: ignore[arg-type]
        error_at, error = max((s.last_error_at, s.last_error), (self._last_fault_at, self._last_fault))
        if s.failures_in_a_row or now - error_at < warn_s:
            return DiagnosticStatus.WARN, f"connected; last error {now - error_at:.1f} s ago: {error}"
        past = {"link error": s.stats.communication_errors, "reconnection": s.disconnects, "I/O fault": self._io_faults, "refused command": s.commands_failed}
        if not any(past.values()):
            return DiagnosticStatus.OK, "connected"
        counts = ", ".join(f"{n} {what}{'s' * (n != 1)}" for what, n in past.items() if n)
        return DiagnosticStatus.OK, f"connected; recovered from {counts}; the last {(now - error_at) / 60.0:.1f} min ago: {error}"

    def close(self) -> None:
        """Stop the I/O thread and close the port."""
        self._stop.set()
        self.supervisor.wake.set()
        self._io.join(timeout=5.0)
        self.supervisor.driver.close()


def main(args: Sequence[str] | None = None) -> int:
    """Entry point: spin the node until SIGINT, SIGTERM or SIGHUP (exit 0); exit status 2 on bad parameters."""
    return spin_node(PtuDriverNode, NODE_NAME, args, threads=1)


if __name__ == "__main__":
    raise SystemExit(main())
