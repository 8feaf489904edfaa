"""Grasp features from what the camera sees: contours extracted from the rendered (or real) image.

Segmentation, for labelling: the grasp dataset generator (labelling.py), brace-label and the test
that checks the host's C++ grasp features against these (tools/tests/test_grasp_features_agree.py)
take their contours from it, so a dataset needs no trained background model. Inside the field of
view, a pixel is sheet when its green excess G - max(R, B) is at least GREEN_EXCESS (the sheet is the
only green thing on the table); everything else is object. A 3x3 opening removes speckle; external
contours of the connected components with at least MIN_AREA_PX pixels are kept, each assigned to the
ground-truth object id that covers most of its pixels (the labeller knows which object is which).
Contour points are mapped to table mm with the inverse homography; outward normals come from the
contour tangent over +-NORMAL_HALF_WINDOW contour points.

The 9 features of contacts (p1, n1), (p2, n2) (fingers on object A), (p3, n3) (on object B), with n_i
the outward normal of the contour p_i lies on and c the centroid of A's contour (1-based indices):
  f1 = n1.n2, f2 = n2.n3, f3 = n3.n1
  f4..f6 = (p_i - p_j).n_i / |p_i - p_j| for (i, j) = (1, 2), (2, 3), (3, 1)
  f7..f9 = (c - p_i).n_i / |c - p_i|     for i = 1, 2, 3
The 6 extended features (the host's `--features extended`, brace/grasp.hpp, one definition: this
docstring, the header's comment and data/README.md say the same), with s_i the smoothed normal (a
Gaussian along the contour, sigma = finger width / 2 in arc length) and d = p1 - p2:
  f10 = s1.s2, f11 = d.s1 / |d|, f12 = -d.s2 / |d|,
  f13 = max(spread_1, spread_2), spread = 1 - |mean of the unit normals within +-finger width / 2|,
  f14 = |d| / max opening,
  f15 = the force-closure quality the contour shows: the oracle's Ferrari-Canny L1 epsilon
        (oracle.grasp_epsilon) of forces -n1 at p1, -n2 at p2, +n3 at p3, mu = FEATURE_MU, torque about
        c over rho = the largest distance from c to A's contour (torque_scale).
f10..f14 are functions of the fingers alone; f15 involves the third contact (the 9 cosines cannot tell a
grasp from its per-contact mirror images; f15 can). The host's `brace grasp features` computes the
same numbers from the same contour (tools/tests/test_grasp_features_agree.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import cKDTree

from .camera import Camera
from .oracle import grasp_epsilon
from .shapes import polygon_area_centroid

GREEN_EXCESS = 20
MIN_AREA_PX = 150
NORMAL_HALF_WINDOW = 4
N_FEATURES = 9
N_EXTENDED = 15
FEATURE_MU = 0.5  # f15's friction: the oracle's (OracleParams.mu)
FINGER_WIDTH_MM = 10.0  # data/arm/pincher.yaml gripper.finger_width
MAX_OPENING_MM = 30.0  # data/arm/pincher.yaml gripper.max_opening


def segment(image: np.ndarray, fov: np.ndarray) -> np.ndarray:
    """255 where the RGB image is not the green sheet, inside the field of view."""
    img = image.astype(np.int16)
    excess = img[..., 1] - np.maximum(img[..., 0], img[..., 2])
    fg = ((excess < GREEN_EXCESS) & (fov > 0)).astype(np.uint8) * 255
    return cv2.morphologyEx(fg, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))


@dataclass
class ImageContour:
    object_id: int
    points_px: np.ndarray  # N x 2 image px
    points_mm: np.ndarray  # N x 2 table mm
    normals_mm: np.ndarray  # N x 2 outward unit normals in the table frame
    centroid_mm: np.ndarray
    tree: cKDTree
    smooth_normals_mm: np.ndarray  # N x 2 smoothed outward unit normals (smoothed_normals)
    spread: np.ndarray  # N, 0 on a straight side, up to 1 around a tip

    def nearest_index(self, p_mm: np.ndarray) -> int:
        """Index of the contour point nearest p_mm."""
        return int(self.tree.query(p_mm)[1])

    def nearest(self, p_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(point, normal, distance mm) of the contour point nearest p_mm."""
        d, i = self.tree.query(p_mm)
        return self.points_mm[i], self.normals_mm[i], float(d)


