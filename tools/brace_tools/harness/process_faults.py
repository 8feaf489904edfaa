"""Process faults on the controller side: the host killed mid-move (the firmware's watchdog stops
the arm; how long until the simulated servos are at rest, and what the next host sees) and the
native controller killed and restarted mid-move on the same bus (how the host learns of it)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

from brace import command_t, controller_status_t

from .. import paths
from ..ax12sim.control_client import SimControl
from ..emu import Emulator
from ..link.client import ControllerClient, LinkError, fault_names
from ..linkproxy import LinkProxy
from .controller_setup import move_under_way, ready
from .moving_host import LONG_MOVE

S = controller_status_t


@dataclass
class WatchdogResult:
    watchdog_ms: int
    still_s: float = float("nan")  # host killed -> every simulated servo at rest
    faults: int = 0  # what the controller shows to the next host
    short_of_target_rad: float = 0.0  # it stopped; it did not finish the move
    reason: str = ""


def _sim_positions(sim: SimControl) -> list[float]:
    return [float(sv["position"]) for sv in sim(cmd="state")["servos"]]


def _moved(a: list[float], b: list[float]) -> bool:
    return max(abs(x - y) for x, y in zip(a, b)) >= 0.5  # half a position unit


def _sim_moving(sim: SimControl, dt_s: float = 0.02) -> bool:
    """Whether any simulated servo moves more than half a position unit in dt_s."""
    a = _sim_positions(sim)
    time.sleep(dt_s)
    return _moved(a, _sim_positions(sim))


def _time_until_still(sim: SimControl, t0: float, watchdog_s: float, timeout_s: float) -> float | None:
    """Seconds from t0 until the simulated servos came to rest, or None if they never did.

    At rest: no servo moves half a unit over at least 100 ms. A simulator that is not scheduled
    for a while looks just as still, so the rest must also last until the watchdog must have fired
    (t0 + watchdog + 0.25 s); a servo that moves again before then was not at rest."""
    window: list[tuple[float, list[float]]] = []
    while time.monotonic() - t0 < timeout_s:
        window.append((time.monotonic(), _sim_positions(sim)))  # every sample since the last move
        start, first = window[0]
        if any(_moved(pos, first) for _, pos in window[1:]):
            window = window[-1:]
        elif window[-1][0] - start >= 0.1 and window[-1][0] >= t0 + watchdog_s + 0.25:
            return start - t0
        time.sleep(0.02)
    return None


def measure_host_killed(emu: Emulator, watchdog_ms: int = 200, timeout_s: float = 5.0) -> WatchdogResult:
    """Kill the host (SIGKILL) mid-move; time until the simulated servos are at rest (the
    controller's watchdog stops the arm); then a new host sees FAULT_WATCHDOG."""
    res = WatchdogResult(watchdog_ms)
    host = subprocess.Popen(
        [sys.executable, "-m", "brace_tools.harness.moving_host", emu.link_path, str(watchdog_ms)],
        stdout=subprocess.PIPE,
        text=True,
    )
    sim = SimControl(emu.control_path)
    try:
        line = host.stdout.readline() if host.stdout else ""
        if line.strip() != "MOVING":
            res.reason = f"the host process did not start the move (said {line!r}, exit {host.poll()})"
            return res
        if not _sim_moving(sim):
            res.reason = "the servos were not moving when the host was killed"
            return res
        t0 = time.monotonic()
        host.kill()
        host.wait()
        still_s = _time_until_still(sim, t0, watchdog_ms / 1000, timeout_s)
        if still_s is None:
            res.reason = f"the servos were still moving {timeout_s:g} s after the host was killed"
            return res
        res.still_s = still_s
        with ControllerClient.open(emu.link_path) as c:
            c.hello()
            st = c.wait_status(2.0)
            res.faults = st.faults
            res.short_of_target_rad = abs(st.position[0] - LONG_MOVE[0])
        res.reason = (
            "stopped by the watchdog"
            if res.faults & S.FAULT_WATCHDOG
            else f"stopped, but the controller shows {fault_names(res.faults)}, not watchdog"
        )
    finally:
        if host.poll() is None:
            host.kill()
            host.wait()
        sim.close()
    return res


@dataclass
class RestartResult:
    detect_s: float = float("nan")  # controller killed -> the host client's LinkError
    how: str = ""  # what told the host
    boot_ids: tuple[int, int] = (0, 0)
    after: controller_status_t | None = None
    reason: str = ""


def _start_firmware(bus_path: str) -> tuple[subprocess.Popen, str]:
    exe = paths.FIRMWARE_HOST_BUILD / "brace-fw-emu"
    proc = subprocess.Popen(
        [str(exe), "--bus", bus_path, "--link", "pty"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    line = proc.stdout.readline().strip() if proc.stdout else ""
    if not line.startswith("LINK="):
        proc.kill()
        raise RuntimeError(f"restarted brace-fw-emu printed {line!r}, not LINK=")
    return proc, line.split("=", 1)[1]


def measure_controller_restart(emu: Emulator, timeout_s: float = 5.0) -> RestartResult:
    """Mid-move, kill the native controller and start a new one on the same simulated bus; the
    host keeps its port (the proxy is re-pointed at the new pty, as a serial line stays put across a
    reset). Time until the host client learns of the reset, and what it sees after a new hello."""
    res = RestartResult()
    new_fw: subprocess.Popen | None = None
    with LinkProxy(emu.link_path) as proxy, ControllerClient.open(proxy.path) as c:
        first = c.hello()
        ready(c)
        c.queue_segment(c.segment(LONG_MOVE, min_duration=4.0))
        c.command(command_t.START)
        c.wait_status(5.0, move_under_way)
        try:
            fw = emu.process("firmware")
            t0 = time.monotonic()
            os.killpg(fw.pid, signal.SIGKILL)
            fw.wait()
            new_fw, link = _start_firmware(emu.bus_path)
            proxy.retarget(link)
            while time.monotonic() - t0 < timeout_s:
                try:
                    c.pump(0.01)
                except LinkError as e:
                    res.detect_s = time.monotonic() - t0
                    res.how = str(e)
                    break
            else:
                res.reason = f"the host noticed nothing within {timeout_s:g} s"
                return res
            second = c.hello()
            res.boot_ids = (first.boot_id, second.boot_id)
            res.after = c.wait_status(2.0)
            res.reason = "detected"
        finally:
            if new_fw is not None:
                os.killpg(new_fw.pid, signal.SIGTERM)
                new_fw.wait(timeout=3)
    return res
