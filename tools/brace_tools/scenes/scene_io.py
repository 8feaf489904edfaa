"""Reading and writing the scene folder layout (synthetic or real photos with hand labels).

data/scenes/<id>/ holds the camera frame, fov.png (255 = inside the field of view), mask.png (255 =
object, obstacle included), labels.png (object ids, 0 = background) and scene.json. The frame is
image.png (lossless) or image.jpg: a camera that delivers JPEG (an MJPEG webcam, like the simulated
one) is stored as the bytes it sent, never re-encoded (a PNG of the decoded JPEG holds the same pixels
in ~3x the bytes). A folder holds one of them (image.png is used if both are there). Every file is
written atomically (temp file in the same folder, then rename). See data/README.md for the schema;
the fields a real scene may leave out are marked optional there and are optional here.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from .camera import Camera

SCENE_VERSION = 1
IMAGE_NAMES = ("image.png", "image.jpg")
SCENE_FILES = ("fov.png", "mask.png", "labels.png", "scene.json")  # besides one of IMAGE_NAMES
PNG_LEVEL = 9
# zlib Z_FILTERED: 5 % smaller than the default strategy on the noisy camera frames, the same on masks
PNG_STRATEGY = cv2.IMWRITE_PNG_STRATEGY_FILTERED
FILE_MODE = 0o644


class SceneFormatError(ValueError):
    """A scene folder or scene.json does not follow the documented layout."""


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write data to path through a temp file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text_atomic(path: Path, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def dumps(obj: Any, indent: int = 0) -> str:
    """JSON with one key per line and lists of numbers kept on one line (readable and compact)."""
    pad, inner = " " * indent, " " * (indent + 1)
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = [f"{inner}{json.dumps(str(k))}: {dumps(v, indent + 1)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(obj, (list, tuple)):
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in obj):
            return "[" + ", ".join(json.dumps(v) for v in obj) + "]"
        if all(isinstance(v, (list, tuple)) and all(isinstance(x, (int, float)) for x in v) for v in obj):
            return "[" + ", ".join(dumps(v) for v in obj) + "]"
        return "[\n" + ",\n".join(inner + dumps(v, indent + 1) for v in obj) + "\n" + pad + "]"
    return json.dumps(obj)


def write_json_atomic(path: Path, obj: Any) -> None:
    write_text_atomic(path, dumps(obj) + "\n")


def write_png_atomic(path: Path, img: np.ndarray) -> None:
    """RGB (H x W x 3) or grey (H x W) uint8 -> PNG, atomically."""
    if img.dtype != np.uint8:
        raise ValueError("PNG images are 8-bit")
    arr = cv2.cvtColor(img, cv2.COLOR_RGB2BGR) if img.ndim == 3 else img
    ok, buf = cv2.imencode(
        ".png", arr, [cv2.IMWRITE_PNG_COMPRESSION, PNG_LEVEL, cv2.IMWRITE_PNG_STRATEGY, PNG_STRATEGY]
    )
    if not ok:
        raise RuntimeError(f"PNG encoding failed for {path}")
    write_bytes_atomic(path, buf.tobytes())


def read_png(path: Path, colour: bool) -> np.ndarray:
    """PNG (or JPEG) -> RGB (colour) or grey uint8 array; SceneFormatError when missing or unreadable."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR if colour else cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise SceneFormatError(f"cannot read image {path}")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB) if colour else img


@dataclass
class SceneObject:
    id: int
    name: str
    role: str  # "object" or "obstacle"
    pose: tuple[float, float, float] | None = None  # optional: x mm, y mm, theta rad
    outline_mm: np.ndarray | None = None  # optional: true outline, table mm, CCW


@dataclass
class Scene:
    """What scene.json says, plus the folder it came from."""

    id: str
    camera: Camera
    objects: list[SceneObject]
    obstacle_id: int | None
    assemblies: list[dict] = field(default_factory=list)
    source: str = "synthetic"
    folder: Path | None = None
    raw: dict = field(default_factory=dict)

    def object(self, oid: int) -> SceneObject:
        for o in self.objects:
            if o.id == oid:
                return o
        raise KeyError(oid)

    def by_name(self, name: str) -> SceneObject:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)


def _require(d: dict, key: str, where: str) -> Any:
    if key not in d:
        raise SceneFormatError(f"{where}: missing field {key!r}")
    return d[key]


def parse_scene(d: dict, folder: Path | None = None) -> Scene:
    """Validate and read a scene.json document (version 1)."""
    where = str(folder / "scene.json") if folder else "scene.json"
    version = _require(d, "version", where)
    if version != SCENE_VERSION:
        raise SceneFormatError(f"{where}: version {version!r}, this reader knows {SCENE_VERSION}")
    objs = []
    ids = set()
    for o in _require(d, "objects", where):
        oid = int(_require(o, "id", where))
        if not 1 <= oid <= 255 or oid in ids:
            raise SceneFormatError(f"{where}: object id {oid} is not unique in 1..255")
        ids.add(oid)
        pose = None
        if "pose" in o:
            p = o["pose"]
            pose = (float(p["x"]), float(p["y"]), float(p["theta"]))
        outline = np.array(o["outline_mm"], dtype=float) if "outline_mm" in o else None
        if outline is not None and (outline.ndim != 2 or outline.shape[1] != 2 or len(outline) < 3):
            raise SceneFormatError(f"{where}: object {oid} outline_mm is not a polygon")
        objs.append(
            SceneObject(
                id=oid,
                name=str(_require(o, "name", where)),
                role=str(o.get("role", "object")),
                pose=pose,
                outline_mm=outline,
            )
        )
    obstacle = d.get("obstacle")
    obstacle_id = int(obstacle["id"]) if obstacle else None
    if obstacle_id is not None and obstacle_id not in ids:
        raise SceneFormatError(f"{where}: obstacle id {obstacle_id} is not an object")
    for a in d.get("assemblies", []):
        for k in ("inserted", "receiving"):
            if int(_require(_require(a, k, where), "id", where)) not in ids:
                raise SceneFormatError(f"{where}: assembly {k} id is not an object")
    return Scene(
        id=str(_require(d, "id", where)),
        camera=Camera.from_json(_require(d, "camera", where)),
        objects=objs,
        obstacle_id=obstacle_id,
        assemblies=list(d.get("assemblies", [])),
        source=str(d.get("source", "synthetic")),
        folder=folder,
        raw=d,
    )


def load_scene(folder: Path) -> Scene:
    folder = Path(folder)
    try:
        d = json.loads((folder / "scene.json").read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SceneFormatError(f"{folder}: no scene.json") from None
    except json.JSONDecodeError as e:
        raise SceneFormatError(f"{folder / 'scene.json'}: not JSON ({e})") from None
    return parse_scene(d, folder)


def scene_folders(root: Path) -> list[Path]:
    """Sub-folders of root that hold a scene.json, sorted by name."""
    return sorted(p for p in Path(root).iterdir() if (p / "scene.json").is_file())


def image_path(folder: Path) -> Path:
    """The camera frame of a scene folder: image.png, else image.jpg (the same rule as the host's
    brace::scene_image_path). SceneFormatError naming the folder when there is neither."""
    folder = Path(folder)
    for name in IMAGE_NAMES:
        if (folder / name).is_file():
            return folder / name
    raise SceneFormatError(
        f"{folder}: no camera frame (image.png or image.jpg); "
        "put the photo there (see data/README.md for the layout)"
    )


def read_scene_image(folder: Path) -> np.ndarray:
    """The scene folder's camera frame (image.png or image.jpg), RGB uint8."""
    return read_png(image_path(folder), colour=True)
