"""One executed saccade as the algorithms see it: measured states in degrees, motion vectors in centred pixels.

:class:`SaccadeRecord` is what exploration and centring produce, what a sample set stores
(:mod:`saccade_model.samples`) and what a ``saccade_interfaces/Saccade`` message carries
(:mod:`saccade_ros.saccade_msg_ros` writes one, :func:`saccade_ros.messages.saccade_from_message`
reads one back). Pure: numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_core.validation import finite_array, finite_state, integer

__all__ = ["KIND_CENTER", "KIND_EXPLORE", "SaccadeRecord"]

KIND_EXPLORE = 0  # an exploratory saccade of the learner
KIND_CENTER = 1  # a centring saccade of the controller

FloatArray = npt.NDArray[np.float64]


def _frozen_state(value: npt.ArrayLike, name: str) -> FloatArray:
    state = finite_state(name, value)
    state.setflags(write=False)
    return state


@dataclass(frozen=True, eq=False)
class SaccadeRecord:
    """One saccade: measured start/end states (degrees), target, stamp, kind and its motion vectors.

    ``points`` is ``(n, 8)`` centred pixels ``[x_l(t), y_l(t), x_r(t), y_r(t), x_l(t+1), y_l(t+1),
    x_r(t+1), y_r(t+1)]``; ``n`` may be 0 (nothing matched). ``target`` defaults to ``end``.
    ``n_rejected`` counts the motion vectors that were matched but that the saccade does not explain
    (things moving on their own, parts fixed to the head, false matches): not in ``points``.
    """

    start: FloatArray
    end: FloatArray
    points: FloatArray
    target: FloatArray | None = None
    stamp: float = float("nan")  # seconds
    kind: int = KIND_EXPLORE
    n_rejected: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _frozen_state(self.start, "start"))
        object.__setattr__(self, "end", _frozen_state(self.end, "end"))
        object.__setattr__(self, "target", _frozen_state(self.end if self.target is None else self.target, "target"))
        points = np.array(self.points, dtype=np.float64)
        points = finite_array("points", points, 8, what="(p_l(t), p_r(t), p_l(t+1), p_r(t+1))")
        points.setflags(write=False)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "stamp", float(self.stamp))
        object.__setattr__(self, "n_rejected", integer("n_rejected", self.n_rejected, 0))
        if self.kind not in (KIND_EXPLORE, KIND_CENTER):
            raise ValueError(f"kind must be KIND_EXPLORE (0) or KIND_CENTER (1), got {self.kind!r}")

    @property
    def n_samples(self) -> int:
        """Number of motion vectors."""
        return int(self.points.shape[0])

    @property
    def inputs(self) -> FloatArray:
        """``(n, 8)`` inputs ``(s(t), s(t+1), p_l(t), p_r(t))``: degrees, then centred pixels."""
        n = self.n_samples
        return np.hstack([np.tile(self.start, (n, 1)), np.tile(self.end, (n, 1)), self.points[:, :4]])

    @property
    def outputs(self) -> FloatArray:
        """``(n, 4)`` outputs ``(p_l(t+1), p_r(t+1))`` in centred pixels."""
        return np.array(self.points[:, 4:])
