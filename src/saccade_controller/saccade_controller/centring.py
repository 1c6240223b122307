"""Closed-loop centring saccades (paper sec. 5, 6.2, extended), against the ``Head`` seam.

A request centres one target (:class:`~saccade_controller.targets.CentringTarget`, a stereo
correspondence seen at the current state). :func:`centre_feature` repeats, up to
``max_saccades`` times:

1. plan a saccade (:mod:`saccade_controller.planning`: the learned controller searches the forward
   model, a baseline applies its policy); a plan that is not accepted means the target is out of
   reach: on the first saccade the request reports ``DIVERGED`` and **the head is not moved**;
2. move, capture a stereo pair, extract SIFT features (in a window around each expected position
   where the planner is confident: :func:`~saccade_controller.windows.features_after`) and re-detect
   the target near where the planner expects it (:func:`~saccade_controller.redetection.redetect`);
   a target the window rule refuses is looked for in the whole pair by the whole-image rule
   (``RedetectionOptions.window_fallback``); a target not found again ends the request as ``LOST``;
3. measure the achieved error, eq. 2 on the re-detected pixels; below ``tolerance_deg`` the request
   stops, else the re-detected target is the start of a corrective saccade.

The request succeeds (``CENTRED``) only when its final error is within ``success_deg``; a target
re-detected but still farther off is ``NOT_CENTRED``, with the reason. Errors in degrees are eq. 2
in px over the planner's pixels per degree at the image centre (learned: the forward model's
geometry, or the median image motion per degree), the scale the paper uses ("5.5 pixels ... about
0.60°"). Every saccade of a request is kept (:class:`SaccadeStep`).

Units: states ``(pan, tilt)`` degrees, pixels centred (origin at the image centre, x right, y down),
errors px (and degrees where named), times s (wall clock). Pure core: no ROS; the controller node
calls the same functions.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np
import numpy.typing as npt

from saccade_controller.objective import ForwardPredictor, centring_error
from saccade_controller.planning import ModelPlanner, Plan, Planner
from saccade_controller.redetection import Redetection, RedetectionOptions, redetect, retarget
from saccade_controller.search import MinimumSearchResult, SearchOptions
from saccade_controller.targets import CentringTarget, random_target
from saccade_controller.windows import features_after, kept_still
from saccade_core.head import Head, HeadLimits, HeadState, StereoPair
from saccade_core.validation import integer, non_negative_number, positive_number
from saccade_model.matching import FeatureExtractor, MatchOptions, StereoFeatures

__all__ = [
    "CentringOptions",
    "CentringResult",
    "CentringStatus",
    "SaccadeStep",
    "centre_feature",
    "reachable_random_target",
    "saccade_to",
]

_MAX_SKIPPED = 1000  # pairs captured at most while waiting for a later look (a second at 1 kHz)

FloatArray = npt.NDArray[np.float64]


class CentringStatus(IntEnum):
    """Outcome of one centring request."""

    CENTRED = 0  # re-detected, final error within success_deg
    LOST = 1  # the target was not re-detected after a saccade
    DIVERGED = 2  # the target is out of reach (or the search failed): the head was not moved
    MOVED = 3  # moved, verification not asked for (``verify=False``)
    PLANNED = 4  # planned, the head was not moved (``execute=False``)
    NOT_CENTRED = 5  # re-detected, but the final error is above success_deg


@dataclass(frozen=True)
class CentringOptions:
    """The closed loop of a request.

    ``tolerance_deg`` [0.1°]: stop correcting once the error is within it (under a pixel of eq. 2 at
    the focal lengths of ordinary stereo cameras: the head really centres). ``success_deg`` [0.60°, the paper's
    accuracy]: the request succeeds only within it. ``max_saccades`` [3]: the first saccade and up
    to two corrections. ``relooks`` [4]: when the target is not re-detected after a saccade, look again
    at up to this many fresh pairs before the request is ``LOST`` (what hides a target for a moment: a
    passer-by, a flicker, a dropped or blurred frame); 0: one look. ``relook_after_s`` [0.75 s]: each
    further look is at the first pair stamped at least this long after the look before it (on the
    head's clock; the pairs between are captured and not looked at), so that the looks span what
    hides a target for longer than a frame: someone walking past or pausing in front of it covers a
    point for up to a few seconds, and the defaults wait 3 s at the cost of five looks (docs/results.md
    measures them). 0: the next pair.
    """

    tolerance_deg: float = 0.1
    success_deg: float = 0.6
    max_saccades: int = 3
    relooks: int = 4
    relook_after_s: float = 0.75

    def __post_init__(self) -> None:
        for name in ("tolerance_deg", "success_deg"):
            positive_number(name, getattr(self, name), unit="deg")
        integer("max_saccades", self.max_saccades, 1, floats=False)
        integer("relooks", self.relooks, 0, floats=False)
        non_negative_number("relook_after_s", self.relook_after_s, unit="s")


@dataclass(frozen=True, eq=False)
class SaccadeStep:
    """One saccade of a request (angles degrees, pixels centred, errors px, times s)."""

    start: HeadState  # s(t)
    left: FloatArray  # (2,) the target at s(t)
    right: FloatArray
    plan: Plan
    reached: HeadState | None  # measured state after the move; None when not moved
    predicted_left: FloatArray | None  # (2,) where the planner expected the target at the reached state
    predicted_right: FloatArray | None
    found: Redetection | None  # re-detection after the move (None: not verified)
    achieved_error: float  # eq. 2 on the re-detected pixels; NaN when lost or not verified
    after: StereoFeatures | None = field(default=None, repr=False)  # features of the pair after the move (see windowed)
    windowed: bool = False  # ``after`` holds only the features of the re-detection windows (saccade_controller.windows)
    after_stamp: float = math.nan  # stamp of that pair
    looks: int = 1  # pairs captured after the move (more than one: the target was looked for again)
    command_stamp: float = math.nan  # when the move was commanded, in the head's clock (NaN: the head does not say)
    search_seconds: float = 0.0  # the minimum search (and the plan around it)
    seconds: float = 0.0  # the whole saccade: search, move, capture, re-detection
    move_seconds: float = 0.0  # from the command until the head reported the move settled
    capture_seconds: float = 0.0  # from then until a stereo pair taken after it arrived
    detect_seconds: float = 0.0  # SIFT on that pair and the re-detection

    @property
    def goal(self) -> FloatArray:
        """The commanded state."""
        return self.plan.goal

    @property
    def predicted_error(self) -> float:
        """Eq. 2 the planner predicted at the goal (NaN for a policy)."""
        return self.plan.predicted_error


@dataclass(frozen=True, eq=False)
class CentringResult:
    """Outcome of one centring request: every saccade, the final status (see the module docstring)."""

    target: CentringTarget
    status: CentringStatus
    message: str
    saccades: tuple[SaccadeStep, ...]
    degrees_per_px: float  # converts eq. 2 errors in px to degrees (1 / pixels per degree at the centre)
    first_plan: Plan | None = None  # the plan of the first saccade (also when the head did not move)
    total_seconds: float = 0.0
    plan_seconds: float = 0.0  # time spent on a plan that was not executed (diverged, or execute=False)

    @property
    def success(self) -> bool:
        """The target was centred within ``success_deg`` and re-detected."""
        return self.status == CentringStatus.CENTRED

    @property
    def moved(self) -> bool:
        """The head was commanded to move."""
        return any(s.reached is not None for s in self.saccades)

    @property
    def last(self) -> SaccadeStep | None:
        """The last saccade made (None when the head did not move)."""
        return self.saccades[-1] if self.saccades else None

    @property
    def search(self) -> MinimumSearchResult | None:
        """The search of the first saccade."""
        return self.first_plan.search if self.first_plan is not None else None

    @property
    def goal(self) -> FloatArray | None:
        """The last commanded state (the first plan's goal when not moved but planned)."""
        if self.last is not None:
            return self.last.goal
        return self.first_plan.goal if self.first_plan is not None and self.first_plan.accepted else None

    @property
    def reached(self) -> HeadState | None:
        """The state the last saccade reached."""
        return self.last.reached if self.last is not None else None

    @property
    def predicted_error(self) -> float:
        """Eq. 2 predicted for the first saccade's goal, px."""
        return self.first_plan.predicted_error if self.first_plan is not None else math.nan

    @property
    def achieved_error(self) -> float:
        """Eq. 2 on the re-detected pixels after the last saccade, px (NaN: lost, diverged or not verified)."""
        return self.last.achieved_error if self.last is not None else math.nan

    @property
    def achieved_error_deg(self) -> float:
        """:attr:`achieved_error` in degrees."""
        return self.achieved_error * self.degrees_per_px

    @property
    def left(self) -> FloatArray | None:
        """The target re-detected in the left image after the last saccade."""
        found = self.last.found if self.last is not None else None
        return found.left if found is not None and found.found else None

    @property
    def right(self) -> FloatArray | None:
        found = self.last.found if self.last is not None else None
        return found.right if found is not None and found.found else None

    @property
    def predicted_left(self) -> FloatArray | None:
        """Where the planner expected the target in the left image after the last saccade."""
        return self.last.predicted_left if self.last is not None else None

    @property
    def predicted_right(self) -> FloatArray | None:
        return self.last.predicted_right if self.last is not None else None

    @property
    def after(self) -> StereoFeatures | None:
        """The features of the pair after the last saccade."""
        return self.last.after if self.last is not None else None

    @property
    def search_seconds(self) -> float:
        """Time spent planning, over every saccade and any plan that was not executed."""
        return sum(s.search_seconds for s in self.saccades) + self.plan_seconds

    @property
    def displacement(self) -> FloatArray | None:
        """Gaze displacement ``d = s(t) - s(t+1)`` of the whole request (paper Fig. 9 right), degrees."""
        if self.reached is None:
            return None
        return self.target.state.as_array() - self.reached.as_array()


def _check_head_at(head: Head, target: CentringTarget) -> None:
    now = head.state()
    tol = 2.0 * head.limits.resolution + 1e-9
    if abs(now.pan - target.state.pan) > tol or abs(now.tilt - target.state.tilt) > tol:
        raise ValueError(
            f"the head is at ({now.pan:.4f}, {now.tilt:.4f})° but the target was seen at "
            f"({target.state.pan:.4f}, {target.state.tilt:.4f})°: observe the target again"
        )
    if target.image_size is not None and tuple(target.image_size) != tuple(head.image_size):
        raise ValueError(f"target image size {target.image_size} differs from the head's {tuple(head.image_size)}")


def _planner(model: ForwardPredictor | Planner, search: SearchOptions | None) -> Planner:
    """A planner as it is; a forward model planned by the paper's search on it."""
    return model if isinstance(model, Planner) else ModelPlanner(model, search)


def reachable_random_target(
    features: StereoFeatures,
    model: ForwardPredictor | Planner,
    limits: HeadLimits,
    *,
    search: SearchOptions | None = None,
    random_state: int | np.random.Generator | None = None,
    match_options: MatchOptions | None = None,
    max_picks: int = 10,
    again: StereoPair | None = None,
    extractor: FeatureExtractor | None = None,
) -> tuple[CentringTarget, int]:
    """A uniformly chosen stereo correspondence of ``features`` whose first saccade the planner accepts.

    Seen from near a limit of the head, a feature at the image's edge needs a state beyond it (out of
    reach); whoever asks for any feature wants one that can be centred. So a pick the planner refuses is
    left out and another drawn, at most ``max_picks`` in all. With ``again`` (a second look from the
    same state a moment later) a pick that did not keep still is left out too
    (:func:`~saccade_controller.windows.kept_still`, SIFT of two small windows ``extractor`` makes):
    whoever asks for any feature wants one that stays where it is. Returns the target and how many picks
    were refused before it; when every pick was refused, the last one (centring it then reports why).
    """
    integer("max_picks", max_picks, 1)
    planner = _planner(model, search)
    rng = random_state if isinstance(random_state, np.random.Generator) else np.random.default_rng(random_state)
    look = extractor if extractor is not None else FeatureExtractor()
    n_matches = len(features.stereo_matches(match_options))
    refused: set[int] = set()
    target = random_target(features, rng, match_options=match_options)
    while not (planner.plan(target, limits, features.left.image_size, correction=False).accepted and (again is None or kept_still(look, target, again))):
        refused.add(target.index)
        if len(refused) >= max_picks or len(refused) >= n_matches:
            break
        target = random_target(features, rng, match_options=match_options, exclude=refused)
    return target, len(refused) - (target.index in refused)


def _look(
    head: Head,
    current: CentringTarget,
    plan: Plan,
    extractor: FeatureExtractor,
    opts: RedetectionOptions,
    predicted: tuple[FloatArray, FloatArray],
    not_before: float = -math.inf,
) -> tuple[StereoPair, float, StereoFeatures, bool, Redetection]:
    """Capture a pair (the first stamped at ``not_before`` or later) and re-detect the target where the plan expects
    it: the pair, the seconds its capture took, its features, whether those are the windows' only, and the
    re-detection."""
    t0 = time.monotonic()
    pair = head.capture()
    for _ in range(_MAX_SKIPPED):
        if not pair.stamp < not_before:
            break
        pair = head.capture()
    capture_seconds = time.monotonic() - t0
    after, windowed = features_after(extractor, pair, current, predicted, opts, novelty=plan.novelty, scales=plan.scales)
    images = after.images if after.images is not None else (pair.left, pair.right)
    pl, pr = predicted
    found = redetect(current, after, pl, pr, opts, images=images, extractor=extractor, warps=plan.warps, windowed=windowed)
    if windowed and not found.found and opts.window_fallback:  # what the window cannot decide, the whole pair does
        refused = found.message.removeprefix("not re-detected: ")
        after, windowed = extractor.stereo(pair), False
        found = redetect(current, after, pl, pr, opts, images=images, extractor=extractor, warps=plan.warps, fallback=True)
        found = dataclasses.replace(found, message=f"{found.message} in the whole pair (the window's rule: {refused})")
    return pair, capture_seconds, after, windowed, found


def _looks(
    head: Head,
    current: CentringTarget,
    plan: Plan,
    extractor: FeatureExtractor,
    opts: RedetectionOptions,
    predicted: tuple[FloatArray, FloatArray],
    relooks: int,
    relook_after_s: float,
) -> tuple[StereoPair, float, StereoFeatures, bool, Redetection, int]:
    """:func:`_look`, and while the target is not found, again at up to ``relooks`` fresh pairs, each ``relook_after_s``
    after the one before: the last look's pair, the first capture's seconds, the last features, whether those are
    windows only, the re-detection, and the number of looks."""
    pair, capture_seconds, after, windowed, found = _look(head, current, plan, extractor, opts, predicted)
    looks = 1
    while not found.found and looks <= relooks:
        looks += 1
        pair, _, after, windowed, found = _look(head, current, plan, extractor, opts, predicted, pair.stamp + relook_after_s)
    if looks > 1:
        found = dataclasses.replace(found, message=f"{found.message} (look {looks} of {1 + relooks})")
    return pair, capture_seconds, after, windowed, found, looks


def _saccade(
    head: Head,
    current: CentringTarget,
    plan: Plan,
    extractor: FeatureExtractor,
    redetection: RedetectionOptions | None,
    verify: bool,
    search_seconds: float,
    relooks: int = 0,
    relook_after_s: float = 0.0,
) -> SaccadeStep:
    """Move to the plan's goal; unless only moving, capture and re-detect the target where the plan expects it (and,
    while it is not found, at up to ``relooks`` fresh pairs, each ``relook_after_s`` after the one before)."""
    t0 = time.monotonic()
    pan, tilt = head.limits.clip(float(plan.goal[0]), float(plan.goal[1]))
    reached = head.move_to(pan, tilt)
    t_moved = time.monotonic()
    command_stamp = float(getattr(head, "last_command_stamp", math.nan))
    expected = np.asarray(plan.expected(reached.as_array()[None, :]), dtype=np.float64).reshape(-1)
    pl, pr = (expected[0:2], expected[2:4]) if expected.size == 4 and np.all(np.isfinite(expected)) else (None, None)
    common: dict[str, Any] = dict(
        start=current.state,
        left=current.left,
        right=current.right,
        plan=plan,
        reached=reached,
        predicted_left=pl,
        predicted_right=pr,
        search_seconds=search_seconds,
        command_stamp=command_stamp,
        move_seconds=t_moved - t0,
    )
    if not verify:
        return SaccadeStep(**common, found=None, achieved_error=math.nan, seconds=time.monotonic() - t0 + search_seconds)
    if pl is None or pr is None:
        pair = head.capture()
        t_captured, windowed, looks = time.monotonic(), False, 1
        after = extractor.stereo(pair)
        found = Redetection(False, None, None, None, (math.nan, math.nan), "not re-detected: the planner expects no position")
    else:
        opts = redetection if redetection is not None else RedetectionOptions()
        pair, capture_seconds, after, windowed, found, looks = _looks(head, current, plan, extractor, opts, (pl, pr), relooks, relook_after_s)
        t_captured = t_moved + capture_seconds
    achieved = float(centring_error(found.left, found.right)) if found.found and found.left is not None and found.right is not None else math.nan
    t_end = time.monotonic()
    return SaccadeStep(
        **common,
        found=found,
        achieved_error=achieved,
        after=after,
        windowed=windowed,
        after_stamp=pair.stamp,
        looks=looks,
        seconds=t_end - t0 + search_seconds,
        capture_seconds=t_captured - t_moved,
        detect_seconds=t_end - t_captured,
    )


def centre_feature(
    head: Head,
    model: ForwardPredictor | Planner,
    target: CentringTarget,
    *,
    search: SearchOptions | None = None,
    redetection: RedetectionOptions | None = None,
    extractor: FeatureExtractor | None = None,
    options: CentringOptions | None = None,
    verify: bool = True,
    execute: bool = True,
) -> CentringResult:
    """Centre ``target`` in a closed loop of saccades (see the module docstring).

    ``model`` is a forward model (planned by :class:`~saccade_controller.planning.ModelPlanner` with
    ``search``) or any :class:`~saccade_controller.planning.Planner`. ``head`` must be at the state
    where the target was seen (within two PTU steps), else ``ValueError``. ``verify=False`` makes one
    saccade without re-detection (status ``MOVED``); ``execute=False`` only plans (``PLANNED``). A
    target out of reach (``DIVERGED``) never moves the head.
    """
    if not isinstance(target, CentringTarget):
        raise TypeError(f"target must be a CentringTarget, got {type(target).__name__}")
    opts = options if options is not None else CentringOptions()
    planner = _planner(model, search)
    extractor = extractor if extractor is not None else FeatureExtractor()
    t_start = time.monotonic()
    _check_head_at(head, target)
    size = (int(head.image_size[0]), int(head.image_size[1]))
    deg_per_px = 1.0 / planner.pixels_per_degree
    steps: list[SaccadeStep] = []
    current, first_plan = target, None
    status, message = CentringStatus.CENTRED, ""
    extra_plan_seconds = 0.0

    def result(status: CentringStatus, message: str, plan_seconds: float = 0.0) -> CentringResult:
        return CentringResult(target, status, message, tuple(steps), deg_per_px, first_plan, time.monotonic() - t_start, plan_seconds)

    for k in range(opts.max_saccades):
        t_plan = time.monotonic()
        plan = planner.plan(current, head.limits, size, correction=k > 0)
        plan_seconds = time.monotonic() - t_plan
        if first_plan is None:
            first_plan = plan
        if not plan.accepted:
            if k == 0:
                return result(CentringStatus.DIVERGED, f"diverged, head not moved: {plan.message}", plan_seconds)
            message = f"; correction {k} not planned: {plan.message}"
            extra_plan_seconds += plan_seconds
            break
        if not execute:
            return result(CentringStatus.PLANNED, f"planned ({plan.goal[0]:.3f}, {plan.goal[1]:.3f})°, not executed: {plan.message}", plan_seconds)
        step = _saccade(head, current, plan, extractor, redetection, verify, plan_seconds, opts.relooks, opts.relook_after_s)
        steps.append(step)
        if not verify:
            assert step.reached is not None
            return result(CentringStatus.MOVED, f"moved to ({step.reached.pan:.3f}, {step.reached.tilt:.3f})°, not verified")
        assert step.found is not None and step.reached is not None
        if not step.found.found:
            status, message = CentringStatus.LOST, f"lost after saccade {k + 1}: {step.found.message}"
            break
        if step.achieved_error * deg_per_px <= opts.tolerance_deg and not plan.partial:
            break
        current = retarget(current, step.found, step.reached, step.after)
    if status != CentringStatus.LOST:
        status, message = _verdict(steps, deg_per_px, opts.success_deg, message)
    return result(status, message, extra_plan_seconds)


def _verdict(steps: list[SaccadeStep], deg_per_px: float, success_deg: float, note: str) -> tuple[CentringStatus, str]:
    """``CENTRED`` or ``NOT_CENTRED`` from the last re-detected saccade, with a summary."""
    last = steps[-1]
    error_deg = last.achieved_error * deg_per_px
    n = len(steps)
    predicted = steps[0].predicted_error
    summary = f"{n} saccade{'s' if n > 1 else ''}, achieved error {last.achieved_error:.2f} px = {error_deg:.3f}°" + (
        f" (first predicted {predicted:.2f} px)" if math.isfinite(predicted) else ""
    )
    if error_deg <= success_deg:
        return CentringStatus.CENTRED, f"centred: {summary}{note}"
    return CentringStatus.NOT_CENTRED, f"not centred: {summary}, above the success bound {success_deg:g}°{note}"


def _no_expectation(states: FloatArray) -> FloatArray:
    """Where a head without a model expects the target after a move: nowhere (NaN)."""
    return np.full((len(states), 4), np.nan)


def saccade_to(
    head: Head,
    target: CentringTarget,
    goal: npt.ArrayLike,
    *,
    model: ForwardPredictor | None = None,
    redetection: RedetectionOptions | None = None,
    extractor: FeatureExtractor | None = None,
    options: CentringOptions | None = None,
    verify: bool = True,
) -> CentringResult:
    """One saccade to a state chosen elsewhere, measured like :func:`centre_feature` (no correction).

    ``goal`` ``(pan, tilt)`` degrees is clipped to the limits. Re-detection looks near the positions
    ``model`` predicts for the reached state; ``model`` is required when ``verify`` is true. For a
    baseline with its own expectations and corrections, give :func:`centre_feature` a
    :class:`~saccade_controller.planning.PolicyPlanner` instead.
    """
    if not isinstance(target, CentringTarget):
        raise TypeError(f"target must be a CentringTarget, got {type(target).__name__}")
    try:
        g = np.array(goal, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"goal must be a finite (pan, tilt) in degrees, got {goal!r}") from exc
    if g.shape != (2,) or not np.all(np.isfinite(g)):
        raise ValueError(f"goal must be a finite (pan, tilt) in degrees, got {goal!r}")
    if verify and model is None:
        raise ValueError("verification needs a model to predict where the target will be (pass model=...)")
    planner = ModelPlanner(model) if model is not None else None
    t_start = time.monotonic()
    _check_head_at(head, target)
    size = (int(head.image_size[0]), int(head.image_size[1]))
    expected: Callable[[FloatArray], FloatArray]
    if planner is not None:
        from saccade_controller.objective import CentringObjective  # noqa: PLC0415

        objective = CentringObjective(planner.model, target.state.as_array(), target.left, target.right, image_size=size)
        predicted = float(objective(g[None, :])[0])
        expected = objective.predict_pixels
        deg_per_px = 1.0 / planner.pixels_per_degree
    else:
        predicted, deg_per_px = math.nan, math.nan
        expected = _no_expectation

    plan = Plan(goal=g, predicted_error=predicted, accepted=True, partial=False, message="given goal", expected=expected)
    opts = options if options is not None else CentringOptions()
    step = _saccade(head, target, plan, extractor if extractor is not None else FeatureExtractor(), redetection, verify, 0.0, opts.relooks, opts.relook_after_s)
    assert step.reached is not None
    if not verify:
        status, message = CentringStatus.MOVED, f"moved to ({step.reached.pan:.3f}, {step.reached.tilt:.3f})°, not verified"
    elif step.found is None or not step.found.found:
        status, message = CentringStatus.LOST, f"lost: {step.found.message if step.found else 'not verified'}"
    else:
        bound = (options if options is not None else CentringOptions()).success_deg
        status, message = _verdict([step], deg_per_px, bound, "")
    return CentringResult(target, status, message, (step,), deg_per_px, plan, time.monotonic() - t_start)
