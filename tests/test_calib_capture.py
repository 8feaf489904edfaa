"""`brace calib capture` on the emulated arm: a hand (the simulator's) guides the fingertip onto
marks on the table with the torque off, braced reports the joint angles, and the clicks of the same
marks in the camera image (where the demo scene's camera sees them) give a calibration that maps
the camera like the scene's own; too few marks, marks in a line, torque on and a moving arm are
refused and nothing is written. Headless, and in its window on a real X server."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import lcm
import pytest
from arm_session import (
    DEMO,
    ArmStack,
    arm_stack,
    capture_headless,
    capture_in_window,
    check_calibration,
    pixels,
    start_capture,
)
from xwindow import needs_x

from brace import click_t
from brace_tools import paths
from brace_tools.lcm_env import unique_test_url

pytestmark = pytest.mark.timeout(180)

# Marks on the demo sheet (table mm) in the Reactor's reach from the cell's base (260, -40).
MARKS = [(180, 90), (340, 100), (300, 190), (200, 170), (260, 140), (380, 160)]


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ArmStack]:
    with arm_stack(tmp_path_factory.mktemp("arm")) as s:
        yield s


def test_touching_six_marks_writes_a_calibration_that_maps_like_the_camera(stack, tmp_path: Path) -> None:
    out = tmp_path / "calib.yml"
    rc, stdout, stderr = capture_headless(stack, out, MARKS)
    assert rc == 0, stderr
    assert "mark 6: pixel" in stdout and "leave-one-out over 6 marks" in stdout, stdout
    rms = float(stdout.split("image->table rms ")[1].split(" mm")[0])
    assert rms < 3.0, stdout
    assert f"wrote {out}" in stdout
    check_calibration(out, MARKS)


@pytest.mark.parametrize(
    ("marks", "says"),
    [
        (MARKS[:3], "3 marks (a calibration needs at least 4); touch and click more marks"),
        ([(180, 100), (240, 130), (300, 160), (360, 190)], "the marks lie in a line on the table"),
    ],
    ids=["fewer than four", "in a line"],
)
def test_too_few_marks_and_marks_in_a_line_write_nothing(stack, tmp_path: Path, marks, says: str) -> None:
    out = tmp_path / "calib.yml"
    rc, _, stderr = capture_headless(stack, out, marks)
    assert rc == 1 and says in stderr and "nothing written" in stderr, stderr
    assert not out.exists()


def test_a_reading_while_the_torque_is_on_is_refused(stack, tmp_path: Path) -> None:
    out = tmp_path / "calib.yml"
    stack.torque(True)
    try:
        proc = start_capture(stack, out, pixels(MARKS[:4]))
        _, stderr = proc.communicate(timeout=30)
    finally:
        stack.torque(False)
    assert proc.returncode == 1 and "mark 1: the arm's torque is on" in stderr and "TORQUE_OFF" in stderr, (
        stderr
    )
    assert not out.exists()


def test_a_reading_while_the_arm_moves_is_refused(stack, tmp_path: Path) -> None:
    out = tmp_path / "calib.yml"
    stack.sim(cmd="hand", id=1, pos=700, speed=25)  # the waist turns slowly through the whole wait
    try:
        proc = start_capture(stack, out, pixels(MARKS[:4]), "--wait", "2")
        _, stderr = proc.communicate(timeout=30)
    finally:
        stack.hand_to(MARKS[0], speed=1000)
    assert proc.returncode == 1 and "mark 1: the arm is moving (waist moving at" in stderr, stderr
    assert "hold the fingertip still" in stderr and not out.exists()


@needs_x
def test_the_window_shows_the_image_and_marks_and_enter_writes(display, stack, tmp_path: Path) -> None:
    out = tmp_path / "calib.yml"
    rc, stdout, stderr = capture_in_window(display, stack, out, MARKS[:5], tmp_path)
    assert rc == 0, stderr
    assert "brace: refused: not written: 0 marks (a calibration needs at least 4)" in stderr
    assert "mark 5: pixel" in stdout and "leave-one-out over 5 marks" in stdout
    check_calibration(out, MARKS[:5])


def test_clicks_from_brace_clicks_are_read_on_arrival_and_a_moving_arm_is_refused(
    stack, tmp_path: Path
) -> None:
    """--lcm-clicks: the clicks of a brace viewer (here published by the test) on BRACE_CLICKS."""
    out = tmp_path / "calib.yml"
    h, w = cv2.imread(str(DEMO / "image.jpg")).shape[:2]
    lc = lcm.LCM(stack.url)

    def click(px: str) -> None:
        c = click_t()
        c.utime, c.source, c.image_width, c.image_height = time.time_ns() // 1000, "camera:0", w, h
        c.u, c.v = (float(x) for x in px.split(","))
        c.button, c.key = 1, ""
        lc.publish("BRACE_CLICKS", c.encode())

    proc = start_capture(stack, out, [], "--lcm-clicks", "5")
    try:
        assert "waiting for 5 clicks on BRACE_CLICKS" in proc.stdout.readline()
        stack.sim(cmd="hand", id=1, pos=650, speed=25)  # the waist turning slowly
        time.sleep(0.6)
        click(pixels(MARKS[:1])[0])
        refused = proc.stderr.readline()
        assert refused.startswith("brace: refused: mark not taken: the arm is moving (waist moving at"), (
            refused
        )
        for i, (m, px) in enumerate(zip(MARKS[:5], pixels(MARKS[:5]), strict=True)):
            stack.hand_to(m)
            time.sleep(0.5)  # held still on the mark
            click(px)
            line = proc.stdout.readline()
            assert line.startswith(f"mark {i + 1}: pixel"), line
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr
    assert "leave-one-out over 5 marks" in stdout
    check_calibration(out, MARKS[:5])


@pytest.mark.parametrize(
    ("args", "rc", "says"),
    [
        (["--click", "2000,100"], 2, "--click 2000,100 is outside the 1280x800 image"),
        (["--lcm-clicks", "2"], 2, "--lcm-clicks N takes 4 to 100 marks from BRACE_CLICKS"),
        (
            ["--click", "100,100", "--wait", "1"],
            1,
            "mark 1: no BRACE_ARM_STATE from braced yet; start braced",
        ),
    ],
    ids=["click outside the image", "too few lcm clicks", "no braced"],
)
def test_bad_command_lines_and_a_missing_braced_write_nothing(
    tmp_path: Path, args: list, rc: int, says: str
) -> None:
    out = tmp_path / "calib.yml"
    r = subprocess.run(
        [str(paths.HOST_BUILD / "brace"), "calib", "capture", "--scene", str(DEMO), "-o", str(out),
         "--lcm-url", unique_test_url(), *args],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == rc and says in r.stderr and "brace: error:" in r.stderr, r.stderr
    assert not out.exists()
