"""A contact sheet: every scene of a folder as a thumbnail beside its ground-truth labels.

It is a preview, not data: the thumbnails keep 5 bits per channel (32 levels), which makes the PNG
about a third of its size with full 8-bit thumbnails (the noise of the downscaled frames does not
compress)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from .scene_io import read_png, read_scene_image, scene_folders, write_png_atomic

THUMB_W, THUMB_H = 160, 100
THUMB_BITS = 5
COLUMNS = 4
_PALETTE = np.array(
    [
        [0, 0, 0],
        [150, 150, 150],
        [230, 60, 60],
        [60, 120, 230],
        [240, 200, 40],
        [60, 200, 200],
        [200, 80, 200],
        [250, 140, 40],
        [140, 90, 40],
        [255, 255, 255],
    ],
    np.uint8,
)


def _labels_rgb(labels: np.ndarray, fov: np.ndarray) -> np.ndarray:
    rgb = _PALETTE[np.minimum(labels, len(_PALETTE) - 1)]
    rgb[(labels == 0) & (fov > 0)] = (30, 70, 35)
    return rgb


def contact_sheet(root: Path) -> np.ndarray:
    """RGB image: one cell (image | labels, id underneath) per scene folder of root."""
    folders = scene_folders(root)
    if not folders:
        raise FileNotFoundError(f"no scene folders in {root}")
    cell_w, cell_h = 2 * THUMB_W + 6, THUMB_H + 22
    rows = (len(folders) + COLUMNS - 1) // COLUMNS
    sheet = np.full((rows * cell_h + 4, COLUMNS * cell_w + 4, 3), 255, np.uint8)
    for k, f in enumerate(folders):
        img = read_scene_image(f)
        lab = _labels_rgb(read_png(f / "labels.png", colour=False), read_png(f / "fov.png", colour=False))
        a = cv2.resize(img, (THUMB_W, THUMB_H), interpolation=cv2.INTER_AREA)
        drop = 8 - THUMB_BITS
        a = ((a >> drop) << drop) | (1 << (drop - 1))  # the middle of each of the 32 levels
        b = cv2.resize(lab, (THUMB_W, THUMB_H), interpolation=cv2.INTER_NEAREST)
        y, x = 4 + (k // COLUMNS) * cell_h, 4 + (k % COLUMNS) * cell_w
        sheet[y : y + THUMB_H, x : x + THUMB_W] = a
        sheet[y : y + THUMB_H, x + THUMB_W + 2 : x + 2 * THUMB_W + 2] = b
        cv2.putText(
            sheet, f.name, (x + 2, y + THUMB_H + 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA
        )
    return sheet


def write_contact_sheet(root: Path, out: Path) -> None:
    write_png_atomic(out, contact_sheet(root))
