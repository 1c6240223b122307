"""The direct simulated head: a :class:`saccade_core.head.Head` for fast offline experiments.

It moves like a PTU-D46 (targets rounded to whole position steps; optionally the move takes the
time of the unit's trapezoidal speed profile on a simulated clock) and captures stereo pairs
rendered for the reached state. Time is simulated: ``clock`` starts at 0 s, a move advances it by
its duration when ``speed_limited`` (else moves are instantaneous), and every capture is stamped
with the clock and then advances it by one frame period (``1 / imaging.frame_rate_hz``).
Captures are numbered from 0; the noise of capture ``f`` is drawn from ``SeedSequence([seed, f,
camera])``, so two heads with the same seed and the same calls give byte-identical images.

In a messy world (``world``, :mod:`saccade_sim.world`) a capture is the frame exposed from the
clock on with every phenomenon applied (:class:`~saccade_sim.exposure.WorldRenderer`); a frame
of which either image is lost is skipped and the next one taken (the clock advances a frame
period per lost frame, the frame number too); the pair's stamp is the left camera's stamp, which
with stamp jitter is not the true exposure start (:meth:`SimulatedHead.exposure_of` gives the
truth). A world with time-dependent phenomena forces ``speed_limited`` timing: moves take their
trapezoidal duration, captures a frame period, and movers move meanwhile.
"""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

from saccade_core.head import HeadLimits, HeadState, HeadTimeout, StereoPair
from saccade_core.validation import finite_number

from .exposure import FrameExposure, WorldRenderer
from .ground_truth import GroundTruth
from .render import Renderer
from .rig import Rig, load_rig
from .scene import Scene, load_scene
from .scene_change import SceneChange
from .stream import FrameStream
from .world import WorldProfile, load_world

__all__ = ["SimulatedHead"]

_MAX_LOST = 1000  # consecutive lost frames before a capture gives up (a drop probability <= 0.9 makes this ~1e-46)
_KEPT_EXPOSURES = 100_000  # exposures remembered for exposure_of (a few hundred bytes each)


class SimulatedHead:
    """A simulated stereo pan-tilt head (implements :class:`saccade_core.head.Head`)."""

    def __init__(
        self,
        rig: Rig | str | Path = "bumblebee_ptu_d46",
        scene: Scene | str | Path = "lab",
        seed: int = 0,
        speed_limited: bool = False,
        *,
        world: str | Path | WorldProfile = "clean",
        initial_state: tuple[float, float] = (0.0, 0.0),
        renderer: Renderer | None = None,
    ) -> None:
        """``rig``/``scene`` are models or names/paths of YAML files; ``seed`` sets the sensor noise and every random
        process of the world; ``world`` a :class:`~saccade_sim.world.WorldProfile` or anything
        :func:`~saccade_sim.world.load_world` takes (``"clean"``, ``"messy"``, a phenomenon, a YAML path).

        ``speed_limited`` is forced on when the world has time-dependent phenomena. ``renderer``
        may be passed to share one (and its textures) between heads of the same rig and scene.
        """
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be a non-negative int, got {seed!r}")
        self.rig: Rig = rig if isinstance(rig, Rig) else load_rig(rig)
        self.scene: Scene = scene if isinstance(scene, Scene) else load_scene(scene)
        if renderer is not None and (renderer.rig != self.rig or renderer.scene is not self.scene):
            raise ValueError("renderer was built for another rig or scene")
        self.renderer: Renderer = renderer if renderer is not None else Renderer(self.rig, self.scene)
        self.world: WorldProfile = load_world(world, self.rig, self.scene)
        self.ground_truth: GroundTruth = GroundTruth(self.rig, self.scene, self.world if not self.world.is_clean else None)
        self.seed = seed
        self.speed_limited = bool(speed_limited) or self.world.time_dependent
        self.clock: float = 0.0  # simulated seconds
        self.frame_index: int = 0  # number of frames exposed so far (lost ones included)
        self.frames_lost: int = 0
        self.scene_changes: int = 0
        self._check_target(*initial_state)
        self._steps = self.rig.ptu.to_steps(*initial_state)
        self._exposer = WorldRenderer(self.renderer, self.world, seed) if not self.world.is_clean else None
        self._stream = FrameStream(self.world.frame_drops, self.world.stamp_jitter, seed)
        self._exposures: OrderedDict[tuple[float, float, float], FrameExposure] = OrderedDict()
        self.last_exposure: FrameExposure | None = None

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
        """The next stereo pair at the current state that is not lost, stamped (see the module docstring)."""
        state = self.state()
        period = 1.0 / self.rig.imaging.frame_rate_hz
        if self._exposer is None:
            left, right = self.renderer.render_pair(state.pan, state.tilt, seed=self.seed, frame=self.frame_index)
            pair = StereoPair(left=left, right=right, stamp=self.clock, state=state)
            self.frame_index += 1
            self.clock += period
            return pair
        for _ in range(_MAX_LOST):
            frame, start = self.frame_index, self.clock
            self.frame_index += 1
            self.clock += period
            if self._stream.pair_dropped(frame):
                self.frames_lost += 1
                continue
            (left, right), exposure = self._exposer.render_pair(lambda _t: (state.pan, state.tilt), start, frame)
            stamp = self._stream.stamp(start, frame, 0)
            self._remember(stamp, state, exposure)
            return StereoPair(left=left, right=right, stamp=stamp, state=state)
        raise HeadTimeout(f"{_MAX_LOST} frames in a row were lost (frame_drops probability {self.world.frame_drops!r})")

    def _remember(self, stamp: float, state: HeadState, exposure: FrameExposure) -> None:
        self.last_exposure = exposure
        self._exposures[(stamp, state.pan, state.tilt)] = exposure
        while len(self._exposures) > _KEPT_EXPOSURES:
            self._exposures.popitem(last=False)

    def exposure_of(self, pair: StereoPair) -> FrameExposure:
        """How ``pair`` (captured by this head in a messy world) was truly exposed: its frame, each camera's exposure
        start, time, gain and readout (for the ground truth's ``time``). ``KeyError`` for a pair not known."""
        key = (pair.stamp, pair.state.pan, pair.state.tilt)
        if key not in self._exposures:
            raise KeyError(f"no exposure recorded for a pair stamped {pair.stamp!r} at {pair.state!r} (clean world, or another head's pair)")
        return self._exposures[key]

    def change_scene(self) -> SceneChange | None:
        """Apply the world's scene change (boxes moved, the light switched); None when the world has none.

        The renderer, the ground truth (:attr:`ground_truth`, a new object) and :attr:`scene` follow
        the changed scene; each call is a new change (the light switches back on every second one).
        """
        change = self._exposer.change_scene() if self._exposer is not None else None
        if change is None or self._exposer is None:
            return None
        self.scene_changes += 1
        self.renderer = self._exposer.renderer
        self.scene = self.renderer.scene
        self.ground_truth = self.ground_truth.with_scene(self.scene)
        return change
