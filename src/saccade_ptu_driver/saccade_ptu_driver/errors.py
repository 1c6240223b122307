"""Domain errors of the PTU-D46 driver.

Every error a caller of :class:`saccade_ptu_driver.driver.PtuDriver` sees is a :class:`PtuError`;
low-level causes (``serial.SerialException``, ``OSError``, ``TimeoutError``) are chained with
``raise ... from``. The subclasses also derive from the matching built-in so generic handlers
(``except ValueError``, ``except TimeoutError``, ``except ConnectionError``) still work.
"""

from __future__ import annotations

__all__ = [
    "PtuCommandError",
    "PtuConnectionError",
    "PtuError",
    "PtuLimitError",
    "PtuProtocolError",
    "PtuTimeout",
]


class PtuError(Exception):
    """Base of every PTU driver error."""


class PtuConnectionError(PtuError, ConnectionError):
    """The port could not be opened, or it failed or vanished during an exchange."""


class PtuTimeout(PtuError, TimeoutError):
    """The unit did not answer ``command`` within ``timeout`` seconds (or a motion did not end)."""

    def __init__(self, message: str, *, command: str = "", timeout: float = 0.0) -> None:
        super().__init__(message)
        self.command = command
        self.timeout = timeout


class PtuProtocolError(PtuError):
    """The unit answered, but not in a form the protocol allows for ``command``."""

    def __init__(self, message: str, *, command: str = "", line: str = "") -> None:
        super().__init__(message)
        self.command = command
        self.line = line


class PtuCommandError(PtuError):
    """The unit refused ``command`` with ``! <unit_message>`` (other than a limit)."""

    def __init__(self, message: str, *, command: str = "", unit_message: str = "") -> None:
        super().__init__(message)
        self.command = command
        self.unit_message = unit_message


class PtuLimitError(PtuCommandError, ValueError):
    """A position, speed or acceleration outside what the unit allows.

    Raised by the driver *before* anything is sent when it can tell from the limits the unit
    reported, and when the unit itself answers ``! Maximum allowable ...`` and the like.
    ``axis`` is ``"pan"`` or ``"tilt"`` (or ``""`` if unknown), ``value`` the offending value and
    ``limit`` the bound, both in the units the message names (``None`` if unknown).
    """

    def __init__(
        self,
        message: str,
        *,
        axis: str = "",
        value: float | None = None,
        limit: float | None = None,
        command: str = "",
        unit_message: str = "",
    ) -> None:
        super().__init__(message, command=command, unit_message=unit_message)
        self.axis = axis
        self.value = value
        self.limit = limit
