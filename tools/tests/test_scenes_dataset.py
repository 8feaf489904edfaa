"""The bundled data: libsvm grasp files, balanced labels, the demo scene, regeneration bit for bit."""

from __future__ import annotations

import collections
import json

import numpy as np
import pytest

from brace_tools.paths import DATA
from brace_tools.scenes import cli
from brace_tools.scenes.dataset import LibsvmFormatError, format_line, parse_line, read_dataset
from brace_tools.scenes.generate import (
    DEMO_ARM_BASE_MM,
    make_demo,
    make_scene,
    set_camera,
    write_scene_folder,
)
from brace_tools.scenes.layout import clearance, place
from brace_tools.scenes.scene_io import image_path, load_scene, scene_folders
from brace_tools.scenes.shapes import shape

GRASPS = DATA / "grasps" / "bundled.svm"


def test_bundled_grasp_file_is_libsvm_with_nine_features():
    lines = GRASPS.read_text().splitlines()
    assert len(lines) >= 360
    for ln in lines:
        label, feats = parse_line(ln)
        assert label in (1, -1)
        assert sorted(feats) == list(range(1, 10))
        assert all(-1.0 - 1e-6 <= v <= 1.0 + 1e-6 for v in feats.values())
    y, x = read_dataset(GRASPS)
    assert x.shape == (len(lines), 9)


def test_bundled_labels_are_five_good_five_bad_per_object_and_scene():
    meta = json.loads(GRASPS.with_suffix(".json").read_text())
    labels, _ = read_dataset(GRASPS)
    records = meta["records"]
    assert [r["label"] for r in records] == labels.tolist()
    count = collections.Counter((r["scene"], r["fingers"], r["label"]) for r in records)
    assert set(count.values()) == {5}
    scenes = {r["scene"] for r in records}
    assert len(scenes) >= 36
    assert {r["fingers"] for r in records} >= {
        "pen",
        "pen_cap",
        "screwdriver",
        "screwdriver_sleeve",
        "marker",
        "marker_cap",
        "peg",
        "slotted_block",
    }
    eps_good = meta["oracle"]["eps_good"]
    assert all((r["epsilon"] >= eps_good) == (r["label"] == 1) for r in records)


def test_bundled_labels_keep_only_clear_cases_outside_the_margin():
    meta = json.loads(GRASPS.with_suffix(".json").read_text())
    o = meta["oracle"]
    assert o["keep_good_min"] >= 2 * o["eps_good"] and o["keep_bad_max"] == 0.0
    for r in meta["records"]:
        assert r["epsilon"] >= o["keep_good_min"] if r["label"] == 1 else r["epsilon"] <= o["keep_bad_max"]


def test_extended_file_has_the_base_features_and_six_more_on_the_same_lines():
    y, x = read_dataset(GRASPS)
    ye, xe = read_dataset(GRASPS.with_name("bundled_extended.svm"))
    assert xe.shape == (len(y), 15)
    assert (ye == y).all() and np.array_equal(xe[:, :9], x)
    assert (xe[:, 12] >= 0).all() and (xe[:, 12] <= 1).all() and (xe[:, 13] > 0).all()
    # f15, the contour's epsilon, is an L1 epsilon: at least 0, below the unit wrench norm.
    assert (xe[:, 14] >= 0).all() and (xe[:, 14] < 1).all()


def test_bundled_set_has_scenes_backgrounds_and_demo():
    scenes = scene_folders(DATA / "scenes")
    assert len([s for s in scenes if s.name.startswith("s")]) >= 36
    bg = DATA / "scenes" / "background"
    assert len(list(bg.glob("[0-9][0-9][0-9].png"))) >= 8
    assert (bg / "fov.png").is_file() and (bg / "background.json").is_file()
    assert (DATA / "scenes" / "contact_sheet.png").is_file()


