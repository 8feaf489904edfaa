"""Harder lighting and colours: black, white and grey objects, strong gradients, vignetting, colour
casts, hard and soft shadows, with the same ground truth as the bundled scenes."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import cv2
import numpy as np
import pytest

from brace_tools.scenes.conditions import BUNDLED, HARD, HARD_PALETTE, Conditions, recolour
from brace_tools.scenes.generate import generator, make_background, make_scene, set_camera
from brace_tools.scenes.layout import place
from brace_tools.scenes.render import RenderParams, coverage, render
from brace_tools.scenes.shapes import shape

SHEET = (55.0, 135.0, 65.0)


def _params(**changes) -> RenderParams:
    """A frame without noise, JPEG, shadow or lighting effects, so that one effect can be measured."""
    base = RenderParams(
        sheet_rgb=SHEET,
        light_dir=0.0,
        shadow_scale=0.2,
        shadow_strength=0.0,
        shadow_blur_px=0.5,
        gradient=0.0,
        gradient_dir=0.0,
        vignetting=0.0,
        cast=(1.0, 1.0, 1.0),
        blur_px=0.6,
        isp_blur_px=0.6,
        read_noise=0.0,
        shot_gain=0.0,
        jpeg_quality=0,
    )
    return replace(base, **changes)


def _pen(rgb=None, pose=(260.0, 170.0, 0.4)):
    s = shape("pen")
    if rgb is not None:
        s = replace(s, rgb=rgb, bands=tuple(replace(b, rgb=rgb) for b in s.bands))
    return [(1, place(s, pose))]


def _float_image(cam, objects, p):
    return render(cam, objects, p, np.random.default_rng(3)).image.astype(np.float64)


def test_a_black_objects_ground_truth_mask_is_its_outline():
    cam = set_camera(5)
    black = render(cam, _pen(HARD_PALETTE["black"]), _params(), np.random.default_rng(3))
    blue = render(cam, _pen(), _params(), np.random.default_rng(3))
    px = cam.to_image(_pen()[0][1].outline)
    x0, y0 = np.floor(px.min(axis=0)).astype(int) - 2
    x1, y1 = np.ceil(px.max(axis=0)).astype(int) + 3
    truth = np.zeros_like(black.mask)
    truth[y0:y1, x0:x1][coverage(px, (x0, y0, x1, y1)) > 0.5] = 255
    assert np.array_equal(black.mask, truth)
    assert np.array_equal(black.mask, blue.mask)  # the colour never moves the ground truth
    inside = black.mask > 0
    assert inside.sum() > 1000
    assert np.median(black.image[inside].astype(float)) < 40  # and the pen is black in the frame


def test_a_shadow_changes_pixels_but_not_the_mask():
    cam = set_camera(5)
    lit = _params()
    shadowed = replace(lit, shadow_strength=0.5, shadow_blur_px=0.5, shadow_scale=0.6, light_dir=np.pi / 2)
    a = render(cam, _pen(), lit, np.random.default_rng(3))
    b = render(cam, _pen(), shadowed, np.random.default_rng(3))
    assert np.array_equal(a.mask, b.mask) and np.array_equal(a.labels, b.labels)
    ia, ib = a.image.astype(float), b.image.astype(float)
    away = cv2.dilate(a.mask, np.ones((5, 5), np.uint8)) == 0  # not blurred with the pen's colour
    darker = (ib.sum(axis=2) < 0.6 * ia.sum(axis=2)) & away
    assert darker.sum() > 300  # a hard shadow beside the pen, on background pixels
    # a shadow darkens the sheet's own colour: every channel by the same factor
    ratio = ib[darker] / np.maximum(ia[darker], 1)
    assert np.all(np.abs(ratio - ratio.mean(axis=1, keepdims=True)) < 0.08)


def test_gradient_and_vignetting_magnitudes_are_what_was_asked():
    cam = set_camera(5)
    flat = _float_image(cam, [], _params())
    row = cam.height // 2
    cols = np.nonzero(render(cam, [], _params(), np.random.default_rng(3)).fov[row])[0]
    left, right = int(cols[0]) + 20, int(cols[-1]) - 20
    g = 0.3
    lit = _float_image(cam, [], _params(gradient=g, gradient_dir=0.0))
    cu, cv = (cam.width - 1) / 2, (cam.height - 1) / 2
    diag = np.hypot(cu, cv)
    for u in (left, right):
        want = 1 + g * (u - cu) / diag
        got = lit[row, u].sum() / flat[row, u].sum()
        assert got == pytest.approx(want, rel=0.01), u
    v = 0.35
    vig = _float_image(cam, [], _params(vignetting=v))
    fov = render(cam, [], _params(), np.random.default_rng(3)).fov
    ys, xs = np.nonzero(fov)
    k = int(np.argmax((xs - cu) ** 2 + (ys - cv) ** 2))  # the sheet's point nearest a corner
    want = 1 - v * ((xs[k] - cu) ** 2 + (ys[k] - cv) ** 2) / diag**2
    got = vig[ys[k], xs[k]].sum() / flat[ys[k], xs[k]].sum()
    assert got == pytest.approx(want, rel=0.01)
    assert want < 0.8  # the sheet's far corner: most of the asked darkening


def test_a_colour_cast_scales_each_channel_by_its_gain():
    cam = set_camera(5)
    flat = _float_image(cam, [], _params())
    cast = _float_image(cam, [], _params(cast=(1.1, 1.0, 0.9)))
    fov = render(cam, [], _params(), np.random.default_rng(3)).fov > 0
    gains = np.median(cast[fov] / flat[fov], axis=0)
    assert gains == pytest.approx([1.1, 1.0, 0.9], abs=0.01)


def test_hard_conditions_keep_the_layout_and_draw_within_their_ranges():
    cam = set_camera(41)
    for i in range(3):
        _, plain = make_scene(41, i, "p", cam, None)
        _, hard = make_scene(41, i, "h", cam, None, HARD)
        assert [o["pose"] for o in plain["objects"]] == [o["pose"] for o in hard["objects"]]
        r = hard["synthetic"]["render"]
        assert HARD.gradient[0] <= r["gradient"] <= HARD.gradient[1]
        assert HARD.vignetting[0] <= r["vignetting"] <= HARD.vignetting[1]
        assert HARD.shadow_strength[0] <= r["shadow_strength"] <= HARD.shadow_strength[1]
        assert all(abs(c - 1) <= HARD.cast for c in r["cast"])
        colours = hard["synthetic"]["object_colours"]
        palette = set(HARD_PALETTE.values())
        assert all(tuple(c["rgb"]) in palette for c in colours.values())
        assert "conditions" not in plain["synthetic"]  # bundled scene.json stays as it was


def test_mixed_shadows_are_hard_in_some_frames_and_soft_in_others():
    cam = set_camera(41)
    cond = replace(BUNDLED, shadows="mixed")
    blurs = [make_background(41, i, cam, 0, cond)[1]["render"]["shadow_blur_px"] for i in range(12)]
    assert min(blurs) <= 1.0 and max(blurs) >= 3.0


def test_mixed_colours_recolour_some_objects_and_keep_the_others():
    placed = [(k + 1, place(shape(n), (100.0 + 60 * k, 170.0, 0.0))) for k, n in enumerate(["pen"] * 12)]
    out = recolour(placed, replace(BUNDLED, colours="mixed"), generator(1, 9))
    kept = sum(p.shape.rgb == shape("pen").rgb for _, p in out)
    assert 0 < kept < 12
    assert [p.outline.tolist() for _, p in out] == [p.outline.tolist() for _, p in placed]


def test_conditions_refuse_ranges_outside_their_bounds():
    with pytest.raises(ValueError, match="gradient"):
        Conditions(gradient=(0.3, 0.2))
    with pytest.raises(ValueError, match="shadows"):
        Conditions(shadows="dark")


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "brace_tools.scenes.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_cli_options_set_the_drawn_effects_and_bad_ranges_are_usage_errors(tmp_path):
    r = _cli(
        "generate",
        "--count",
        "1",
        "--no-grasps",
        "--preset",
        "hard",
        "--gradient",
        "0.3,0.3",
        "--vignetting",
        "0.35,0.35",
        "--out",
        str(tmp_path),
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "t000" / "scene.json").read_text())
    assert doc["synthetic"]["render"]["gradient"] == 0.3
    assert doc["synthetic"]["render"]["vignetting"] == 0.35
    assert doc["synthetic"]["conditions"]["colours"] == "hard"
    bad = _cli("generate", "--count", "1", "--gradient", "0.5,0.2", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and "LOW <= HIGH" in bad.stderr
    assert "--shadow-strength" in _cli("generate", "--help").stdout
