"""The ptu_driver node against the PTU-D46 emulator (a separate process on a pty), over real DDS."""

from __future__ import annotations

import math
import os
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from subprocess import Popen

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_helpers import LATCHED, Collector, log_lines, set_parameters, trigger, wait_for_path
from rcl_interfaces.msg import Log
from rclpy.qos import QoSProfile
from rosclient import client_node, spin_until
from rosproc import node_process
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from saccade_ros.joint_states_ros import joint_state_command

pytestmark = pytest.mark.ros
DRIVER = ["-m", "saccade_ptu_driver.ptu_driver_node", "--ros-args"]
STEP_RAD = math.radians(0.0129)  # the rig unit's step


@contextmanager
def emulator(link: Path, domain_id: int) -> Iterator[Popen[str]]:
    """``python -m saccade_sim.ptu_emulator --link link`` (the rig's unit, paced like 9600 baud)."""
    with node_process(["-m", "saccade_sim.ptu_emulator", "--link", str(link), "--reset-duration", "0.5"], domain_id) as proc:
        wait_for_path(link)
        yield proc


class Graph:
    """The test's view of one ptu_driver node."""

    def __init__(self, node, executor) -> None:  # type: ignore[no-untyped-def]
        self.node, self.executor = node, executor
        self.joints, self.moving, self.diagnostics, self.rosout = Collector(), Collector(), Collector(), Collector()
        node.create_subscription(JointState, "joint_states", self.joints, 50)
        node.create_subscription(Bool, "ptu/moving", self.moving, LATCHED)
        node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics, 10)
        node.create_subscription(Log, "/rosout", self.rosout, QoSProfile(depth=100))
        self.cmd = node.create_publisher(JointState, "ptu/cmd", 1)

    def until(self, done, timeout: float, what: str) -> None:  # type: ignore[no-untyped-def]
        if not spin_until(self.executor, done, timeout):  # the driver's own account, to tell a lost command from a slow one
            log = "\n  ".join(log_lines(self.rosout, "ptu_driver")[-15:])
            moving = [(round(m_t, 2), m.data) for m_t, m in self.moving.items[-6:]]
            raise AssertionError(f"{what} not within {timeout} s (now {time.monotonic():.2f}); ptu/moving {moving}; the driver's last log lines:\n  {log}")

    def position(self) -> tuple[float, float]:
        msg = self.joints.last
        return msg.position[0], msg.position[1]

    def move(self, pan: float, tilt: float, timeout: float = 10.0) -> list[JointState]:
        """From rest, send a command, wait for moving True then False; the joint states seen meanwhile.

        ``ptu/moving`` is published on change only, so the head must be at rest first: right after a
        (re)connection the driver reports moving until it has seen the position hold for a settle time,
        and a command sent within that time would show no new True.
        """
        self.until(lambda: self.moving.last is not None and not self.moving.last.data, timeout, "ptu/moving false before the move")
        t = time.monotonic()
        self.until(lambda: self.cmd.get_subscription_count() > 0, 10.0, "ptu/cmd subscriber")
        self.cmd.publish(joint_state_command(pan, tilt))
        self.until(lambda: any(m.data for m in self.moving.since(t)), timeout, "ptu/moving true")
        self.until(lambda: self.moving.last is not None and not self.moving.last.data, timeout, "ptu/moving false again")
        stopped = time.monotonic()
        self.until(lambda: len(self.joints.since(stopped)) >= 2, 5.0, "joint states at rest")
        return self.joints.since(t)

    def diagnostic(self) -> dict[str, str]:
        status = self.diagnostics.last.status[0]
        return {kv.key: kv.value for kv in status.values} | {"_level": str(ord(status.level)), "_message": status.message}


