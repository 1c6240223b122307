"""PtuDriver on a bad line: noise, partial and unsolicited lines, limit events, silence, a vanishing port."""

from __future__ import annotations

import dataclasses
import socket
import threading
import time

import pytest
import serial
from ptu_helpers import FAST

from saccade_ptu_driver import PtuConnectionError, PtuDriver, PtuTimeout, SerialTransport
from saccade_sim.ptu_emulator import PtuEmulator

DEG = FAST.pan_resolution / 3600


def test_garbage_bytes_and_lines_on_the_wire(driver: PtuDriver, emulator: PtuEmulator) -> None:
    driver.move_to(10.0, 5.0, wait=True)
    emulator.inject(b"\x00\xfe\x13#%garbage")  # no line end: the next reply starts after it
    assert driver.position() == pytest.approx((10.0, 5.0), abs=DEG)
    emulator.inject(b"\x07\x1b[2J noise line\r\n\xff\xfe\r\n")
    assert driver.position() == pytest.approx((10.0, 5.0), abs=DEG)
    emulator.inject(b"x" * 5000)  # a flood with no line end at all
    assert driver.position() == pytest.approx((10.0, 5.0), abs=DEG)
    stats = driver.stats
    assert stats.communication_errors == 0 and stats.unit_errors == 0
    assert stats.ignored_lines + stats.stale_lines >= 2


def test_unsolicited_lines_are_skipped_and_counted(driver: PtuDriver, emulator: PtuEmulator) -> None:
    emulator.send_line("independent (default) speed control mode")  # flir_ptu issue #22 crashed on this
    time.sleep(0.05)
    driver.move_to(-3.0, 2.0, wait=True)
    assert driver.position() == pytest.approx((-3.0, 2.0), abs=DEG)
    assert driver.stats.ignored_lines >= 1
    assert driver.error_count == 0


class _ChattyTransport(SerialTransport):
    """Opens the port, then has the unit print a line of its own before anything is asked."""

    def __init__(self, url: str, emulator: PtuEmulator) -> None:
        super().__init__(url)
        self.emulator = emulator

    def open(self) -> None:
        super().open()
        self.emulator.send_line("independent (default) speed control mode")
        self.emulator.inject(b"\x00\x00")


def test_connect_tolerates_an_unsolicited_line_and_echo(emulator: PtuEmulator) -> None:
    # a fresh unit: echo on, verbose feedback, and a line nobody asked for
    with PtuDriver(_ChattyTransport(emulator.port, emulator), timeout=0.5) as drv:
        assert drv.limits.pan_max == pytest.approx(7000 * DEG)
        assert drv.position() == (0.0, 0.0)
        assert drv.error_count == 0


def test_partial_lines_at_9600_baud(link: str) -> None:
    config = dataclasses.replace(FAST, baudrate=9600)  # replies come in 8-byte pieces, ~1 ms a byte
    with PtuEmulator(config, link_path=link) as emu, PtuDriver(emu.port, timeout=0.5) as drv:
        emu.inject(b"* 12")  # a stale fragment with no line end: must not be glued to our reply
        time.sleep(0.05)
        assert drv.position() == (0.0, 0.0)
        drv.move_to(15.0, -15.0, wait=True)
        assert drv.position() == pytest.approx((15.0, -15.0), abs=DEG)
        assert drv.error_count == 0


def test_limit_events_reach_the_driver_also_inside_replies(emulator: PtuEmulator) -> None:
    hits: list[str] = []
    with PtuDriver(emulator.port, timeout=0.5, on_limit_hit=hits.append) as drv:
        drv.command("LD")  # the unit no longer refuses; it runs into its stop instead
        drv.command("PP9000")  # raw: the driver's own check is bypassed on purpose
        time.sleep(0.5)
        pan, _ = drv.wait_until_done(timeout=2.0)
        assert pan == pytest.approx(7000 * DEG)
        assert hits == ["pan"] and drv.stats.limit_events_pan == 1
        emulator.inject(b"!T")  # an event on its own, with no line end
        assert drv.position()[1] == 0.0
        assert hits == ["pan", "tilt"] and drv.stats.limit_events_tilt == 1
        drv.command("LE")


def test_silence_gives_a_clear_timeout_quickly_and_recovers(driver: PtuDriver, emulator: PtuEmulator) -> None:
    emulator.set_silent(True)
    t0 = time.monotonic()
    with pytest.raises(PtuTimeout, match=r"no reply to 'PP' from '.*ptu' within 0\.5 s") as info:
        driver.position()
    assert time.monotonic() - t0 < 1.0
    assert (info.value.command, info.value.timeout) == ("PP", 0.5)
    emulator.set_silent(False)
    driver.move_to(5.0, 5.0, wait=True)
    assert driver.position() == pytest.approx((5.0, 5.0), abs=DEG)
    assert driver.stats.timeouts == 1 and driver.connected


