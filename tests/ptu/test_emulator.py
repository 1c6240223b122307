"""PTU-D46 emulator over a real pty, spoken to with plain pyserial: the protocol as the unit speaks it."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import serial
from ptu_helpers import FAST, FakeClock, RawPort

from saccade_sim.motion import TrapezoidalAxis, move_duration
from saccade_sim.ptu_emulator import EmulatorConfig, PtuEmulator

# The manual's example unit (half-step): limits -3090..3090 / -907..604, max speed 2902, min 31.
MANUAL = EmulatorConfig(
    pan_min=-3090,
    pan_max=3090,
    tilt_min=-907,
    tilt_max=604,
    pan_resolution=185.1428,
    tilt_resolution=185.1428,
    max_speed=2902,
    min_speed=31,
    speed=1000,
    base_speed=100,
    accel=2000,
    baudrate=None,
    reset_duration=0.3,
)


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def manual(clock: FakeClock) -> Iterator[tuple[PtuEmulator, RawPort]]:
    emu = PtuEmulator(MANUAL, clock=clock)
    port = RawPort(emu.start())
    yield emu, port
    port.close()
    emu.stop()


def test_power_up_echo_and_verbose_then_terse(manual: tuple[PtuEmulator, RawPort]) -> None:
    _, port = manual
    assert port.ask("PP ") == ["PP * Current Pan position is 0"]
    assert port.ask("PX TN ", 2) == ["PX * Maximum Pan position is 3090", "TN * Minimum Tilt position is -907"]
    assert port.ask("ED FT ", 2) == ["ED *", "*"]  # ED is echoed before it takes effect
    assert port.ask("PN PX TN TX PR TR ", 6) == ["* -3090", "* 3090", "* -907", "* 604", "* 185.1428", "* 185.1428"]
    assert port.ask("PU PL PS PA PB PO ", 6) == ["* 2902", "* 31", "* 1000", "* 2000", "* 100", "* 0"]
    # the mode queries answer their sentence in terse feedback too (the manual: F * ASCII terse mode)
    assert port.ask("E F L C ", 4) == [
        "* Echoing OFF",
        "* ASCII terse mode",
        "* Limit bounds are ENABLED (soft limits enabled)",
        "* independent (default) speed control mode",
    ]
    assert port.ask("pp\rtP\r", 2) == ["* 0", "* 0"]  # case-insensitive, CR ends a command too
    assert port.ask("V ") == ["* Pan-Tilt Controller v2.14.0, (C)2006 Directed Perception, Inc., All Rights Reserved"]
    assert port.ask("EE PP ", 2) == ["*", "PP * 0"]  # EE itself is typed with echo still off


def test_verbose_replies_are_the_units_sentences(manual: tuple[PtuEmulator, RawPort], clock: FakeClock) -> None:
    """Every verbose query reply as the unit words it (docs/ptu_emulator.md lists the sources), echo on as at power-up."""
    _, port = manual
    assert port.ask("PR ") == ["PR * 185.1428 seconds arc per position"]  # ARIA and MRPT read the number first
    assert port.ask("TR E F L C ", 5) == [
        "TR * 185.1428 seconds arc per position",
        "E * Echoing ON",
        "F * ASCII verbose mode",
        "L * Limit bounds are ENABLED (soft limits enabled)",
        "C * independent (default) speed control mode",
    ]
    assert port.ask("PN PX TN TX ", 4) == [
        "PN * Minimum Pan position is -3090",
        "PX * Maximum Pan position is 3090",
        "TN * Minimum Tilt position is -907",
        "TX * Maximum Tilt position is 604",
    ]
    assert port.ask("PU PL TS TA PB ", 5) == [
        "PU * Maximum Pan speed is 2902 positions/sec",
        "PL * Minimum Pan speed is 31 positions/sec",
        "TS * Target Tilt speed is 1000 positions/sec",
        "TA * Tilt acceleration is 2000 positions/sec^2",
        "PB * Current Pan base speed is 100 positions/sec",
    ]
    # PO answers where the axis is going, PP where it is
    assert port.ask("PP500 PO TO PP ", 4) == ["PP500 *", "PO * Target Pan position is 500", "TO * Target Tilt position is 0", "PP * Current Pan position is 0"]
    assert port.ask("LD L ED E ", 4) == ["LD *", "L * Limit bounds are DISABLED (hard limits only: use care)", "ED *", "* Echoing OFF"]


def test_errors_in_the_units_words(manual: tuple[PtuEmulator, RawPort]) -> None:
    _, port = manual
    port.ask("ED ")
    assert port.ask("PP3200 TP-1000 TP605 PP-3091 ", 4) == [
        "! Maximum allowable Pan position is 3090",
        "! Minimum allowable Tilt position is -907",
        "! Maximum allowable Tilt position is 604",
        "! Minimum allowable Pan position is -3090",
    ]
    assert port.ask("PS3000 TS2903 PS10 ", 3) == [
        "! Pan speed cannot exceed 2902 positions/sec",
        "! Tilt speed cannot exceed 2902 positions/sec",
        "! Motor speed cannot be less than 31 pos/sec",
    ]
    assert port.ask("POS XYZ PP1.5 PR5 W ", 5) == [
        "! Illegal argument",
        "! Illegal Command",
        "! Illegal argument",
        "! Illegal argument",
        "! Illegal Command",
    ]
    assert port.ask("PO3000 PO200 ", 2) == ["*", "! Maximum allowable Pan position is 3090"]  # offsets add up


def test_motion_follows_the_trapezoidal_profile_in_time(manual: tuple[PtuEmulator, RawPort], clock: FakeClock) -> None:
    emu, port = manual
    port.ask("ED FT ", 2)
    t0 = clock.t
    assert port.ask("PP3000 ") == ["*"]
    ref = TrapezoidalAxis(speed=1000, accel=2000, base_speed=100, now=t0)
    eta = ref.command(3000, t0)
    assert eta == pytest.approx(move_duration(3000, 1000, 2000, 100))
    for dt in (0.1, 0.5, 1.7, 2.9):
        clock.t = t0 + dt
        assert port.ask("PP ") == [f"* {round(ref.position(t0 + dt))}"]
        state = emu.state()
        assert state.pan_moving and not state.tilt_moving
        assert state.pan_positions == pytest.approx(ref.position(t0 + dt))
        assert state.pan_velocity == pytest.approx(ref.velocity(t0 + dt) * 185.1428 / 3600)
    clock.t = t0 + eta + 0.01
    assert port.ask("PP ") == ["* 3000"]
    assert emu.position_deg() == pytest.approx((3000 * 185.1428 / 3600, 0.0))
    # speed changes on the fly
    port.ask("PP0 ")
    clock.advance(1.0)
    assert port.ask("PS500 ") == ["*"]
    clock.advance(1.0)
    assert emu.state().pan_velocity == pytest.approx(-500 * 185.1428 / 3600)


def test_await_blocks_later_commands_until_the_motion_ends(manual: tuple[PtuEmulator, RawPort], clock: FakeClock) -> None:
    _, port = manual
    port.ask("ED FT ", 2)
    assert port.ask("PP1000 ") == ["*"]
    port.send("A PP ")
    assert port.silence(0.15) == b""  # A waits, and PP waits behind it
    clock.advance(move_duration(1000, 1000, 2000, 100) + 0.01)
    assert port.lines(2) == ["*", "* 1000"]


def test_slaved_mode_holds_positions_until_await(manual: tuple[PtuEmulator, RawPort], clock: FakeClock) -> None:
    _, port = manual
    port.ask("ED FT ", 2)
    assert port.ask("S PP500 TP-300 ", 3) == ["*", "*", "*"]
    clock.advance(2.0)
    assert port.ask("PP TP ", 2) == ["* 0", "* 0"]  # nothing moved yet
    port.send("A ")
    assert port.silence(0.1) == b""
    clock.advance(2.0)
    assert port.lines(1) == ["*"]
    assert port.ask("PP TP I ", 3) == ["* 500", "* -300", "*"]


def test_halt_decelerates_short_of_the_target(manual: tuple[PtuEmulator, RawPort], clock: FakeClock) -> None:
    emu, port = manual
    port.ask("ED FT ", 2)
    port.ask("PP3000 TP500 ", 2)
    clock.advance(1.5)  # cruising at 1000 positions/s; a stop takes (1000^2 - 100^2) / 4000 = 247.5 positions
    before = emu.state().pan_positions
    assert port.ask("H ") == ["*"]
    clock.advance(5.0)
    state = emu.state()
    assert not state.moving
    assert state.pan_positions == pytest.approx(before + 247.5)
    assert port.ask("HP HT ", 2) == ["*", "*"]


def test_limits_disabled_runs_into_the_stop_and_reports_it_asynchronously(manual: tuple[PtuEmulator, RawPort], clock: FakeClock) -> None:
    emu, port = manual
    port.ask("ED FT ", 2)
    assert port.ask("LD L PP5000 ", 3) == ["*", "* Limit bounds are DISABLED (hard limits only: use care)", "*"]
    clock.advance(10.0)
    time.sleep(0.1)  # the serving thread notices the stop on its next turn
    assert port.ask("PP ") == ["!P* 3090"]  # the event has no line end: it leads the next line
    assert not emu.state().moving
    assert port.ask("LE PP5000 ", 2) == ["*", "! Maximum allowable Pan position is 3090"]


def test_pure_velocity_mode(manual: tuple[PtuEmulator, RawPort], clock: FakeClock) -> None:
    emu, port = manual
    port.ask("ED FT ", 2)
    assert port.ask("CV C PS-500 ", 3) == ["*", "* pure velocity speed control mode", "*"]
    clock.advance(2.0)
    assert emu.state().pan_velocity == pytest.approx(-500 * 185.1428 / 3600)
    assert port.ask("PS ") == ["* -500"]
    assert port.ask("PS0 ") == ["*"]
    clock.advance(2.0)
    assert not emu.state().moving
    assert port.ask("CI PS ", 2) == ["*", "* 1000"]


def test_defaults_save_restore_factory(manual: tuple[PtuEmulator, RawPort]) -> None:
    _, port = manual
    port.ask("ED FT ", 2)
    assert port.ask("PS2000 DS PS700 PS DR PS DF PS ", 8) == [
        "*",
        "*",
        "*",
        "* 700",
        "*",
        "* 2000",
        "*",
        "PS * Target Pan speed is 1000 positions/sec",
    ]
    # factory defaults bring echo and verbose feedback back
    assert port.ask("PP ") == ["PP * Current Pan position is 0"]


def test_reset_runs_to_the_limits_and_back_in_real_time() -> None:
    config = dataclasses.replace(MANUAL, reset_duration=0.4)
    with PtuEmulator(config) as emu:
        port = RawPort(emu.slave_path or "")
        port.ask("ED FT ", 2)
        port.ask("PP1000 ")
        t0 = time.monotonic()
        port.send("R PP ")
        extremes = [0.0, 0.0, 0.0, 0.0]
        while not port.serial.in_waiting and time.monotonic() - t0 < 3.0:
            s = emu.state()
            extremes = [
                min(extremes[0], s.pan_positions),
                max(extremes[1], s.pan_positions),
                min(extremes[2], s.tilt_positions),
                max(extremes[3], s.tilt_positions),
            ]
            time.sleep(0.002)
        assert port.lines(2) == ["!T!T!P!P*", "* 0"]
        elapsed = time.monotonic() - t0
        assert 0.3 <= elapsed <= 2.0
        assert extremes == pytest.approx([-3090, 3090, -907, 604], abs=60)
        assert port.ask("RP ", timeout=3.0) == ["!P!P*"]
        port.close()


def test_several_commands_unsolicited_help_and_unit_select(manual: tuple[PtuEmulator, RawPort]) -> None:
    _, port = manual
    port.ask("ED FT ", 2)
    lines = port.ask("? ", 6)
    assert lines[-1] == "*" and "PTU-D46 emulator" in lines[0]
    assert port.ask("_0 O ", 2) == ["*", "* 120,78,78"]
    assert port.ask("FV O ", 2) == ["*", "* Input 12 VDC @ 78 degF"]


def _fastest_answer(port: RawPort, text: str, repeats: int) -> tuple[str, float]:
    """The one-line answer to ``text`` and the shortest of ``repeats`` round trips, s (write to last byte)."""
    took = []
    for _ in range(repeats):
        t0 = time.monotonic()
        (line,) = port.ask(text)
        took.append(time.monotonic() - t0)
    return line, min(took)


def test_output_pacing_at_9600_baud() -> None:
    with PtuEmulator(dataclasses.replace(MANUAL, baudrate=9600)) as emu:
        port = RawPort(emu.slave_path or "")
        t0 = time.monotonic()
        lines = port.ask("PN PX TN TX PR TR ", 6)  # ~200 bytes: at least 0.2 s at 960 bytes/s
        assert time.monotonic() - t0 >= 0.18
        assert lines[0] == "PN * Minimum Pan position is -3090"
        port.close()


def test_a_short_reply_takes_its_line_time_too() -> None:
    """No byte arrives sooner than on a real 9600-baud line: a reply's last byte its length in character times after
    the command (what the driver's estimate of when the unit answered relies on)."""
    with PtuEmulator(dataclasses.replace(MANUAL, baudrate=9600)) as emu:
        port = RawPort(emu.slave_path or "")
        port.ask("ED FT ", 2)
        line, took = _fastest_answer(port, "PP ", 5)
        assert line == "* 0"
        assert took / (len(line) + 2) >= 10.0 / 9600 * 0.97, took  # its CR LF too
        port.close()


def test_a_command_acts_when_its_last_byte_has_crossed_the_line() -> None:
    """The incoming line is paced too: 40 blanks and ``PP `` take 43 character times to reach the unit, so its
    5-byte answer comes no sooner than 48 character times after the write (the pty itself delivers at once)."""
    with PtuEmulator(dataclasses.replace(MANUAL, baudrate=9600)) as emu:
        port = RawPort(emu.slave_path or "")
        port.ask("ED FT ", 2)
        line, took = _fastest_answer(port, " " * 40 + "PP ", 3)
        assert line == "* 0"
        assert took >= (43 + 5) * 10.0 / 9600 * 0.97, took
        port.close()


def test_the_unit_keeps_listening_while_it_answers() -> None:
    """Full duplex: a move sent while six long replies (about 0.2 s of line time) are still going out starts once
    its own bytes have arrived, not after those replies; its ``*`` is sent after them, in order."""
    with PtuEmulator(dataclasses.replace(MANUAL, baudrate=9600, echo=False)) as emu:
        port = RawPort(emu.slave_path or "")
        t0 = time.monotonic()
        port.send("PN PX TN TX PR TR ")  # verbose: about 200 bytes of answers
        time.sleep(0.02)
        port.send("PP1000 ")
        moving = None
        while moving is None and time.monotonic() - t0 < 1.0:
            if emu.state().pan != 0.0:
                moving = time.monotonic() - t0
        lines = port.lines(7)
        answered = time.monotonic() - t0
        assert moving is not None and moving < 0.1, moving
        assert answered >= 0.18 and lines[-1] == "*" and lines[0].endswith(" -3090"), (answered, lines)
        port.close()


def test_link_path_is_replaced_and_removed_and_the_port_vanishes(tmp_path: Path) -> None:
    link = tmp_path / "ptu"
    link.symlink_to("/nonexistent/stale")
    emu = PtuEmulator(FAST, link_path=link)
    slave = emu.start()
    assert os.readlink(link) == slave and emu.port == str(link)
    port = RawPort(str(link))
    assert port.ask("PP ") == ["PP * Current Pan position is 0"]
    emu.stop()
    assert not os.path.lexists(link)
    with pytest.raises(serial.SerialException):
        port.serial.read(1)
    port.close()
    with pytest.raises(RuntimeError, match="not running"):
        _ = emu.port
    emu.stop()  # idempotent
    emu.start()  # replug: same unit, new pty, same link
    port = RawPort(str(link))
    assert port.ask("PP ") == ["PP * Current Pan position is 0"]
    port.close()
    emu.stop()


def test_config_from_degrees_and_validation() -> None:
    paper = EmulatorConfig.from_degrees()
    assert (paper.pan_min, paper.pan_max, paper.tilt_min, paper.tilt_max) == (-7000, 7000, -3655, 2411)
    assert paper == EmulatorConfig()
    half = EmulatorConfig.from_degrees((-158.9, 158.9), (-46.6, 31.1), 185.1428, max_speed=149.2)
    assert (half.pan_max, half.tilt_min, half.tilt_max, half.max_speed) == (3089, -906, 604, 2901)
    with pytest.raises(ValueError, match=r"pan limits must satisfy min < 0 < max positions, got 10\.\.20"):
        EmulatorConfig(pan_min=10, pan_max=20)
    with pytest.raises(ValueError, match="min_speed <= speed <= max_speed positions/s, got 124 <= 99999 <= 11667"):
        EmulatorConfig(speed=99999)
    with pytest.raises(ValueError, match="tilt_resolution must be > 0 arc-seconds per position, got 0"):
        EmulatorConfig(tilt_resolution=0)


def test_cli_prints_the_pty_path_and_serves_it(tmp_path: Path) -> None:
    link = tmp_path / "cli-ptu"
    args = ["--link", str(link), "--baud", "0", "--pan-limits", "-45", "45", "--resolution", "46.2857"]  # override the rig's
    proc = subprocess.Popen(
        [sys.executable, "-m", "saccade_sim.ptu_emulator", *args],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()
        assert first.startswith("/dev/") and str(link) in first
        port = RawPort(str(link))
        assert port.ask("ED FT PX ", 3) == ["ED *", "*", "* 3500"]
        port.close()
    finally:
        proc.terminate()
        assert proc.wait(timeout=5) == 0
    assert not link.exists()
