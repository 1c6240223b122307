"""Draw the view where the head will come to rest while it is still on its way there.

The emulated unit's motion is planned in full when a command arrives (:mod:`saccade_sim.motion`),
so the pose it will rest at is known long before it gets there. :class:`RestPosePreparer` runs a
thread that, after each command (once the line has been quiet for ``quiet_s``: the pan and the tilt
command of one move may come one after the other), asks where the plan rests and, when that is a
new pose, has it drawn (:meth:`saccade_sim.render.Renderer.prepare`). The first frame exposed there
then costs what a resting head's frame costs, and it is the same image: only the time of the drawing
moves, from the exposure into the move.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from saccade_core.validation import non_negative_number

__all__ = ["RestPosePreparer"]


class RestPosePreparer:
    """Calls ``prepare(pan, tilt)`` for each new pose ``rest_pose()`` names after a :meth:`notify`.

    ``rest_pose``: where the current plan comes to rest, ``(pan, tilt)`` degrees, or None (no rest in
    sight, or nothing to draw). ``prepare`` runs on the preparer's own thread; an error it raises ends
    the thread with its traceback on stderr (:func:`threading.excepthook`), and the exposures draw as
    they would without it.
    """

    def __init__(self, rest_pose: Callable[[], tuple[float, float] | None], prepare: Callable[[float, float], None], *, quiet_s: float = 0.02) -> None:
        non_negative_number("quiet_s", quiet_s, unit="s")
        self._rest_pose, self._prepare, self._quiet_s = rest_pose, prepare, float(quiet_s)
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self.last_prepared: tuple[float, float] | None = None  # the pose drawn ahead last
        self.prepared = 0  # poses drawn ahead
        self._thread = threading.Thread(target=self._run, name="saccade_sim rest pose", daemon=True)
        self._thread.start()

    def notify(self) -> None:
        """A command reached the unit (cheap: call it from the line's thread)."""
        self._wake.set()

    def stop(self, timeout: float = 2.0) -> None:
        """End the thread (idempotent)."""
        self._stopping.set()
        self._wake.set()
        self._thread.join(timeout)

    def _run(self) -> None:
        while not self._stopping.is_set():
            self._wake.wait()
            self._wake.clear()
            while self._wake.wait(self._quiet_s) and not self._stopping.is_set():  # until the line is quiet
                self._wake.clear()
            if self._stopping.is_set():
                return
            pose = self._rest_pose()
            if pose is not None and pose != self.last_prepared:
                self._prepare(*pose)
                self.last_prepared = pose
                self.prepared += 1
