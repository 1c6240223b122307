"""The automatic choices of :class:`~saccade_model.forward_model.ForwardModel`: geometry or none, which local model.

With ``geometry="auto"`` or ``local_model="auto"``, :func:`candidates` lists what is compared and
:func:`select` scores each on held-out saccades (a random ``validation_fraction`` of them): the
prototypes are fitted once per geometry on the rest, and the score is the RMS of the 99 % best
predicted held-out vectors (:func:`trimmed_rms`: a few false matches must not decide).
:func:`refit_geometry` then fits the chosen geometry on all the data, keeping the one fitted on the
training part where the refit predicts the data worse.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from saccade_model.head_geometry import HeadGeometry

if TYPE_CHECKING:
    from saccade_model.forward_model import ForwardModel

__all__ = ["Candidate", "candidates", "derived_seed", "fit_geometry", "refit_geometry", "select", "trimmed_rms"]

FloatArray = npt.NDArray[np.float64]
Candidate = tuple[bool, str]  # (with a head geometry, local model)
LOCAL_MODELS = ("affine", "average")  # what local_model="auto" compares (linear is never better than affine here)
_TRIM = 0.99  # validation score: RMS of the 99 % best-predicted vectors


def derived_seed(random_state: int | np.random.Generator | None, stream: int) -> int | np.random.Generator | None:
    """An independent, reproducible seed for one use of ``random_state`` (a Generator is shared as it is)."""
    if isinstance(random_state, (int, np.integer)):
        return int(np.random.SeedSequence([int(random_state), stream]).generate_state(1)[0])
    return random_state


def trimmed_rms(predicted: FloatArray, actual: FloatArray) -> float:
    """RMS over the output coordinates of the ``_TRIM`` best-predicted rows (the validation score), px."""
    e2 = np.sum((predicted - actual) ** 2, axis=1)
    keep = max(1, int(np.ceil(_TRIM * e2.size)))
    return float(np.sqrt(np.mean(np.partition(e2, keep - 1)[:keep]) / actual.shape[1]))


def _saccade_groups(inputs: FloatArray) -> npt.NDArray[np.int64]:
    """Group index of each row: rows with the same ``(s(t), s(t+1))`` belong to one saccade."""
    _, groups = np.unique(inputs[:, 0:4], axis=0, return_inverse=True)
    return np.asarray(groups, dtype=np.int64).reshape(-1)


def fit_geometry(model: ForwardModel, a: FloatArray, u: FloatArray, start: HeadGeometry | None = None) -> HeadGeometry:
    """The head geometry fitted to ``(a, u)`` by the model's :meth:`~saccade_model.forward_model.ForwardModel._fit_geometry`
    (from ``start``, a fitted geometry, if given): every geometry fit of a model goes through that one method."""
    return model._fit_geometry(a, u, start)  # noqa: SLF001


def candidates(geometry: str, local_model: str) -> list[Candidate]:
    """What ``geometry`` and ``local_model`` (``"auto"`` or a fixed choice) leave to compare, in order of preference."""
    geometries = (True, False) if geometry == "auto" else (geometry == "fit",)
    local_models = LOCAL_MODELS if local_model == "auto" else (str(local_model),)
    out = [(g, m) for g in geometries for m in local_models]
    if local_model == "auto":  # without a geometry the weighted average is the paper's weakest (eq. 10)
        out = [(g, m) for g, m in out if g or m != "average"]
    return out


def select(
    model: ForwardModel, a: FloatArray, u: FloatArray, choices: list[Candidate]
) -> tuple[list[Candidate], list[str], HeadGeometry | None, dict[str, float]]:
    """Score each of ``choices`` on held-out saccades; returns them best first, any problems, the geometry fitted on
    the training part (None if none was) and the scores by name (px)."""
    groups = _saccade_groups(a)
    n_groups = int(groups.max()) + 1
    rng = np.random.default_rng(derived_seed(model.random_state, 2))
    n_val = int(round(model.validation_fraction * n_groups))
    if n_groups < 5 or n_val < 1:
        return choices, [f"{n_groups} saccades: too few to hold some out, took {choices[0]}"], None, {}
    held = np.isin(groups, rng.choice(n_groups, n_val, replace=False))
    train, val = ~held, held
    problems: list[str] = []
    geometry = None
    if any(g for g, _ in choices):
        try:
            geometry = fit_geometry(model, a[train], u[train])
        except ValueError as error:
            if model.geometry == "fit":
                raise ValueError(f"cannot fit the head geometry: {error}") from error
            problems.append(f"geometry: {error}")
            choices = [c for c in choices if not c[0]] or [(False, "affine")]
    scores: dict[str, float] = {}
    trials: dict[bool, ForwardModel] = {}  # the local model does not change the prototypes: one K-means per geometry
    for use_geometry, local_model in choices:
        trial = trials.get(use_geometry)
        if trial is None:
            trial = type(model)(**(model.get_params() | {"geometry": "fit" if use_geometry else "none", "local_model": local_model}))
            trial.n_prototypes = min(int(model.n_prototypes), int(train.sum()))
            trial._fit_core(a[train], u[train], geometry if use_geometry else None, local_model)  # noqa: SLF001
            trials[use_geometry] = trial
        trial.local_model_ = local_model
        scores[f"{'geometry + ' if use_geometry else ''}{local_model}"] = trimmed_rms(trial.predict(a[val]), u[val])
    order = np.argsort(list(scores.values()), kind="stable")
    return [choices[int(i)] for i in order], problems, geometry, scores


def refit_geometry(model: ForwardModel, a: FloatArray, u: FloatArray, validated: HeadGeometry | None, problems: list[str]) -> HeadGeometry | None:
    """The chosen geometry fitted on all of ``(a, u)``, starting from ``validated`` (the one fitted on the training part,
    if any: only the fit's last stage runs again); ``validated`` where the refit fails or predicts the data 1.5 times
    worse. Appends what went wrong to ``problems``."""
    geometry = None
    try:
        geometry = fit_geometry(model, a, u, start=validated)
    except ValueError as error:
        if model.geometry == "fit" and validated is None:
            raise ValueError(f"cannot fit the head geometry: {error}") from error
        problems.append(f"geometry on all the data: {error}")
    if validated is not None and (geometry is None or trimmed_rms(geometry.predict(a), u) > 1.5 * trimmed_rms(validated.predict(a), u)):
        problems.append("the geometry refitted on all the data predicts them worse than the one fitted on the training part: kept that one")
        geometry = validated
    return geometry
