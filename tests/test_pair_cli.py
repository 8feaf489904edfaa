"""`brace pair`, headless: the clicks of a user pairing the demo scene's pen and cap (the image points
of the bundled spec's table points, through the calibration) give back that spec, which `brace run`
plans; bad clicks are refused naming the click and why, and nothing is written. And its window on a
real X server (Xvfb), driven by xdotool as a user's mouse and keys: the window shows the image with
the overlay (checked on a screenshot), the clicks write the spec, q quits without writing."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import cv2
import pytest
from xwindow import click_at, first_frame, needs_x, shows_image, window, xdotool

from brace_tools import lcm_env, paths
from brace_tools.bench.e2e import prepared_inputs

DEMO = paths.DATA / "scenes" / "demo"


def _brace(*args: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(paths.HOST_BUILD / "brace"), *map(str, args)], capture_output=True, text=True, timeout=120
    )


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    return prepared_inputs(tmp_path_factory.mktemp("pair"))


def _pixel(calib: Path, xy: list[float]) -> str:
    r = _brace("calib", "map", calib, "--inverse", xy[0], xy[1])
    assert r.returncode == 0, r.stderr
    u, v = r.stdout.split()
    return f"{float(u):.2f},{float(v):.2f}"


def _user_clicks(calib: Path) -> list[str]:
    """Inserted object, receiving object, both correspondences, the obstacle: as a user would."""
    spec = json.loads((DEMO / "spec.json").read_text())
    a, b = spec["point_pairs"]
    table = [a["inserted"], a["receiving"], a["inserted"], a["receiving"], b["inserted"], b["receiving"]]
    return [_pixel(calib, p) for p in table + [spec["obstacle_table"]]]


def _pair(bg: Path, calib: Path, out: Path, clicks: list[str], *extra: object):
    args = ["pair", "--scene", DEMO, "--bg", bg, "--calib", calib, "-o", out, *extra]
    for c in clicks:
        args += ["--click", c]
    return _brace(*args)


def test_clicks_give_the_bundled_spec_and_brace_run_plans_it(inputs, tmp_path: Path) -> None:
    bg, calib = inputs
    out = tmp_path / "spec.json"
    r = _pair(bg, calib, out, _user_clicks(calib))
    assert r.returncode == 0, r.stderr
    assert "insert 3 into 4, obstacle 5" in r.stdout
    got, want = json.loads(out.read_text()), json.loads((DEMO / "spec.json").read_text())
    for g, w in zip(got["point_pairs"], want["point_pairs"], strict=True):
        for role in ("inserted", "receiving"):
            assert abs(g[role][0] - w[role][0]) < 0.5 and abs(g[role][1] - w[role][1]) < 0.5, (g, w)
    assert (tmp_path / "spec.png").stat().st_size > 10_000  # the picture of the pairing
    run = _brace(
        "run", "--scene", DEMO, "--bg", bg, "--calib", calib, "--spec", out,
        "--lcm-url", lcm_env.unique_test_url(), "--out", tmp_path / "run",
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert json.loads((tmp_path / "run" / "plan.json").read_text())["segments"]


def test_the_suggestion_is_taken_by_accept(inputs, tmp_path: Path) -> None:
    bg, calib = inputs
    r = _pair(bg, calib, tmp_path / "s.json", [], "--suggest", "--accept", "--obstacle-table", "260,32")
    assert r.returncode == 0, r.stderr
    assert "suggestion: insert 3 into 4" in r.stdout
    assert len(json.loads((tmp_path / "s.json").read_text())["point_pairs"]) == 2


@pytest.mark.parametrize(
    ("case", "says"),
    [
        ("outside", "--click 1 (100.0,100.0), asked to click the inserted object"),
        ("twice", "object 3 is already chosen (inserted); click another object as the receiving object"),
        ("not rigid", "no rigid motion matches these points"),
        ("too few", "the clicks stop before the pairing is complete (next: click the obstacle"),
    ],
)
def test_bad_clicks_are_refused_and_nothing_is_written(inputs, tmp_path: Path, case: str, says: str) -> None:
    bg, calib = inputs
    good = _user_clicks(calib)
    clicks = {
        "outside": ["100,100"],
        "twice": [good[0], good[0]],
        "not rigid": good[:5] + ["628,540"],  # on the cap, but 35 mm from the first target
        "too few": good[:6],
    }[case]
    out = tmp_path / "spec.json"
    r = _pair(bg, calib, out, clicks)
    assert r.returncode == 1, r.stdout
    assert says in r.stderr and "nothing written" in r.stderr
    assert not out.exists() and not (tmp_path / "spec.png").exists()


# ---- the window ----------------------------------------------------------------------------


def _start(disp: str, bg: Path, calib: Path, out: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [str(paths.HOST_BUILD / "brace"), "pair", "--scene", str(DEMO), "--bg", str(bg), "--calib", str(calib),
         "-o", str(out)],
        env={**os.environ, "DISPLAY": disp, "XDG_RUNTIME_DIR": str(out.parent)},
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


@needs_x
def test_the_window_shows_the_overlay_and_clicks_write_the_spec(display, inputs, tmp_path: Path) -> None:
    bg, calib = inputs
    out = tmp_path / "spec.json"
    proc = _start(display, bg, calib, out)
    try:
        win = window(display, "brace pair")
        shot, ox, oy = first_frame(display, win)
        # the image: the scene's frame under the overlay (background dimmed, objects tinted)
        corr = shows_image(shot, ox, oy, cv2.imread(str(DEMO / "image.jpg")))
        assert corr > 0.6, f"the window does not show the scene image (correlation {corr:.2f})"
        yellow = (shot[:, :, 2] > 200) & (shot[:, :, 1] > 200) & (shot[:, :, 0] < 80)
        assert yellow.sum() > 200, "no component ids drawn"
        click_at(display, win, ox, oy, [tuple(float(x) for x in c.split(",")) for c in _user_clicks(calib)])
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr
    assert "insert 3 into 4, obstacle 5" in stdout
    spec = json.loads(out.read_text())
    assert len(spec["point_pairs"]) == 2 and "obstacle_table" in spec


@needs_x
def test_q_quits_without_writing(display, inputs, tmp_path: Path) -> None:
    bg, calib = inputs
    out = tmp_path / "spec.json"
    proc = _start(display, bg, calib, out)
    try:
        win = window(display, "brace pair")
        first_frame(display, win)
        xdotool(display, "key", "--window", win, "q")
        _, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 1 and "pairing cancelled; nothing written" in stderr
    assert not out.exists() and not (tmp_path / "spec.png").exists()


def test_brace_run_interactive_plans_what_the_clicks_say(inputs, tmp_path: Path) -> None:
    bg, calib = inputs
    args = ["run", "--scene", DEMO, "--bg", bg, "--calib", calib, "--lcm-url", lcm_env.unique_test_url()]
    args += ["--out", tmp_path / "run"]
    for c in _user_clicks(calib):
        args += ["--click", c]
    r = _brace(*args)
    assert r.returncode == 0, r.stderr
    spec = json.loads((tmp_path / "run" / "spec.json").read_text())
    assert len(spec["point_pairs"]) == 2
    assert (tmp_path / "run" / "pairing.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "run" / "plan.json").read_text())["segments"]
    both = _brace(*args[:-2], "--spec", DEMO / "spec.json")
    assert both.returncode == 2 and "leave out --spec" in both.stderr
