"""Exploratory saccades that cover the pan-tilt state space evenly (paper sec. 4, eqs. 4-5).

Given the current state and the visited states ``{s_k}``, the planner draws ``n_candidates``
states uniformly in a box centred on the current state, cropped to the head limits, and returns the
candidate of lowest kernel density ``p(x) ∝ sum_k exp(-0.5 ||s_k - x||^2 / h^2)`` (the paper's unit
kernel: ``h = 1°``). All in degrees.

The box. The paper takes a square of side 50° ("should be smaller than the field of view"). What
the box must cover is what centring will ask for: a feature at the edge of the view needs a gaze
shift of half the field of view along that axis, and a model trained on smaller shifts has to
extrapolate there. So by default (``box_side="auto"``) the box is learned from what the head sees:
its half-sides are the half field of view per axis, ``(w / 2, h / 2) / g`` with ``g`` the median
image motion per degree of gaze of the motion vectors seen so far (:meth:`ExplorationPlanner.observe`),
so each saccade still overlaps its start view by at least half an image. Until the first motion
vectors arrive the box has side ``initial_box_side`` (5°: a first look that any lens overlaps).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from saccade_core.head import HeadLimits
from saccade_core.validation import finite_array, finite_state, integer, one_of, positive_number
from saccade_model.gain import gain_from_norms, gain_norms

__all__ = ["ExplorationPlanner", "kernel_density"]

FloatArray = npt.NDArray[np.float64]


def _as_states(value: npt.ArrayLike, name: str) -> FloatArray:
    return finite_array(name, value, 2, what="(pan, tilt in degrees)")


def kernel_density(points: npt.ArrayLike, visited: npt.ArrayLike, bandwidth: float = 1.0) -> FloatArray:
    """Unnormalised density ``sum_k exp(-0.5 ||s_k - x||^2 / h^2)`` of ``visited (K, 2)`` at ``points (n, 2)`` [deg].

    Returns ``(n,)``; zeros when nothing was visited (the normalisation ``gamma`` of eq. 4 does not
    change the argmin of eq. 5 and is omitted).
    """
    x = _as_states(points, "points")
    s = _as_states(visited, "visited")
    positive_number("bandwidth", bandwidth, unit="deg")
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
        ``"auto"`` [default]: the box's half-sides are the half field of view per axis, learned from
        the motion vectors (module docstring); or the side of a square box in degrees (the paper: 50).
    initial_box_side:
        With ``"auto"``: the side of the square box until motion vectors are observed [5°].
    bandwidth:
        Kernel width ``h`` [1°, the paper's unit kernel].
    random_state:
        Seed or ``numpy.random.Generator`` for the candidates.
    """

    def __init__(
        self,
        limits: HeadLimits,
        n_candidates: int = 50,
        box_side: float | str = "auto",
        bandwidth: float = 1.0,
        random_state: int | np.random.Generator | None = None,
        *,
        initial_box_side: float = 5.0,
    ) -> None:
        if not isinstance(limits, HeadLimits):
            raise TypeError(f"limits must be a HeadLimits, got {type(limits).__name__}")
        if limits.pan_min > limits.pan_max or limits.tilt_min > limits.tilt_max:
            raise ValueError(f"limits are empty: {limits!r}")
        self.limits = limits
        self.n_candidates = integer("n_candidates", n_candidates, minimum=1)
        self.box_side: float | str = (
            str(one_of("box_side", box_side, ("auto",))) if isinstance(box_side, str) else positive_number("box_side (or 'auto')", box_side, unit="deg")
        )
        self.initial_box_side = positive_number("initial_box_side", initial_box_side, unit="deg")
        self.bandwidth = positive_number("bandwidth", bandwidth, unit="deg")
        self._rng = np.random.default_rng(random_state)
        self._seen: list[tuple[FloatArray, FloatArray]] = []  # gaze shift and motion norms observed (a bounded sample)
        self._image_size: tuple[int, int] | None = None
        self.pixels_per_degree_: float | None = None

    @property
    def half_box(self) -> FloatArray:
        """Half-sides (pan, tilt) of the candidate box now, degrees."""
        if self.box_side != "auto":
            return np.full(2, float(self.box_side) / 2.0)
        if self.pixels_per_degree_ is None or self._image_size is None:
            return np.full(2, self.initial_box_side / 2.0)
        return 0.5 * np.asarray(self._image_size, dtype=np.float64) / self.pixels_per_degree_

    def observe(self, inputs: npt.ArrayLike, outputs: npt.ArrayLike, image_size: tuple[int, int]) -> None:
        """Learn the image motion per degree from motion vectors ``inputs (n, 8)`` -> ``outputs (n, 4)`` of
        ``image_size`` (width, height) images (the ``"auto"`` box follows it)."""
        a = np.asarray(inputs, dtype=np.float64).reshape(-1, 8)
        u = np.asarray(outputs, dtype=np.float64).reshape(-1, 4)
        if a.shape[0] != u.shape[0]:
            raise ValueError(f"inputs {a.shape} and outputs {u.shape} must have the same number of rows")
        if len(image_size) != 2 or not all(int(v) > 0 for v in image_size):
            raise ValueError(f"image_size must be two positive integers (width, height), got {image_size!r}")
        self._image_size = (int(image_size[0]), int(image_size[1]))
        moved = np.hypot(*(a[:, 2:4] - a[:, 0:2]).T) > 0
        if not moved.any():
            return
        self._seen.append(gain_norms(a[moved][:500], u[moved][:500]))  # what the gain needs of them: two norms a row
        del self._seen[:-200]  # the last 200 saccades are plenty for a median
        gain = gain_from_norms(np.concatenate([x for x, _ in self._seen]), np.concatenate([y for _, y in self._seen]), default=np.nan)
        if np.isfinite(gain) and gain > 0:
            self.pixels_per_degree_ = float(gain)

    def search_box(self, current: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(low, high)`` corners [deg] of the search box around ``current``, cropped to the limits."""
        c = finite_state("current", current)
        slack = self.limits.resolution  # a state quantised to PTU steps may lie up to a step outside
        lim = self.limits
        if not (lim.pan_min - slack <= c[0] <= lim.pan_max + slack and lim.tilt_min - slack <= c[1] <= lim.tilt_max + slack):
            raise ValueError(f"current state {tuple(c)} lies outside the head limits {self.limits!r}")
        c = np.array(lim.clip(float(c[0]), float(c[1])))
        lo = np.array([self.limits.pan_min, self.limits.tilt_min])
        hi = np.array([self.limits.pan_max, self.limits.tilt_max])
        half = self.half_box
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
        n_saccades = integer("n_saccades", n_saccades, minimum=0)
        states = np.empty((n_saccades + 1, 2))
        states[0] = finite_state("start", start)
        for k in range(int(n_saccades)):
            states[k + 1] = self.next_state(states[k], states[: k + 1])
        return states
