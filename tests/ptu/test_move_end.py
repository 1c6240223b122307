"""When a move ended: the unit's profile confirmed by the sample after it, or that sample when the profile failed.

The pure bookkeeping (:class:`~saccade_ptu_driver.tracking.MoveEnd`) is checked on hand-made samples;
the driver's figure against the emulated unit's own end of motion (watched at 2 kHz) on a
9600-baud line, where one position query takes some 20 ms: the end it reports must lie at the
unit's stop (within a few ms), not at the sample's stamp, and where the unit moves slower than the profile the driver
read from it, at the sample that found it done (never before the stop).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest

from saccade_ptu_driver import PtuDriver
from saccade_ptu_driver.tracking import MoveEnd
from saccade_sim.ptu_emulator import EmulatorConfig, PtuEmulator

# a unit paced like the real one's 9600-baud line: 60 deg/s, 300 deg/s^2 (positions of 0.0129 deg)
PACED = EmulatorConfig.from_degrees(max_speed=300.0, speed=60.0, accel=300.0, baudrate=9600)


def test_a_confirmed_prediction_is_the_end() -> None:
    end = MoveEnd()
    end.commanded(10.0, predicted=10.5)
    assert end.observe(10.01, 10.02, moving=True, at_target=False) is None
    assert end.observe(10.505, 10.515, moving=False, at_target=True) == 10.5  # the profile's end, not the sample's
    assert end.observe(10.6, 10.61, moving=False, at_target=True) == 10.5  # later samples keep it


def test_the_end_lies_between_the_last_motion_and_the_confirming_sample() -> None:
    end = MoveEnd()
    end.commanded(10.0, predicted=10.3)
    end.observe(10.32, 10.33, moving=True, at_target=False)  # asked after the prediction, still moving: it failed
    assert end.observe(10.38, 10.39, moving=False, at_target=True) == 10.39
    end.commanded(20.0, predicted=20.3)
    end.observe(20.28, 20.31, moving=True, at_target=False)  # asked before the prediction, read after it
    assert end.observe(20.33, 20.34, moving=False, at_target=True) == 20.31
    end.commanded(30.0, predicted=29.9)  # a prediction before the command: never before the command
    assert end.observe(30.01, 30.02, moving=False, at_target=True) == 30.0


def test_without_a_prediction_or_short_of_the_target_the_sample_is_the_end() -> None:
    end = MoveEnd()
    end.commanded(10.0, predicted=None)  # a halt, a reset
    assert end.observe(10.2, 10.21, moving=False, at_target=False) == 10.21
    end.commanded(20.0, predicted=20.3)
    assert end.observe(20.31, 20.32, moving=False, at_target=False) == 20.32  # stopped short: the profile does not apply
    end.observe(20.4, 20.41, moving=True, at_target=False)  # moving again (a command from elsewhere)
    assert end.ended is None


class StopWatch:
    """Watches the emulated unit at 2 kHz and remembers when it last came to rest."""

    def __init__(self, emulator: PtuEmulator) -> None:
        self.emulator, self.stopped_at = emulator, 0.0
        self._moving = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            s = self.emulator.state()
            if self._moving and not s.moving:
                self.stopped_at = s.stamp
            self._moving = s.moving
            time.sleep(0.0005)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()


@pytest.fixture
def paced(link: str) -> Iterator[tuple[PtuEmulator, PtuDriver, StopWatch]]:
    with PtuEmulator(PACED, link_path=link) as emu, PtuDriver(emu.port) as drv:
        watch = StopWatch(emu)
        try:
            yield emu, drv, watch
        finally:
            watch.close()


def done_state(drv: PtuDriver, first_look: float):  # type: ignore[no-untyped-def]
    """Sample as the driver node does: just after the predicted end, then at 20 Hz until done."""
    time.sleep(max(first_look - time.monotonic(), 0.0))
    for _ in range(100):
        state = drv.state()
        if not state.moving:
            return state
        time.sleep(0.05)
    raise AssertionError("the move did not end within 5 s")


def test_the_driver_reports_the_units_stop_not_its_sample(paced: tuple[PtuEmulator, PtuDriver, StopWatch]) -> None:
    _, drv, watch = paced
    drv.state()  # where the first move starts from (without it the driver cannot predict that move's end)
    gains, errors = [], []
    for pan, tilt in ((20.0, -5.0), (-10.0, 8.0), (-9.0, 8.0), (15.0, 15.0)):
        drv.move_to(pan, tilt)
        assert drv.state().arrived is None  # the first sample after the command: on its way
        predicted = drv.expected_arrival
        assert predicted is not None
        state = done_state(drv, predicted + 0.005)
        assert state.arrived is not None
        time.sleep(0.01)  # the watch has seen the stop
        assert watch.stopped_at - 0.002 <= state.arrived <= watch.stopped_at + 0.012, (state.arrived, watch.stopped_at)
        gains.append(state.stamp - state.arrived)
        errors.append(state.arrived - watch.stopped_at)
        print(
            f"predicted {predicted - watch.stopped_at:+.4f} s, reported {state.arrived - watch.stopped_at:+.4f} s, "
            f"sample {state.stamp - watch.stopped_at:+.4f} s from the stop"
        )
    # the sample that confirms it is stamped in the middle of a 9600-baud query: the end is known that much sooner
    assert min(gains) >= 0.008, gains
    # each axis from when the unit answered its command (its reply's line time back from its last byte): the profile's
    # end lies at the stop itself, where a late-read reply only makes it later
    assert sorted(errors)[len(errors) // 2] <= 0.004, errors


def test_a_unit_slower_than_its_profile_ends_at_the_sample(paced: tuple[PtuEmulator, PtuDriver, StopWatch]) -> None:
    _, drv, watch = paced
    drv.state()
    slower = round(100.0 * 3600.0 / PACED.pan_resolution)  # 100 deg/s^2 in positions/s^2
    drv.command(f"PA{slower}")  # behind the driver's back: it still predicts with 300 deg/s^2
    drv.move_to(25.0, 0.0)
    predicted = drv.expected_arrival
    assert predicted is not None
    state = done_state(drv, predicted + 0.005)
    time.sleep(0.01)
    assert state.arrived is not None
    assert watch.stopped_at > predicted + 0.05  # the profile failed by far
    assert state.arrived == state.stamp  # so the sample that found it done is all it can tell
    assert state.arrived >= watch.stopped_at - 0.002


def test_an_unpaced_line_never_makes_the_end_early(link: str) -> None:
    """A pty emulator that answers at once (no line time): the replies came faster than a 9600-baud line could carry
    them, so the driver takes them as read (not their line time earlier) and the predicted end is never before the stop."""
    unpaced = EmulatorConfig.from_degrees(max_speed=300.0, speed=60.0, accel=300.0, baudrate=None)
    with PtuEmulator(unpaced, link_path=link) as emu, PtuDriver(emu.port) as drv:
        watch = StopWatch(emu)
        try:
            drv.state()
            for pan, tilt in ((12.0, -4.0), (-6.0, 3.0)):
                drv.move_to(pan, tilt)
                predicted = drv.expected_arrival
                assert predicted is not None
                state = done_state(drv, predicted + 0.005)
                time.sleep(0.01)
                assert state.arrived is not None and state.arrived >= watch.stopped_at - 0.001, (state.arrived, watch.stopped_at)
        finally:
            watch.close()
