"""The quick profiles of the paper-reproduction reports run end to end and their numbers pass honest sanity bounds:
``experiments/forward_model.py --quick`` (Table 1 and the figures) and ``experiments/centring.py --quick`` (requests
counted against the ground truth, baselines, life-long learning). Both get one ``--data`` folder, as a user running
both reports gets: the same DS1 and the same model on it, made by the first."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SUMMARY_KEYS = {
    "requests",
    "success_pct",
    "success_02_pct",
    "first_success_pct",
    "final_truth_median_deg",
    "final_sift_median_px",
    "lost_pct",
    "diverged_pct",
    "saccades_mean",
    "saccades_max",
    "search_median_ms",
}


@pytest.fixture(scope="module")
def experiment_data(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    """The reports' shared ``--data`` folder (data sets and models, cached there by their contents)."""
    return tmp_path_factory.mktemp("experiment_data")


@pytest.mark.slow
def test_quick_forward_model_report(tmp_path: pathlib.Path, experiment_data: pathlib.Path) -> None:
    out = tmp_path / "report"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "forward_model.py"), "--quick", "--out", str(out), "--no-progress", "--data", str(experiment_data)],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    for name in (
        "report.md",
        "metrics.json",
        "fig3_states.png",
        "fig4_displacements.png",
        "fig6_vectors.png",
        "fig7_8_rms_vs_k.png",
        "fig8_rms_vs_saccades.png",
        "ds1.model",
    ):
        assert (out / name).stat().st_size > 0, name
    metrics = json.loads((out / "metrics.json").read_text())
    fits = metrics["geometry_fits"]  # the variants on one DS1 share each distinct geometry fit
    assert fits["run"] < fits["requested"] / 2, fits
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


@pytest.mark.slow
def test_quick_centring_report(tmp_path: pathlib.Path, experiment_data: pathlib.Path) -> None:
    out = tmp_path / "centring"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "experiments" / "centring.py"),
            "--quick",
            "--no-progress",
            "--out",
            str(out),
            "--data",
            str(experiment_data),
            "--conditions",
            "main,near",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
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


@pytest.mark.slow
def test_quick_redetection_report(tmp_path: pathlib.Path, experiment_data: pathlib.Path) -> None:
    """Both re-detection rules on the same requests: the window's decides nothing the whole image's refuses, a covered
    target is lost under both, and the window costs a fraction of the whole pair's SIFT."""
    out = tmp_path / "redetection"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "experiments" / "redetection.py"),
            "--quick",
            "--requests",
            "5",
            "--no-progress",
            "--out",
            str(out),
            "--data",
            str(experiment_data),
            "--worlds",
            "exposure+jpeg,occluded",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    worlds = json.loads((out / "metrics.json").read_text())["worlds"]
    assert set(worlds) == {"exposure+jpeg", "occluded"}
    for name, world in worlds.items():
        assert world["paired_first_saccade"]["window_only"] == 0, name
        for rule in ("image", "window"):
            assert world[rule]["requests"] == 5 and world[rule]["false_accepts"] == 0 and world[rule]["false_centred"] == 0
    assert worlds["occluded"]["window"]["lost_pct"] == worlds["occluded"]["image"]["lost_pct"] == 100.0
    clear = worlds["exposure+jpeg"]
    assert clear["window"]["lost_pct"] <= clear["image"]["lost_pct"] and clear["window"]["windowed_pct"] > 50.0
    assert clear["window"]["detect_cpu_ms_median"] < 0.5 * clear["image"]["detect_cpu_ms_median"]
    assert "Both rules on the same requests" in (out / "report.md").read_text()
