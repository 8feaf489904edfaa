"""The objects of a scene: real-size 2D silhouettes in millimetres, each with a colour and a texture.

Every shape lives in its own object frame: x along the object's long axis, the origin at the area
centroid of its outline, the outline a counter-clockwise polygon (mm). Long objects are described by a
half-width profile along x (tail at small x, tip at large x) that is mirrored about the axis; the
slotted block and the obstacles are explicit polygons. Colours are sRGB 0..255.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

OBSTACLE_NAMES = ("obstacle_block", "obstacle_rail")


@dataclass(frozen=True)
class Band:
    """A coloured stretch of an object between two x values of its profile frame (before centring)."""

    x_min: float
    x_max: float
    rgb: tuple[int, int, int]


@dataclass(frozen=True)
class Shape:
    """A silhouette: outline (N x 2, mm, CCW, centroid at the origin), colour, texture and height."""

    name: str
    outline: np.ndarray
    rgb: tuple[int, int, int]
    texture: str  # "cylinder", "ridges", "wood", "matte", "metal"
    height_mm: float  # above the table, sets the shadow offset
    offset: np.ndarray  # profile-frame position of the centroid (to place bands, pairs)
    bands: tuple[Band, ...] = field(default_factory=tuple)

    def to_profile(self, pts: np.ndarray) -> np.ndarray:
        """Object-frame points (centroid origin) -> profile-frame points (where bands are defined)."""
        return np.asarray(pts, dtype=float) + self.offset

    def from_profile(self, pts: np.ndarray) -> np.ndarray:
        """Profile-frame points -> object-frame points (centroid origin)."""
        return np.asarray(pts, dtype=float) - self.offset


def polygon_area_centroid(poly: np.ndarray) -> tuple[float, np.ndarray]:
    """Signed area (mm^2, positive for CCW) and area centroid of a simple polygon."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * float(cross.sum())
    cx = float(((x + xn) * cross).sum()) / (6.0 * area)
    cy = float(((y + yn) * cross).sum()) / (6.0 * area)
    return area, np.array([cx, cy])


def _arc(cx: float, cy: float, r: float, a0: float, a1: float, n: int) -> list[tuple[float, float]]:
    return [(cx + r * np.cos(a), cy + r * np.sin(a)) for a in np.linspace(a0, a1, n)]


def _profile_polygon(profile: list[tuple[float, float]], round_tail: bool, round_tip: bool) -> np.ndarray:
    """Mirror a half-width profile [(x, w), ...] (x increasing) into a CCW polygon.

    A rounded end replaces the flat end with a half circle of the end's half-width.
    """
    xs = [p[0] for p in profile]
    if any(b <= a for a, b in zip(xs, xs[1:])):
        raise ValueError("profile x must increase")
    lower = [(x, -w) for x, w in profile]
    upper = [(x, w) for x, w in reversed(profile)]
    pts: list[tuple[float, float]] = []
    pts += lower
    if round_tip:
        x, w = profile[-1]
        pts += _arc(x, 0.0, w, -np.pi / 2, np.pi / 2, 13)[1:-1]
    pts += upper
    if round_tail:
        x, w = profile[0]
        pts += _arc(x, 0.0, w, np.pi / 2, 3 * np.pi / 2, 13)[1:-1]
    return np.array(pts, dtype=float)


def _smooth_profile(points: list[tuple[float, float]], step: float = 2.0) -> list[tuple[float, float]]:
    """Linear interpolation of a coarse profile at `step` mm, so outlines have dense vertices."""
    xs = np.array([p[0] for p in points])
    ws = np.array([p[1] for p in points])
    grid = np.unique(np.concatenate([np.arange(xs[0], xs[-1], step), xs]))
    return [(float(x), float(np.interp(x, xs, ws))) for x in grid]


def _make(
    name: str,
    poly: np.ndarray,
    rgb: tuple[int, int, int],
    texture: str,
    height: float,
    bands: tuple[Band, ...] = (),
) -> Shape:
    area, c = polygon_area_centroid(poly)
    if area < 0:
        poly = poly[::-1].copy()
    return Shape(
        name=name, outline=poly - c, rgb=rgb, texture=texture, height_mm=height, offset=c, bands=bands
    )


def _pen() -> Shape:
    prof = _smooth_profile([(0, 4.5), (118, 4.5), (132, 1.8), (137, 1.0), (140, 0.5)])
    return _make(
        "pen",
        _profile_polygon(prof, True, False),
        (35, 70, 175),
        "cylinder",
        9.0,
        (Band(-5, 12, (230, 230, 235)), Band(110, 141, (200, 200, 205))),
    )


def _pen_cap() -> Shape:
    prof = _smooth_profile([(0, 6.0), (50, 6.0)])
    return _make(
        "pen_cap",
        _profile_polygon(prof, False, True),
        (25, 55, 150),
        "cylinder",
        12.0,
        (Band(38, 57, (190, 190, 200)),),
    )


