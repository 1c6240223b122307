"""Planning one centring saccade: where to move, and where the target is then expected.

A **planner** turns a target seen at the current state into a :class:`Plan`: the goal state, the
error it predicts there, whether it trusts the goal (else the target is out of reach and the head
must not move), and where it expects the target in both images at any reached state (re-detection
looks there). The closed loop of :func:`saccade_controller.centring.centre_feature` asks a planner
for every saccade of a request, so the learned controller and the baselines are measured the same
way, each with its own expectations.

* :class:`ModelPlanner`: the paper's controller, a minimum search of the predicted centring error
  (eq. 2) on the forward model (eq. 3), preceded by a coarse look over every state that can centre
  something in view (:func:`~saccade_controller.search.coarse_to_fine`). A model that knows no head
  geometry can only interpolate: its search is confined to the gaze shifts the exploration made
  (``shift_range_``), and a target beyond them gets a *partial* saccade to the edge of that range,
  then a correction from there.
* :class:`PolicyPlanner`: a controller that maps a target to a goal directly (the geometric
  baseline, the direct inverse learner), with its own expectation of where the target lands.

Units: states degrees, pixels centred, errors px.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from saccade_controller.objective import CentringObjective, ForwardPredictor
from saccade_controller.search import MinimumSearchResult, SearchOptions, SearchStatus, coarse_to_fine
from saccade_controller.targets import CentringTarget
from saccade_core.head import HeadLimits, HeadState
from saccade_core.validation import positive_number

__all__ = ["ModelPlanner", "Plan", "Planner", "PolicyPlanner", "fov_half_widths"]

FloatArray = npt.NDArray[np.float64]
Expectation = Callable[[FloatArray], FloatArray]
"""``expected(states (M, 2) deg) -> (M, 4)``: where the target is expected, ``(p_l, p_r)`` centred px."""

_FOV_MARGIN = 1.5  # the coarse look covers this many half fields of view around the current state
_SCALE_STEP_PX = 2.0  # offset used to measure how the model magnifies the neighbourhood of the target


@dataclass(frozen=True, eq=False)
class Plan:
    """One planned saccade (angles degrees, pixels centred, errors px)."""

    goal: FloatArray  # (2,) state to move to (within the limits)
    predicted_error: float  # eq. 2 the planner predicts at the goal (NaN: it does not predict errors)
    accepted: bool  # False: the target is out of reach (or the search failed): do not move
    partial: bool  # the goal is a step towards a target beyond what the planner can predict
    message: str
    expected: Expectation  # where the target is expected at a reached state
    search: MinimumSearchResult | None = None
    novelty: float = math.nan  # how far the planned saccade lies from the training data (ForwardModel.novelty)
    warps: tuple[FloatArray, FloatArray] | None = None  # (2, 2) local map of the image around the target, now -> at the goal

    @property
    def scales(self) -> tuple[float, float]:
        """Expected size of the target at the goal over its size now (left, right): ``sqrt(|det|)`` of the warps."""
        if self.warps is None:
            return (1.0, 1.0)
        out = [float(np.sqrt(abs(np.linalg.det(w)))) for w in self.warps]
        return out[0], out[1]


@runtime_checkable
class Planner(Protocol):
    """What the centring loop needs of a controller."""

    @property
    def pixels_per_degree(self) -> float:
        """Image motion per degree at the image centre (px/deg), to express errors in degrees."""
        ...

    def plan(self, target: CentringTarget, limits: HeadLimits, image_size: tuple[int, int], *, correction: bool) -> Plan:
        """The saccade that centres ``target``; ``correction``: the target is already near the centre."""
        ...


def fov_half_widths(pixels_per_degree: float, image_size: tuple[int, int]) -> FloatArray:
    """Half the field of view (pan, tilt) in degrees, at the centre's scale: ``(w / 2, h / 2) / pixels_per_degree``."""
    return 0.5 * np.asarray(image_size, dtype=np.float64) / positive_number("pixels_per_degree", pixels_per_degree)


def _local_pixels_per_degree(objective: CentringObjective, state: FloatArray) -> float:
    """Image motion per degree at ``state`` from the objective's model (for a model without ``pixels_per_degree``)."""
    h = 0.5
    points = state[None, :] + np.array([[0.0, 0.0], [h, 0.0], [0.0, h]])
    out = objective.predict_pixels(points)
    jac = (out[1:, 0:2] - out[0, 0:2]) / h
    value = float(np.sqrt(abs(np.linalg.det(jac))))
    return value if math.isfinite(value) and value > 0 else 1.0


