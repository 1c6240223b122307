"""`experiments/forward_model.py --quick` runs end to end and its numbers pass honest sanity bounds."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_quick_forward_model_report(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "report"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "forward_model.py"), "--quick", "--out", str(out), "--no-progress"],
        capture_output=True, text=True, timeout=240, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    for name in ("report.md", "metrics.json", "fig3_states.png", "fig4_displacements.png", "fig6_vectors.png",
                 "fig7_8_rms_vs_k.png", "fig8_rms_vs_saccades.png", "ds1.model"):  # fmt: skip
        assert (out / name).stat().st_size > 0, name
    metrics = json.loads((out / "metrics.json").read_text())
    local = metrics["local_models"]
    ours = metrics["table1"]["ours"]
    # the held-out sets (new trajectory; new scene) are predicted far better than by "no motion"
    # and better than by the weighted average of eq. 10
    text = (out / "report.md").read_text()
    assert "Table 1" in text and "paper" in text
    for name in ("DS2", "DS3"):
        mean = sum(ours[name]) / 4
        assert mean < sum(local["average"][name]) / 4
    no_motion_row = next(line for line in text.splitlines() if line.startswith("| no motion"))
    no_motion = [float(v) for v in no_motion_row.strip("|").split("|")[1:]]
    assert sum(ours["DS2"]) / 4 < 0.5 * no_motion[1]
    assert sum(ours["DS1"]) / 4 < 0.2 * no_motion[0]
