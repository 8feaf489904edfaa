"""brace-label non-interactive: clicks from arguments write the dataset, undo removes, runs resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from brace_tools import label
from brace_tools.scenes.dataset import parse_line

DEMO = Path(__file__).resolve().parents[2] / "data" / "scenes" / "demo"


def _px(h: np.ndarray, p: list[float]) -> str:
    v = h @ np.array([p[0], p[1], 1.0])
    return f"{v[0] / v[2]:.2f},{v[1] / v[2]:.2f}"


def _grasp(key: str, k: int) -> str:
    """Fingers across the pen (lower side point k and its mirror on the upper side), third on the cap."""
    d = json.loads((DEMO / "scene.json").read_text())
    h = np.array(d["camera"]["homography_table_to_image"])
    pen = next(o for o in d["objects"] if o["name"] == "pen")["outline_mm"]
    cap = next(o for o in d["objects"] if o["name"] == "pen_cap")["outline_mm"]
    n = (len(pen) - 11) // 2
    return f"{_px(h, pen[k])} {_px(h, pen[2 * n - 1 - k])} {_px(h, cap[3])} {key}"


@pytest.mark.skipif(not (DEMO / "scene.json").exists(), reason="bundled demo scene missing")
def test_clicks_write_the_dataset_undo_and_resume(tmp_path: Path) -> None:
    out = tmp_path / "labels.svm"
    assert (
        label.main([str(DEMO), "-o", str(out), "--clicks", f"{_grasp('g', 20)}; {_grasp('b', 30)}; u"]) == 0
    )
    lines = out.read_text().splitlines()
    assert len(lines) == 1  # the second grasp was undone
    lab, feats = parse_line(lines[0])
    assert lab == 1 and sorted(feats) == list(range(1, 10))
    assert feats[1] < -0.9  # n1.n2: fingers on opposite sides of the pen
    # A new run resumes and appends.
    assert label.main([str(DEMO), "-o", str(out), "--clicks", _grasp("b", 25)]) == 0
    lines = out.read_text().splitlines()
    assert [parse_line(x)[0] for x in lines] == [1, -1]
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["version"] == 1 and len(meta["records"]) == 2


@pytest.mark.skipif(not (DEMO / "scene.json").exists(), reason="bundled demo scene missing")
def test_a_click_far_from_any_outline_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "labels.svm"
    assert label.main([str(DEMO), "-o", str(out), "--clicks", "5,5 6,6 7,7 g"]) == 1
    assert not out.exists()


def test_click_syntax_errors_are_reported() -> None:
    with pytest.raises(label.LabelError):
        label.parse_clicks("1,2 3,4 g")
