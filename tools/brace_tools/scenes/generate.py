"""Generating scene folders: composition, layout, rendering and scene.json, all from explicit seeds.

Every random draw comes from a numpy Generator made by `generator(set_seed, stream, index)`
(PCG64 over SeedSequence(set_seed, spawn_key=(stream, index))): the camera of a set is stream 0,
scene i is stream 1 index i, background frame i is stream 2, the grasp labels of scene i stream 3,
the demo scene stream 4. The same seed therefore gives byte-identical files.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .assembly import PAIRS, assembly_pair
from .camera import Camera, random_camera
from .layout import LayoutError, Placed, clearance, inside_sheet, layout, place
from .render import Rendered, random_params, render
from .scene_io import IMAGE_NAMES, SCENE_VERSION, write_bytes_atomic, write_json_atomic, write_png_atomic
from .shapes import OBSTACLE_NAMES, shape, transform

STREAM_CAMERA, STREAM_SCENE, STREAM_BACKGROUND, STREAM_LABELS, STREAM_DEMO = range(5)
GENERATOR_NAME = "brace-scenes 1"


def generator(set_seed: int, stream: int, index: int = 0) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(set_seed, spawn_key=(stream, index))))


def set_camera(set_seed: int) -> Camera:
    """The camera of a set of scenes, rounded through its JSON form so files and renders agree."""
    cam = random_camera(generator(set_seed, STREAM_CAMERA))
    return Camera.from_json(cam.to_json())


@dataclass
class SceneSpec:
    obstacle: str
    pairs: list[tuple[str, str]]
    extras: list[str]


def compose(rng: np.random.Generator, index: int) -> SceneSpec:
    """Which objects a scene holds: one pair (cycling through all four), maybe a second, maybe an extra."""
    obstacle = OBSTACLE_NAMES[int(rng.integers(len(OBSTACLE_NAMES)))]
    pairs = [PAIRS[index % len(PAIRS)]]
    others = [p for p in PAIRS if p not in pairs]
    if rng.uniform() < 0.5:
        pairs.append(others.pop(int(rng.integers(len(others)))))
    extras = []
    if rng.uniform() < 0.4:
        loose = [n for p in others for n in p]
        extras.append(loose[int(rng.integers(len(loose)))])
    return SceneSpec(obstacle=obstacle, pairs=pairs, extras=extras)


def _pose_json(pose: tuple[float, float, float]) -> dict:
    return {"x": round(pose[0], 4) + 0.0, "y": round(pose[1], 4) + 0.0, "theta": round(pose[2], 6) + 0.0}


def _round_pose(pose: tuple[float, float, float]) -> tuple[float, float, float]:
    return (round(pose[0], 4), round(pose[1], 4), round(pose[2], 6))


def scene_json(scene_id: str, cam: Camera, placed: list[tuple[int, Placed]], obstacle_id: int,
               pairs: list[tuple[str, str]], synthetic: dict, image_name: str = "image.png") -> dict:
    by_name = {p.shape.name: (oid, p) for oid, p in placed}
    objects = []
    for oid, p in placed:
        objects.append({
            "id": oid, "name": p.shape.name, "role": "obstacle" if oid == obstacle_id else "object",
            "pose": _pose_json(p.pose),
            "outline_mm": [[round(float(x), 4), round(float(y), 4)] for x, y in p.outline],
        })
    assemblies = []
    for ins, rec in pairs:
        a = assembly_pair(ins, rec)
        (ii, pi), (ir, pr) = by_name[ins], by_name[rec]
        ti, tr = transform(a.points_inserted, pi.pose), transform(a.points_receiving, pr.pose)
        assemblies.append({
            "inserted": {"id": ii, "name": ins}, "receiving": {"id": ir, "name": rec},
            "point_pairs": [{"inserted_object_mm": [round(float(v), 4) for v in a.points_inserted[k]],
                             "receiving_object_mm": [round(float(v), 4) for v in a.points_receiving[k]],
                             "inserted_table_mm": [round(float(v), 4) for v in ti[k]],
                             "receiving_table_mm": [round(float(v), 4) for v in tr[k]]}
                            for k in range(len(a.points_inserted))],
            "relative_pose": _pose_json(a.relative),
        })
    obs = next(p for oid, p in placed if oid == obstacle_id)
    return {
        "version": SCENE_VERSION, "id": scene_id, "source": "synthetic",
        "units": {"length": "mm", "angle": "rad", "pose": "object frame (centroid origin) in table frame"},
        "files": {"image": image_name, "fov": "fov.png", "mask": "mask.png", "labels": "labels.png"},
        "camera": cam.to_json(),
        "objects": objects,
        "obstacle": {"id": obstacle_id, "name": obs.shape.name,
                     "kind": obs.shape.name.removeprefix("obstacle_")},
        "assemblies": assemblies,
        "synthetic": synthetic,
    }


def frame_name(rendered: Rendered) -> str:
    """image.jpg when the camera delivered JPEG (its bytes are kept as sent), else image.png."""
    return "image.jpg" if rendered.jpeg is not None else "image.png"


def write_scene_folder(folder: Path, rendered: Rendered, doc: dict) -> None:
    folder = Path(folder)
    name = frame_name(rendered)
    if rendered.jpeg is not None:
        write_bytes_atomic(folder / name, rendered.jpeg)
    else:
        write_png_atomic(folder / name, rendered.image)
    for other in IMAGE_NAMES:            # a regenerated folder keeps one frame, the one scene.json names
        if other != name and (folder / other).exists():
            (folder / other).unlink()
    write_png_atomic(folder / "fov.png", rendered.fov)
    write_png_atomic(folder / "mask.png", rendered.mask)
    write_png_atomic(folder / "labels.png", rendered.labels)
    write_json_atomic(folder / "scene.json", doc)


def _placed_with_ids(items: list[Placed]) -> list[tuple[int, Placed]]:
    return [(k + 1, place(p.shape, _round_pose(p.pose))) for k, p in enumerate(items)]


def make_scene(set_seed: int, index: int, scene_id: str, cam: Camera,
               jpeg_quality: int | None) -> tuple[Rendered, dict]:
    """Render scene `index` of the set `set_seed`; returns the images and scene.json."""
    rng = generator(set_seed, STREAM_SCENE, index)
    spec = compose(rng, index)
    names = [n for p in spec.pairs for n in p] + spec.extras
    while True:
        try:
            items = layout(rng, shape(spec.obstacle), [shape(n) for n in names])
            break
        except LayoutError:
            if len(names) <= 2:
                raise
            spec = SceneSpec(spec.obstacle, spec.pairs[:1], [])
            names = list(spec.pairs[0])
    placed = _placed_with_ids(items)     # obstacle is id 1; poses rounded as scene.json stores them
    params = random_params(rng, jpeg_quality)
    rendered = render(cam, placed, params, rng)
    doc = scene_json(scene_id, cam, placed, 1, spec.pairs,
                     {"generator": GENERATOR_NAME, "set_seed": set_seed, "stream": STREAM_SCENE,
                      "index": index, "render": params.to_json()}, frame_name(rendered))
    return rendered, doc


def make_background(set_seed: int, index: int, cam: Camera, jpeg_quality: int | None) -> tuple[Rendered, dict]:
    rng = generator(set_seed, STREAM_BACKGROUND, index)
    params = random_params(rng, jpeg_quality)
    return render(cam, [], params, rng), {"index": index, "render": params.to_json()}


# Where the demo's arm stands (table mm): beside the sheet's near edge. The arm cannot turn its hand
# (4-DOF), so the layout is one it can assemble: the pen is pushed into the cap along a line through
# the waist, and the pen starts on another such line, so the arm picks it up across its axis and turns
# it onto the cap's line with the waist.
DEMO_ARM_BASE_MM = (260.0, -40.0)


def demo_layout() -> tuple[list[Placed], list[tuple[str, str]]]:
    """The cap on a line through the arm's base (radius = distance from the base), its opening
    outward, its closed end 4 mm short of the obstacle's face at 92 mm: pushing the pen inward along
    that line slides the cap onto the obstacle, which braces it, and the pen goes into the cap. The pen
    lies on another radial line 55 degrees clockwise, tip inward, its centre at 215 mm: it is grasped
    near the tip (inside the Pincher's reach), turned about the waist and pushed. A screwdriver and its
    sleeve lie elsewhere."""
    base = np.array(DEMO_ARM_BASE_MM)
    beta = np.pi / 2                                           # the cap's line: straight up the sheet
    u = np.array([np.cos(beta), np.sin(beta)])
    block, cap, pen = shape("obstacle_block"), shape("pen_cap"), shape("pen")
    face_r = 92.0
    block_centre = base + (face_r - float(block.outline[:, 1].max())) * u   # its 40 mm side radial
    cap_end = float(cap.outline[:, 0].max())                  # closed end, object frame +x (inward)
    cap_pos = base + (face_r + 4.0 + cap_end) * u
    pen_beta = beta - np.radians(55.0)
    w = np.array([np.cos(pen_beta), np.sin(pen_beta)])
    pen_pos = base + 215.0 * w
    items = [place(block, (float(block_centre[0]), float(block_centre[1]), beta - np.pi / 2)),
             place(pen, (float(pen_pos[0]), float(pen_pos[1]), pen_beta + np.pi)),
             place(cap, (float(cap_pos[0]), float(cap_pos[1]), beta + np.pi)),
             place(shape("screwdriver"), (130.0, 290.0, 0.05)),
             place(shape("screwdriver_sleeve"), (90.0, 150.0, 1.3))]
    return items, [("pen", "pen_cap"), ("screwdriver", "screwdriver_sleeve")]


def make_demo(set_seed: int, cam: Camera, jpeg_quality: int | None) -> tuple[Rendered, dict]:
    items, pairs = demo_layout()
    for k, a in enumerate(items):
        if not inside_sheet(a, 5.0):
            raise RuntimeError(f"demo object {a.shape.name} leaves the sheet")
        for b in items[k + 1:]:
            if clearance(a, b) <= 2.0:
                raise RuntimeError(f"demo objects {a.shape.name} and {b.shape.name} touch")
    placed = _placed_with_ids(items)
    rng = generator(set_seed, STREAM_DEMO)
    params = random_params(rng, jpeg_quality)
    rendered = render(cam, placed, params, rng)
    doc = scene_json("demo", cam, placed, 1, pairs,
                     {"generator": GENERATOR_NAME, "set_seed": set_seed, "stream": STREAM_DEMO, "index": 0,
                      "render": params.to_json(),
                      "demo": "push the pen (id 2) along its axis into the cap (id 3); the cap is braced "
                              "by the obstacle (id 1), 4 mm behind its closed end; the arm's base at "
                              f"{DEMO_ARM_BASE_MM} mm"}, frame_name(rendered))
    return rendered, doc
