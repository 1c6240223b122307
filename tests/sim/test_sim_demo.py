"""The demo runs end to end, writes its images and reports what it did."""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import pytest

from saccade_bringup import offline_demo as demo


def test_demo_writes_pairs_and_reports(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert demo.main(["--scene", "lab", "--out", str(tmp_path), "--seed", "3"]) == 0
    out = capsys.readouterr().out
    for index in range(len(demo.DEMO_STATES)):
        for side in ("left", "right"):
            image = cv2.imread(str(tmp_path / f"pair{index}_{side}.png"), cv2.IMREAD_UNCHANGED)
            assert image is not None and image.shape == (480, 640)
    assert (tmp_path / "saccade_matches.png").is_file()
    matches = int(re.search(r"(\d+) mutual matches", out).group(1))  # type: ignore[union-attr]
    assert matches >= 50
    assert re.search(r"render_pair_ms median=\d+\.\d", out)
    assert len(re.findall(r"SIFT features L \d+ R \d+", out)) == len(demo.DEMO_STATES)


def test_demo_rejects_unknown_scene(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown scene 'nowhere'"):
        demo.main(["--scene", "nowhere", "--out", str(tmp_path)])
