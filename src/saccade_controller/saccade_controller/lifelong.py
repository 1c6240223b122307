"""Life-long improvement of the forward model from verified centring saccades (paper sec. 7).

Every saccade of a centring request that re-detected its target (the first one and each
correction, whatever the request's final status) is an observation of eq. 3: the target's own
motion vector ``(s(t), s(t+1), p_l(t), p_r(t)) -> (p_l(t+1), p_r(t+1))``, with the *measured* states
and the re-detected pixels. Optionally (``use_all_vectors``) every feature matched
across the centring saccade (:func:`~saccade_model.matching.match_saccade`, all four mutual
pairings) is an observation too; the target's own vector is then included once (it is added when the
matcher did not find it), and a saccade whose re-detection kept only its windows' features
(``SaccadeStep.windowed``) has the whole pair after it extracted for this. Observations are written into the prototype memory with
``model.add_prototypes(inputs, outputs, mode)``: ``"append"`` grows the memory by one prototype per
observation; ``"replace"`` overwrites, per observation, the most similar prototype in the 12-D
joint space, so the memory size stays fixed. Lost, diverged or unverified saccades give nothing.

Nothing that moved on its own is learned. With ``use_all_vectors`` the matched vectors of a saccade
pass the same consensus as exploration's (:func:`~saccade_model.consensus.saccade_consensus`): the
vectors the saccade does not explain, the target's own among them, are left out. And an observation
whose after-position lies farther than ``max_surprise_px`` from where the model predicted it (in
either image) is left out: the model saw that feature's motion coming to within its accuracy, a
feature that arrives elsewhere moved on its own (or was mismatched). The controller sets the bound to
its success bound in pixels (``success_deg`` at the model's pixels per degree).

Units: states degrees, pixels centred.
"""

from __future__ import annotations

from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

from saccade_controller.centring import CentringResult, SaccadeStep
from saccade_core.head import StereoPair
from saccade_core.validation import number_in_range
from saccade_model.consensus import saccade_consensus
from saccade_model.matching import FeatureExtractor, MatchOptions, StereoFeatures, match_saccade

__all__ = ["LifelongLearner", "PrototypeMemory", "observations"]

FloatArray = npt.NDArray[np.float64]
Mode = Literal["off", "append", "replace"]
_MODES = ("off", "append", "replace")
_SAME_PX = 0.5  # a matched vector within this of the target's own (both images, before and after) is the target


class PrototypeMemory(Protocol):
    """What life-long learning needs of a forward model (``saccade_model.forward_model.ForwardModel``)."""

    def add_prototypes(self, inputs: npt.ArrayLike, outputs: npt.ArrayLike, mode: Literal["append", "replace"] = "append") -> npt.NDArray[np.int64]: ...

    def predict(self, inputs: npt.ArrayLike) -> npt.NDArray[np.float64]: ...


def _step_vector(step: SaccadeStep) -> tuple[FloatArray, FloatArray]:
    assert step.reached is not None and step.found is not None and step.found.left is not None and step.found.right is not None
    inputs = np.concatenate([step.start.as_array(), step.reached.as_array(), step.left, step.right])[None, :]
    outputs = np.concatenate([step.found.left, step.found.right])[None, :]
    return inputs, outputs


