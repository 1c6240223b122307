"""Training the forward model from a sample set, with a held-out check (used by the learner node and bag tools)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_model.forward_model import ForwardModel
from saccade_model.samples import SampleSet

__all__ = ["TrainingResult", "rms", "train_forward_model"]


@dataclass(frozen=True, eq=False)
class TrainingResult:
    """A fitted model and how well it predicts [px]."""

    model: ForwardModel
    train_rms: float  # RMS over the four output coordinates, training samples [px]
    heldout_rms: float  # the same on the held-out saccades [px]; NaN when none were held out
    n_samples: int  # training motion vectors
    n_heldout: int  # held-out motion vectors
    message: str


def rms(predicted: npt.ArrayLike, actual: npt.ArrayLike) -> float:
    """Root-mean-square error over all coordinates [px]."""
    diff = np.asarray(predicted, dtype=np.float64) - np.asarray(actual, dtype=np.float64)
    return float(np.sqrt(np.mean(diff**2))) if diff.size else float("nan")


def train_forward_model(
    samples: SampleSet,
    *,
    n_prototypes: int = 16000,
    n_neighbours: int = 40,
    kernel_scale: float = 1.0,
    heldout_fraction: float = 0.1,
    max_eval_samples: int = 50_000,
    random_state: int | np.random.Generator | None = None,
) -> TrainingResult:
    """Fit a :class:`ForwardModel` on ``samples``, holding out the last saccades for a check.

    ``n_prototypes`` is capped at half the training samples (the paper's 16 000 prototypes came from
    31 715 samples; with every sample as its own prototype the model generalises worse, see the
    forward-model report's K sweep); 0 keeps every sample. The last
    ``heldout_fraction`` of the saccades (at least one, when there are 10 or more saccades) are held
    out: they come from states the model has not seen, like new saccades. RMS figures use at most
    ``max_eval_samples`` randomly chosen motion vectors each.
    """
    if not 0.0 <= heldout_fraction < 1.0:
        raise ValueError(f"heldout_fraction must be in [0, 1), got {heldout_fraction!r}")
    if samples.n_samples == 0:
        raise ValueError(f"the sample set has no motion vectors ({samples.n_saccades} saccades)")
    n_held = int(round(samples.n_saccades * heldout_fraction)) if samples.n_saccades >= 10 else 0
    if heldout_fraction > 0 and samples.n_saccades >= 10:
        n_held = max(n_held, 1)
    train = samples.subset(slice(0, samples.n_saccades - n_held))
    held = samples.subset(slice(samples.n_saccades - n_held, samples.n_saccades))
    if train.n_samples == 0:
        raise ValueError("no motion vectors left to train on after holding out saccades")
    if isinstance(n_prototypes, bool) or int(n_prototypes) != n_prototypes or n_prototypes < 0:
        raise ValueError(f"prototypes must be a non-negative integer (0: every sample), got {n_prototypes!r}")
    k = 0 if n_prototypes == 0 else max(1, min(int(n_prototypes), train.n_samples // 2))
    capped = "" if k in (0, int(n_prototypes)) else (f" (asked for {n_prototypes}: capped at half the {train.n_samples} "
                                                     "training motion vectors)")  # fmt: skip
    model = ForwardModel(n_prototypes=k, n_neighbours=n_neighbours, kernel_scale=kernel_scale, random_state=random_state)
    model.fit(train.inputs, train.outputs)
    rng = np.random.default_rng(random_state)

    def check(s: SampleSet) -> float:
        if s.n_samples == 0:
            return float("nan")
        pick = rng.permutation(s.n_samples)[:max_eval_samples]
        return rms(model.predict(s.inputs[pick]), s.outputs[pick])

    train_rms, heldout_rms = check(train), check(held)
    chosen = f"head geometry {'fitted' if model.geometry_ is not None else 'none'}, local model {model.local_model_}"
    thinned = "" if model.n_samples_used_ == train.n_samples else f" (a random {model.n_samples_used_} of them fitted)"
    message = (f"K = {model.n_prototypes_} prototypes{capped} from {train.n_samples} motion vectors{thinned} of {train.n_saccades} "
               f"saccades ({chosen}); RMS {train_rms:.2f} px on training, {heldout_rms:.2f} px on {held.n_saccades} "
               "held-out saccades")  # fmt: skip
    return TrainingResult(model, train_rms, heldout_rms, train.n_samples, held.n_samples, message)
