"""Exploratory saccades that cover the pan-tilt state space evenly (paper sec. 4, eqs. 4-5).

The planner keeps no state of its own: given the current state and the visited states
``{s_k}``, it draws ``n_candidates`` states uniformly in a square box of side ``box_side`` centred on
the current state, cropped to the head limits, and returns the candidate of lowest kernel density
``p(x) ∝ sum_k exp(-0.5 ||s_k - x||^2 / h^2)`` (the paper's unit kernel: ``h = 1°``). All in degrees.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from saccade_learner.head import HeadLimits

__all__ = ["ExplorationPlanner", "kernel_density"]

FloatArray = npt.NDArray[np.float64]


def _as_states(value: npt.ArrayLike, name: str) -> FloatArray:
    states = np.asarray(value, dtype=np.float64)
    if states.size == 0:
        return states.reshape(0, 2)
    if states.ndim != 2 or states.shape[1] != 2:
        raise ValueError(f"{name} must have shape (n, 2) (pan, tilt in degrees), got {states.shape}")
    if not np.all(np.isfinite(states)):
        raise ValueError(f"{name} must be finite; {int(np.sum(~np.isfinite(states)))} entries are NaN or inf")
    return states


def _as_state(value: npt.ArrayLike, name: str) -> FloatArray:
    state = np.asarray(value, dtype=np.float64).reshape(-1)
    if state.shape != (2,) or not np.all(np.isfinite(state)):
        raise ValueError(f"{name} must be a finite (pan, tilt) pair in degrees, got {np.asarray(value)!r}")
    return state


def kernel_density(points: npt.ArrayLike, visited: npt.ArrayLike, bandwidth: float = 1.0) -> FloatArray:
    """Unnormalised density ``sum_k exp(-0.5 ||s_k - x||^2 / h^2)`` of ``visited (K, 2)`` at ``points (n, 2)`` [deg].

    Returns ``(n,)``; zeros when nothing was visited (the normalisation ``gamma`` of eq. 4 does not
    change the argmin of eq. 5 and is omitted).
    """
    x = _as_states(points, "points")
    s = _as_states(visited, "visited")
    if not bandwidth > 0:
        raise ValueError(f"bandwidth must be > 0 degrees, got {bandwidth!r}")
    if s.shape[0] == 0:
        return np.zeros(x.shape[0])
    # ||s - x||^2 expanded; clipped at 0 against round-off.
    d2 = np.sum(x**2, 1)[:, None] + np.sum(s**2, 1)[None, :] - 2.0 * (x @ s.T)
    density: FloatArray = np.exp(-0.5 * np.maximum(d2, 0.0) / bandwidth**2).sum(axis=1)
    return density


class ExplorationPlanner:
    """Chooses the next exploratory state by eqs. 4-5.

    Parameters
    ----------
    limits:
        Reachable states of the head; candidates never leave them.
    n_candidates:
        Random candidate states per saccade [50].
    box_side:
        Side of the square search box centred on the current state [50°]; it should be smaller than
        the field of view so that the next view overlaps the current one.
    bandwidth:
        Kernel width ``h`` [1°, the paper's unit kernel].
    random_state:
        Seed or ``numpy.random.Generator`` for the candidates.
    """

    def __init__(
        self,
        limits: HeadLimits,
        n_candidates: int = 50,
        box_side: float = 50.0,
        bandwidth: float = 1.0,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        if not isinstance(limits, HeadLimits):
            raise TypeError(f"limits must be a HeadLimits, got {type(limits).__name__}")
        if limits.pan_min > limits.pan_max or limits.tilt_min > limits.tilt_max:
            raise ValueError(f"limits are empty: {limits!r}")
        if int(n_candidates) != n_candidates or n_candidates < 1:
            raise ValueError(f"n_candidates must be a positive integer, got {n_candidates!r}")
        if not (np.isfinite(box_side) and box_side > 0):
            raise ValueError(f"box_side must be a positive number of degrees, got {box_side!r}")
        if not (np.isfinite(bandwidth) and bandwidth > 0):
            raise ValueError(f"bandwidth must be a positive number of degrees, got {bandwidth!r}")
        self.limits = limits
        self.n_candidates = int(n_candidates)
        self.box_side = float(box_side)
        self.bandwidth = float(bandwidth)
        self._rng = np.random.default_rng(random_state)

    def search_box(self, current: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(low, high)`` corners [deg] of the search box around ``current``, cropped to the limits."""
        c = _as_state(current, "current")
        slack = self.limits.resolution  # a state quantised to PTU steps may lie up to a step outside
        lim = self.limits
        if not (lim.pan_min - slack <= c[0] <= lim.pan_max + slack and lim.tilt_min - slack <= c[1] <= lim.tilt_max + slack):
            raise ValueError(f"current state {tuple(c)} lies outside the head limits {self.limits!r}")
        c = np.array(lim.clip(float(c[0]), float(c[1])))
        lo = np.array([self.limits.pan_min, self.limits.tilt_min])
        hi = np.array([self.limits.pan_max, self.limits.tilt_max])
        half = self.box_side / 2.0
        return np.maximum(c - half, lo), np.minimum(c + half, hi)

    def candidates(self, current: npt.ArrayLike) -> FloatArray:
        """``(n_candidates, 2)`` states drawn uniformly in the cropped search box [deg]."""
        low, high = self.search_box(current)
        return self._rng.uniform(low, high, size=(self.n_candidates, 2))

    def next_state(self, current: npt.ArrayLike, visited: npt.ArrayLike) -> tuple[float, float]:
        """The candidate of lowest kernel density of ``visited (K, 2)`` (eq. 5), as ``(pan, tilt)`` degrees."""
        candidates = self.candidates(current)
        density = kernel_density(candidates, visited, self.bandwidth)
        best = candidates[int(np.argmin(density))]
        return float(best[0]), float(best[1])

    def trajectory(self, start: npt.ArrayLike, n_saccades: int) -> FloatArray:
        """``(n_saccades + 1, 2)`` states [deg]: ``start`` then each next state given all states visited so far."""
        if int(n_saccades) != n_saccades or n_saccades < 0:
            raise ValueError(f"n_saccades must be a non-negative integer, got {n_saccades!r}")
        states = np.empty((int(n_saccades) + 1, 2))
        states[0] = _as_state(start, "start")
        for k in range(int(n_saccades)):
            states[k + 1] = self.next_state(states[k], states[: k + 1])
        return states
