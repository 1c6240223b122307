"""Training the forward model from a sample set, with a held-out check that decides whether the model may be used.

The last saccades of the set are held out: they come from states the model has not seen, as new
saccades do. The model is **plausible** when, on them, every prediction is finite, the median error
of a motion vector (the larger of its left and right image errors) is within
``max_median_error_deg`` and its 90th percentile within ``max_p90_error_deg``, both converted to
pixels with the model's own pixels per degree (the scale the centring uses). A model that could not
centre (a sample set of noise, a head geometry gone astray, motion vectors of things that move on
their own) fails it, and the learner keeps the model it had (:attr:`TrainingResult.plausible`).
Units: pixels, degrees. Pure: no ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_core.validation import integer, number_in_range
from saccade_model.forward_model import ForwardModel
from saccade_model.samples import SampleSet

__all__ = ["Plausibility", "TrainingResult", "heldout_errors", "rms", "train_forward_model"]


@dataclass(frozen=True)
class Plausibility:
    """The held-out errors a usable model stays within (see the module docstring), in degrees of gaze.

    The defaults are fractions of the centring's success bound (0.6°, the paper's accuracy): a median
    of a third of it, and a 90th percentile of three times it (near objects and the view's edges are
    harder; a model that misses a tenth of the scene by more than that extrapolates wildly).
    """

    max_median_error_deg: float = 0.2
    max_p90_error_deg: float = 1.8

    def __post_init__(self) -> None:
        number_in_range("max_median_error_deg", self.max_median_error_deg, 0.0, 180.0, low_open=True)
        number_in_range("max_p90_error_deg", self.max_p90_error_deg, 0.0, 180.0, low_open=True)


@dataclass(frozen=True, eq=False)
class TrainingResult:
    """A fitted model, how well it predicts [px], and whether it may be used (``plausible``)."""

    model: ForwardModel
    train_rms: float  # RMS over the four output coordinates, training samples [px]
    heldout_rms: float  # the same on the held-out saccades [px]; NaN when none were held out
    n_samples: int  # training motion vectors
    n_heldout: int  # held-out motion vectors
    message: str
    heldout_median_px: float = float("nan")  # median error of a held-out motion vector (worse camera) [px]
    heldout_p90_px: float = float("nan")  # its 90th percentile [px]
    rejected_fraction: float = 0.0  # of the matches the sample set saw, the share its saccades did not explain
    plausible: bool = True  # within the Plausibility bounds on the held-out saccades (the training ones without any)
    refusal: str = ""  # why not, when not plausible


def rms(predicted: npt.ArrayLike, actual: npt.ArrayLike) -> float:
    """Root-mean-square error over all coordinates [px]."""
    diff = np.asarray(predicted, dtype=np.float64) - np.asarray(actual, dtype=np.float64)
    return float(np.sqrt(np.mean(diff**2))) if diff.size else float("nan")


def heldout_errors(predicted: npt.ArrayLike, actual: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Per motion vector, the larger of its left and right image errors ``(n,)`` [px] (inf where a prediction is not finite)."""
    p = np.asarray(predicted, dtype=np.float64).reshape(-1, 4)
    a = np.asarray(actual, dtype=np.float64).reshape(-1, 4)
    error = np.maximum(np.hypot(*(p[:, 0:2] - a[:, 0:2]).T), np.hypot(*(p[:, 2:4] - a[:, 2:4]).T))
    return np.where(np.isfinite(error), error, np.inf)


def _verdict(errors: npt.NDArray[np.float64], px_per_deg: float, bounds: Plausibility, where: str) -> str:
    """Why a model with these per-vector errors is not plausible ('' when it is)."""
    if errors.size == 0:
        return ""
    if not np.all(np.isfinite(errors)):
        return f"{int(np.sum(~np.isfinite(errors)))} of {errors.size} predictions on the {where} are not finite"
    median, p90 = float(np.median(errors)), float(np.percentile(errors, 90))
    for name, value, bound in (("median", median, bounds.max_median_error_deg), ("90th-percentile", p90, bounds.max_p90_error_deg)):
        if value > bound * px_per_deg:
            return (
                f"its {name} error on the {where} is {value:.2f} px = {value / px_per_deg:.2f} deg, above the plausible "
                f"{bound:g} deg ({bound * px_per_deg:.2f} px at its {px_per_deg:.2f} px/deg): a model that cannot centre"
            )
    return ""


