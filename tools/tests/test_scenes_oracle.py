"""The grasp-label oracle: force closure and Ferrari-Canny epsilon on hand-made contacts."""

from __future__ import annotations

import numpy as np
import pytest

from brace_tools.scenes.oracle import (
    Contact,
    OracleParams,
    Outline,
    epsilon_l1,
    grasp_epsilon,
    label_contacts,
    primitive_wrenches,
)

SQUARE = np.array([[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]])
CENTRE = np.zeros(2)
RHO = float(np.hypot(10, 10))


def _eps(points, forces, mu):
    return grasp_epsilon(np.array(points, float), np.array(forces, float), mu, CENTRE, RHO)


def _support_epsilon(wrenches: np.ndarray, n_dirs: int = 200000) -> float:
    """Independent estimate: min over directions u of max_i u.w_i (distance to the hull boundary)."""
    rng = np.random.default_rng(0)
    u = rng.normal(size=(n_dirs, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return float((u @ wrenches.T).max(axis=1).min())


def test_square_two_antipodal_fingers_and_third_contact_is_force_closure_with_friction():
    eps = _eps([[-10, 0], [10, 0], [0, -10]], [[1, 0], [-1, 0], [0, 1]], mu=0.5)
    assert eps > 0.05


def test_parallel_contacts_without_friction_are_not_force_closure():
    assert _eps([[-10, 0], [10, 0], [-10, 5]], [[1, 0], [-1, 0], [1, 0]], mu=0.0) == 0.0


def test_any_three_frictionless_contacts_are_not_force_closure():
    # planar frictionless closure needs 4 contacts: 3 wrenches span at most a 3D cone without the origin inside
    assert _eps([[-10, 0], [10, 3], [0, -10]], [[1, 0], [-1, 0], [0, 1]], mu=0.0) == 0.0


def test_fingers_on_one_side_are_not_force_closure():
    assert _eps([[-10, -5], [-10, 5], [0, -10]], [[1, 0], [1, 0], [0, 1]], mu=0.5) == 0.0


def test_epsilon_matches_support_function_estimate():
    w = primitive_wrenches(
        np.array([[-10, 2], [10, -1], [3, -10]], float),
        np.array([[1, 0], [-1, 0], [0, 1]], float),
        0.4,
        CENTRE,
        RHO,
    )
    eps = epsilon_l1(w)
    est = _support_epsilon(w)
    assert eps > 0
    assert est == pytest.approx(eps, rel=0.02)
    assert est >= eps - 1e-9  # sampling directions can only overestimate the minimum


def test_epsilon_is_invariant_to_moving_the_whole_grasp():
    pts = np.array([[-10, 2], [10, -1], [3, -10]], float)
    forces = np.array([[1, 0], [-1, 0], [0, 1]], float)
    e0 = grasp_epsilon(pts, forces, 0.5, CENTRE, RHO)
    th = 0.7
    r = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    off = np.array([123.0, -45.0])
    e1 = grasp_epsilon(pts @ r.T + off, forces @ r.T, 0.5, off, RHO)
    assert e1 == pytest.approx(e0, abs=1e-9)


def test_epsilon_grows_with_friction():
    pts, forces = [[-10, 2], [10, -1], [3, -10]], [[1, 0], [-1, 0], [0, 1]]
    values = [_eps(pts, forces, mu) for mu in (0.2, 0.4, 0.6, 0.8)]
    assert all(b > a for a, b in zip(values, values[1:]))


def test_third_contact_pushes_along_the_other_objects_outward_normal():
    a = Outline(SQUARE)
    c1 = Contact(np.array([-10.0, 0.0]), np.array([-1.0, 0.0]))
    c2 = Contact(np.array([-10.0, 6.0]), np.array([-1.0, 0.0]))
    # B lies to the right of A; its face at x = 10 has outward normal -x: it pushes A back to the left,
    # opposing the two fingers on A's left side: with friction this closes the grasp.
    third = Contact(np.array([10.0, 3.0]), np.array([-1.0, 0.0]))
    label, eps = label_contacts(a, c1, c2, third, OracleParams(mu=0.5, eps_good=0.01))
    assert label == 1 and eps > 0.01
    # the same face seen with the normal flipped pushes A the same way as the fingers: no closure
    flipped = Contact(third.point, np.array([1.0, 0.0]))
    label, eps = label_contacts(a, c1, c2, flipped, OracleParams(mu=0.5, eps_good=0.01))
    assert label == -1 and eps == 0.0


def test_outline_samples_lie_on_the_outline_with_outward_normals():
    a = Outline(SQUARE[::-1])  # clockwise input is reoriented
    rng = np.random.default_rng(3)
    for _ in range(50):
        c = a.sample(rng)
        assert np.isclose(np.abs(c.point).max(), 10.0)
        assert float(c.normal @ c.point) > 0  # outward: away from the centre
    opp = a.opposite(Contact(np.array([-10.0, 0.0]), np.array([-1.0, 0.0])), rng, spread_mm=0.0)
    assert np.allclose(opp.point, [10.0, 0.0])


def test_smoothed_normals_equal_the_side_normal_on_a_straight_side_and_spread_marks_corners():
    from brace_tools.scenes.features import smoothed_normals

    side = np.linspace(-20, 20, 81)[:-1]  # a 40 mm square, 0.5 mm steps, CCW
    pts = np.concatenate(
        [
            np.column_stack([side, np.full(80, -20.0)]),
            np.column_stack([np.full(80, 20.0), side]),
            np.column_stack([-side, np.full(80, 20.0)]),
            np.column_stack([np.full(80, -20.0), -side]),
        ]
    )
    normals = np.repeat(np.array([[0, -1], [1, 0], [0, 1], [-1, 0]], float), 80, axis=0)
    smooth, spread = smoothed_normals(pts, normals, finger_width=10.0)
    mid = 40  # middle of the bottom side, 20 mm from corners
    assert np.allclose(smooth[mid], [0, -1]) and spread[mid] == pytest.approx(0.0)
    corner = 80  # the bottom-right corner
    assert smooth[corner] @ np.array([1, -1]) / np.sqrt(2) > 0.95
    assert spread[corner] > 0.2
