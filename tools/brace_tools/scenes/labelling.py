"""Grasp labels for a scene folder: oracle labels on the true shapes, features from the image contours.

For each assembly pair in scene.json, both roles are labelled: fingers on the inserted object with the
third contact on the receiving one, and the reverse. Per role `per_object` grasps are kept, half good
and half bad, clear cases only (OracleParams.keeps: good with epsilon >= keep_good_min, bad with
epsilon <= keep_bad_max), by rejection sampling: p1 uniform along A's true outline, p2 either uniform or near the
point opposite p1 (half the draws each, so good grasps are found on every shape), p3 uniform along B's
true outline; fingers closer than MIN_FINGER_GAP_MM are redrawn.

The true outline is scene.json's `outline_mm` when present (synthetic scenes, or a labelling tool
that records polygons); otherwise the object's region of labels.png, mapped to the table with the
scene's camera (real photos with hand-painted labels).
"""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np

from .dataset import GraspRecord
from .features import extended_features, extract_contours, features, torque_scale
from .oracle import OracleParams, Outline, label_contacts
from .scene_io import Scene, SceneFormatError, load_scene, read_png, read_scene_image

log = logging.getLogger(__name__)
MIN_FINGER_GAP_MM = 5.0
MAX_DRAWS = 20000


class LabellingError(RuntimeError):
    """A scene cannot give the requested balanced labels."""


def true_outline(scene: Scene, oid: int, labels: np.ndarray) -> np.ndarray:
    obj = scene.object(oid)
    if obj.outline_mm is not None:
        return obj.outline_mm
    region = (labels == oid).astype(np.uint8)
    contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise SceneFormatError(f"scene {scene.id}: object {oid} has no pixels in labels.png")
    c = max(contours, key=cv2.contourArea)[:, 0, :].astype(float)
    return scene.camera.to_table(c)


def _role(
    scene: Scene,
    fa: int,
    fb: int,
    outlines: dict[int, Outline],
    contours: dict,
    rng: np.random.Generator,
    per_object: int,
    params: OracleParams,
) -> list[GraspRecord]:
    a, b = outlines[fa], outlines[fb]
    ca, cb = contours[fa], contours[fb]
    rho_a = torque_scale(ca.points_mm, ca.centroid_mm)  # f15's torque scale
    half = per_object // 2
    need = {1: half, -1: per_object - half}
    kept: dict[int, list[GraspRecord]] = {1: [], -1: []}
    for _ in range(MAX_DRAWS):
        if all(len(kept[k]) >= need[k] for k in need):
            break
        c1 = a.sample(rng)
        c2 = a.opposite(c1, rng) if rng.uniform() < 0.5 else a.sample(rng)
        c3 = b.sample(rng)
        if np.linalg.norm(c1.point - c2.point) < MIN_FINGER_GAP_MM:
            continue
        lab, eps = label_contacts(a, c1, c2, c3, params)
        if len(kept[lab]) >= need[lab] or not params.keeps(lab, eps):
            continue
        i, j, k = ca.nearest_index(c1.point), ca.nearest_index(c2.point), cb.nearest_index(c3.point)
        p = np.stack([ca.points_mm[i], ca.points_mm[j], cb.points_mm[k]])
        if np.linalg.norm(p[0] - p[1]) < 1e-6:
            continue
        n = np.stack([ca.normals_mm[i], ca.normals_mm[j], cb.normals_mm[k]])
        f = features(p, n, ca.centroid_mm)
        ext = extended_features(p, n, ca.smooth_normals_mm[[i, j]], ca.spread[[i, j]], ca.centroid_mm, rho_a)
        kept[lab].append(
            GraspRecord(
                scene=scene.id,
                fingers=scene.object(fa).name,
                fingers_id=fa,
                third=scene.object(fb).name,
                third_id=fb,
                contacts_mm=np.stack([c1.point, c2.point, c3.point]),
                epsilon=eps,
                label=lab,
                features=f,
                extended=ext,
            )
        )
    if any(len(kept[k]) < need[k] for k in need):
        raise LabellingError(
            f"scene {scene.id}: only {len(kept[1])} good / {len(kept[-1])} bad grasps "
            f"for {scene.object(fa).name} after {MAX_DRAWS} draws"
        )
    return kept[1] + kept[-1]


def label_scene(
    folder: Path, rng: np.random.Generator, per_object: int = 10, params: OracleParams = OracleParams()
) -> list[GraspRecord]:
    """Balanced grasp records for every object of every assembly pair of the scene in `folder`."""
    scene = load_scene(folder)
    image = read_scene_image(Path(folder))
    fov = read_png(Path(folder) / "fov.png", colour=False)
    labels = read_png(Path(folder) / "labels.png", colour=False)
    contours = extract_contours(image, fov, labels, scene.camera)
    records: list[GraspRecord] = []
    for asm in scene.assemblies:
        ins, rec = int(asm["inserted"]["id"]), int(asm["receiving"]["id"])
        outlines = {i: Outline(true_outline(scene, i, labels)) for i in (ins, rec)}
        for fa, fb in ((ins, rec), (rec, ins)):
            missing = [i for i in (fa, fb) if i not in contours]
            if missing:
                log.warning("scene %s: no image contour for object(s) %s; skipped", scene.id, missing)
                continue
            records += _role(scene, fa, fb, outlines, contours, rng, per_object, params)
    return records
