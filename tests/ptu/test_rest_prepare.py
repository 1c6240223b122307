"""The view where a move ends is drawn while the head is on its way: the emulator's commands wake the preparer."""

from __future__ import annotations

import threading
import time

import pytest
from ptu_helpers import RawPort

from saccade_sim.ptu_emulator import PtuEmulator
from saccade_sim.ptu_unit import EmulatorConfig
from saccade_sim.rest_prepare import RestPosePreparer

# a slow unit: a move of 3000 positions takes over a second, ample time to see the drawing ahead happen mid-move
SLOW = EmulatorConfig(
    pan_min=-3090, pan_max=3090, tilt_min=-907, tilt_max=604, pan_resolution=185.1428, tilt_resolution=185.1428,
    max_speed=2902, min_speed=31, speed=2000, base_speed=100, accel=2000, baudrate=None, reset_duration=0.3,
)  # fmt: skip
HORIZON_S = 3600.0


def test_the_pose_a_move_ends_at_is_drawn_once_while_the_head_moves_and_is_exactly_where_it_rests() -> None:
    drawn: list[tuple[float, float, bool]] = []
    emulator: PtuEmulator | None = None

    def rest_pose() -> tuple[float, float] | None:
        assert emulator is not None
        rest = emulator.state_at(emulator.now() + HORIZON_S)
        return None if rest.moving else (rest.pan, rest.tilt)

    def prepare(pan: float, tilt: float) -> None:
        assert emulator is not None
        drawn.append((pan, tilt, emulator.state().moving))

    preparer = RestPosePreparer(rest_pose, prepare)
    emulator = PtuEmulator(SLOW, on_command=preparer.notify)
    port = RawPort(emulator.start())
    try:
        port.ask("ED ")  # terse replies
        port.send("PP3000 TP-600 ")  # both axes of one move in one exchange, as the driver sends them: one pose to draw
        port.lines(2)
        deadline = time.monotonic() + 1.0
        while not drawn and time.monotonic() < deadline:
            time.sleep(0.005)
        assert len(drawn) == 1 and drawn[0][2], drawn  # drawn while moving
        while emulator.state().moving:
            time.sleep(0.02)
        rest = emulator.state()
        assert drawn[0][:2] == (rest.pan, rest.tilt)  # the very floats an exposure at rest renders at
        assert drawn[0][0] == pytest.approx(3000 * 185.1428 / 3600.0)
        port.ask("PP ")  # a query reaches the unit too: the pose is the same, nothing is drawn again
        time.sleep(0.1)
        assert len(drawn) == 1 and preparer.prepared == 1
    finally:
        port.close()
        emulator.stop()
        preparer.stop()


def test_a_plan_that_rests_nowhere_and_an_owner_that_wants_nothing_draw_nothing() -> None:
    calls: list[tuple[float, float]] = []
    answers: list[tuple[float, float] | None] = [None]
    preparer = RestPosePreparer(lambda: answers[0], lambda p, t: calls.append((p, t)), quiet_s=0.0)
    try:
        preparer.notify()
        time.sleep(0.05)
        assert calls == [] and preparer.last_prepared is None
        answers[0] = (1.5, -2.0)
        preparer.notify()
        deadline = time.monotonic() + 1.0
        while not calls and time.monotonic() < deadline:
            time.sleep(0.005)
        assert calls == [(1.5, -2.0)] and preparer.last_prepared == (1.5, -2.0)
    finally:
        preparer.stop()
    assert not any(t.name == "saccade_sim rest pose" and t.is_alive() for t in threading.enumerate())
    with pytest.raises(ValueError, match="quiet_s"):
        RestPosePreparer(lambda: None, lambda p, t: None, quiet_s=-1.0)