def observations(
    result: CentringResult,
    before: StereoFeatures | None = None,
    after: StereoFeatures | None = None,
    *,
    use_all_vectors: bool = False,
    match_options: MatchOptions | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Observations ``inputs (n, 8)``, ``outputs (n, 4)`` of one centring request (``n = 0`` if nothing was re-detected).

    One target vector per re-detected saccade, in order. With ``use_all_vectors`` also every motion
    vector matched across each of those saccades: ``before`` is the pair at the request's start
    (each correction starts from the previous saccade's pair), ``after`` overrides the last
    saccade's pair; their vectors take the measured states of the saccade.
    """
    if not isinstance(result, CentringResult):
        raise TypeError(f"result must be a CentringResult, got {type(result).__name__}")
    parts_in: list[FloatArray] = []
    parts_out: list[FloatArray] = []
    previous = before
    extractor = FeatureExtractor() if use_all_vectors else None
    for k, step in enumerate(result.saccades):
        pair_after = after if (after is not None and k == len(result.saccades) - 1) else _whole(step, extractor)
        if step.found is None or not step.found.found or step.reached is None:
            previous = pair_after
            continue
        inputs, outputs = _step_vector(step)
        parts_in.append(inputs)
        parts_out.append(outputs)
        if use_all_vectors:
            if previous is None or pair_after is None:
                raise ValueError("use_all_vectors needs the stereo features before and after each saccade")
            motion = match_saccade(previous, pair_after, step.start, step.reached, options=match_options)
            if len(motion):
                own = np.concatenate([inputs[0, 4:], outputs[0]])
                same = np.all(np.abs(np.hstack([motion.inputs[:, 4:], motion.outputs]) - own) <= _SAME_PX, axis=1)
                shift = float(np.hypot(*(step.reached.as_array() - step.start.as_array())))
                explained = saccade_consensus(np.vstack([own, motion.points[~same]]), motion.image_size[0], shift).inliers
                if not explained[0]:  # the target's own vector: not explained by its saccade
                    parts_in.pop()
                    parts_out.pop()
                parts_in.append(motion.inputs[~same][explained[1:]])
                parts_out.append(motion.outputs[~same][explained[1:]])
        previous = pair_after
    if not parts_in:
        return np.empty((0, 8)), np.empty((0, 4))
    return np.vstack(parts_in), np.vstack(parts_out)


def _whole(step: SaccadeStep, extractor: FeatureExtractor | None) -> StereoFeatures | None:
    """The features of the pair after ``step``: as kept, or (given an ``extractor``) of the whole pair where the step
    kept only its re-detection windows."""
    after = step.after
    if after is None or not step.windowed or extractor is None or after.images is None:
        return after
    return extractor.stereo(StereoPair(after.images[0], after.images[1], after.stamp, after.state))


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
    max_surprise_px
        Observations farther than this from the model's prediction (either image) are not learned (module
        docstring); ``None``: no bound.

    Attributes ``n_observed`` (centring saccades given), ``n_learned`` (saccades that were used),
    ``n_vectors`` (observations written), ``n_surprising`` (observations left out by ``max_surprise_px``).
    """

    def __init__(
        self,
        model: PrototypeMemory,
        mode: Mode = "append",
        use_all_vectors: bool = False,
        *,
        match_options: MatchOptions | None = None,
        max_surprise_px: float | None = None,
    ) -> None:
        if max_surprise_px is not None:
            number_in_range("max_surprise_px", max_surprise_px, 0.0, np.inf, low_open=True)
        if mode not in _MODES:
            raise ValueError(f"mode must be one of {_MODES}, got {mode!r}")
        if not callable(getattr(model, "add_prototypes", None)):
            raise TypeError(f"model must have add_prototypes(inputs, outputs, mode), got {type(model).__name__}")
        self.model = model
        self.mode: Mode = mode
        self.use_all_vectors = bool(use_all_vectors)
        self.match_options = match_options
        self.max_surprise_px = max_surprise_px
        self.n_surprising = 0
        self.n_observed = 0
        self.n_learned = 0
        self.n_vectors = 0

    def observe(self, result: CentringResult, before: StereoFeatures | None = None, after: StereoFeatures | None = None) -> npt.NDArray[np.int64]:
        """Learn from one centring saccade; returns the prototype slots written (empty when nothing was learned)."""
        self.n_observed += 1
        inputs, outputs = observations(result, before, after, use_all_vectors=self.use_all_vectors, match_options=self.match_options)
        if self.mode == "off" or inputs.shape[0] == 0:
            return np.empty(0, np.int64)
        if self.max_surprise_px is not None:
            predicted = np.asarray(self.model.predict(inputs), dtype=np.float64)
            miss = np.maximum(np.hypot(*(predicted[:, 0:2] - outputs[:, 0:2]).T), np.hypot(*(predicted[:, 2:4] - outputs[:, 2:4]).T))
            expected = np.isfinite(miss) & (miss <= self.max_surprise_px)
            self.n_surprising += int(np.count_nonzero(~expected))
            inputs, outputs = inputs[expected], outputs[expected]
            if inputs.shape[0] == 0:
                return np.empty(0, np.int64)
        slots = np.asarray(self.model.add_prototypes(inputs, outputs, mode=self.mode), dtype=np.int64)
        self.n_learned += 1
        self.n_vectors += int(inputs.shape[0])
        return slots

    def __repr__(self) -> str:
        return (
            f"LifelongLearner(mode={self.mode!r}, use_all_vectors={self.use_all_vectors}, "
            f"observed={self.n_observed}, learned={self.n_learned}, vectors={self.n_vectors}, surprising={self.n_surprising})"
        )