def _bearing_error(p: np.ndarray, heading: float, base: np.ndarray) -> float:
    """Angle between the line through p with this heading and the line from the base to p."""
    r = p - base
    return float(abs(np.sin(np.arctan2(r[1], r[0]) - heading)))


def test_demo_is_assemblable_by_an_arm_that_cannot_turn_its_hand():
    scene = load_scene(DATA / "scenes" / "demo")
    base = np.array(DEMO_ARM_BASE_MM)
    pen, cap = scene.by_name("pen"), scene.by_name("pen_cap")
    obstacle = scene.object(scene.obstacle_id)
    # the push runs along a line through the waist: the cap's axis points at the base, opening outward
    assert _bearing_error(np.array(cap.pose[:2]), cap.pose[2], base) < 1e-6
    cap_r = float(np.linalg.norm(np.array(cap.pose[:2]) - base))
    opening = np.array(cap.pose[:2]) - 27.0 * np.array([np.cos(cap.pose[2]), np.sin(cap.pose[2])])
    assert np.linalg.norm(opening - base) > cap_r
    # the pen lies on another line through the base, tip inward, so the waist turns it onto the cap's
    assert _bearing_error(np.array(pen.pose[:2]), pen.pose[2], base) < 1e-6
    tip = np.array(pen.pose[:2]) + 70.0 * np.array([np.cos(pen.pose[2]), np.sin(pen.pose[2])])
    assert np.linalg.norm(tip - base) < np.linalg.norm(np.array(pen.pose[:2]) - base)
    # where the hand works is inside the Pincher's reach at grasp height (90..196 mm)
    pairs = scene.assemblies[0]["point_pairs"]
    for p in pairs:
        for key in ("inserted_table_mm", "receiving_table_mm"):
            assert 90.0 < np.linalg.norm(np.array(p[key]) - base) < 196.0
    # the obstacle face is square to the push, a few mm behind the cap's closed end
    assert abs(np.sin(obstacle.pose[2] - cap.pose[2])) > 1 - 1e-6
    gap = clearance(place(shape("pen_cap"), cap.pose), place(shape(obstacle.name), obstacle.pose))
    assert 2.0 < gap < 6.0
    # nothing else stands between: the pen is clear of everything else
    pen_placed = place(shape("pen"), pen.pose)
    for o in scene.objects:
        if o.id != pen.id:
            assert clearance(pen_placed, place(shape(o.name), o.pose)) > 2.0


def test_committed_scene_and_demo_regenerate_bit_for_bit(tmp_path):
    cam = set_camera(cli.BUNDLE_SEED)
    rendered, doc = make_scene(cli.BUNDLE_SEED, 7, "s007", cam, None)
    write_scene_folder(tmp_path / "s007", rendered, doc)
    rendered, doc = make_demo(cli.BUNDLE_SEED, cam, None)
    write_scene_folder(tmp_path / "demo", rendered, doc)
    for sid in ("s007", "demo"):
        for name in (
            image_path(DATA / "scenes" / sid).name,
            "fov.png",
            "mask.png",
            "labels.png",
            "scene.json",
        ):
            assert (tmp_path / sid / name).read_bytes() == (DATA / "scenes" / sid / name).read_bytes(), (
                sid,
                name,
            )


def test_libsvm_lines_round_trip_and_bad_lines_are_rejected():
    feats = np.array([0.5, -1, 0.25, 0, 1, -0.125, 0.3, 0.7, -0.9])
    label, parsed = parse_line(format_line(-1, feats))
    assert label == -1 and np.allclose([parsed[i] for i in range(1, 10)], feats)
    assert format_line(1, feats).startswith("+1 1:0.500000 2:-1.000000")
    for bad in ("", "x 1:0.1", "+1 1:0.1 1:0.2", "+1 2:0.1 1:0.3", "+1 1=0.2", "+1 a:0.1"):
        with pytest.raises(LibsvmFormatError):
            parse_line(bad)
