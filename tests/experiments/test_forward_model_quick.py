"""`experiments/forward_model.py --quick` runs end to end and its numbers pass honest sanity bounds."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.slow
@pytest.mark.xdist_group("experiment_data")  # one worker: the two reports share their data (conftest.py)
def test_quick_forward_model_report(tmp_path: pathlib.Path, experiment_data: pathlib.Path) -> None:
    out = tmp_path / "report"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "forward_model.py"), "--quick", "--out", str(out), "--no-progress",
         "--data", str(experiment_data)],
        capture_output=True, text=True, timeout=280, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    for name in ("report.md", "metrics.json", "fig3_states.png", "fig4_displacements.png", "fig6_vectors.png",
                 "fig7_8_rms_vs_k.png", "fig8_rms_vs_saccades.png", "ds1.model"):  # fmt: skip
        assert (out / name).stat().st_size > 0, name
    metrics = json.loads((out / "metrics.json").read_text())
    table = metrics["table1"]
    ours, medians = table["ours"], table["median"]
    # the default model chose the geometry on held-out DS1 saccades, and it generalises to DS3's nearer scene
    assert table["geometry"] and set(table["selection_px"]) >= {"affine", "geometry + average"}
    paper = metrics["tried"]["paper: raw inputs, linear C a (eq. 6, 9)"]["rms"]
    for name in ("DS2", "DS3"):
        assert np.mean(ours[name]) < 0.25 * np.mean(paper[name])
        assert np.mean(medians[name]) < 0.5
    text = (out / "report.md").read_text()
    assert "Table 1" in text and "paper" in text and "What was tried" in text and "/tmp" not in text
    no_motion_row = next(line for line in text.splitlines() if line.startswith("| no motion"))
    no_motion = [float(v) for v in no_motion_row.strip("|").split("|")[1:]]
    assert np.mean(ours["DS2"]) < 0.05 * no_motion[1]
    assert metrics["coverage"]["covered_pct"] > 90.0  # exploration covers the shifts centring needs
