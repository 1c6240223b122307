"""The centring experiment's quick profile runs end to end and writes its report (Markdown, JSON, figures)."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SUMMARY_KEYS = {"requests", "success_pct", "success_02_pct", "first_success_pct", "final_truth_median_deg", "final_sift_median_px",
                "lost_pct", "diverged_pct", "saccades_mean", "saccades_max", "search_median_ms"}  # fmt: skip


@pytest.mark.slow
@pytest.mark.xdist_group("experiment_data")  # one worker: the two reports share their data (conftest.py)
def test_quick_centring_report(tmp_path: pathlib.Path, experiment_data: pathlib.Path) -> None:
    out = tmp_path / "centring"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "centring.py"), "--quick", "--no-progress", "--out", str(out),
         "--data", str(experiment_data), "--conditions", "main,near"],
        cwd=ROOT, capture_output=True, text=True, timeout=280, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("report.md", "metrics.json", "requests.json", "fig9_centring.png", "fig10_lifelong.png", "baselines.png", "sweep.png"):
        assert (out / name).stat().st_size > 0, name
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["summary"]) == SUMMARY_KEYS  # exactly these keys, for the main condition
    assert set(metrics["conditions"]) == {"main", "lab_near"} and all(set(c) == SUMMARY_KEYS for c in metrics["conditions"].values())
    summary = metrics["summary"]
    assert summary["requests"] == 6 and 0.0 <= summary["success_pct"] <= 100.0 and summary["saccades_max"] <= 3
    main = metrics["main"]["controllers"]
    assert set(main) == {"forward model", "geometric", "direct inverse"}
    assert main["geometric"]["requests"] == main["direct inverse"]["requests"] == 6  # same requests for every controller
    assert main["forward model"]["diverged_reachable"] == 0  # diverged only when out of reach (ground truth)
    assert set(metrics["lifelong"]) == {"append", "replace"}
    assert metrics["lifelong"]["replace"]["prototypes"] == metrics["model"]["K"]
    assert metrics["lifelong"]["append"]["prototypes"] == metrics["model"]["K"] + metrics["main"]["observations"]
    assert metrics["sweep"]["saccades"] == [12, 24]
    requests = json.loads((out / "requests.json").read_text())
    assert {r["controller"] for r in requests} >= {"forward model", "geometric", "direct inverse", "append", "replace"}
    assert all(r["final_truth_px"] is not None for r in requests)  # every request measured against the ground truth
    report = (out / "report.md").read_text()
    assert "ours beside the paper" in report and "5.5 px = 0.60°" in report and "/tmp" not in report
