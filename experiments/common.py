"""Shared steps of the paper-reproduction experiments: data sets from the simulated head, error measures."""

from __future__ import annotations

import hashlib
import pathlib
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from tqdm import tqdm
from world_truth import ExposureLog, static_truth

from saccade_core.saccade_record import SaccadeRecord
from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import ExplorationStep, explore
from saccade_model.guided import DEFAULT_GUIDED
from saccade_model.matching import MatchOptions
from saccade_model.samples import SampleSet, SampleSetMetadata, SampleSetWriter, TornRecordWarning
from saccade_sim.head import SimulatedHead

if TYPE_CHECKING:
    from saccade_model.forward_model import ForwardModel

__all__ = ["DatasetSpec", "coordinate_rms", "dataset", "dataset_truth", "no_motion_prediction", "trained_model", "true_vectors"]

COORDINATES = ("x_l", "y_l", "x_r", "y_r")


@dataclass(frozen=True)
class DatasetSpec:
    """How to make one exploration data set on the simulated head (paper sec. 6.1)."""

    name: str  # e.g. "DS1"
    rig: str  # rig name or YAML path
    scene: str  # scene name or YAML path
    seed: int  # trajectory (planner) and sensor-noise seed
    n_saccades: int
    start: tuple[float, float] = (0.0, 0.0)  # first state [deg]
    ratio: float | None = None  # Lowe's ratio test in matching; None: the paper's threshold-free mutual checks
    box_side: float | str = "auto"  # exploration candidate box: "auto" (the field of view, learned) or the side in degrees
    world: str = "clean"  # what real cameras and rooms add (saccade_sim.world: clean, messy, a phenomenon, a,b, a path)
    guided: bool = True  # the learner's guided second look at each saccade (saccade_model.guided); False: unique matches alone

    def head(self) -> SimulatedHead:
        """The simulated head this data set is explored with, at its start."""
        return SimulatedHead(self.rig, self.scene, seed=self.seed, initial_state=self.start, world=self.world)

    def stem(self) -> str:
        """The cache file's name: rig, scene, world and settings (paths by their file names), so that data sets of other
        rigs, scenes, worlds or settings never replace each other."""
        tag = ("mutual" if self.ratio is None else f"ratio{self.ratio:g}") + ("_guided" if self.guided else "")
        box = "autobox" if self.box_side == "auto" else f"box{float(self.box_side):g}"
        world = "" if self.world == "clean" else "_" + "+".join(pathlib.Path(w).stem for w in self.world.split(","))
        return f"{self.name.lower()}_{pathlib.Path(self.rig).stem}_{pathlib.Path(self.scene).stem}{world}_seed{self.seed}_{tag}_{box}"

    def metadata(self, head: SimulatedHead) -> SampleSetMetadata:
        # The models' contents, not only their names, key the cache: an edited scene file makes new data.
        digest = hashlib.sha256(repr((head.rig, head.scene, head.world)).encode()).hexdigest()[:16]
        return SampleSetMetadata(
            rig=self.rig,
            scene=self.scene,
            seed=self.seed,
            image_size=head.image_size,
            extra={
                "name": self.name,
                "start": list(self.start),
                "ratio": self.ratio,
                "box_side": self.box_side,
                "world": self.world,
                "guided": self.guided,
                "models_sha256": digest,
                "generator": "experiments.common.dataset",
            },
        )