def _normals(pts: np.ndarray) -> np.ndarray:
    k = NORMAL_HALF_WINDOW
    t = np.roll(pts, -k, axis=0) - np.roll(pts, k, axis=0)
    area, _ = polygon_area_centroid(pts)
    n = np.stack([t[:, 1], -t[:, 0]], axis=1) if area > 0 else np.stack([-t[:, 1], t[:, 0]], axis=1)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def smoothed_normals(
    pts: np.ndarray, normals: np.ndarray, finger_width: float = FINGER_WIDTH_MM
) -> tuple[np.ndarray, np.ndarray]:
    """(smoothed normals, spread) of a closed contour, as the host's grasp::add_smoothed.

    Smoothed normal: the normalised Gaussian-weighted sum of the normals, sigma = finger_width / 2 of
    arc length (in points at the mean spacing, at least 0.5), truncated at 3 sigma. Spread: 1 - |sum of
    the unit normals within +-finger_width / 2| / their count.
    """
    n = len(pts)
    ds = max(float(np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1).mean()), 1e-9)
    sigma = max(finger_width / 2 / ds, 0.5)
    half = min(n // 2, int(np.ceil(3 * sigma)))
    pad = min(n // 2, max(0, int(np.round(finger_width / 2 / ds))))
    s = np.zeros_like(normals)
    m = np.zeros_like(normals)
    for d in range(-half, half + 1):
        shifted = np.roll(normals, -d, axis=0)
        s += np.exp(-0.5 * d * d / (sigma * sigma)) * shifted
        if abs(d) <= pad:
            m += shifted
    norm = np.linalg.norm(s, axis=1, keepdims=True)
    smooth = np.where(norm > 1e-12, s / np.maximum(norm, 1e-12), normals)
    spread = 1.0 - np.linalg.norm(m, axis=1) / (2 * pad + 1)
    return smooth, spread


def extract_contours(
    image: np.ndarray, fov: np.ndarray, labels: np.ndarray, cam: Camera
) -> dict[int, ImageContour]:
    """Object id -> the largest image contour assigned to it."""
    fg = segment(image, fov)
    contours, _ = cv2.findContours(fg, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    best: dict[int, tuple[float, ImageContour]] = {}
    for c in contours:
        area = cv2.contourArea(c)
        if area < MIN_AREA_PX or len(c) < 4 * NORMAL_HALF_WINDOW:
            continue
        filled = np.zeros_like(fg)
        cv2.drawContours(filled, [c], -1, 255, thickness=-1)
        ids = labels[(filled > 0) & (labels > 0)]
        if ids.size == 0:
            continue
        oid = int(np.bincount(ids).argmax())
        px = c[:, 0, :].astype(float)
        mm = cam.to_table(px)
        _, cen = polygon_area_centroid(mm)
        nrm = _normals(mm)
        smooth, spread = smoothed_normals(mm, nrm)
        ic = ImageContour(
            object_id=oid,
            points_px=px,
            points_mm=mm,
            normals_mm=nrm,
            centroid_mm=cen,
            tree=cKDTree(mm),
            smooth_normals_mm=smooth,
            spread=spread,
        )
        if oid not in best or area > best[oid][0]:
            best[oid] = (area, ic)
    return {k: v for k, (_, v) in best.items()}


def features(p: np.ndarray, n: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The 9 features of contacts p (3 x 2), outward normals n (3 x 2) and centroid c (2,)."""
    p = np.asarray(p, dtype=float)
    n = np.asarray(n, dtype=float)
    f = np.empty(N_FEATURES)
    for i in range(3):
        j = (i + 1) % 3
        f[i] = float(n[i] @ n[j])
        d = p[i] - p[j]
        f[3 + i] = float(d @ n[i]) / max(float(np.linalg.norm(d)), 1e-9)
        e = c - p[i]
        f[6 + i] = float(e @ n[i]) / max(float(np.linalg.norm(e)), 1e-9)
    return f


def torque_scale(points: np.ndarray, centroid: np.ndarray) -> float:
    """f15's rho: the largest distance from centroid to a contour point."""
    return float(np.linalg.norm(np.asarray(points, dtype=float) - centroid, axis=1).max())


def extended_features(
    p: np.ndarray,
    n: np.ndarray,
    s: np.ndarray,
    spread: np.ndarray,
    c: np.ndarray,
    rho: float,
    max_opening: float = MAX_OPENING_MM,
) -> np.ndarray:
    """The 6 extended features f10..f15: contacts p (3 x 2), their contour normals n (3 x 2), the
    fingers' smoothed normals s (2 x 2) and spreads (2,), A's centroid c and torque scale rho."""
    p = np.asarray(p, dtype=float)
    n = np.asarray(n, dtype=float)
    d = p[0] - p[1]
    dn = max(float(np.linalg.norm(d)), 1e-12)
    eps = (
        grasp_epsilon(p, np.stack([-n[0], -n[1], n[2]]), FEATURE_MU, np.asarray(c, dtype=float), rho)
        if rho > 0
        else 0.0
    )
    return np.array(
        [
            float(s[0] @ s[1]),
            float(d @ s[0]) / dn,
            float(-d @ s[1]) / dn,
            float(max(spread[0], spread[1])),
            dn / max_opening,
            eps,
        ]
    )
