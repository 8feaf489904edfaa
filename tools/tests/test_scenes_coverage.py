"""Object coverage and the ground truth it defines: "more than half of the pixel's area is object"."""

from __future__ import annotations

import cv2
import numpy as np

from brace_tools.scenes.camera import Camera, apply_homography
from brace_tools.scenes.render import SUPERSAMPLE, coverage, ground_truth


def _clip(
    poly: list[tuple[float, float]], axis: int, bound: float, keep_below: bool
) -> list[tuple[float, float]]:
    """Sutherland-Hodgman: the part of a polygon on one side of x or y = bound."""
    out: list[tuple[float, float]] = []
    for k in range(len(poly)):
        p, q = poly[k], poly[(k + 1) % len(poly)]
        pin = (p[axis] <= bound) if keep_below else (p[axis] >= bound)
        qin = (q[axis] <= bound) if keep_below else (q[axis] >= bound)
        if pin:
            out.append(p)
        if pin != qin:
            t = (bound - p[axis]) / (q[axis] - p[axis])
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def _area(poly: list[tuple[float, float]]) -> float:
    if len(poly) < 3:
        return 0.0
    a = np.array(poly)
    return 0.5 * abs(float(np.dot(a[:, 0], np.roll(a[:, 1], -1)) - np.dot(a[:, 1], np.roll(a[:, 0], -1))))


def _exact_coverage(px: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """Area of a convex polygon inside each pixel square [u-1/2, u+1/2] x [v-1/2, v+1/2], by clipping."""
    x0, y0, x1, y1 = box
    out = np.zeros((y1 - y0, x1 - x0))
    for v in range(y0, y1):
        for u in range(x0, x1):
            poly = [tuple(p) for p in px]
            for axis, bound, below in (
                (0, u - 0.5, False),
                (0, u + 0.5, True),
                (1, v - 0.5, False),
                (1, v + 0.5, True),
            ):
                poly = _clip(poly, axis, bound, below)
                if not poly:
                    break
            out[v - y0, u - x0] = _area(poly)
    return out


def _rotated_rect(cx: float, cy: float, w: float, h: float, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    corners = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])
    return corners @ np.array([[c, s], [-s, c]]) + [cx, cy]


def test_coverage_matches_the_exact_pixel_area_of_a_rotated_rectangle():
    px = _rotated_rect(20.37, 15.81, 17.3, 6.2, 0.41)
    box = (5, 3, 36, 29)
    cov = coverage(px, box)
    exact = _exact_coverage(px, box)
    # each sub-pixel row misplaces an edge by at most one sample spacing: error <= 1/s of a pixel
    assert np.abs(cov - exact).max() <= 1.0 / SUPERSAMPLE + 1e-9
    assert abs(cov.sum() - 17.3 * 6.2) < 0.02 * 17.3 * 6.2
    assert cov.min() >= 0 and cov.max() == 1.0


def test_ground_truth_is_more_than_half_of_the_pixel_area():
    px = _rotated_rect(30.2, 22.6, 31.0, 9.4, -0.77)
    box = (0, 0, 64, 48)
    cam = Camera(
        homography=np.eye(3),
        table_corners=np.zeros((4, 2)),
        image_corners=np.zeros((4, 2)),
        width=64,
        height=48,
    )
    labels = ground_truth(cam, [(7, box, coverage(px, box))])
    exact = _exact_coverage(px, box)
    assert set(np.unique(labels).tolist()) == {0, 7}
    clear = np.abs(exact - 0.5) > 1.0 / SUPERSAMPLE  # away from the sampling tolerance
    assert np.array_equal((labels == 7)[clear], (exact > 0.5)[clear])
    # an axis-aligned edge through pixel centres (coverage exactly 1/2) is background: "more than half"
    half = np.array([[2.0, 2.0], [10.0, 2.0], [10.0, 9.0], [2.0, 9.0]])
    cov = coverage(half, (0, 0, 12, 12))
    assert cov[5, 2] == 0.5 and cov[5, 10] == 0.5 and cov[5, 6] == 1.0 and cov[5, 1] == 0.0
    lab = ground_truth(
        Camera(np.eye(3), np.zeros((4, 2)), np.zeros((4, 2)), 12, 12), [(1, (0, 0, 12, 12), cov)]
    )
    assert lab[5, 2] == 0 and lab[5, 3] == 1 and lab[5, 9] == 1 and lab[5, 10] == 0


def test_a_blurred_coverage_crosses_one_half_on_the_true_edge():
    """What makes the image and the ground truth agree: a symmetric blur of a straight edge's coverage
    (the optics and ISP blurs of the renderer) crosses 1/2 on the true edge."""
    # a long edge at 0.3 rad through (100.37, 60), object on its left
    a = 0.3
    d = np.array([np.sin(a), np.cos(a)])  # along the edge (mostly down the image)
    n = np.array([np.cos(a), -np.sin(a)])  # normal, pointing out of the object
    p0 = np.array([100.37, 60.0])
    poly = np.array([p0 - 200 * d, p0 + 200 * d, p0 + 200 * d - 150 * n, p0 - 200 * d - 150 * n])
    box = (40, 20, 160, 100)
    cov = coverage(poly, box)
    for sigma in (0.5, 0.9, 1.3):
        blurred = cv2.GaussianBlur(cov, (0, 0), sigma)
        for row in range(25, 55):
            v = box[1] + row
            line = blurred[row]
            k = int(np.nonzero((line[:-1] > 0.5) & (line[1:] <= 0.5))[0][0])
            u = box[0] + k + (line[k] - 0.5) / (line[k] - line[k + 1])  # linear interpolation
            # signed distance of (u, v) from the true edge along its normal
            dist = float(np.dot(np.array([u, v]) - p0, n))
            assert abs(dist) < 0.1, (sigma, row, dist)


def test_coverage_through_a_homography_keeps_the_polygon_area():
    h = np.array([[1.9, 0.02, 120.0], [0.01, -1.85, 700.0], [1e-5, 2e-5, 1.0]])
    mm = _rotated_rect(100.0, 120.0, 60.0, 14.0, 0.2)
    px = apply_homography(h, mm)
    x0, y0 = np.floor(px.min(0)).astype(int) - 2
    x1, y1 = np.ceil(px.max(0)).astype(int) + 3
    cov = coverage(px, (int(x0), int(y0), int(x1), int(y1)))
    assert abs(cov.sum() - _area([tuple(p) for p in px])) < 0.01 * _area([tuple(p) for p in px])
