"""The centring error of the paper (eq. 2) predicted by a forward model (eq. 3), as a search objective.

For a feature seen at centred pixels ``p_l(t), p_r(t)`` at the current state ``s(t)``, a candidate
state ``s(t+1)`` is scored by the predicted ``||p_l(t+1) + p_r(t+1)||`` (px): zero when the feature
is centred, or placed symmetrically about the image centre, in the two images. One call scores a
whole batch of candidates with one ``model.predict`` call.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from saccade_core.validation import centred_pixel, finite_state
from saccade_core.validation import image_size as checked_image_size

if TYPE_CHECKING:
    from saccade_model.fast_predict import Kernel

__all__ = ["CentringObjective", "ForwardPredictor", "centring_error"]

FloatArray = npt.NDArray[np.float64]


@runtime_checkable
class ForwardPredictor(Protocol):
    """What the objective needs of a forward model (``saccade_model.forward_model.ForwardModel``)."""

    def predict(self, inputs: FloatArray) -> FloatArray:
        """``inputs (M, 8) = [s(t), s(t+1), p_l(t), p_r(t)]`` (deg, deg, px, px) to
        ``(M, 4) = [p_l(t+1), p_r(t+1)]`` centred px."""
        ...


def centring_error(p_left: npt.ArrayLike, p_right: npt.ArrayLike) -> FloatArray:
    """Eq. 2: ``||p_l + p_r||`` (px) for centred pixels ``(..., 2)``."""
    total = np.asarray(p_left, dtype=np.float64) + np.asarray(p_right, dtype=np.float64)
    return np.asarray(np.sqrt(np.sum(total * total, axis=-1)), dtype=np.float64)


class CentringObjective:
    """``fun(points (M, 2) deg) -> (M,)`` predicted centring error (px) of a feature, for the search.

    Parameters
    ----------
    model
        Anything with ``predict(inputs (M, 8)) -> (M, 4)`` (duck-typed :class:`ForwardPredictor`).
    state
        Current state ``s(t) = (pan, tilt)``, degrees.
    p_left, p_right
        The feature in the left and right image at ``s(t)``, centred px (origin at the image
        centre, x right, y down; :mod:`saccade_core.pixels`).
    image_size
        ``(width, height)`` px; when given, pixels outside the image are rejected.
    fast
        Evaluate through the model's compiled one-feature path when it has one
        (``ForwardModel.feature_predictor``: the same predictions to round-off) [True]; False: ``model.predict``.

    Raises
    ------
    ValueError
        For a non-finite state or pixel, or a pixel outside the image (quoting the value).
    """

    def __init__(
        self,
        model: ForwardPredictor,
        state: npt.ArrayLike,
        p_left: npt.ArrayLike,
        p_right: npt.ArrayLike,
        *,
        image_size: tuple[int, int] | None = None,
        fast: bool = True,
    ) -> None:
        if not callable(getattr(model, "predict", None)):
            raise TypeError(f"model must have predict(inputs (M, 8)) -> (M, 4), got {type(model).__name__}")
        if image_size is not None:
            image_size = checked_image_size("image_size", image_size)
        s = finite_state("state", state)
        self._model = model
        pixels = [centred_pixel("p_left", p_left, image_size), centred_pixel("p_right", p_right, image_size)]
        self._prefix = np.concatenate([s, np.zeros(2), *pixels])
        self.image_size = image_size
        # a model that can answer for one feature at many states (ForwardModel.feature_predictor) does so compiled
        factory = getattr(model, "feature_predictor", None) if fast else None
        self._feature = factory(s, self._prefix[4:6], self._prefix[6:8]) if callable(factory) else None

    @property
    def kernel(self) -> Kernel | None:
        """The compiled forward model of this feature (:mod:`saccade_model.fast_predict`), which the
        minimum search evaluates without leaving compiled code; None when the model has none (or ``fast=False``)."""
        return None if self._feature is None else self._feature.kernel

    @property
    def state(self) -> FloatArray:
        """The current state ``s(t)``, degrees."""
        return self._prefix[0:2].copy()

    @property
    def p_left(self) -> FloatArray:
        """The feature in the left image at ``s(t)``, centred px."""
        return self._prefix[4:6].copy()

    @property
    def p_right(self) -> FloatArray:
        """The feature in the right image at ``s(t)``, centred px."""
        return self._prefix[6:8].copy()

    def predict_pixels(self, points: npt.ArrayLike) -> FloatArray:
        """Predicted ``[p_l(t+1), p_r(t+1)]`` ``(M, 4)`` centred px for candidate states ``(M, 2)`` deg."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points must have shape (M, 2) (pan, tilt degrees), got {pts.shape}")
        out: FloatArray
        if self._feature is not None:
            out = np.asarray(self._feature.predict(pts), dtype=np.float64)
        else:
            inputs = np.empty((pts.shape[0], 8))
            inputs[:] = self._prefix
            inputs[:, 2:4] = pts
            out = np.asarray(self._model.predict(inputs), dtype=np.float64)
        if out.shape != (pts.shape[0], 4):
            raise ValueError(f"model.predict returned shape {out.shape} for inputs {inputs.shape}; expected ({pts.shape[0]}, 4)")
        return out

    def __call__(self, points: npt.ArrayLike) -> FloatArray:
        """Predicted centring error ``||p_l(t+1) + p_r(t+1)||`` (px) ``(M,)`` at states ``(M, 2)`` deg."""
        out = self.predict_pixels(points)
        sx = out[:, 0] + out[:, 2]
        sy = out[:, 1] + out[:, 3]
        return np.sqrt(sx * sx + sy * sy)

    def __repr__(self) -> str:
        s, pl, pr = self.state, self.p_left, self.p_right
        return (
            f"CentringObjective(state=({s[0]:g}, {s[1]:g}), p_left=({pl[0]:g}, {pl[1]:g}), p_right=({pr[0]:g}, {pr[1]:g}), model={type(self._model).__name__})"
        )
