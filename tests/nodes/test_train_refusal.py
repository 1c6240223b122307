"""learner/train refuses a model that could not centre and keeps the one it had (issue: a world that is not clean).

A learner node process over real DDS, its data directory holding a sample set of a real exploration
(SIFT on rendered pairs) and a corrupted copy of it: each saccade's after-positions shuffled among
its vectors (what a view full of things moving on their own, or a broken matcher, gives). Training
on the good set writes a model; training on the corrupted one is answered with the reason, and the
model file stays byte for byte the one written before (the controller, which loads the file when it
changes, keeps its model).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosclient import client_node, spin_until
from rosproc import ros_env

from saccade_bringup.graph import Graph, NodeSpec, config_dir
from saccade_core.saccade_record import SaccadeRecord
from saccade_interfaces.srv import Train
from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import explore
from saccade_model.matching import MatchOptions
from saccade_model.samples import SampleSet, SampleSetMetadata, SampleSetWriter
from saccade_model.training import train_forward_model
from saccade_sim.head import SimulatedHead

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _explored(n_saccades: int) -> SampleSet:
    head = SimulatedHead("bumblebee_ptu_d46", "lab", seed=21)
    records: list[SaccadeRecord] = []
    explore(
        head, n_saccades, ExplorationPlanner(head.limits, random_state=21), match_options=MatchOptions(ratio=0.6), on_saccade=lambda s: records.append(s.record)
    )
    return SampleSet(records, SampleSetMetadata(image_size=head.image_size))


def _shuffled(samples: SampleSet, seed: int, n_saccades: int = 8) -> SampleSet:
    """The first ``n_saccades`` of ``samples`` with each saccade's after-positions shuffled among its vectors (a few
    saccades suffice: the fit of a head geometry to such vectors takes long for nothing)."""
    rng = np.random.default_rng(seed)
    records = []
    for r in samples.records[:n_saccades]:
        points = r.points.copy()
        points[:, 4:8] = points[rng.permutation(len(points)), 4:8]
        records.append(SaccadeRecord(start=r.start, end=r.end, points=points, target=r.target, stamp=r.stamp))
    return SampleSet(records, samples.metadata)


def _write(samples: SampleSet, path: Path) -> None:
    with SampleSetWriter(path, samples.metadata) as writer:
        for record in samples.records:
            writer.append(record)


@pytest.fixture(scope="module")
def samples() -> SampleSet:
    """14 exploratory saccades of the simulated head, shared by the module's tests."""
    return _explored(14)


def test_a_model_that_cannot_centre_is_refused_in_process(samples: SampleSet) -> None:
    good = train_forward_model(samples, n_prototypes=300, random_state=0)
    bad = train_forward_model(_shuffled(samples, 1), n_prototypes=300, random_state=0)
    assert good.plausible and good.refusal == "" and good.heldout_median_px < 1.0, good.message
    assert not bad.plausible and "median error on the" in bad.refusal and bad.message.startswith("refused"), bad.message


def test_the_train_service_refuses_a_corrupted_set_and_keeps_the_model(samples: SampleSet, tmp_path: Path, ros_domain_id: int) -> None:
    _write(samples, tmp_path / "explore.samples")
    _write(_shuffled(samples, 2), tmp_path / "corrupted.samples")
    model = tmp_path / "forward.model"
    learner = NodeSpec(
        "learner", "saccade_learner.learner_node", config_dir() / "learner.yaml", {"dataset": str(tmp_path / "explore.samples"), "model_path": str(model)}
    )
    with Graph([learner], env=ros_env(ros_domain_id), log_dir=tmp_path / "logs") as graph, client_node("train_test", ros_domain_id) as (node, executor):
        train = node.create_client(Train, "learner/train")
        assert spin_until(executor, train.service_is_ready, 60.0), f"no learner; exited: {graph.failed()}"

        def call(request: Train.Request) -> Train.Response:
            future = train.call_async(request)
            assert spin_until(executor, future.done, 180.0), f"no answer; exited: {graph.failed()}"
            return future.result()

        first = call(Train.Request(prototypes=300))
        assert first.success and model.is_file(), first.message
        written = model.read_bytes()
        refused = call(Train.Request(prototypes=300, dataset="corrupted.samples"))
        assert not refused.success and refused.message.startswith("refused"), refused.message
        assert "left as it was" in refused.message and refused.train_rms > 10 * first.train_rms
        assert model.read_bytes() == written and not (tmp_path / "forward.model.previous").exists()
        assert graph.failed() == {}