class ModelPlanner:
    """The learned controller: minimum search of the predicted centring error on a forward model.

    Parameters
    ----------
    model
        A fitted forward model (``predict``; ``pixels_per_degree``, ``novelty``, ``geometry_`` and
        ``shift_range_`` are used when it has them, as :class:`~saccade_model.forward_model.ForwardModel` does).
    search
        Budgets of the search (:class:`~saccade_controller.search.SearchOptions`).
    """

    def __init__(self, model: ForwardPredictor, search: SearchOptions | None = None) -> None:
        if not callable(getattr(model, "predict", None)):
            raise TypeError(f"model must have predict(inputs (M, 8)) -> (M, 4), got {type(model).__name__}")
        self.model = model
        self.search = search if search is not None else SearchOptions()
        self._ppd: float | None = None
        ppd = getattr(model, "pixels_per_degree", None)
        if isinstance(ppd, (int, float)) and math.isfinite(ppd) and ppd > 0:
            self._ppd = float(ppd)

    @property
    def pixels_per_degree(self) -> float:
        """The model's image motion per degree at the centre (measured on the model at home if it has none)."""
        if self._ppd is None:
            objective = CentringObjective(self.model, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
            self._ppd = _local_pixels_per_degree(objective, np.zeros(2))
        return self._ppd

    @property
    def _knows_geometry(self) -> bool:
        return getattr(self.model, "geometry_", None) is not None

    def _trusted_shift(self) -> FloatArray | None:
        """The largest gaze change per axis the model can predict (None: no limit, it has a head geometry)."""
        if self._knows_geometry:
            return None
        shift = getattr(self.model, "shift_range_", None)
        if shift is None:
            return None
        arr = np.asarray(shift, dtype=np.float64).reshape(-1)
        return arr if arr.shape == (2,) and np.all(np.isfinite(arr)) and np.all(arr > 0) else None

    def warm_up(self) -> float:
        """Plan once for a made-up target, so the compiled search and model are compiled (or loaded from numba's cache)
        before the first request needs them; returns the seconds it took. A cold cache takes tens of seconds (a fresh install's
        first plan compiles for about a minute; a warm one plans in about a second)."""
        started = time.monotonic()
        limits = HeadLimits(-30.0, 30.0, -30.0, 30.0, 0.01)  # any values: only the code paths are compiled
        zeros = np.zeros(128, dtype=np.float32)
        target = CentringTarget(HeadState(0.0, 0.0), np.array([4.0, 1.0]), np.array([3.0, 1.0]), zeros, zeros)
        for correction in (False, True):
            self.plan(target, limits, (100, 100), correction=correction)
        return time.monotonic() - started

    def plan(self, target: CentringTarget, limits: HeadLimits, image_size: tuple[int, int], *, correction: bool) -> Plan:
        state = target.state.as_array()
        objective = CentringObjective(self.model, state, target.left, target.right, image_size=image_size)
        ppd = self.pixels_per_degree
        if correction:  # the target is near the centre: look around the shift its error calls for
            shift = max(3.0 * target.error / (2.0 * ppd), 10.0 * limits.resolution)
            window = np.array([shift, shift])
        else:
            window = _FOV_MARGIN * fov_half_widths(ppd, image_size)
        bounds = limits
        trusted = self._trusted_shift()
        if trusted is not None:  # confine the search to the gaze shifts the model saw
            window = np.minimum(window, trusted)
            lo, hi = np.maximum(state - trusted, (limits.pan_min, limits.tilt_min)), np.minimum(state + trusted, (limits.pan_max, limits.tilt_max))
            bounds = HeadLimits(float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), limits.resolution)
        result = coarse_to_fine(objective, state, bounds, (float(window[0]), float(window[1])), self.search)
        goal = np.array(result.x, dtype=np.float64)
        accepted, partial, why = self.search.accepts(result), False, ""
        if not accepted and result.status == SearchStatus.OUT_OF_BOUNDS and bounds is not limits:
            if not _on_limit(result.centre, limits):  # the minimum lies beyond the explored shifts, not the head's limits
                accepted, partial = True, True
                why = f"partial saccade to the edge of the explored gaze shifts (±{trusted[0]:.1f}°, ±{trusted[1]:.1f}°)"  # type: ignore[index]
        if not accepted:
            reach = "out of reach: " if result.status == SearchStatus.OUT_OF_BOUNDS else "search failed: "
            why = reach + result.message
        novelty = math.nan
        novelty_of = getattr(self.model, "novelty", None)
        if callable(novelty_of):
            inputs = np.concatenate([state, goal, target.left, target.right])[None, :]
            novelty = float(np.asarray(novelty_of(inputs)).reshape(-1)[0])
        return Plan(
            goal=goal,
            predicted_error=float(result.fun),
            accepted=accepted,
            partial=partial,
            message=why or result.message,
            expected=objective.predict_pixels,
            search=result,
            novelty=novelty,
            warps=local_warps(self.model, objective, goal) if accepted else None,
        )


