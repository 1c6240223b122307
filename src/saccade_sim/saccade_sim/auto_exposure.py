"""Each camera's own auto-exposure loop, as ordinary USB and machine-vision cameras run it.

Per camera the loop keeps an exposure ``E`` (exposure time times analog gain, relative to the
world's nominal exposure). From the last frame it metered (a thumbnail of the irradiance at the
nominal exposure, so saturation is seen as the camera sees it) it finds the exposure ``E*`` whose
clipped mean grey level equals its target, and relaxes toward it with its own time constant:
``log E <- log E + (1 - exp(-dt / tau)) (log E* - log E)``, ``dt`` the time since the last frame
(a camera streams while the head moves, so a long move lets the loop converge). Each camera's
target wanders on its own (:class:`~saccade_sim.photometric.SlowDrift` in log units: metering
differences, firmware), so the two cameras' gains differ and change over seconds. ``E`` is
realised by the exposure time first (up to ``max_exposure_s``), then by analog gain (up to
``max_gain``); beyond both the frame is under-exposed, below the shortest exposure over-exposed.
The first frame a camera meters starts it converged (the camera was running before).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .photometric import SlowDrift
from .world_specs import AutoExposureSpec

__all__ = ["AutoExposure", "exposure_for_target"]


def exposure_for_target(thumbnail: npt.NDArray[np.float32], target_dn: float, low: float, high: float) -> float:
    """The relative exposure in ``[low, high]`` whose mean of ``min(thumbnail * E, 255)`` is ``target_dn`` (bisection)."""
    values = thumbnail.reshape(-1).astype(np.float64)

    def mean_at(log_e: float) -> float:
        return float(np.minimum(values * math.exp(log_e), 255.0).mean())

    lo, hi = math.log(low), math.log(high)
    if mean_at(hi) <= target_dn:
        return high
    if mean_at(lo) >= target_dn:
        return low
    for _ in range(40):
        middle = 0.5 * (lo + hi)
        if mean_at(middle) < target_dn:
            lo = middle
        else:
            hi = middle
    return math.exp(0.5 * (lo + hi))


class AutoExposure:
    """The loops of both cameras (state: each camera's exposure, its last metering and when it was)."""

    def __init__(
        self,
        spec: AutoExposureSpec,
        nominal_exposure_s: float,
        cameras: tuple[np.random.Generator, np.random.Generator],
        drifts: tuple[np.random.Generator, np.random.Generator],
    ) -> None:
        """``cameras``: each camera's own stream (its loop's lag), ``drifts``: the streams of their metering drifts."""
        self.spec = spec
        self.nominal_exposure_s = float(nominal_exposure_s)
        self.time_constants = tuple(spec.time_constant_s * math.exp(spec.time_constant_spread * float(rng.standard_normal())) for rng in cameras)
        self.drifts = tuple(SlowDrift(spec.drift, spec.drift_period_s, rng) for rng in drifts)
        self._log_e: list[float | None] = [None, None]
        self._time = [0.0, 0.0]
        self._thumbnail: list[npt.NDArray[np.float32] | None] = [None, None]

    @property
    def _bounds(self) -> tuple[float, float]:
        spec = self.spec
        return spec.min_exposure_s / self.nominal_exposure_s, spec.max_exposure_s * spec.max_gain / self.nominal_exposure_s

    def target_dn(self, camera: int, time_s: float) -> float:
        """Camera ``camera``'s target mean grey level at ``time_s`` (its drift included)."""
        return min(self.spec.target_dn * math.exp(self.drifts[camera](time_s)), 254.0)

    def settings(self, camera: int, time_s: float) -> tuple[float, float] | None:
        """``(exposure time s, analog gain)`` for a frame of ``camera`` starting at ``time_s`` (None before any metering)."""
        thumbnail, log_e = self._thumbnail[camera], self._log_e[camera]
        if thumbnail is None or log_e is None:
            return None
        wanted = math.log(exposure_for_target(thumbnail, self.target_dn(camera, time_s), *self._bounds))
        elapsed = max(time_s - self._time[camera], 0.0)
        log_e += (1.0 - math.exp(-elapsed / self.time_constants[camera])) * (wanted - log_e)
        self._log_e[camera], self._time[camera] = log_e, time_s
        total = math.exp(log_e) * self.nominal_exposure_s
        exposure = min(max(total, self.spec.min_exposure_s), self.spec.max_exposure_s)
        return exposure, min(max(total / exposure, 1.0), self.spec.max_gain)

    def meter(self, camera: int, time_s: float, thumbnail: npt.NDArray[np.float32]) -> None:
        """Record what camera ``camera`` saw at ``time_s`` (irradiance at the nominal exposure); the first metering
        starts its loop converged on it."""
        self._thumbnail[camera] = thumbnail
        if self._log_e[camera] is None:
            self._log_e[camera] = math.log(exposure_for_target(thumbnail, self.target_dn(camera, time_s), *self._bounds))
            self._time[camera] = time_s