def _split_heldout(samples: SampleSet, heldout_fraction: float) -> tuple[SampleSet, SampleSet]:
    """``(training, held-out)``: the last ``heldout_fraction`` of the saccades held out (at least one, from 10 saccades)."""
    number_in_range("heldout_fraction", heldout_fraction, 0.0, 1.0, high_open=True)
    if samples.n_samples == 0:
        raise ValueError(f"the sample set has no motion vectors ({samples.n_saccades} saccades)")
    n_held = int(round(samples.n_saccades * heldout_fraction)) if samples.n_saccades >= 10 else 0
    if heldout_fraction > 0 and samples.n_saccades >= 10:
        n_held = max(n_held, 1)
    train = samples.subset(slice(0, samples.n_saccades - n_held))
    if train.n_samples == 0:
        raise ValueError("no motion vectors left to train on after holding out saccades")
    return train, samples.subset(slice(samples.n_saccades - n_held, samples.n_saccades))


def train_forward_model(
    samples: SampleSet,
    *,
    n_prototypes: int = 16000,
    n_neighbours: int = 40,
    kernel_scale: float = 1.0,
    heldout_fraction: float = 0.1,
    max_eval_samples: int = 50_000,
    plausibility: Plausibility | None = None,
    random_state: int | np.random.Generator | None = None,
) -> TrainingResult:
    """Fit a :class:`ForwardModel` on ``samples``, holding out the last saccades for a check.

    ``n_prototypes`` is capped at half the training samples (the paper's 16 000 prototypes came from
    31 715 samples; with every sample as its own prototype the model generalises worse, see the
    forward-model report's K sweep); 0 keeps every sample. The last
    ``heldout_fraction`` of the saccades (at least one, when there are 10 or more saccades) are held
    out: they come from states the model has not seen, like new saccades. RMS figures use at most
    ``max_eval_samples`` randomly chosen motion vectors each. ``plausibility`` (default
    :class:`Plausibility`) decides :attr:`TrainingResult.plausible` (module docstring).
    """
    bounds = plausibility if plausibility is not None else Plausibility()
    train, held = _split_heldout(samples, heldout_fraction)
    k_asked = integer("prototypes", n_prototypes, 0)
    k = 0 if k_asked == 0 else max(1, min(k_asked, train.n_samples // 2))
    capped = "" if k in (0, k_asked) else f" (asked for {k_asked}: capped at half the {train.n_samples} training motion vectors)"
    model = ForwardModel(n_prototypes=k, n_neighbours=n_neighbours, kernel_scale=kernel_scale, random_state=random_state)
    model.fit(train.inputs, train.outputs)
    rng = np.random.default_rng(random_state)

    def predicted(s: SampleSet) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        pick = rng.permutation(s.n_samples)[:max_eval_samples]
        return model.predict(s.inputs[pick]), s.outputs[pick]

    train_pred, train_true = predicted(train)
    held_pred, held_true = predicted(held) if held.n_samples else (np.empty((0, 4)), np.empty((0, 4)))
    checked = (held_pred, held_true, "held-out saccades") if held.n_samples else (train_pred, train_true, "training saccades")
    errors = heldout_errors(checked[0], checked[1])
    px_per_deg = model.pixels_per_degree
    refusal = _verdict(errors, px_per_deg, bounds, checked[2]) if math.isfinite(px_per_deg) and px_per_deg > 0 else "no image motion"
    matched = samples.n_samples + sum(r.n_rejected for r in samples.records)
    rejected = 1.0 - samples.n_samples / matched if matched else 0.0
    median, p90 = (float(np.median(errors)), float(np.percentile(errors, 90))) if errors.size else (float("nan"), float("nan"))
    train_rms, heldout_rms = rms(train_pred, train_true), rms(held_pred, held_true) if held.n_samples else float("nan")
    chosen = f"head geometry {'fitted' if model.geometry_ is not None else 'none'}, local model {model.local_model_}"
    thinned = "" if model.n_samples_used_ == train.n_samples else f" (a random {model.n_samples_used_} of them fitted)"
    message = (
        f"K = {model.n_prototypes_} prototypes{capped} from {train.n_samples} motion vectors{thinned} of {train.n_saccades} "
        f"saccades ({chosen}); RMS {train_rms:.2f} px on training, {heldout_rms:.2f} px on {held.n_saccades} "
        f"held-out saccades (median {median:.2f} px, 90th percentile {p90:.2f} px on the {checked[2]}); "
        f"{rejected:.1%} of the matches not explained by their saccade, left out"
    )
    if refusal:
        message = f"refused: {refusal}. {message}"
    return TrainingResult(model, train_rms, heldout_rms, train.n_samples, held.n_samples, message, median, p90, rejected, not refusal, refusal)
