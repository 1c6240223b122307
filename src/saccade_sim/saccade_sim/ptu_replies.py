"""The PTU-D46's replies in the unit's own words, for :class:`saccade_sim.ptu_unit.PtuUnit`.

A query answers ``* <value>`` in terse feedback (``FT``) and ``* <sentence>`` in verbose feedback
(``FV``, the power-up mode); the sentences are below, ``{axis}`` the unit's word for the axis
(``Pan``, ``Tilt``). The mode queries ``E``, ``F``, ``L`` and ``C`` answer their sentence in both
modes: the manual shows ``F * ASCII terse mode`` after ``FT``, the FLIR E-series library expects
``E * Echoing ON`` after it set terse feedback, and flir_ptu reads the mode from the first letter of
the ``C`` reply after ``ft``. Where each sentence comes from (the PTU-D46 manual v2.14.0, the
D300 manual, MRPT, ARIA, Miro, flir_ptu, flirptu): the table in ``docs/ptu_emulator.md``.
"""

from __future__ import annotations

__all__ = ["AXIS_SENTENCES", "CONTROL_MODE", "ECHO", "FEEDBACK", "LIMITS", "voltage"]

# <axis letter><op> queries, verbose; the terse reply is the value alone
AXIS_SENTENCES: dict[str, str] = {
    "P": "Current {axis} position is {value}",
    "O": "Target {axis} position is {value}",  # the desired position (where the axis is going)
    "S": "Target {axis} speed is {value} positions/sec",
    "A": "{axis} acceleration is {value} positions/sec^2",
    "B": "Current {axis} base speed is {value} positions/sec",
    "U": "Maximum {axis} speed is {value} positions/sec",
    "L": "Minimum {axis} speed is {value} positions/sec",
    "R": "{value} seconds arc per position",
    "N": "Minimum {axis} position is {value}",
    "X": "Maximum {axis} position is {value}",
}

ECHO = {True: "Echoing ON", False: "Echoing OFF"}
FEEDBACK = {True: "ASCII verbose mode", False: "ASCII terse mode"}
LIMITS = {True: "Limit bounds are ENABLED (soft limits enabled)", False: "Limit bounds are DISABLED (hard limits only: use care)"}
CONTROL_MODE = {"independent": "independent (default) speed control mode", "velocity": "pure velocity speed control mode"}


def voltage(volts: float, degrees_f: float) -> str:
    """The verbose answer to ``O``: the input supply voltage and the controller's temperature."""
    return f"Input {volts:.0f} VDC @ {degrees_f:.0f} degF"
