"""scene.json: version, required fields, consistency with the shapes, and the real-photo path."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from brace_tools.paths import DATA
from brace_tools.scenes.assembly import assembly_pair
from brace_tools.scenes.camera import apply_homography, homography_from_points
from brace_tools.scenes.labelling import label_scene
from brace_tools.scenes.scene_io import (
    SCENE_VERSION,
    SceneFormatError,
    image_path,
    load_scene,
    parse_scene,
    scene_folders,
)
from brace_tools.scenes.shapes import shape, transform

SCENES = DATA / "scenes"


def _docs():
    return [json.loads((f / "scene.json").read_text()) for f in scene_folders(SCENES)]


def test_every_bundled_scene_json_has_version_and_required_fields():
    docs = _docs()
    assert len(docs) >= 37
    for d in docs:
        assert d["version"] == SCENE_VERSION == 1
        for key in ("id", "source", "camera", "objects", "obstacle", "assemblies"):
            assert key in d, key
        assert len(d["camera"]["correspondences"]) == 4
        ids = [o["id"] for o in d["objects"]]
        assert len(set(ids)) == len(ids)
        assert d["obstacle"]["id"] in ids
        assert d["assemblies"], d["id"]
        for o in d["objects"]:
            assert set(o["pose"]) == {"x", "y", "theta"}
            assert len(o["outline_mm"]) >= 4


def test_outline_is_the_shape_at_its_pose():
    for d in _docs():
        for o in d["objects"]:
            p = o["pose"]
            expected = transform(shape(o["name"]).outline, (p["x"], p["y"], p["theta"]))
            assert np.allclose(np.array(o["outline_mm"]), expected, atol=2e-3), (d["id"], o["name"])


def test_camera_homography_maps_the_corner_correspondences():
    for d in _docs():
        h = np.array(d["camera"]["homography_table_to_image"])
        table = np.array([c["table_mm"] for c in d["camera"]["correspondences"]])
        image = np.array([c["image_px"] for c in d["camera"]["correspondences"]])
        assert np.allclose(apply_homography(h, table), image, atol=1e-3)
        fitted = homography_from_points(table, image)
        assert np.allclose(fitted, h / h[2, 2], rtol=1e-4, atol=1e-8)


def test_assembly_point_pairs_coincide_after_the_relative_transform():
    for d in _docs():
        for a in d["assemblies"]:
            pair = assembly_pair(a["inserted"]["name"], a["receiving"]["name"])
            moved = transform(pair.points_receiving, pair.relative)
            assert np.allclose(moved, pair.points_inserted, atol=1e-9)
            by_id = {o["id"]: o for o in d["objects"]}
            ins = by_id[a["inserted"]["id"]]["pose"]
            for pp in a["point_pairs"]:
                t = transform(np.array([pp["inserted_object_mm"]]), (ins["x"], ins["y"], ins["theta"]))
                assert np.allclose(t[0], pp["inserted_table_mm"], atol=1e-3)


def test_reader_rejects_other_versions_and_bad_ids():
    d = json.loads((SCENES / "s000" / "scene.json").read_text())
    with pytest.raises(SceneFormatError):
        parse_scene({**d, "version": 2})
    with pytest.raises(SceneFormatError):
        parse_scene({k: v for k, v in d.items() if k != "camera"})
    dup = json.loads(json.dumps(d))
    dup["objects"][1]["id"] = dup["objects"][0]["id"]
    with pytest.raises(SceneFormatError):
        parse_scene(dup)


def test_real_photo_layout_without_synthetic_fields_loads_and_labels(tmp_path):
    """A hand-labelled photo: no poses, no outlines, no homography, no synthetic block."""
    src = SCENES / "s001"
    dst = tmp_path / "real01"
    dst.mkdir()
    shutil.copy(image_path(src), dst / image_path(src).name)
    for name in ("fov.png", "mask.png", "labels.png"):
        shutil.copy(src / name, dst / name)
    d = json.loads((src / "scene.json").read_text())
    real = {
        "version": 1,
        "id": "real01",
        "source": "real",
        "camera": {"correspondences": d["camera"]["correspondences"]},
        "objects": [{"id": o["id"], "name": o["name"], "role": o["role"]} for o in d["objects"]],
        "obstacle": {"id": d["obstacle"]["id"]},
        "assemblies": [
            {"inserted": {"id": a["inserted"]["id"]}, "receiving": {"id": a["receiving"]["id"]}}
            for a in d["assemblies"]
        ],
    }
    (dst / "scene.json").write_text(json.dumps(real))
    scene = load_scene(dst)
    assert scene.source == "real" and all(o.pose is None and o.outline_mm is None for o in scene.objects)
    records = label_scene(dst, np.random.default_rng(0), per_object=6)
    assert len(records) == 6 * 2 * len(d["assemblies"])
    assert sum(r.label == 1 for r in records) == len(records) // 2
