"""The interactive windows on a real X server (Xvfb), driven by xdotool as a user's mouse and keys:
the viewer, the threshold trackbar of `brace bg train` and the labelling window each show their
image (checked on a screenshot) and what the user does lands where it should (the click on LCM and
the saved frame, the model file, the dataset). Pairing and calibration capture have their own files (test_pair_cli.py,
test_calib_capture.py)."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import cv2
import lcm
import numpy as np
import pytest
import yaml
from xwindow import click_at, locate_scaled, needs_x, screenshot, wait_drawn, window, xdotool

from brace import click_t
from brace_tools import lcm_env, paths

pytestmark = [needs_x, pytest.mark.timeout(120)]

DEMO = paths.DATA / "scenes" / "demo"
BACKGROUND = paths.DATA / "scenes" / "background"
TRACKBAR = "brace bg train: threshold (Enter accepts, Esc cancels)"


def _env(display: str, tmp_path: Path) -> dict[str, str]:
    return {**os.environ, "DISPLAY": display, "XDG_RUNTIME_DIR": str(tmp_path)}


def _brace(display: str, tmp_path: Path, *args: object) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [str(paths.HOST_BUILD / "brace"), *map(str, args)],
        env=_env(display, tmp_path),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_the_viewer_shows_the_image_and_publishes_the_clicked_pixel(display, tmp_path: Path) -> None:
    url = lcm_env.unique_test_url()
    got: list[click_t] = []
    lc = lcm.LCM(url)
    lc.subscribe("BRACE_CLICKS", lambda _c, data: got.append(click_t.decode(data)))
    stop = threading.Event()
    spin = threading.Thread(
        target=lambda: [lc.handle_timeout(20) for _ in iter(stop.is_set, True)], daemon=True
    )
    spin.start()
    image = cv2.imread(str(DEMO / "image.jpg"))
    saved = tmp_path / "frames"
    proc = _brace(
        display, tmp_path, "viewer", "--images", DEMO / "image.jpg", "--lcm-url", url, "--save", saved
    )
    try:
        win = window(display, "brace viewer")
        _, ox, oy, corr = wait_drawn(display, win, image)
        assert corr > 0.9, f"the viewer does not show the image (correlation {corr:.2f})"
        xdotool(display, "mousemove", "--window", win, ox + 300, oy + 200, "key", "--window", win, "g")
        xdotool(display, "click", "1")
        end = time.monotonic() + 10
        while not got and time.monotonic() < end:
            time.sleep(0.05)
        xdotool(display, "key", "--window", win, "s")
        xdotool(display, "key", "--window", win, "q")
        stdout, _ = proc.communicate(timeout=20)
    finally:
        proc.kill()
        stop.set()
        spin.join(2)
    assert proc.returncode == 0
    frame = cv2.imread(str(saved / "frame-001.png"))  # the frame shown, saved by s
    assert f"saved {saved / 'frame-001.png'}" in stdout and frame is not None
    assert frame.shape == image.shape and np.abs(frame.astype(int) - image).mean() < 2
    assert got, "no click on BRACE_CLICKS"
    c = got[0]
    assert (abs(c.u - 300) <= 1, abs(c.v - 200) <= 1, c.button, c.key) == (True, True, 1, "g"), vars(c)
    assert (c.image_width, c.image_height) == (image.shape[1], image.shape[0])


def _train(display: str, tmp_path: Path, out: Path) -> subprocess.Popen[str]:
    return _brace(
        display, tmp_path, "bg", "train", "--images", BACKGROUND / "[0-9]*.png", "--masks", BACKGROUND / "fov.png",
        "--method", "original", "-o", out,
    )  # fmt: skip


def _threshold(model: Path) -> float:
    return float(yaml.safe_load(model.read_text())["threshold"])


def _handle(shot: np.ndarray, below: int) -> tuple[int, int]:
    """The trackbar's handle under the image: the right end of the slider's filled (blue) part."""
    part = shot[below:].astype(int)
    blue = (part[:, :, 0] > part[:, :, 2] + 40) & (part[:, :, 0] > 150)
    ys, xs = np.nonzero(blue)
    assert xs.size > 20, "no trackbar under the image"
    return int(xs.max()) + 4, below + int(np.median(ys))


def test_the_threshold_trackbar_shows_the_mask_and_its_value_is_saved(display, tmp_path: Path) -> None:
    first = cv2.imread(sorted(str(p) for p in BACKGROUND.glob("[0-9]*.png"))[0])
    auto, slid = tmp_path / "auto.yml", tmp_path / "slid.yml"
    for out, slide in ((auto, False), (slid, True)):
        proc = _train(display, tmp_path, out)
        try:
            win = window(display, TRACKBAR)
            time.sleep(1.0)
            shot = screenshot(display, win)
            ox, oy, scale, corr = locate_scaled(shot, first)
            assert corr > 0.5, f"the window does not show the preview (correlation {corr:.2f})"
            if slide:  # the handle gets the focus, Home takes the slider to its minimum (distance 0.1)
                hx, hy = _handle(shot, oy + int(first.shape[0] * scale))
                xdotool(display, "mousemove", "--window", win, hx, hy, "click", "1")
                xdotool(display, "key", "--window", win, "Home")
                time.sleep(0.5)
            xdotool(display, "key", "--window", win, "Return")
            _, stderr = proc.communicate(timeout=30)
        finally:
            proc.kill()
        assert proc.returncode == 0, stderr
    assert _threshold(slid) > 0.99 > _threshold(auto) > 0  # distance 0.1: exp(-0.005)


def test_escape_in_the_trackbar_window_writes_nothing(display, tmp_path: Path) -> None:
    out = tmp_path / "bg.yml"
    proc = _train(display, tmp_path, out)
    try:
        win = window(display, TRACKBAR)
        time.sleep(1.0)
        xdotool(display, "key", "--window", win, "Escape")
        _, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 1 and "brace: error:" in stderr and not out.exists()


def _grasp_pixels() -> list[tuple[float, float]]:
    """Fingers across the demo pen, the third contact on the cap (as tools/tests/test_label.py)."""
    d = json.loads((DEMO / "scene.json").read_text())
    h = np.array(d["camera"]["homography_table_to_image"])
    pen = next(o for o in d["objects"] if o["name"] == "pen")["outline_mm"]
    cap = next(o for o in d["objects"] if o["name"] == "pen_cap")["outline_mm"]
    n = (len(pen) - 11) // 2
    out = []
    for p in (pen[20], pen[2 * n - 1 - 20], cap[3]):
        v = h @ np.array([p[0], p[1], 1.0])
        out.append((v[0] / v[2], v[1] / v[2]))
    return out


@pytest.mark.skipif(
    importlib.util.find_spec("tkinter") is None,
    reason="brace-label's window is Tk: Python without tkinter (make setup installs python3-tk)",
)
def test_the_labelling_window_shows_the_outlines_and_g_appends_a_good_grasp(display, tmp_path: Path) -> None:
    out = tmp_path / "labels.svm"
    proc = subprocess.Popen(
        [sys.executable, "-m", "brace_tools.label", str(DEMO), "-o", str(out)],
        env=_env(display, tmp_path),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        win = window(display, "brace-label: 3 clicks, then g/b; u undo, r reset, q quit")
        # the outlines cross the middle patch the match uses (0.71 with them, 1.00 without)
        shot, ox, oy, corr = wait_drawn(display, win, cv2.imread(str(DEMO / "image.jpg")), enough=0.6)
        assert corr > 0.6, f"the labelling window does not show the scene (correlation {corr:.2f})"
        orange = (shot[:, :, 0] < 40) & (shot[:, :, 1] > 170) & (shot[:, :, 1] < 230) & (shot[:, :, 2] > 220)
        assert orange.sum() > 300, "no object outlines drawn"
        click_at(display, win, ox, oy, _grasp_pixels(), 0.2)
        xdotool(display, "key", "--window", win, "g")
        time.sleep(0.5)
        xdotool(display, "key", "--window", win, "q")
        _, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr
    lines = out.read_text().splitlines()
    assert len(lines) == 1 and lines[0].startswith("+1 "), lines
