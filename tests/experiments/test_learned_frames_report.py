"""``experiments/learned_frames.py`` on a short exploration: the learned camera frames, turned into the tilt link's frame and
scaled by the baseline as the state_publisher does, lie near the rig's true ones. The bounds (0.5 deg, 1 cm: the target
after 300 saccades) are loose for 12 saccades yet fail for any wrong axis, sign or side in the conversion (each of those
moves a camera by centimetres, a baseline, or turns it by tens of degrees)."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_learned_frames_of_a_short_exploration_lie_near_the_rigs(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "learned_frames"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "experiments" / "learned_frames.py"),
            "--saccades",
            "12",
            "-K",
            "500",
            "--out",
            str(out),
            "--data",
            str(tmp_path / "data"),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=ROOT,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["saccades"] == 12 and metrics["baseline_m"] == pytest.approx(0.12, abs=1e-3)
    for side in ("left", "right"):
        camera = metrics["cameras"][side]
        assert camera["rotation_error_deg"] < 0.5 and camera["position_error_cm"] < 1.0, (side, camera)
    assert metrics["tilt_axis"]["offset_error_cm"] < 1.0
    assert "Optical frames in the tilt link" in (out / "report.md").read_text()
