"""``experiments/vector_budget.py`` runs end to end: per world, the vectors the detections allow bound what is matched."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_the_budget_of_two_worlds_is_reported_and_bounded_by_the_detections(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "budget"
    command = [sys.executable, str(ROOT / "experiments" / "vector_budget.py"), "--worlds", "clean,compression", "--saccades", "2", "--out", str(out)]
    proc = subprocess.run([*command, "--no-progress"], capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    worlds = {w["world"]: w for w in json.loads((out / "metrics.json").read_text())["worlds"]}
    assert set(worlds) == {"clean", "compression"}
    for w in worlds.values():
        assert 0 < w["unique"] < w["guided"] <= w["possible"] < w["features"], w  # a matcher cannot beat the detections
        assert w["guided_false"] <= 0.01 * w["guided"], w
    assert "possible" in (out / "report.md").read_text()
