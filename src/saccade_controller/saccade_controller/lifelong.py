"""Life-long improvement of the forward model from verified centring saccades (paper sec. 7).

A centring saccade that re-detected its target (status ``CENTRED``) is an observation of eq. 3:
the target's own motion vector ``(s(t), s(t+1), p_l(t), p_r(t)) -> (p_l(t+1), p_r(t+1))``, with the
*measured* states and the re-detected pixels. Optionally (``use_all_vectors``) every feature matched
across the centring saccade (:func:`~saccade_learner.matching.match_saccade`, all four mutual
pairings) is an observation too; the target's own vector is then included once (it is added when the
matcher did not find it). Observations are written into the prototype memory with
``model.add_prototypes(inputs, outputs, mode)``: ``"append"`` grows the memory by one prototype per
observation; ``"replace"`` overwrites, per observation, the most similar prototype in the 12-D
joint space, so the memory size stays fixed. Lost, diverged or unverified saccades give nothing.

Units: states degrees, pixels centred.
"""

from __future__ import annotations

from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt
from saccade_learner.matching import MatchOptions, StereoFeatures, match_saccade

from saccade_controller.centring import CentringResult, CentringStatus

__all__ = ["LifelongLearner", "PrototypeMemory", "observations"]

FloatArray = npt.NDArray[np.float64]
Mode = Literal["off", "append", "replace"]
_MODES = ("off", "append", "replace")
_SAME_PX = 0.5  # a matched vector within this of the target's own (both images, before and after) is the target


class PrototypeMemory(Protocol):
    """What life-long learning needs of a forward model (``saccade_learner.forward_model.ForwardModel``)."""

    def add_prototypes(
        self, inputs: npt.ArrayLike, outputs: npt.ArrayLike, mode: Literal["append", "replace"] = "append"
    ) -> npt.NDArray[np.int64]: ...


def _target_vector(result: CentringResult) -> tuple[FloatArray, FloatArray]:
    assert result.reached is not None and result.left is not None and result.right is not None
    t = result.target
    inputs = np.concatenate([t.state.as_array(), result.reached.as_array(), t.left, t.right])[None, :]
    outputs = np.concatenate([result.left, result.right])[None, :]
    return inputs, outputs


def observations(
    result: CentringResult,
    before: StereoFeatures | None = None,
    after: StereoFeatures | None = None,
    *,
    use_all_vectors: bool = False,
    match_options: MatchOptions | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Observations ``inputs (n, 8)``, ``outputs (n, 4)`` of one centring saccade (``n = 0`` unless ``CENTRED``).

    ``before``/``after`` (the pairs at ``s(t)`` and ``s(t+1)``; ``after`` defaults to
    ``result.after``) are needed only with ``use_all_vectors``; their motion vectors take the
    measured states of the result. The target's own vector comes first.
    """
    if not isinstance(result, CentringResult):
        raise TypeError(f"result must be a CentringResult, got {type(result).__name__}")
    if result.status != CentringStatus.CENTRED:
        return np.empty((0, 8)), np.empty((0, 4))
    inputs, outputs = _target_vector(result)
    if not use_all_vectors:
        return inputs, outputs
    after = after if after is not None else result.after
    if before is None or after is None:
        raise ValueError("use_all_vectors needs the stereo features before and after the saccade")
    assert result.reached is not None
    motion = match_saccade(before, after, result.target.state, result.reached, options=match_options)
    if len(motion) == 0:
        return inputs, outputs
    own = np.concatenate([inputs[0, 4:], outputs[0]])
    same = np.all(np.abs(np.hstack([motion.inputs[:, 4:], motion.outputs]) - own) <= _SAME_PX, axis=1)
    keep = ~same
    return np.vstack([inputs, motion.inputs[keep]]), np.vstack([outputs, motion.outputs[keep]])


class LifelongLearner:
    """Feeds verified centring saccades into a forward model's prototype memory (paper sec. 7).

    Parameters
    ----------
    model
        A fitted model with ``add_prototypes`` (``ForwardModel``).
    mode
        ``"off"`` (observe, change nothing), ``"append"`` or ``"replace"``.
    use_all_vectors
        Learn from every motion vector matched across the centring saccade, not only the target's.
    match_options
        Matching options for ``use_all_vectors`` (the experiments: ``MatchOptions(ratio=0.8)``).

    Attributes ``n_observed`` (centring saccades given), ``n_learned`` (saccades that were used),
    ``n_vectors`` (observations written).
    """

    def __init__(
        self,
        model: PrototypeMemory,
        mode: Mode = "append",
        use_all_vectors: bool = False,
        *,
        match_options: MatchOptions | None = None,
    ) -> None:
        if mode not in _MODES:
            raise ValueError(f"mode must be one of {_MODES}, got {mode!r}")
        if not callable(getattr(model, "add_prototypes", None)):
            raise TypeError(f"model must have add_prototypes(inputs, outputs, mode), got {type(model).__name__}")
        self.model = model
        self.mode: Mode = mode
        self.use_all_vectors = bool(use_all_vectors)
        self.match_options = match_options
        self.n_observed = 0
        self.n_learned = 0
        self.n_vectors = 0

    def observe(
        self, result: CentringResult, before: StereoFeatures | None = None, after: StereoFeatures | None = None
    ) -> npt.NDArray[np.int64]:
        """Learn from one centring saccade; returns the prototype slots written (empty when nothing was learned)."""
        self.n_observed += 1
        inputs, outputs = observations(
            result, before, after, use_all_vectors=self.use_all_vectors, match_options=self.match_options
        )
        if self.mode == "off" or inputs.shape[0] == 0:
            return np.empty(0, np.int64)
        slots = np.asarray(self.model.add_prototypes(inputs, outputs, mode=self.mode), dtype=np.int64)
        self.n_learned += 1
        self.n_vectors += int(inputs.shape[0])
        return slots

    def __repr__(self) -> str:
        return (f"LifelongLearner(mode={self.mode!r}, use_all_vectors={self.use_all_vectors}, "
                f"observed={self.n_observed}, learned={self.n_learned}, vectors={self.n_vectors})")  # fmt: skip
