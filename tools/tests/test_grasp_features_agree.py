"""The dataset generator's grasp features (Python) and the host's (C++, `brace grasp features`) are one
definition: on the same image contour and contacts they give the same 15 numbers."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from brace_tools.paths import DATA, HOST_BUILD
from brace_tools.scenes.features import (
    FINGER_WIDTH_MM,
    MAX_OPENING_MM,
    N_EXTENDED,
    extended_features,
    extract_contours,
    features,
    torque_scale,
)
from brace_tools.scenes.scene_io import load_scene, read_png, read_scene_image

BRACE = Path(os.environ.get("BRACE_BIN", HOST_BUILD / "brace"))


def _scene_contours(name: str):
    folder = DATA / "scenes" / name
    scene = load_scene(folder)
    cs = extract_contours(
        read_scene_image(folder),
        read_png(folder / "fov.png", colour=False),
        read_png(folder / "labels.png", colour=False),
        scene.camera,
    )
    asm = scene.assemblies[0]
    return cs[int(asm["inserted"]["id"])], cs[int(asm["receiving"]["id"])]


def _python_rows(a, b, triples: np.ndarray) -> np.ndarray:
    rho = torque_scale(a.points_mm, a.centroid_mm)
    rows = []
    for i, j, k in triples:
        p = np.stack([a.points_mm[i], a.points_mm[j], b.points_mm[k]])
        n = np.stack([a.normals_mm[i], a.normals_mm[j], b.normals_mm[k]])
        rows.append(
            np.concatenate(
                [
                    features(p, n, a.centroid_mm),
                    extended_features(
                        p, n, a.smooth_normals_mm[[i, j]], a.spread[[i, j]], a.centroid_mm, rho
                    ),
                ]
            )
        )
    return np.array(rows)


def _host_rows(a, b, triples: np.ndarray, tmp_path: Path) -> np.ndarray:
    def contour(c) -> dict:
        return {
            "points_mm": c.points_mm.tolist(),
            "normals": c.normals_mm.tolist(),
            "centroid_mm": c.centroid_mm.tolist(),
        }

    doc = {
        "a": contour(a),
        "b": contour(b),
        "triples": triples.tolist(),
        "finger_width_mm": FINGER_WIDTH_MM,
        "max_opening_mm": MAX_OPENING_MM,
    }
    path = tmp_path / "contours.json"
    path.write_text(json.dumps(doc))
    out = subprocess.run(
        [str(BRACE), "grasp", "features", str(path)], capture_output=True, text=True, check=True
    )
    return np.array(json.loads(out.stdout)["rows"])


@pytest.mark.skipif(not BRACE.exists(), reason=f"{BRACE} is not built (make host)")
def test_host_and_generator_compute_the_same_extended_features_on_an_image_contour(tmp_path):
    a, b = _scene_contours("demo")
    rng = np.random.default_rng(7)
    n = 400
    triples = np.column_stack(
        [
            rng.integers(0, len(a.points_mm), n),
            rng.integers(0, len(a.points_mm), n),
            rng.integers(0, len(b.points_mm), n),
        ]
    )
    # Near-antipodal finger pairs too, so force-closure grasps (f15 > 0) are among them.
    for q in range(0, n, 2):
        i = triples[q, 0]
        d = a.points_mm - a.points_mm[i]
        ok = (np.linalg.norm(d, axis=1) > 5) & (a.normals_mm @ a.normals_mm[i] < -0.9)
        if ok.any():
            triples[q, 1] = int(np.flatnonzero(ok)[rng.integers(0, ok.sum())])
    triples = triples[triples[:, 0] != triples[:, 1]]
    py = _python_rows(a, b, triples)
    host = _host_rows(a, b, triples, tmp_path)
    assert host.shape == py.shape == (len(triples), N_EXTENDED)
    assert (py[:, 14] > 0.05).sum() >= 20, "the check needs force-closure grasps"
    assert (py[:, 14] == 0).sum() >= 20, "and grasps without force closure"
    np.testing.assert_allclose(host, py, rtol=0, atol=1e-7)