def local_warps(model: ForwardPredictor, objective: CentringObjective, goal: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """How the image around the target maps from now to ``goal``, per image: the ``(2, 2)`` Jacobian of the model's
    prediction with respect to the target's pixels (both images moved alike: the same depth). ``None`` if degenerate."""
    h = _SCALE_STEP_PX
    base = np.concatenate([objective.state, goal, objective.p_left, objective.p_right])
    inputs = np.repeat(base[None, :], 3, axis=0)
    inputs[1, [4, 6]] += h  # both images' x: the same feature (disparity kept)
    inputs[2, [5, 7]] += h
    out = np.asarray(model.predict(inputs), dtype=np.float64)
    warps = []
    for k in (0, 2):
        jac = np.column_stack([out[1, k : k + 2] - out[0, k : k + 2], out[2, k : k + 2] - out[0, k : k + 2]]) / h
        scale = float(np.sqrt(abs(np.linalg.det(jac))))
        if not (np.all(np.isfinite(jac)) and 0.25 < scale < 4.0):
            return None
        warps.append(jac)
    return warps[0], warps[1]


class PolicyPlanner:
    """A controller that maps a target straight to a goal (a baseline), with its own expectations.

    Parameters
    ----------
    policy
        ``policy(state (2,), p_left (2,), p_right (2,)) -> (pan, tilt)`` degrees.
    expect
        ``expect(state (2,), p_left, p_right, states (M, 2)) -> (M, 4)``: where the policy expects the
        target after moving to each of ``states``.
    pixels_per_degree
        The image motion per degree the policy assumes (for errors in degrees).
    """

    def __init__(
        self,
        policy: Callable[[FloatArray, FloatArray, FloatArray], tuple[float, float]],
        expect: Callable[[FloatArray, FloatArray, FloatArray, FloatArray], FloatArray],
        pixels_per_degree: float,
    ) -> None:
        self.policy = policy
        self.expect = expect
        self._ppd = positive_number("pixels_per_degree", pixels_per_degree)

    @property
    def pixels_per_degree(self) -> float:
        return self._ppd

    def plan(self, target: CentringTarget, limits: HeadLimits, image_size: tuple[int, int], *, correction: bool) -> Plan:
        state = target.state.as_array()
        goal = np.asarray(self.policy(state, target.left, target.right), dtype=np.float64).reshape(-1)
        if goal.shape != (2,) or not np.all(np.isfinite(goal)):
            return Plan(
                goal=state,
                predicted_error=math.nan,
                accepted=False,
                partial=False,
                message=f"the policy gave no finite goal: {goal!r}",
                expected=lambda s: np.full((len(s), 4), np.nan),
            )
        clipped = np.array(limits.clip(float(goal[0]), float(goal[1])))
        inside = bool(np.allclose(clipped, goal))
        left, right = target.left.copy(), target.right.copy()

        def expected(states: FloatArray) -> FloatArray:
            return np.asarray(self.expect(state, left, right, np.asarray(states, dtype=np.float64)), dtype=np.float64)

        message = f"policy goal ({goal[0]:.3f}, {goal[1]:.3f})°" + ("" if inside else " beyond the limits: out of reach")
        return Plan(goal=clipped, predicted_error=math.nan, accepted=inside, partial=False, message=message, expected=expected)


def _on_limit(x: FloatArray, limits: HeadLimits) -> bool:
    """Whether ``x`` lies within two steps of a head limit."""
    tol = 2.0 * limits.resolution
    return bool(x[0] - limits.pan_min <= tol or limits.pan_max - x[0] <= tol or x[1] - limits.tilt_min <= tol or limits.tilt_max - x[1] <= tol)
