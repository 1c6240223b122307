"""Stop signals for the processes that own a graph (``bringup``, ``demo``): an exception in the main thread.

SIGINT (Ctrl-C), SIGTERM (``kill``, systemd's stop, ``timeout``) and SIGHUP (a closed terminal) raise
:class:`StopRequested` within :func:`signals_stop`, wherever the main thread is, as ``KeyboardInterrupt``
is raised for SIGINT; the ``finally`` or ``with`` that owns the :class:`~saccade_bringup.graph.Graph`
then stops its nodes, and later signals are ignored so that stop runs to its end.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from types import FrameType

__all__ = ["STOP_SIGNALS", "StopRequested", "signals_stop"]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""What stops a graph's owner: Ctrl-C, ``kill``/systemd/``timeout``, a closed terminal."""


class StopRequested(BaseException):
    """One of :data:`STOP_SIGNALS` arrived (raised in the main thread, as ``KeyboardInterrupt`` is for SIGINT)."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"{signal.Signals(signum).name} received")
        self.signum = signum


@contextmanager
def signals_stop(signals: Sequence[int] = STOP_SIGNALS) -> Iterator[None]:
    """Within: the first of ``signals`` raises :class:`StopRequested`; every later one is ignored, so the clean-up
    that follows (stopping the graph) runs to its end. The previous handlers come back on exit."""

    def handle(signum: int, frame: FrameType | None) -> None:
        for number in signals:
            signal.signal(number, signal.SIG_IGN)
        raise StopRequested(signum)

    previous = {number: signal.signal(number, handle) for number in signals}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