def test_driver_moves_clamps_halts_and_survives_the_emulator_being_killed(tmp_path: Path, ros_domain_id: int) -> None:
    link = tmp_path / "ptu"
    args = [*DRIVER, "-p", f"port:={link}", "-p", "publish_rate_hz:=20.0", "-p", "reconnect_interval_s:=0.3", "-p", "error_warn_s:=3.0"]
    with emulator(link, ros_domain_id) as emu, node_process(args, ros_domain_id), client_node("driver_test", ros_domain_id) as (node, executor):
        g = Graph(node, executor)
        g.until(lambda: len(g.joints.messages) >= 3, 20.0, "joint_states")
        assert list(g.joints.last.name) == ["ptu_pan", "ptu_tilt"]
        g.until(lambda: g.moving.last is not None and not g.moving.last.data, 5.0, "latched ptu/moving false")
        g.until(lambda: g.diagnostics.last is not None, 5.0, "/diagnostics")
        d = g.diagnostic()
        assert d["connected"] == "True" and d["_level"] == "0" and float(d["pan_max_deg"]) == pytest.approx(90.0, abs=0.02)
        pan_max, tilt_min = math.radians(float(d["pan_max_deg"])), math.radians(float(d["tilt_min_deg"]))

        # A move: joint_states follow in radians, the velocity is measured (0 at rest, ~30 deg/s on the way).
        seen = g.move(0.3, -0.1)
        assert g.position() == pytest.approx((0.3, -0.1), abs=STEP_RAD)
        speeds = [abs(m.velocity[0]) for m in seen]
        assert max(speeds) == pytest.approx(math.radians(30.0), rel=0.25) and speeds[-1] == 0.0

        # Out of limits: clamped onto the unit's limit, the reason logged, never beyond.
        seen = g.move(2.0, -1.5)
        assert g.position() == pytest.approx((pan_max, tilt_min), abs=STEP_RAD)
        assert max(m.position[0] for m in seen) <= pan_max + 1e-9
        g.until(lambda: any("clamped" in line for line in log_lines(g.rosout, "ptu_driver")), 5.0, "clamp log")
        clamp = [line for line in log_lines(g.rosout, "ptu_driver") if "clamped" in line]
        assert any("pan target +114.5916 deg" in line and "maximum +89.99" in line for line in clamp), clamp

        # Halt mid-move: it stops short of the target.
        t = time.monotonic()
        g.cmd.publish(joint_state_command(-1.0, 0.0))
        g.until(lambda: any(m.data for m in g.moving.since(t)), 5.0, "moving")
        g.until(lambda: g.joints.last.position[0] < pan_max - 0.3, 5.0, "under way")
        reply = trigger(node, executor, "ptu/halt")
        assert reply.success, reply.message
        g.until(lambda: not g.moving.last.data, 5.0, "stopped after halt")
        assert -0.9 < g.position()[0] < pan_max - 0.3

        # The emulator dies (SIGKILL: its symlink dangles) -> diagnostics say disconnected, the node lives on.
        os.killpg(emu.pid, signal.SIGKILL)
        emu.wait()
        # the dead pty's number may go to another test's new pty at once, where a real port's device node stays gone:
        # the link keeps dangling at a pty name the kernel never hands out
        gone = link.with_name(f".{link.name}.gone")
        gone.symlink_to("/dev/pts/gone")
        os.replace(gone, link)
        killed = time.monotonic()
        g.until(lambda: any(m.status[0].values[0].value == "False" for m in g.diagnostics.since(killed)), 10.0, "disconnected")
        assert g.diagnostic()["_level"] == "2" and "disconnected" in g.diagnostic()["_message"]
        quiet_from = time.monotonic() + 0.2
        g.until(lambda: time.monotonic() > quiet_from + 0.6, 2.0, "a pause")
        assert [m for m in g.joints.since(quiet_from)] == []
        halt = trigger(node, executor, "ptu/halt")
        assert not halt.success and "not connected" in halt.message

        # ... and a new emulator at the same path: the node reconnects and goes on.
        with emulator(link, ros_domain_id):
            back = time.monotonic()
            g.until(lambda: len(g.joints.since(back)) >= 3, 15.0, "joint_states after the restart")
            g.until(lambda: g.diagnostic()["connected"] == "True", 5.0, "connected again")
            assert int(g.diagnostic()["reconnects"]) >= 1 and int(g.diagnostic()["disconnects"]) >= 1
            assert g.position() == pytest.approx((0.0, 0.0), abs=STEP_RAD)  # a power-cycled unit starts at home
            g.move(-0.2, 0.15)
            assert g.position() == pytest.approx((-0.2, 0.15), abs=STEP_RAD)
            # /diagnostics: WARN right after the recovery, then OK for good, saying what the link recovered from
            levels = [ord(m.status[0].level) for m in g.diagnostics.since(back) if m.status[0].values[0].value == "True"]
            assert levels and levels[0] == 1, levels
            g.until(lambda: g.diagnostic()["_level"] == "0", 10.0, "/diagnostics OK after the recovery")
            ok_from = time.monotonic()
            g.until(lambda: time.monotonic() > ok_from + 2.5, 5.0, "OK a while")
            assert {ord(m.status[0].level) for m in g.diagnostics.since(ok_from)} == {0}
            message = g.diagnostic()["_message"]
            assert message.startswith("connected; recovered from") and "1 reconnection" in message, message
            assert any("reconnected" in line for line in log_lines(g.rosout, "ptu_driver"))