def dataset(spec: DatasetSpec, directory: pathlib.Path, *, progress: bool = True) -> SampleSet:
    """The sample set of ``spec``, generated on the simulated head, cached in ``directory``.

    An existing file with the same metadata is reused and, when it holds fewer saccades than asked
    for (an interrupted run), resumed where it stopped: the planner sees every visited state. Beside
    it, ``<stem>.truth.npy`` says which motion vectors the ground truth calls true
    (:func:`world_truth.static_truth`; :func:`dataset_truth` reads it).
    """
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{spec.stem()}.samples"
    truth_path = path.with_suffix(".truth.npy")
    head = spec.head()
    metadata = spec.metadata(head)
    visited: npt.NDArray[np.float64] | None = None
    truth: list[npt.NDArray[np.bool_]] = []
    if path.exists():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TornRecordWarning)
            existing = SampleSet.load(path)
        known = np.load(truth_path) if truth_path.exists() else np.zeros(0, bool)
        if existing.metadata.to_json() != metadata.to_json() or known.shape[0] != existing.n_samples:
            warnings.warn(f"{path} was made with other settings or models ({existing.metadata}), or its truth is missing; making it anew", stacklevel=2)
            path.unlink()
            truth_path.unlink(missing_ok=True)
            return dataset(spec, directory, progress=progress)
        if existing.n_saccades >= spec.n_saccades:
            return existing.subset(slice(0, spec.n_saccades))
        if not head.world.is_clean:  # the world's time cannot be resumed: the data set is made anew
            path.unlink()
            truth_path.unlink()
            return dataset(spec, directory, progress=progress)
        visited = existing.states
        truth.append(known)
        head.move_to(*map(float, visited[-1]))
        writer = SampleSetWriter(path, metadata, resume=True)
    else:
        writer = SampleSetWriter(path, metadata)
    log = ExposureLog(head)
    # The planner's random stream: a fresh generator per (seed, resume point) keeps reruns reproducible.
    planner = ExplorationPlanner(head.limits, box_side=spec.box_side, random_state=np.random.default_rng([spec.seed, writer.n_saccades]))
    if visited is not None:  # a resumed run: the box follows the motion already seen
        planner.observe(existing.inputs, existing.outputs, head.image_size)
    todo = spec.n_saccades - writer.n_saccades
    with writer, tqdm(total=todo, desc=f"{spec.name} ({pathlib.Path(spec.scene).stem}, {spec.world})", unit="saccade", disable=not progress) as bar:

        def step(s: ExplorationStep) -> None:
            truth.append(static_truth(log, s.record, s.before.stamp, s.after.stamp))
            np.save(truth_path, np.concatenate(truth))
            bar.update(1)
            bar.set_postfix(vectors=len(s.motion))

        result = explore(
            log,
            todo,
            planner,
            writer=writer,
            visited=visited,
            on_saccade=step,
            match_options=MatchOptions(ratio=spec.ratio),
            guided=DEFAULT_GUIDED if spec.guided else None,
        )
    if not result.success:
        raise RuntimeError(f"{spec.name}: exploration stopped early: {result.message}")
    return SampleSet.load(path).subset(slice(0, spec.n_saccades))


def dataset_truth(spec: DatasetSpec, directory: pathlib.Path, samples: SampleSet) -> npt.NDArray[np.bool_]:
    """Per motion vector of ``samples`` (the data set of ``spec``, or its first saccades), whether the ground truth calls
    it true (:func:`world_truth.static_truth`)."""
    known = np.load(directory / f"{spec.stem()}.truth.npy")
    if known.shape[0] < samples.n_samples:
        raise ValueError(f"the truth of {spec.stem()} covers {known.shape[0]} motion vectors, the data set {samples.n_samples}")
    return known[: samples.n_samples]


def true_vectors(samples: SampleSet, keep: npt.NDArray[np.bool_]) -> SampleSet:
    """``samples`` with only the motion vectors ``keep`` (one flag per vector, in order) of each saccade."""
    records, start = [], 0
    for r in samples.records:
        mask = keep[start : start + r.n_samples]
        start += r.n_samples
        records.append(SaccadeRecord(start=r.start, end=r.end, points=r.points[mask], target=r.target, stamp=r.stamp, kind=r.kind))
    return SampleSet(records, samples.metadata)


