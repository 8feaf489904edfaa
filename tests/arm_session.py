"""The emulated arm a user's session runs on: the Reactor arm file's 8 simulated AX-12 (shoulder and
elbow pairs rigidly coupled), the native emulated controller and braced on a test LCM URL; and a
hand that guides the fingertip onto a table point with the torque off (the simulator's `hand`)."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import lcm
import numpy as np
import yaml

from brace import arm_state_t, command_t, controller_status_t
from brace_tools import paths
from brace_tools.arm_file import servo_ids
from brace_tools.ax12sim.control_client import SimControl
from brace_tools.emu import Emulator
from brace_tools.emu.braced import braced_command
from brace_tools.harness.controller_setup import PAIRED_SIM_ARGS
from brace_tools.lcm_env import ensure_multicast_route, unique_test_url

REACTOR = paths.DATA / "arm" / "reactor.yaml"
CELL = paths.DATA / "calib" / "cell.yaml"
RAD_PER_UNIT = math.radians(300.0) / 1024.0  # AX-12: 300 degrees over 1024 units (ROBOTIS e-Manual)
DEMO = paths.DATA / "scenes" / "demo"


def table_to_image(table_mm: tuple[float, float], scene: Path = DEMO) -> tuple[float, float]:
    """Where the scene's camera sees a table point (the generator's ground-truth homography)."""
    import json

    h = np.array(json.loads((scene / "scene.json").read_text())["camera"]["homography_table_to_image"])
    p = h.reshape(3, 3) @ np.array([table_mm[0], table_mm[1], 1.0])
    return float(p[0] / p[2]), float(p[1] / p[2])


@dataclass
class Arm:
    """The arm file's links and servo map, and the cell's base (what the hand needs)."""

    doc: dict
    base_mm: tuple[float, float, float]

    @classmethod
    def load(cls, arm: Path = REACTOR, cell: Path = CELL) -> Arm:
        b = yaml.safe_load(cell.read_text())["arm_base"]
        return cls(yaml.safe_load(arm.read_text()), (b["x_mm"], b["y_mm"], b["theta"]))

    def ik_down(self, table_mm: tuple[float, float], z: float) -> dict[str, float]:
        """Joint angles (rad) putting the fingertip at a table point, z m above it, hand pointing down
        (the arm file's convention: 0 = straight up; elbow up)."""
        links = self.doc["links"]
        bx, by, th = self.base_mm
        dx, dy = (table_mm[0] - bx) / 1000.0, (table_mm[1] - by) / 1000.0
        x, y = math.cos(th) * dx + math.sin(th) * dy, -math.sin(th) * dx + math.cos(th) * dy
        l1, l2 = links["upper_arm"], links["forearm"]
        r, h = math.hypot(x, y), z + links["hand"] - links["base_height"]
        d = math.hypot(r, h)
        elbow = math.acos((d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2))
        shoulder = math.atan2(r, h) - math.acos((l1 * l1 + d * d - l2 * l2) / (2 * l1 * d))
        return {
            "waist": math.atan2(-x, y),
            "shoulder": shoulder,
            "elbow": elbow,
            "wrist": math.pi - shoulder - elbow,
        }

    def raw(self, angles: dict[str, float]) -> dict[int, float]:
        """Servo ID -> raw position of the first servo of each joint (a pair's second follows)."""
        out = {}
        for j in self.doc["joints"]:
            if j["name"] in angles:
                out[int(j["id"])] = j["center"] + j["direction"] * angles[j["name"]] / RAD_PER_UNIT
        return out


class ArmStack:
    """Simulator + native controller + braced, and an LCM listener of BRACE_ARM_STATE."""

    def __init__(self, log_dir: Path, arm: Path = REACTOR) -> None:
        ensure_multicast_route()
        self.url = unique_test_url()
        self.arm = Arm.load(arm)
        self.emu = Emulator("native", servo_ids(arm), sim_args=PAIRED_SIM_ARGS, log_dir=str(log_dir)).start()
        self.log = open(log_dir / "braced.log", "wb")  # noqa: SIM115
        self.braced = subprocess.Popen(
            braced_command(self.emu.link_path, self.url, arm), stdout=self.log, stderr=subprocess.STDOUT
        )
        self.sim = SimControl(self.emu.control_path)
        self.lc = lcm.LCM(self.url)
        self.last: arm_state_t | None = None
        self.lc.subscribe("BRACE_ARM_STATE", self._on)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _on(self, _: str, data: bytes) -> None:
        self.last = arm_state_t.decode(data)

    def _spin(self) -> None:
        while not self._stop:
            self.lc.handle_timeout(20)

    def wait(self, what: str, ok, timeout_s: float = 20.0) -> arm_state_t:  # noqa: ANN001
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if self.last is not None and self.last.link_up and self.last.num_joints > 0 and ok(self.last):
                return self.last
            time.sleep(0.02)
        raise AssertionError(f"braced's arm state never showed {what}; last {self.last}")

    def command(self, op: int) -> None:
        c = command_t()
        c.utime, c.op = time.time_ns() // 1000, op
        self.lc.publish("BRACE_COMMAND", c.encode())

    def torque(self, on: bool) -> None:
        self.command(command_t.TORQUE_ON if on else command_t.TORQUE_OFF)
        self.wait(f"torque {'on' if on else 'off'}", lambda s: bool(s.torque_on) == on)

    def hand_to(self, table_mm: tuple[float, float], z: float = 0.01, speed: float = 400.0) -> None:
        """Guide the fingertip onto a table point as a hand does, torque off, and wait until it rests."""
        for ident, pos in self.arm.raw(self.arm.ik_down(table_mm, z)).items():
            self.sim(cmd="hand", id=ident, pos=round(pos, 3), speed=speed)
        end = time.monotonic() + 20
        while any(s["hand"] for s in self.sim(cmd="state")["servos"]):
            assert time.monotonic() < end, "the hand did not get there"
            time.sleep(0.05)

    def stop(self) -> None:
        self._stop = True
        self._thread.join(2)
        self.sim.close()
        if self.braced.poll() is None:
            self.braced.send_signal(signal.SIGINT)
            try:
                self.braced.wait(5)
            except subprocess.TimeoutExpired:
                self.braced.kill()
                self.braced.wait()
        self.log.close()
        self.emu.stop()


@contextmanager
def arm_stack(log_dir: Path) -> Iterator[ArmStack]:
    """The emulated arm, ready (controller idle, link up) with its torque off."""
    stack = ArmStack(log_dir)
    try:
        stack.wait(
            "the controller ready",
            lambda s: s.controller_state == controller_status_t.STATE_IDLE and s.faults == 0,
            30,
        )
        stack.torque(False)
        yield stack
    finally:
        stack.stop()


# ---- brace calib capture, as a user runs it ------------------------------------------------


def pixels(marks: list[tuple[float, float]]) -> list[str]:
    return [f"{u:.2f},{v:.2f}" for u, v in map(table_to_image, marks)]


def start_capture(stack: ArmStack, out: Path, clicks: list[str], *extra: object, env: dict | None = None):
    args = [
        paths.HOST_BUILD / "brace",
        "calib",
        "capture",
        "--scene",
        DEMO,
        "-o",
        out,
        "--lcm-url",
        stack.url,
    ]
    for c in clicks:
        args += ["--click", c]
    return subprocess.Popen(
        [str(a) for a in [*args, *extra]],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def capture_headless(stack: ArmStack, out: Path, marks: list, *extra: object) -> tuple[int, str, str]:
    """The user's session: the fingertip on each mark in turn, the next once brace took the last."""
    stack.hand_to(marks[0])
    proc = start_capture(stack, out, pixels(marks), *extra)
    said = []
    try:
        for i in range(1, len(marks)):
            line = proc.stdout.readline()
            said.append(line)
            assert line.startswith(f"mark {i}:"), (line, proc.stderr.read() if not line else "")
            stack.hand_to(marks[i])
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    return proc.returncode, "".join(said) + stdout, stderr


def calib_map(calib: Path, u: float, v: float) -> tuple[float, float]:
    r = subprocess.run(
        [str(paths.HOST_BUILD / "brace"), "calib", "map", str(calib), str(u), str(v)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    x, y = r.stdout.split()
    return float(x), float(y)


def check_calibration(calib: Path, marks: list) -> None:
    """The written file holds the marks where the fingertip was, and maps the camera as the scene's
    own camera does (to the AX-12's resolution, 0.29 degrees a unit)."""
    doc = yaml.safe_load(calib.read_text())
    assert doc["kind"] == "brace-calibration" and len(doc["marks"]) == len(marks)
    for got, want in zip(doc["marks"], marks, strict=True):
        assert abs(got["table_mm"][0] - want[0]) < 3 and abs(got["table_mm"][1] - want[1]) < 3, (got, want)
    for table in [(260, 150), (200, 120), (350, 180)]:
        x, y = calib_map(calib, *table_to_image(table))
        assert abs(x - table[0]) < 3 and abs(y - table[1]) < 3, (table, x, y)


def capture_in_window(
    display: str, stack: ArmStack, out: Path, marks: list, tmp: Path, *extra: object
) -> tuple[int, str, str]:
    """The same in the window on a real X server: Enter with no marks (refused), then each mark
    touched and clicked, the window checked for the camera image and the drawn marks, Enter."""
    import cv2
    from xwindow import first_frame, screenshot, shows_image, window, xdotool

    env = {**os.environ, "DISPLAY": display, "XDG_RUNTIME_DIR": str(tmp)}
    proc = start_capture(stack, out, [], *extra, env=env)
    try:
        win = window(display, "brace calib capture")
        stack.wait("torque off", lambda s: not s.torque_on)
        shot, ox, oy = first_frame(display, win)
        corr = shows_image(shot, ox, oy, cv2.imread(str(DEMO / "image.jpg")))
        assert corr > 0.6, f"the window does not show the camera image (correlation {corr:.2f})"
        xdotool(display, "key", "--window", win, "Return")
        for m, px in zip(marks, pixels(marks), strict=True):
            stack.hand_to(m)
            time.sleep(0.4)  # held still on the mark
            u, v = (float(x) for x in px.split(","))
            xdotool(display, "mousemove", "--window", win, round(ox + u), round(oy + v), "click", "1")
        time.sleep(0.3)
        shot = screenshot(display, win)
        magenta = (shot[:, :, 0] > 200) & (shot[:, :, 1] < 60) & (shot[:, :, 2] > 200)
        assert magenta.sum() > 40 * len(marks), "the marks are not drawn"
        xdotool(display, "key", "--window", win, "Return")
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    return proc.returncode, stdout, stderr
