"""The direct simulated head: a :class:`saccade_core.head.Head` for fast offline experiments.

It moves like a PTU-D46 (targets rounded to whole position steps; optionally the move takes the
time of the unit's trapezoidal speed profile on a simulated clock) and captures stereo pairs
rendered for the reached state. Time is simulated: ``clock`` starts at 0 s, a move advances it by
its duration when ``speed_limited`` (else moves are instantaneous), and every capture is stamped
with the clock and then advances it by one frame period (``1 / imaging.frame_rate_hz``).
Captures are numbered from 0; the noise of capture ``f`` is drawn from ``SeedSequence([seed, f,
camera])``, so two heads with the same seed and the same calls give byte-identical images.
"""

from __future__ import annotations

from pathlib import Path

from saccade_core.head import HeadLimits, HeadState, StereoPair
from saccade_core.validation import finite_number

from .ground_truth import GroundTruth
from .render import Renderer
from .rig import Rig, load_rig
from .scene import Scene, load_scene

__all__ = ["SimulatedHead"]


class SimulatedHead:
    """A simulated stereo pan-tilt head (implements :class:`saccade_core.head.Head`)."""

    def __init__(
        self,
        rig: Rig | str | Path = "bumblebee_ptu_d46",
        scene: Scene | str | Path = "lab",
        seed: int = 0,
        speed_limited: bool = False,
        *,
        initial_state: tuple[float, float] = (0.0, 0.0),
        renderer: Renderer | None = None,
    ) -> None:
        """``rig``/``scene`` are models or names/paths of YAML files; ``seed`` sets the sensor noise.

        ``renderer`` may be passed to share one (and its textures) between heads of the same rig
        and scene.
        """
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be a non-negative int, got {seed!r}")
        self.rig: Rig = rig if isinstance(rig, Rig) else load_rig(rig)
        self.scene: Scene = scene if isinstance(scene, Scene) else load_scene(scene)
        if renderer is not None and (renderer.rig != self.rig or renderer.scene is not self.scene):
            raise ValueError("renderer was built for another rig or scene")
        self.renderer: Renderer = renderer if renderer is not None else Renderer(self.rig, self.scene)
        self.ground_truth: GroundTruth = GroundTruth(self.rig, self.scene)
        self.seed = seed
        self.speed_limited = bool(speed_limited)
        self.clock: float = 0.0  # simulated seconds
        self.frame_index: int = 0  # number of captures so far
        self._check_target(*initial_state)
        self._steps = self.rig.ptu.to_steps(*initial_state)

    @property
    def limits(self) -> HeadLimits:
        """Pan/tilt limits (degrees) and step size of the simulated PTU."""
        return self.rig.ptu.limits

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the images, pixels."""
        return self.rig.image_size

    @property
    def steps(self) -> tuple[int, int]:
        """Current ``(pan, tilt)`` position in PTU steps."""
        return self._steps

    def state(self) -> HeadState:
        """The current (quantised) state, degrees."""
        return HeadState(*self.rig.ptu.from_steps(*self._steps))

    def _check_target(self, pan: float, tilt: float) -> None:
        limits = self.limits
        for name, value, low, high in (("pan", pan, limits.pan_min, limits.pan_max), ("tilt", tilt, limits.tilt_min, limits.tilt_max)):
            value = finite_number(name, value)
            if not low <= value <= high:
                raise ValueError(f"{name} {value!r} deg is outside the limits [{low}, {high}] deg")

    def move_to(self, pan: float, tilt: float) -> HeadState:
        """Move to ``(pan, tilt)`` degrees (rounded to whole steps), wait until settled, return the state.

        Raises ``ValueError`` naming the value for a non-finite target or one outside :attr:`limits`,
        ``TypeError`` for a target that is not a number.
        """
        if hasattr(pan, "item"):  # numpy scalars
            pan = pan.item()
        if hasattr(tilt, "item"):
            tilt = tilt.item()
        self._check_target(pan, tilt)
        start = self.state()
        self._steps = self.rig.ptu.to_steps(pan, tilt)
        reached = self.state()
        if self.speed_limited:
            self.clock += self.rig.ptu.move_duration((start.pan, start.tilt), (reached.pan, reached.tilt))
        return reached

    def capture(self) -> StereoPair:
        """Render the stereo pair at the current state, stamped with the simulated clock."""
        state = self.state()
        left, right = self.renderer.render_pair(state.pan, state.tilt, seed=self.seed, frame=self.frame_index)
        pair = StereoPair(left=left, right=right, stamp=self.clock, state=state)
        self.frame_index += 1
        self.clock += 1.0 / self.rig.imaging.frame_rate_hz
        return pair