def _screwdriver() -> Shape:
    prof = _smooth_profile(
        [(0, 11.0), (10, 14.0), (80, 13.0), (92, 9.0), (100, 6.0), (102, 3.0), (194, 3.0), (200, 2.2)]
    )
    return _make(
        "screwdriver",
        _profile_polygon(prof, True, False),
        (190, 35, 30),
        "ridges",
        28.0,
        (Band(99, 201, (165, 165, 170)),),
    )


def _screwdriver_sleeve() -> Shape:
    prof = _smooth_profile([(0, 6.5), (100, 6.5)])
    return _make("screwdriver_sleeve", _profile_polygon(prof, False, True), (235, 175, 40), "matte", 13.0)


def _marker() -> Shape:
    prof = _smooth_profile([(0, 9.0), (100, 9.0), (110, 6.0), (117, 4.5), (118, 2.5), (125, 2.0)])
    return _make(
        "marker",
        _profile_polygon(prof, True, False),
        (40, 40, 45),
        "cylinder",
        18.0,
        (Band(20, 75, (235, 235, 230)),),
    )


def _marker_cap() -> Shape:
    prof = _smooth_profile([(0, 10.5), (44, 10.5)])
    return _make(
        "marker_cap",
        _profile_polygon(prof, False, True),
        (45, 45, 50),
        "cylinder",
        21.0,
        (Band(40, 56, (200, 40, 40)),),
    )


def _peg() -> Shape:
    c = 1.5
    poly = np.array(
        [(0, -7 + c), (c, -7), (60 - c, -7), (60, -7 + c), (60, 7 - c), (60 - c, 7), (c, 7), (0, 7 - c)],
        dtype=float,
    )
    return _make("peg", poly, (205, 165, 110), "wood", 14.0)


def _slotted_block() -> Shape:
    # 80 x 50 mm block, a 15 mm wide slot 30 mm deep cut into its +x face.
    poly = np.array(
        [(-40, -25), (40, -25), (40, -7.5), (10, -7.5), (10, 7.5), (40, 7.5), (40, 25), (-40, 25)],
        dtype=float,
    )
    return _make("slotted_block", poly, (165, 115, 70), "wood", 20.0)


def _obstacle_block() -> Shape:
    poly = np.array([(-60, -20), (60, -20), (60, 20), (-60, 20)], dtype=float)
    return _make("obstacle_block", poly, (125, 125, 135), "metal", 40.0)


def _obstacle_rail() -> Shape:
    poly = np.array([(-150, -10), (150, -10), (150, 10), (-150, 10)], dtype=float)
    return _make("obstacle_rail", poly, (95, 95, 105), "metal", 25.0)


_FACTORIES = {
    "pen": _pen,
    "pen_cap": _pen_cap,
    "screwdriver": _screwdriver,
    "screwdriver_sleeve": _screwdriver_sleeve,
    "marker": _marker,
    "marker_cap": _marker_cap,
    "peg": _peg,
    "slotted_block": _slotted_block,
    "obstacle_block": _obstacle_block,
    "obstacle_rail": _obstacle_rail,
}

OBJECT_NAMES = tuple(n for n in _FACTORIES if n not in OBSTACLE_NAMES)


def shape(name: str) -> Shape:
    """The shape called `name` (one of OBJECT_NAMES or OBSTACLE_NAMES)."""
    try:
        return _FACTORIES[name]()
    except KeyError:
        raise KeyError(f"unknown object {name!r}; known: {', '.join(_FACTORIES)}") from None


def transform(pts: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    """Object-frame points -> table mm for pose (x mm, y mm, theta rad)."""
    x, y, th = pose
    c, s = np.cos(th), np.sin(th)
    p = np.asarray(pts, dtype=float)
    return np.stack([c * p[:, 0] - s * p[:, 1] + x, s * p[:, 0] + c * p[:, 1] + y], axis=1)


def inverse_transform(pts: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    """Table mm -> object-frame points for pose (x mm, y mm, theta rad)."""
    x, y, th = pose
    c, s = np.cos(th), np.sin(th)
    p = np.asarray(pts, dtype=float) - np.array([x, y])
    return np.stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1]], axis=1)


def resample(poly: np.ndarray, step: float) -> np.ndarray:
    """Points every `step` mm (at most) along a closed polygon, vertices included."""
    out = []
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        k = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        t = np.arange(k)[:, None] / k
        out.append(a + t * (b - a))
    return np.concatenate(out)


def outward_normals(poly: np.ndarray) -> np.ndarray:
    """Unit outward normal of each edge i -> i+1 of a CCW polygon."""
    d = np.roll(poly, -1, axis=0) - poly
    n = np.stack([d[:, 1], -d[:, 0]], axis=1)
    return n / np.linalg.norm(n, axis=1, keepdims=True)
