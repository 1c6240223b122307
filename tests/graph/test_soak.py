"""The soak benchmark, two minutes of it: the live graph explores, trains and centres while a bag records it all."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]


def test_a_short_soak_drops_nothing_and_its_bag_teaches_the_same_samples(tmp_path: Path, ros_domain_id: int) -> None:
    figures = tmp_path / "soak.json"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id))
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "bench" / "soak.py"),
            "--minutes",
            "2",
            "--saccades",
            "30",
            "--centres",
            "5",
            "--sample-every",
            "10",
            "--workdir",
            str(tmp_path / "work"),
            "--json",
            str(figures),
        ],
        capture_output=True,
        text=True,
        timeout=400,
        env=env,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    out = json.loads(figures.read_text())
    assert out["saccades"] == 30 and out["bag_learnt_saccades"] == 30, out["checks"]
    assert out["bag_saccade_records"] == 30 + out["centring_saccades"] and out["centring_saccades"] >= 5
    assert all(out["checks"].values()) and len(out["checks"]) == 4  # memory is not judged in a run this short
    assert out["pace_last_third"] >= 0.9 * out["pace_first_third"] > 0.5
    assert len(out["samples"]) >= 4 and set(out["peak_rss_mb"]) == {"sim", "ptu_driver", "learner", "controller", "state_publisher", "recorder"}
    assert out["centred_within_0_6_deg"] >= 4
