"""The grasp-label oracle: planar 3-contact force closure with Coulomb friction, Ferrari-Canny epsilon.

A candidate grasp of an assembly pair (A, B) has two finger contacts p1, p2 on the outline of A and a
third contact p3 on the outline of B (B braced, touching A there). All three forces act on A:
fingers push along A's inward normal (-n_A), B pushes along its own outward normal (+n_B). Each
force may tilt inside its friction cone (half-angle atan(mu)); the two cone edges of each contact are
its primitive wrenches (fx, fy, tau / rho), tau about A's centroid, rho = A's largest centroid-to-outline
distance, so forces and torques are comparable.

Quality: the Ferrari-Canny epsilon over the L1 grasp wrench space, i.e. the convex hull of the union of
the six primitive wrenches (unit normal forces summing to at most 1). epsilon is the distance from the
wrench origin to the nearest hull facet when the origin is strictly inside (force closure), 0 otherwise
(including degenerate hulls, e.g. every frictionless 3-contact grasp). Label +1 when
epsilon >= eps_good, -1 otherwise. Everything is computed from the TRUE outlines (table mm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .shapes import outward_normals, polygon_area_centroid


@dataclass(frozen=True)
class OracleParams:
    mu: float = 0.5  # Coulomb friction coefficient at every contact
    eps_good: float = 0.05  # epsilon at or above which a grasp is labelled good
    norm: str = "L1"  # grasp wrench space: hull of the union of primitive wrenches
    # Which labelled candidates a dataset keeps (clear cases only, as the original's hand labels):
    # good ones with epsilon >= keep_good_min, bad ones with epsilon <= keep_bad_max (0: no force
    # closure at all). Candidates in between are drawn, labelled and discarded.
    keep_good_min: float = 0.10
    keep_bad_max: float = 0.0

    def keeps(self, label: int, eps: float) -> bool:
        """True when a candidate of this label and epsilon is a clear case the dataset keeps."""
        return eps >= self.keep_good_min if label > 0 else eps <= self.keep_bad_max

    def to_json(self) -> dict:
        return {
            "mu": self.mu,
            "eps_good": self.eps_good,
            "norm": self.norm,
            "keep_good_min": self.keep_good_min,
            "keep_bad_max": self.keep_bad_max,
            "torque_scale": "rho = max distance from the fingers object's centroid to its outline",
        }


def primitive_wrenches(
    points: np.ndarray, forces: np.ndarray, mu: float, centre: np.ndarray, rho: float
) -> np.ndarray:
    """(2N) x 3 wrenches (fx, fy, tau/rho) of the friction-cone edges of N contacts.

    points: N x 2 contact positions; forces: N x 2 unit normal-force directions (pushing into the
    body); mu >= 0; centre: the torque reference; rho > 0: the torque scale (same units as points).
    """
    pts = np.asarray(points, dtype=float)
    f = np.asarray(forces, dtype=float)
    f = f / np.linalg.norm(f, axis=1, keepdims=True)
    t = np.stack([-f[:, 1], f[:, 0]], axis=1)  # tangent
    edges = []
    for sign in (1.0, -1.0):
        e = f + sign * mu * t
        e = e / np.linalg.norm(e, axis=1, keepdims=True)
        r = pts - centre
        tau = r[:, 0] * e[:, 1] - r[:, 1] * e[:, 0]
        edges.append(np.column_stack([e, tau / rho]))
    return np.concatenate(edges)


def epsilon_l1(wrenches: np.ndarray) -> float:
    """Ferrari-Canny epsilon of the convex hull of the wrenches; 0 when the origin is not inside."""
    w = np.unique(np.round(np.asarray(wrenches, dtype=float), 12), axis=0)
    if len(w) < 4:
        return 0.0
    try:
        hull = ConvexHull(w)
    except QhullError:
        return 0.0  # flat hull: no force closure
    offsets = -hull.equations[:, -1]  # distance origin -> facet plane
    m = float(offsets.min())
    return m if m > 1e-12 else 0.0


def grasp_epsilon(points: np.ndarray, forces: np.ndarray, mu: float, centre: np.ndarray, rho: float) -> float:
    """Epsilon quality of contacts `points` pushing along `forces` on a body with `centre`, `rho`."""
    return epsilon_l1(primitive_wrenches(points, forces, mu, centre, rho))


@dataclass(frozen=True)
class Contact:
    point: np.ndarray  # table mm
    normal: np.ndarray  # outward unit normal of the outline it lies on


class Outline:
    """A true outline (table mm, CCW) with arc-length sampling of contact points and normals."""

    def __init__(self, poly: np.ndarray) -> None:
        poly = np.asarray(poly, dtype=float)
        area, c = polygon_area_centroid(poly)
        if area < 0:
            poly = poly[::-1].copy()
        self.poly = poly
        self.centroid = c
        self.rho = float(np.linalg.norm(poly - c, axis=1).max())
        self.normals = outward_normals(poly)
        seg = np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1)
        self.cum = np.concatenate([[0.0], np.cumsum(seg)])
        self.length = float(self.cum[-1])

    def at(self, s: float) -> Contact:
        """The contact at arc length s (mod the perimeter)."""
        s = float(s) % self.length
        i = int(np.searchsorted(self.cum, s, side="right") - 1)
        i = min(i, len(self.poly) - 1)
        a, b = self.poly[i], self.poly[(i + 1) % len(self.poly)]
        t = (s - self.cum[i]) / max(self.cum[i + 1] - self.cum[i], 1e-12)
        return Contact(point=a + t * (b - a), normal=self.normals[i].copy())

    def sample(self, rng: np.random.Generator) -> Contact:
        return self.at(float(rng.uniform(0, self.length)))

    def opposite(self, c: Contact, rng: np.random.Generator, spread_mm: float = 6.0) -> Contact:
        """A contact near where the ray from c along its inward normal leaves the outline."""
        best_s, best_d = None, np.inf
        for i in range(len(self.poly)):
            a, b = self.poly[i], self.poly[(i + 1) % len(self.poly)]
            d = -c.normal
            m = np.array([[d[0], a[0] - b[0]], [d[1], a[1] - b[1]]])
            if abs(np.linalg.det(m)) < 1e-12:
                continue
            dist, t = np.linalg.solve(m, a - c.point)
            if 0 <= t <= 1 and 0.5 < dist < best_d:
                best_d, best_s = dist, self.cum[i] + t * (self.cum[i + 1] - self.cum[i])
        if best_s is None:
            return self.sample(rng)
        return self.at(best_s + float(rng.uniform(-spread_mm, spread_mm)))


def label_contacts(
    fingers: Outline, c1: Contact, c2: Contact, c3: Contact, params: OracleParams
) -> tuple[int, float]:
    """(+1 / -1, epsilon) of fingers at c1, c2 on `fingers` and the other object's contact c3."""
    pts = np.stack([c1.point, c2.point, c3.point])
    forces = np.stack([-c1.normal, -c2.normal, c3.normal])
    eps = grasp_epsilon(pts, forces, params.mu, fingers.centroid, fingers.rho)
    return (1 if eps >= params.eps_good else -1), eps
