"""The centring experiment's quick profile runs end to end and writes its report (Markdown, JSON, figures)."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_quick_centring_report(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "centring"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "centring.py"), "--quick", "--no-progress", "--out", str(out),
         "--data", str(tmp_path / "datasets")],
        cwd=ROOT, capture_output=True, text=True, timeout=280, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("report.md", "metrics.json", "trials.json", "fig9_centring.png", "fig10_lifelong.png", "baselines.png", "sweep.png"):
        assert (out / name).stat().st_size > 0, name
    metrics = json.loads((out / "metrics.json").read_text())
    main = metrics["main"]["controllers"]
    assert set(main) == {"forward model", "geometric", "direct inverse"}
    assert main["forward model"]["executed"] == 6  # the quick profile's trials
    assert main["geometric"]["attempts"] == main["direct inverse"]["attempts"] == 6  # same targets
    assert set(metrics["lifelong"]) >= {"append", "replace"}
    assert metrics["lifelong"]["replace"]["prototypes"] == metrics["model"]["K"]
    assert metrics["lifelong"]["append"]["prototypes"] == metrics["model"]["K"] + metrics["main"]["observations"]
    assert metrics["sweep"]["saccades"] == [12, 24]
    trials = json.loads((out / "trials.json").read_text())
    assert {t["controller"] for t in trials} >= {"forward model", "geometric", "direct inverse", "append", "replace"}
    report = (out / "report.md").read_text()
    assert "ours beside the paper" in report and "5.5 px = 0.60°" in report