def test_reject_mode_and_run_time_parameter_checks(tmp_path: Path, ros_domain_id: int) -> None:
    link = tmp_path / "ptu"
    args = [*DRIVER, "-p", f"port:={link}", "-p", "limits_mode:=reject", "-p", "publish_rate_hz:=20.0"]
    with emulator(link, ros_domain_id), node_process(args, ros_domain_id), client_node("reject_test", ros_domain_id) as (node, executor):
        g = Graph(node, executor)
        g.until(lambda: len(g.joints.messages) >= 3 and g.cmd.get_subscription_count() > 0, 20.0, "joint_states")
        g.cmd.publish(joint_state_command(0.2, 0.7))  # tilt 40.1 deg: beyond +31
        g.until(lambda: any("rejected" in line for line in log_lines(g.rosout, "ptu_driver")), 5.0, "rejection log")
        line = next(line for line in log_lines(g.rosout, "ptu_driver") if "rejected" in line)
        assert "tilt target +40.1070 deg" in line and "maximum +30.99" in line and "nothing sent" in line
        settle = time.monotonic() + 1.0
        g.until(lambda: time.monotonic() > settle, 2.0, "a second")
        assert g.position() == pytest.approx((0.0, 0.0), abs=STEP_RAD)  # nothing moved, not even pan
        assert not any(m.data for m in g.moving.messages[1:])

        bad = set_parameters(node, executor, "ptu_driver", limits_mode="sideways")
        assert not bad[0].successful and bad[0].reason == "limits_mode must be one of clamp, reject; got 'sideways'"
        fast = set_parameters(node, executor, "ptu_driver", publish_rate_hz=500.0)
        assert not fast[0].successful and "Min: 0.5, Max: 50.0" in fast[0].reason
        fixed = set_parameters(node, executor, "ptu_driver", port="/dev/ttyUSB9")
        assert not fixed[0].successful and "read-only" in fixed[0].reason

        ok = set_parameters(node, executor, "ptu_driver", limits_mode="clamp")
        assert ok[0].successful
        g.move(0.2, 0.7)
        assert g.position() == pytest.approx((0.2, math.radians(30.99)), abs=2 * STEP_RAD)

        reset = trigger(node, executor, "ptu/reset")  # recalibrates: the unit runs to its limits and homes
        assert reset.success and reset.message == "reset done", reset.message
        after = time.monotonic()
        g.until(lambda: len(g.joints.since(after)) >= 2, 5.0, "joint_states after the reset")
        assert g.position() == pytest.approx((0.0, 0.0), abs=STEP_RAD)


def test_a_resting_unit_is_sampled_at_the_rest_rate_and_a_command_is_taken_at_once(tmp_path: Path, ros_domain_id: int) -> None:
    """``rest_rate_hz`` 1: joint_states at 20 Hz while the unit moves and for a second after, then at 1 Hz; a command
    sent at rest is acted on at once (the unit moves within a fraction of the rest period), and rest_rate_hz 0 brings
    the full rate back at rest."""
    link = tmp_path / "ptu"
    args = [*DRIVER, "-p", f"port:={link}", "-p", "publish_rate_hz:=20.0", "-p", "rest_rate_hz:=1.0"]
    with emulator(link, ros_domain_id), node_process(args, ros_domain_id), client_node("rest_test", ros_domain_id) as (node, executor):
        g = Graph(node, executor)
        moved = g.move(0.1, 0.05)  # from rest; its samples come at the full rate
        gaps = [b - a for (a, _), (b, _) in zip(g.joints.items[-len(moved) :], g.joints.items[-len(moved) + 1 :])]
        assert len(moved) >= 5 and sorted(gaps)[len(gaps) // 2] < 0.1, gaps
        stopped = time.monotonic()
        g.until(lambda: time.monotonic() > stopped + 4.5, 6.0, "a rest")
        resting = [t for t, _ in g.joints.items if t > stopped + 1.5]  # the full rate's second after the stop is over
        assert 2 <= len(resting) <= 4, resting  # 1 Hz over 3 s
        sent = time.monotonic()
        g.cmd.publish(joint_state_command(-0.1, 0.0))
        g.until(lambda: any(m.data for m in g.moving.since(sent)), 5.0, "ptu/moving true")
        woke = next(t for t, m in g.moving.items if t >= sent and m.data) - sent
        assert woke < 0.5, f"the command was taken {woke:.2f} s after it was sent"
        g.until(lambda: g.moving.last is not None and not g.moving.last.data, 10.0, "ptu/moving false again")
        assert set_parameters(node, executor, "ptu_driver", rest_rate_hz=0.0)[0].successful
        again = time.monotonic()
        g.until(lambda: time.monotonic() > again + 3.0, 4.0, "a rest at the full rate")
        assert len([t for t, _ in g.joints.items if t > again + 1.5]) >= 20
