"""A new user's whole session on the emulated arm, as docs/walkthrough.md tells it: calibrate by
touching marks with the fingertip (torque off), train the background, pair the pen and its cap by
clicks, then plan and execute. Headless (click lists), and on a real X server (Xvfb) with every
window driven by xdotool. The spec and the calibration it wrote are checked, and the arm carries out
the plan."""

from __future__ import annotations

import json
import os
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import pytest
from arm_session import (
    DEMO,
    ArmStack,
    arm_stack,
    capture_headless,
    capture_in_window,
    check_calibration,
    table_to_image,
)
from xwindow import click_at, first_frame, locate_scaled, needs_x, screenshot, shows_image, window, xdotool

from brace import controller_status_t
from brace_tools import paths

pytestmark = pytest.mark.timeout(300)

BRACE = paths.HOST_BUILD / "brace"
BACKGROUND = paths.DATA / "scenes" / "background"
MARKS = [(180, 90), (340, 100), (300, 190), (200, 170), (380, 160)]


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ArmStack]:
    with arm_stack(tmp_path_factory.mktemp("arm")) as s:
        yield s


def _run(*args: object, env: dict | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BRACE), *map(str, args)], capture_output=True, text=True, timeout=240, env=env)


def _pair_clicks() -> list[tuple[float, float]]:
    """Where the user clicks: the pen, the cap, the pen's two points and where each goes in the cap,
    the obstacle (the demo spec's table points, seen through the scene's camera)."""
    spec = json.loads((DEMO / "spec.json").read_text())
    a, b = spec["point_pairs"]
    table = [a["inserted"], a["receiving"], a["inserted"], a["receiving"], b["inserted"], b["receiving"]]
    return [table_to_image(p) for p in [*table, spec["obstacle_table"]]]


def _train_in_window(display: str, env: dict, out: Path) -> None:
    """brace bg train with its threshold trackbar: the window shows the live mask; Enter accepts."""
    proc = subprocess.Popen(
        [str(BRACE), "bg", "train", "--images", str(BACKGROUND / "[0-9]*.png"), "--masks",
         str(BACKGROUND / "fov.png"), "--method", "original", "-o", str(out)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        win = window(display, "brace bg train: threshold (Enter accepts, Esc cancels)")
        first = cv2.imread(sorted(str(p) for p in BACKGROUND.glob("[0-9]*.png"))[0])
        time.sleep(1.0)
        _, _, _, corr = locate_scaled(screenshot(display, win), first)
        assert corr > 0.5, f"the trackbar window does not show the preview (correlation {corr:.2f})"
        xdotool(display, "key", "--window", win, "Return")
        _, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr


def _pair_in_window(display: str, env: dict, args: list) -> None:
    proc = subprocess.Popen(
        [str(BRACE), "pair", *map(str, args)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        win = window(display, "brace pair")
        shot, ox, oy = first_frame(display, win)
        assert shows_image(shot, ox, oy, cv2.imread(str(DEMO / "image.jpg"))) > 0.6
        click_at(display, win, ox, oy, _pair_clicks())
        _, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr


def _check_spec(spec: Path) -> None:
    """The clicked spec is the bundled one, to the calibration's millimetres."""
    got, want = json.loads(spec.read_text()), json.loads((DEMO / "spec.json").read_text())
    for g, w in zip(got["point_pairs"], want["point_pairs"], strict=True):
        for role in ("inserted", "receiving"):
            assert abs(g[role][0] - w[role][0]) < 3 and abs(g[role][1] - w[role][1]) < 3, (g, w)
    assert abs(got["obstacle_table"][0] - 260) < 3 and abs(got["obstacle_table"][1] - 32) < 3


@pytest.mark.parametrize("where", ["headless", pytest.param("xvfb", marks=needs_x)])
def test_a_new_users_session_calibrates_trains_pairs_and_assembles(
    where: str, stack: ArmStack, tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    calib, bg, spec, out = (
        tmp_path / "calib.yml",
        tmp_path / "bg.yml",
        tmp_path / "spec.json",
        tmp_path / "run",
    )
    stack.wait("the controller idle", lambda s: s.controller_state == controller_status_t.STATE_IDLE)
    if where == "xvfb":
        display = request.getfixturevalue("display")
        env = {**os.environ, "DISPLAY": display, "XDG_RUNTIME_DIR": str(tmp_path)}
        rc, stdout, stderr = capture_in_window(display, stack, calib, MARKS, tmp_path, "--torque-off")
        stack.wait("the torque back on after --torque-off", lambda s: s.torque_on)
    else:
        env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
        stack.torque(False)  # what --torque-off does; the hand needs it before brace starts
        rc, stdout, stderr = capture_headless(stack, calib, MARKS)
    assert rc == 0, stderr
    assert "leave-one-out over 5 marks" in stdout
    check_calibration(calib, MARKS)

    if where == "xvfb":
        _train_in_window(display, env, bg)
    else:
        r = _run(
            "bg", "train", "--images", BACKGROUND / "[0-9]*.png", "--masks", BACKGROUND / "fov.png", "-o", bg
        )
        assert r.returncode == 0, r.stderr

    pair = ["--scene", DEMO, "--bg", bg, "--calib", calib, "-o", spec]
    if where == "xvfb":
        _pair_in_window(display, env, pair)
    else:
        clicks = [a for u, v in _pair_clicks() for a in ("--click", f"{u:.2f},{v:.2f}")]
        r = _run("pair", *pair, *clicks, env=env)
        assert r.returncode == 0, r.stderr
    _check_spec(spec)

    r = _run(
        "run", "--scene", DEMO, "--bg", bg, "--calib", calib, "--spec", spec, "--lcm-url", stack.url,
        "--execute", "--out", out, env=env,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    run = json.loads((out / "run.json").read_text())
    assert run["executed"] is True and run["status"] == "done", run
