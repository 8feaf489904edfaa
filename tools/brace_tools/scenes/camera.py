"""The camera-to-table mapping: a pinhole camera looking down on the table plane (mm).

The table frame is right-handed on the table: x along the image columns, y away from the image bottom,
the green sheet spanning [0, sheet_w] x [0, sheet_h] mm. A point (x, y, 0) of the table maps to image
pixel (u, v) through the homography H = K [r1 r2 t] of the pinhole camera (pixel centres at integer
coordinates). Both H and the four sheet-corner correspondences are stored, because calibration fits its
bilinear and homography models to the four pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

IMAGE_W = 1280
IMAGE_H = 800
SHEET_W_MM = 520.0
SHEET_H_MM = 340.0


@dataclass(frozen=True)
class Camera:
    """Table (mm) -> image (px) homography, its inverse, and the four corner correspondences."""

    homography: np.ndarray  # 3x3, table mm -> image px
    table_corners: np.ndarray  # 4x2 mm: the sheet corners (0,0), (w,0), (w,h), (0,h)
    image_corners: np.ndarray  # 4x2 px: where those corners are in the image
    width: int = IMAGE_W
    height: int = IMAGE_H

    @property
    def inverse(self) -> np.ndarray:
        return np.linalg.inv(self.homography)

    def to_image(self, pts_mm: np.ndarray) -> np.ndarray:
        """N x 2 table mm -> N x 2 image px."""
        return apply_homography(self.homography, pts_mm)

    def to_table(self, pts_px: np.ndarray) -> np.ndarray:
        """N x 2 image px -> N x 2 table mm."""
        return apply_homography(self.inverse, pts_px)

    def to_json(self) -> dict:
        return {
            "model": "homography",
            "homography_table_to_image": [[float(f"{v:.10g}") for v in row] for row in self.homography],
            "correspondences": [
                {
                    "table_mm": [round(float(t[0]), 4), round(float(t[1]), 4)],
                    "image_px": [round(float(i[0]), 4), round(float(i[1]), 4)],
                }
                for t, i in zip(self.table_corners, self.image_corners)
            ],
            "image_size": [self.width, self.height],
        }

    @staticmethod
    def from_json(d: dict) -> Camera:
        """Reads what to_json writes; a real scene may give only the correspondences (H is then fitted)."""
        corr = d["correspondences"]
        table = np.array([c["table_mm"] for c in corr], dtype=float)
        image = np.array([c["image_px"] for c in corr], dtype=float)
        if "homography_table_to_image" in d:
            h = np.array(d["homography_table_to_image"], dtype=float)
        else:
            h = homography_from_points(table, image)
        w, hh = d.get("image_size", [IMAGE_W, IMAGE_H])
        return Camera(homography=h, table_corners=table, image_corners=image, width=int(w), height=int(hh))


def apply_homography(h: np.ndarray, pts: np.ndarray) -> np.ndarray:
    p = np.asarray(pts, dtype=float)
    q = np.concatenate([p, np.ones((len(p), 1))], axis=1) @ h.T
    return q[:, :2] / q[:, 2:3]


def homography_from_points(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Direct linear transform: H with dst ~ H src, from >= 4 point pairs (normalised so H[2,2] = 1)."""
    src = np.asarray(src, dtype=float)
    dst = np.asarray(dst, dtype=float)
    if len(src) < 4 or src.shape != dst.shape:
        raise ValueError("need at least 4 matching point pairs")
    rows = []
    for (x, y), (u, v) in zip(src, dst):
        rows.append([x, y, 1, 0, 0, 0, -u * x, -u * y, -u])
        rows.append([0, 0, 0, x, y, 1, -v * x, -v * y, -v])
    _, _, vt = np.linalg.svd(np.array(rows))
    h = vt[-1].reshape(3, 3)
    return h / h[2, 2]


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def pinhole(
    focal_px: float,
    height_mm: float,
    centre_mm: tuple[float, float],
    yaw: float = 0.0,
    pitch: float = 0.0,
    roll: float = 0.0,
    principal: tuple[float, float] = ((IMAGE_W - 1) / 2, (IMAGE_H - 1) / 2),
) -> Camera:
    """A camera height_mm above table point centre_mm, looking down, tilted by small angles (rad)."""
    k = np.array([[focal_px, 0, principal[0]], [0, focal_px, principal[1]], [0, 0, 1]])
    looking_down = np.diag([1.0, -1.0, -1.0])  # camera x = table x, camera y = -table y
    r = _rot_x(pitch) @ _rot_y(roll) @ _rot_z(yaw) @ looking_down
    c = np.array([centre_mm[0], centre_mm[1], height_mm])
    t = -r @ c
    h = k @ np.column_stack([r[:, 0], r[:, 1], t])
    h = h / h[2, 2]
    table = np.array([[0, 0], [SHEET_W_MM, 0], [SHEET_W_MM, SHEET_H_MM], [0, SHEET_H_MM]], dtype=float)
    return Camera(homography=h, table_corners=table, image_corners=apply_homography(h, table))


def random_camera(rng: np.random.Generator) -> Camera:
    """The rig's camera, with the small placement differences of re-mounting it between sessions."""
    return pinhole(
        focal_px=float(rng.uniform(1280, 1320)),
        height_mm=float(rng.uniform(690, 710)),
        centre_mm=(SHEET_W_MM / 2 + float(rng.uniform(-8, 8)), SHEET_H_MM / 2 + float(rng.uniform(-6, 6))),
        yaw=float(rng.uniform(-0.02, 0.02)),
        pitch=float(rng.uniform(-0.02, 0.02)),
        roll=float(rng.uniform(-0.02, 0.02)),
    )