def test_a_silent_unit_fails_the_connection_naming_the_command(emulator: PtuEmulator) -> None:
    emulator.set_silent(True)
    t0 = time.monotonic()
    with pytest.raises(PtuConnectionError, match=r"did not initialise: no reply to 'ED'") as info:
        PtuDriver(emulator.port, timeout=0.3)
    assert isinstance(info.value.__cause__, PtuTimeout)
    assert time.monotonic() - t0 < 1.5


def test_port_vanishes_then_comes_back_at_the_same_path(link: str) -> None:
    emu = PtuEmulator(FAST, link_path=link)
    emu.start()
    drv = PtuDriver(link, timeout=0.5)
    try:
        drv.set_speed(77.0, 33.0)
        drv.move_to(20.0, 0.0, wait=True)
        emu.stop()  # unplugged: the pty is gone
        t0 = time.monotonic()
        with pytest.raises(PtuConnectionError, match=r"PTU port '.*ptu' failed") as info:
            drv.position()
        assert time.monotonic() - t0 < 1.0
        assert isinstance(info.value.__cause__, OSError)  # serial.SerialException is an OSError (IOError)
        assert not drv.connected
        with pytest.raises(PtuConnectionError, match=r"cannot open PTU port '.*ptu'"):
            drv.position()  # still gone: the retry fails clearly, at once
        emu = PtuEmulator(FAST, link_path=link)  # power-cycled unit: echo on, verbose, at 0, default speeds
        emu.start()
        assert drv.position() == (0.0, 0.0)  # reconnected on its own
        assert drv.speed() == pytest.approx((77.0, 33.0), abs=DEG)  # what we set survives the power cycle
        stats = drv.stats
        assert stats.reconnects == 1 and stats.connection_errors == 2
        drv.move_to(-10.0, 10.0, wait=True)
        assert emu.position_deg() == pytest.approx((-10.0, 10.0), abs=DEG)
    finally:
        drv.close()
        emu.stop()


def test_replug_without_auto_reconnect_needs_reconnect(link: str) -> None:
    emu = PtuEmulator(FAST, link_path=link)
    emu.start()
    drv = PtuDriver(link, timeout=0.5, auto_reconnect=False)
    try:
        drv.move_to(5.0, 0.0, wait=True)
        emu.stop()
        emu.start()  # the same unit on a new pty: it kept its position
        with pytest.raises(PtuConnectionError):
            drv.position()
        with pytest.raises(PtuConnectionError, match="disconnected; call reconnect"):
            drv.position()
        drv.reconnect()
        assert drv.position() == pytest.approx((5.0, 0.0), abs=DEG)
    finally:
        drv.close()
        emu.stop()


def test_threads_share_one_driver(driver: PtuDriver) -> None:
    errors: list[BaseException] = []
    seen: list[tuple[float, float]] = []

    def poll() -> None:
        try:
            for _ in range(40):
                seen.append(driver.position())
        except (PtuTimeout, PtuConnectionError, AssertionError) as exc:  # would be a failure
            errors.append(exc)

    threads = [threading.Thread(target=poll) for _ in range(4)]
    for t in threads:
        t.start()
    for target in (10.0, -10.0, 0.0):
        driver.move_to(target, -target / 2, wait=True)
    for t in threads:
        t.join()
    assert errors == [] and len(seen) == 160
    assert all(-10.0 - DEG <= p <= 10.0 + DEG and -5.0 - DEG <= t <= 5.0 + DEG for p, t in seen)
    assert driver.error_count == 0


def test_a_pyserial_url_works_like_a_device(emulator: PtuEmulator) -> None:
    """``socket://host:port`` (a serial-to-Ethernet adapter), bridged here to the emulator's pty."""
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    pty = serial.serial_for_url(emulator.port, timeout=0.005)
    stop = threading.Event()

    def bridge() -> None:
        conn, _ = server.accept()
        conn.settimeout(0.005)
        with conn:
            while not stop.is_set():
                try:
                    data = conn.recv(4096)
                    if not data:
                        return
                    pty.write(data)
                except TimeoutError:
                    pass
                if waiting := pty.in_waiting:
                    conn.sendall(pty.read(waiting))

    thread = threading.Thread(target=bridge, daemon=True)
    thread.start()
    try:
        with PtuDriver(f"socket://127.0.0.1:{port}", timeout=0.5) as drv:
            assert drv.description == f"socket://127.0.0.1:{port}"
            drv.move_to(12.0, -6.0, wait=True)
            assert drv.position() == pytest.approx((12.0, -6.0), abs=DEG)
            assert emulator.position_deg() == pytest.approx((12.0, -6.0), abs=DEG)
    finally:
        stop.set()
        thread.join(timeout=2.0)
        pty.close()
        server.close()
