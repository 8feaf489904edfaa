"""Rendering a scene: a 1280x800 top-down colour image with the camera effects of a cheap webcam.

Order of the effects, as light goes through a real camera: sheet and table surface -> soft shadows ->
objects (colour, bands, texture, shading) -> lighting gradient and slight colour cast -> vignetting ->
optics blur -> sensor noise (read + shot) -> demosaicing / noise reduction (a small blur of the noisy
signal) -> 8-bit quantisation -> optional JPEG (the webcam's MJPEG encoder, 4:2:2 chroma).

Objects are drawn with their area coverage: the fraction of each pixel's square that the true outline
covers, from SUPERSAMPLE x SUPERSAMPLE samples at the sub-pixel centres. The same coverage defines the
ground truth: a pixel is labelled with an object when MORE THAN HALF of its area is that object (what
a careful human labeller or a matting ground truth means). A symmetric blur of a straight edge keeps
its 50 % level on the true edge, which is also where the coverage crosses 1/2, so the rendered image
and the ground truth agree on where an edge is. Shadows darken the sheet but are background.
The field of view is the part of the image that shows the sheet (minus a thin border), where vision
looks.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from .camera import SHEET_H_MM, SHEET_W_MM, Camera
from .conditions import BUNDLED, SOFT_SHADOW_BLUR_PX, Conditions, shadow_blur_range
from .layout import Placed
from .shapes import inverse_transform

SHEET_RGB = (55, 135, 65)
TABLE_RGB = (178, 168, 150)
FOV_BORDER_PX = 6
SUPERSAMPLE = 8  # coverage samples per pixel side (64 per pixel)
JPEG_QUALITY_RANGE = (60, 75)  # drawn per frame, inclusive
# UVC webcams' MJPEG is 4:2:2 (chroma halved horizontally only), not the 4:2:0 of still-image JPEG
JPEG_SAMPLING = "4:2:2"


@dataclass(frozen=True)
class RenderParams:
    """Per-frame camera and lighting effects (all drawn from the scene's Generator)."""

    sheet_rgb: tuple[float, float, float]
    light_dir: float  # rad, direction the light comes from (shadows fall opposite)
    shadow_scale: float  # shadow offset in mm per mm of object height
    shadow_strength: float  # 0..1 darkening under a full shadow
    shadow_blur_px: float
    gradient: float  # relative brightness change across the image diagonal
    gradient_dir: float  # rad
    vignetting: float  # relative darkening at the image corners
    cast: tuple[float, float, float]  # per-channel gains (R, G, B)
    blur_px: float  # Gaussian sigma of the optics
    isp_blur_px: float  # Gaussian sigma of demosaicing and noise reduction (after noise)
    read_noise: float  # DN (8-bit levels), standard deviation
    shot_gain: float  # DN per DN: variance grows as shot_gain * signal
    jpeg_quality: int  # 0 = lossless PNG only

    def to_json(self) -> dict:
        d = asdict(self)
        return {
            k: (
                round(v, 6)
                if isinstance(v, float)
                else [round(x, 6) for x in v]
                if isinstance(v, tuple)
                else v
            )
            for k, v in d.items()
        }


def random_params(
    rng: np.random.Generator,
    jpeg_quality: int | None,
    cond: Conditions = BUNDLED,
    extra: np.random.Generator | None = None,
) -> RenderParams:
    """Effects of one frame. jpeg_quality None draws from JPEG_QUALITY_RANGE, 0 disables the JPEG stage.
    The ranges come from `cond`; `rng` is drawn the same number of times whatever they are, and the
    draws only harder conditions need (hard or soft shadow of a mixed set) come from `extra`."""
    sheet = tuple(float(c + rng.uniform(-6, 6)) for c in SHEET_RGB)
    lo, hi = JPEG_QUALITY_RANGE
    q = int(rng.integers(lo, hi + 1)) if jpeg_quality is None else int(jpeg_quality)
    blur = SOFT_SHADOW_BLUR_PX if extra is None else shadow_blur_range(cond, extra)
    return RenderParams(
        sheet_rgb=sheet,  # type: ignore[arg-type]
        light_dir=float(rng.uniform(-np.pi, np.pi)),
        shadow_scale=float(rng.uniform(0.08, 0.25)),
        shadow_strength=float(rng.uniform(*cond.shadow_strength)),
        shadow_blur_px=float(rng.uniform(*blur)),
        gradient=float(rng.uniform(*cond.gradient)),
        gradient_dir=float(rng.uniform(-np.pi, np.pi)),
        vignetting=float(rng.uniform(*cond.vignetting)),
        cast=tuple(float(rng.uniform(1 - cond.cast, 1 + cond.cast)) for _ in range(3)),  # type: ignore[arg-type]
        blur_px=float(rng.uniform(0.5, 0.9)),
        isp_blur_px=float(rng.uniform(0.6, 0.9)),
        read_noise=float(rng.uniform(0.8, 1.6)),
        shot_gain=float(rng.uniform(0.005, 0.015)),
        jpeg_quality=q,
    )


@dataclass
class Rendered:
    image: np.ndarray  # H x W x 3 uint8, RGB
    labels: np.ndarray  # H x W uint8, object id, 0 = background
    mask: np.ndarray  # H x W uint8, 255 = object (obstacle included)
    fov: np.ndarray  # H x W uint8, 255 = inside the field of view
    jpeg: bytes | None = (
        None  # the camera's own JPEG of `image` (its exact bytes), None without the JPEG stage
    )


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], cells: int) -> np.ndarray:
    """Low-frequency noise in [-1, 1] of the given shape, from a coarse random grid."""
    h, w = shape
    gh = max(2, h * cells // max(h, w))
    gw = max(2, w * cells // max(h, w))
    g = rng.uniform(-1, 1, (gh, gw)).astype(np.float32)
    return cv2.resize(g, (w, h), interpolation=cv2.INTER_CUBIC)


def table_coordinates(cam: Camera) -> np.ndarray:
    """H x W x 2 float32: the table mm seen at every pixel centre."""
    v, u = np.mgrid[0 : cam.height, 0 : cam.width].astype(np.float64)
    pts = np.stack([u.ravel(), v.ravel()], axis=1)
    return cam.to_table(pts).reshape(cam.height, cam.width, 2).astype(np.float32)


def field_of_view(cam: Camera) -> np.ndarray:
    """255 where the image shows the sheet, FOV_BORDER_PX inside its edge."""
    fov = np.zeros((cam.height, cam.width), np.uint8)
    cv2.fillPoly(fov, [np.round(cam.image_corners * 16).astype(np.int32)], 255, cv2.LINE_8, shift=4)
    k = 2 * FOV_BORDER_PX + 1
    return cv2.erode(fov, np.ones((k, k), np.uint8))


def _surface(cam: Camera, xy: np.ndarray, p: RenderParams, rng: np.random.Generator) -> np.ndarray:
    """Sheet and table colours, with paper and wood texture, as float32 RGB."""
    h, w = cam.height, cam.width
    on_sheet = (
        (xy[..., 0] >= 0) & (xy[..., 0] <= SHEET_W_MM) & (xy[..., 1] >= 0) & (xy[..., 1] <= SHEET_H_MM)
    ).astype(np.float32)
    paper = 1.0 + 0.03 * _smooth_noise(rng, (h, w), 24)
    grain = 1.0 + 0.03 * np.sin(xy[..., 1] * 0.2 + 3.0 * _smooth_noise(rng, (h, w), 8))
    sheet = np.array(p.sheet_rgb, np.float32)[None, None, :] * paper[..., None]
    table = np.array(TABLE_RGB, np.float32)[None, None, :] * grain[..., None]
    return table + on_sheet[..., None] * (sheet - table)


def _bbox(pts_px: np.ndarray, cam: Camera, pad: int) -> tuple[int, int, int, int]:
    x0 = max(0, int(np.floor(pts_px[:, 0].min())) - pad)
    y0 = max(0, int(np.floor(pts_px[:, 1].min())) - pad)
    x1 = min(cam.width, int(np.ceil(pts_px[:, 0].max())) + pad + 1)
    y1 = min(cam.height, int(np.ceil(pts_px[:, 1].max())) + pad + 1)
    return x0, y0, x1, y1


def _object_colour(obj: Placed, xy: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Colour (float32 RGB) of the object at table points xy (h x w x 2): bands, texture, shading."""
    s = obj.shape
    h, w = xy.shape[:2]
    local = inverse_transform(xy.reshape(-1, 2).astype(np.float64), obj.pose)
    prof = s.to_profile(local)
    px, py = prof[:, 0].reshape(h, w), prof[:, 1].reshape(h, w)
    col = np.empty((h, w, 3), np.float32)
    col[:] = np.array(s.rgb, np.float32)
    for b in s.bands:
        sel = (px >= b.x_min) & (px < b.x_max)
        col[sel] = np.array(b.rgb, np.float32)
    half = float(np.abs(s.outline[:, 1]).max())
    wn = np.clip(py / half, -1.0, 1.0).astype(np.float32)
    fine = rng.normal(0, 1, (h, w)).astype(np.float32)
    if s.texture in ("cylinder", "ridges"):
        shade = 0.72 + 0.28 * np.sqrt(np.clip(1 - wn**2, 0, 1))
        spec = 70.0 * np.exp(-(((wn - 0.35) / 0.12) ** 2))
        if s.texture == "ridges":
            shade = shade * (1.0 + 0.10 * np.sin(2 * np.pi * py / 3.0)).astype(np.float32)
        col = col * shade[..., None] + spec[..., None] * 0.6
    elif s.texture == "wood":
        grain = 1.0 + 0.07 * np.sin(2 * np.pi * (py + 2.5 * np.sin(px / 9.0)) / 3.5) + 0.02 * fine
        col = col * grain[..., None].astype(np.float32)
    elif s.texture == "metal":
        brushed = 1.0 + 0.04 * cv2.GaussianBlur(fine, (0, 0), 3.0) * 4 + 0.06 * wn
        col = col * brushed[..., None].astype(np.float32)
    else:  # matte
        col = col * (0.9 + 0.1 * np.sqrt(np.clip(1 - wn**2, 0, 1)))[..., None].astype(np.float32)
    return col


def coverage(px: np.ndarray, box: tuple[int, int, int, int], s: int = SUPERSAMPLE) -> np.ndarray:
    """Area fraction (float32, 0..1, steps of 1/s^2) of each pixel of box = (x0, y0, x1, y1) inside the
    polygon px (N x 2 image px, pixel centres at integers, so pixel (u, v) is the square
    [u - 1/2, u + 1/2] x [v - 1/2, v + 1/2]). Samples at the centres of an s x s grid of sub-pixels;
    a sample is inside by the even-odd rule, scanline by scanline: an edge crosses the sample row y when
    y lies in [min(y_a, y_b), max(y_a, y_b)) (half-open, so a vertex is counted once), and a sample is
    inside when an odd number of crossings lie to its left."""
    x0, y0, x1, y1 = box
    w, h = x1 - x0, y1 - y0
    ys = y0 - 0.5 + (np.arange(h * s) + 0.5) / s
    a = np.asarray(px, dtype=np.float64)
    b = np.roll(a, -1, axis=0)
    lo, hi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    rows, edges = np.nonzero((ys[:, None] >= lo[None, :]) & (ys[:, None] < hi[None, :]))
    ea, eb = a[edges], b[edges]
    t = (ys[rows] - ea[:, 1]) / (eb[:, 1] - ea[:, 1])  # denominator != 0 on a crossing row
    xc = ea[:, 0] + t * (eb[:, 0] - ea[:, 0])
    # the first sample column j whose centre x0 - 1/2 + (j + 1/2)/s lies right of the crossing
    col = np.clip(np.floor((xc - x0 + 0.5) * s - 0.5).astype(np.int64) + 1, 0, w * s)
    toggles = np.zeros((h * s, w * s + 1), np.int32)
    np.add.at(toggles, (rows, col), 1)
    inside = np.bitwise_xor.accumulate((toggles[:, : w * s] & 1).astype(np.uint8), axis=1)
    return (inside.reshape(h, s, w, s).sum(axis=(1, 3), dtype=np.int32) / float(s * s)).astype(np.float32)


def object_coverage(cam: Camera, obj: Placed) -> tuple[tuple[int, int, int, int], np.ndarray]:
    """The object's bounding box in the image (x0, y0, x1, y1) and its coverage there."""
    px = cam.to_image(obj.outline)
    box = _bbox(px, cam, 2)
    return box, coverage(px, box)


def ground_truth(cam: Camera, covers: list[tuple[int, tuple[int, int, int, int], np.ndarray]]) -> np.ndarray:
    """Labels: the id of the object that covers more than half of a pixel's area, else 0."""
    labels = np.zeros((cam.height, cam.width), np.uint8)
    for oid, (x0, y0, x1, y1), cov in covers:
        labels[y0:y1, x0:x1][cov > 0.5] = oid
    return labels


def render(
    cam: Camera, objects: list[tuple[int, Placed]], p: RenderParams, rng: np.random.Generator
) -> Rendered:
    """Render placed objects (with their ids, 1..255) seen by `cam` with effects `p`."""
    h, w = cam.height, cam.width
    xy = table_coordinates(cam)
    img = _surface(cam, xy, p, rng)

    # soft shadows: each outline shifted away from the light by height * shadow_scale, blurred
    shadow = np.zeros((h, w), np.uint8)
    away = np.array([-np.cos(p.light_dir), -np.sin(p.light_dir)])
    for _, obj in objects:
        off = away * obj.shape.height_mm * p.shadow_scale
        px = cam.to_image(obj.outline + off)
        cv2.fillPoly(shadow, [np.round(px * 16).astype(np.int32)], 255, cv2.LINE_AA, shift=4)
    sh = cv2.GaussianBlur(shadow.astype(np.float32) / 255.0, (0, 0), p.shadow_blur_px)
    img *= (1.0 - p.shadow_strength * sh)[..., None]

    covers = []
    for oid, obj in objects:
        box, cov = object_coverage(cam, obj)
        covers.append((oid, box, cov))
        x0, y0, x1, y1 = box
        a = cov[..., None]
        col = _object_colour(obj, xy[y0:y1, x0:x1], rng)
        img[y0:y1, x0:x1] = img[y0:y1, x0:x1] * (1 - a) + col * a

    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    cu, cv_ = (w - 1) / 2, (h - 1) / 2
    diag = float(np.hypot(cu, cv_))
    grad = 1.0 + p.gradient * ((u - cu) * np.cos(p.gradient_dir) + (v - cv_) * np.sin(p.gradient_dir)) / diag
    vig = 1.0 - p.vignetting * ((u - cu) ** 2 + (v - cv_) ** 2) / diag**2
    img *= (grad * vig)[..., None] * np.array(p.cast, np.float32)[None, None, :]

    img = cv2.GaussianBlur(img, (0, 0), p.blur_px)
    sigma = np.sqrt(p.read_noise**2 + p.shot_gain * np.clip(img, 0, None))
    img = img + sigma * rng.standard_normal(img.shape, dtype=np.float32)
    img = cv2.GaussianBlur(img, (0, 0), p.isp_blur_px)
    out = np.clip(np.round(img), 0, 255).astype(np.uint8)
    if p.jpeg_quality > 0:
        ok, buf = cv2.imencode(
            ".jpg",
            cv2.cvtColor(out, cv2.COLOR_RGB2BGR),
            [
                cv2.IMWRITE_JPEG_QUALITY,
                p.jpeg_quality,
                cv2.IMWRITE_JPEG_SAMPLING_FACTOR,
                cv2.IMWRITE_JPEG_SAMPLING_FACTOR_422,
            ],
        )
        if not ok:
            raise RuntimeError("JPEG encoding failed")
        out = cv2.cvtColor(cv2.imdecode(buf, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
        jpeg = buf.tobytes()
    else:
        jpeg = None

    labels = ground_truth(cam, covers)
    mask = np.where(labels > 0, 255, 0).astype(np.uint8)
    return Rendered(image=out, labels=labels, mask=mask, fov=field_of_view(cam), jpeg=jpeg)
