"""Assembly pairs: which points of two objects coincide when they are assembled, and the final pose.

For each pair (inserted, receiving) the point pairs are given in the profile frames of shapes.py and
returned in the object frames (centroid origin). Each pair is two points on the inserted object's
outline (at the shoulder where the receiving object's rim ends up) and the two matching rim points of
the receiving object. The final relative transform (pose of the receiving object in the inserted
object's frame) is the rigid 2D fit of those pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .shapes import shape

# (inserted, receiving, [(inserted profile point), (receiving profile point)] x 2)
_PAIRS: dict[tuple[str, str], list[tuple[tuple[float, float], tuple[float, float]]]] = {
    ("pen", "pen_cap"): [((118.0, 4.5), (0.0, 4.5)), ((118.0, -4.5), (0.0, -4.5))],
    ("screwdriver", "screwdriver_sleeve"): [((102.0, 3.0), (0.0, 3.0)), ((102.0, -3.0), (0.0, -3.0))],
    ("marker", "marker_cap"): [((100.0, 9.0), (0.0, 9.0)), ((100.0, -9.0), (0.0, -9.0))],
    ("peg", "slotted_block"): [((60.0, 7.0), (10.0, -7.0)), ((60.0, -7.0), (10.0, 7.0))],
}

PAIRS = tuple(_PAIRS)


@dataclass(frozen=True)
class AssemblyPair:
    inserted: str
    receiving: str
    points_inserted: np.ndarray  # 2 x 2, object frame of `inserted` (mm)
    points_receiving: np.ndarray  # 2 x 2, object frame of `receiving` (mm)
    relative: tuple[float, float, float]  # pose of `receiving` in the frame of `inserted` when assembled


def rigid_from_pairs(src: np.ndarray, dst: np.ndarray) -> tuple[float, float, float]:
    """Least-squares rigid 2D transform (x, y, theta) with dst ~ R(theta) src + (x, y)."""
    src = np.asarray(src, dtype=float)
    dst = np.asarray(dst, dtype=float)
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - cs, dst - cd
    num = float((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum())
    den = float((a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]).sum())
    th = float(np.arctan2(num, den))
    c, s = np.cos(th), np.sin(th)
    t = cd - np.array([c * cs[0] - s * cs[1], s * cs[0] + c * cs[1]])
    return (float(t[0]), float(t[1]), th)


def assembly_pair(inserted: str, receiving: str) -> AssemblyPair:
    """The assembly of `inserted` into `receiving` (a key of PAIRS)."""
    try:
        pairs = _PAIRS[(inserted, receiving)]
    except KeyError:
        raise KeyError(f"no assembly of {inserted!r} into {receiving!r}") from None
    si, sr = shape(inserted), shape(receiving)
    pi = si.from_profile(np.array([p for p, _ in pairs]))
    pr = sr.from_profile(np.array([q for _, q in pairs]))
    # receiving-frame points land on inserted-frame points: pose of receiving in inserted's frame.
    rel = rigid_from_pairs(pr, pi)
    return AssemblyPair(
        inserted=inserted, receiving=receiving, points_inserted=pi, points_receiving=pr, relative=rel
    )


def pair_of(name: str) -> tuple[str, str] | None:
    """The assembly pair an object belongs to, or None."""
    for p in PAIRS:
        if name in p:
            return p
    return None