def coordinate_rms(predicted: npt.ArrayLike, actual: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """RMS error per output coordinate ``(x_l, y_l, x_r, y_r)`` [px] of ``(N, 4)`` arrays."""
    p = np.asarray(predicted, dtype=np.float64)
    a = np.asarray(actual, dtype=np.float64)
    if p.shape != a.shape or p.ndim != 2 or p.shape[1] != 4:
        raise ValueError(f"predicted {p.shape} and actual {a.shape} must both be (N, 4)")
    return np.sqrt(np.mean((p - a) ** 2, axis=0))


def no_motion_prediction(inputs: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """The trivial predictor ``p(t+1) = p(t)``: a floor every learned model must beat by far."""
    return np.asarray(inputs, dtype=np.float64)[:, 4:8].copy()


def ground_truth_errors(samples: SampleSet, rig: str, scene: str) -> npt.NDArray[np.float64]:
    """Per motion vector: distance [px] of the observed left ``p_l(t+1)`` from the true one (evaluation only).

    The simulator's ground truth back-projects ``p_l(t)`` at ``s(t)`` and projects the 3-D point at
    ``s(t+1)``; a gross value means a false match. NaN where the ray hits nothing.
    """
    from saccade_sim.ground_truth import GroundTruth  # noqa: PLC0415
    from saccade_sim.rig import load_rig  # noqa: PLC0415
    from saccade_sim.scene import load_scene  # noqa: PLC0415

    truth = GroundTruth(load_rig(rig), load_scene(scene))
    errors = []
    for record in samples.records:
        world = truth.backproject(0, record.points[:, 0:2], record.start, centred=True)
        left_after, _ = truth.project(world, record.end, centred=True)
        errors.append(np.hypot(*(left_after - record.points[:, 4:6]).T))
    return np.concatenate(errors) if errors else np.empty(0)


def matching_comparison(rig: str, scene: str, ratio: float | None, n_saccades: int, seed: int) -> dict[str, dict[str, float]]:
    """Outlier rates (> 10 px from the truth) and vectors per saccade: the paper's checks vs with the ratio test."""
    out: dict[str, dict[str, float]] = {}
    for label, r in (("paper (mutual checks only)", None), (f"mutual + ratio {ratio}", ratio)):
        head = SimulatedHead(rig, scene, seed=seed)
        planner = ExplorationPlanner(head.limits, random_state=seed)
        records = []
        explore(head, n_saccades, planner, match_options=MatchOptions(ratio=r), on_saccade=lambda s: records.append(s.record))  # noqa: B023
        errors = ground_truth_errors(SampleSet(records, SampleSetMetadata()), rig, scene)
        errors = errors[np.isfinite(errors)]
        out[label] = {
            "vectors_per_saccade": len(errors) / max(n_saccades, 1),
            "outlier_rate": float(np.mean(errors > 10)),
            "rms_px": float(np.sqrt(np.mean(errors**2))),
        }
    return out


def trained_model(
    train: SampleSet, name: str, directory: pathlib.Path, *, n_prototypes: int = 16000, seed: int = 0, **params: object
) -> tuple[ForwardModel, float]:
    """The forward model of ``train`` with ``params`` (the defaults: the model every user gets), cached in
    ``directory`` by a digest of the data and the settings, so the forward-model and centring reports
    evaluate the very same model. Returns the model and its fit time in seconds (0 when loaded).

    ``n_prototypes`` is capped at the samples (0: every sample); everything the model chooses itself
    (geometry, local model) it chooses on held-out saccades of ``train``.
    """
    import json  # noqa: PLC0415
    import time  # noqa: PLC0415

    from saccade_model.forward_model import ForwardModel, ModelFileError  # noqa: PLC0415

    k = 0 if n_prototypes == 0 or n_prototypes >= train.n_samples else int(n_prototypes)
    settings = {"n_prototypes": k, "random_state": seed, **params}
    digest = hashlib.sha256(train.inputs.tobytes() + train.outputs.tobytes() + json.dumps(settings, sort_keys=True).encode())
    directory.mkdir(parents=True, exist_ok=True)
    safe = "".join(c if c.isalnum() or c in "-_.+" else "_" for c in name)  # a scene or rig given as a path names no directory
    path = directory / f"{safe}_{digest.hexdigest()[:16]}.model"
    if path.exists():
        try:
            return ForwardModel.load(path), 0.0
        except ModelFileError:
            path.unlink()
    t0 = time.monotonic()
    model = ForwardModel(**settings).fit(train.inputs, train.outputs)  # type: ignore[arg-type]
    seconds = time.monotonic() - t0
    model.save(path)
    return model, seconds
