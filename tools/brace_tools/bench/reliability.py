"""Reliability benchmark (`make bench`): what the emulated controller does under faults.

- Link: the native emulated controller behind brace-linkproxy at 1% byte corruption and 1% byte
  drops (both directions, seeded, from the first byte: handshake included); a long run of tiny
  segments through ControllerClient.run_segments, and the same as one BRACE_PLAN through braced;
  segments sent, executed (the firmware's segments_done / last_done_segment, read at the end over the
  same faulty line with STATUS, which link v2 answers reliably), duplicated, lost, and the
  retransmissions and rejected frames on both ends.
- Bus: the simulator's fault injection (lost replies, corrupted checksums, a servo unplugged
  mid-move, overload on one joint, low voltage): time from injection to the controller reporting the
  fault (controller_fault_t) and to motion stopped (every joint's velocity ~0), and recovery after
  CLEAR_FAULTS.
- Process: the host goes silent mid-plan (watchdog: time to the fault and to rest), and the
  controller is restarted mid-plan (how the host learns of it).
- Fuzzing: executions per target of the last `make fuzz` (firmware/build/fuzz/summary.json, and the
  host's file parsers in host/build-fuzz/summary.json).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from brace import (
    arm_state_t,
    command_t,
    controller_status_t,
    joint_config_t,
    link_stats_t,
    plan_status_t,
    plan_t,
    segment_t,
)

from .. import paths
from ..ax12sim.control_client import SimControl
from ..emu import EMULATED_WATCHDOG_MS, Emulator
from ..emu.braced import BRACED, braced_command
from ..link.client import ControllerClient, LinkError, blank, fault_names
from ..linkproxy import LinkFaults, LinkProxy
from . import format_table

HEADER = ("reliability", "outcome", "detail")
S = controller_status_t
STEP_RAD = 0.005  # tiny moves: one or two AX-12 position units
STILL_RAD_S = 0.05  # "motion stopped": every joint slower than this
FUZZ_SUMMARY = paths.FIRMWARE / "build" / "fuzz" / "summary.json"
HOST_FUZZ_SUMMARY = paths.ROOT / "host" / "build-fuzz" / "summary.json"
# Fast tiny moves: acceleration and jerk limits raised so that a 0.005 rad step takes ~45 ms
# (stock limits: ~95 ms); the run is about the link, and 2,000 steps should not take 4 minutes.
FAST = {"max_acceleration": [100.0] * 5 + [0.0] * 3, "max_jerk": [2000.0] * 5 + [0.0] * 3}


# ---- helpers shared with tests/test_reliability_*.py -------------------------------------------


def stock_config(**overrides: Any) -> joint_config_t:
    """The firmware's default joint configuration (firmware/core/joint_config.c: 5 joints on IDs 1-5,
    0 rad = position 512, the AX-12's full 300 degree range, 4 rad/s, 20 rad/s^2, 200 rad/s^3,
    200 Hz control, 100 Hz telemetry, the emulated controller's 1 s watchdog), with fields replaced
    by overrides."""
    cfg = blank(joint_config_t)
    cfg.utime = time.time_ns() // 1000
    cfg.num_joints = 5
    cfg.servo_id = bytes([1, 2, 3, 4, 5, 0, 0, 0])
    half_range = math.radians(512 * 300.0 / 1024.0)
    cfg.center = [512] * 5 + [0] * 3
    cfg.direction = [1] * 5 + [0] * 3
    cfg.min_position = [-half_range] * 5 + [0.0] * 3
    cfg.max_position = [math.radians(511 * 300.0 / 1024.0)] * 5 + [0.0] * 3
    cfg.max_velocity = [4.0] * 5 + [0.0] * 3
    cfg.max_acceleration = [20.0] * 5 + [0.0] * 3
    cfg.max_jerk = [200.0] * 5 + [0.0] * 3
    cfg.control_hz, cfg.telemetry_hz, cfg.watchdog_ms = 200, 100, EMULATED_WATCHDOG_MS
    cfg.estop_mode = joint_config_t.ESTOP_HOLD
    cfg.return_delay = 0
    cfg.status_return_level = 1
    for k, v in overrides.items():
        setattr(cfg, k, v)
    return cfg


def ready(c: ControllerClient) -> controller_status_t:
    """After hello: clear what the boot scan raised on a busy machine (a servo that answered late is
    re-pinged by CLEAR_FAULTS), torque on; returns a fault-free status. Reads the status reliably
    (STATUS), so it works on a line that telemetry datagrams rarely cross."""
    st = c.read_status()
    if st.faults:
        c.command(command_t.CLEAR_FAULTS)
        st = c.read_status()
    c.command(command_t.TORQUE_ON)
    return st


def hello_through(c: ControllerClient, attempts: int = 5) -> None:
    """Handshake, again if an attempt fails (on a bad line a hello can be broken by a stale frame)."""
    for k in range(attempts):
        try:
            c.hello()
            return
        except LinkError:
            if k == attempts - 1:
                raise


def tiny_segments(c: ControllerClient, n: int, first_id: int = 1) -> list:
    segs = []
    for k in range(n):
        s = c.segment([STEP_RAD if k % 2 == 0 else -STEP_RAD, 0.0, 0.0, 0.0, 0.0], min_duration=0.01)
        s.segment_id = first_id + k
        segs.append(s)
    return segs


def still(st: controller_status_t) -> bool:
    return all(abs(v) < STILL_RAD_S for v in st.velocity[: st.num_joints])


# ---- link ------------------------------------------------------------------------------------------


@dataclass
class LinkRun:
    segments: int
    ok: bool = False
    reason: str = ""
    status: controller_status_t | None = None
    elapsed_s: float = 0.0
    in_order: bool = True
    order_violations: list[tuple[int, int]] = field(default_factory=list)
    host_retransmits: int = 0
    host_counters: dict[str, int] = field(default_factory=dict)
    proxy: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def executed(self) -> int:
        return self.status.segments_done if self.status else 0

    def summary(self) -> str:
        st = self.status
        if st is None:
            return self.reason
        return (
            f"sent {self.segments}, executed {st.segments_done}, last {st.last_done_segment}, "
            f"duplicated {max(0, st.segments_done - max(0, st.last_done_segment))}, "
            f"lost {max(0, self.segments - st.segments_done)}; retransmits host {self.host_retransmits} / "
            f"controller {st.retransmits}; controller rejected crc {st.rx_crc_errors}, cobs "
            f"{st.rx_cobs_errors}, size {st.rx_size_errors}, duplicates {st.rx_duplicates}, out of order "
            f"{st.rx_out_of_order}; host rejected crc {self.host_counters.get('rx_crc_errors', 0)}, cobs "
            f"{self.host_counters.get('rx_cobs_errors', 0)}, size {self.host_counters.get('rx_size_errors', 0)}; "
            f"{self.elapsed_s:.1f} s"
        )


def run_segments_through_proxy(
    emu: Emulator,
    segments: int,
    faults: LinkFaults,
    seed: int,
    timeout_s: float | None = None,
    progress: bool = False,
    fragment: int | None = None,
) -> LinkRun:
    """Through the faulty line from the first byte: handshake, configuration, `segments` tiny segments,
    and the firmware's counters read at the end over the same line (STATUS, answered reliably)."""
    run = LinkRun(segments)
    with (
        LinkProxy(emu.link_path, faults, seed=seed) as proxy,
        ControllerClient.open(proxy.path, fragment) as c,
    ):
        start = time.monotonic()
        bar = tqdm(total=segments, desc="segments", disable=not progress, unit="seg")

        def watch(st: controller_status_t) -> None:
            # every status: executed so far == id of the last executed (ids 1..N, in order)
            if st.segments_done > 0 and st.segments_done != st.last_done_segment:
                run.in_order = False
                run.order_violations.append((st.segments_done, st.last_done_segment))
            if st.segments_done > bar.n:
                bar.update(st.segments_done - bar.n)

        try:
            hello_through(c)
            c.configure(stock_config(**FAST))  # the emulated controller's watchdog, fast tiny moves
            ready(c)
            c.on_status = watch
            result = c.run_segments(
                tiny_segments(c, segments), timeout_s=timeout_s or 60.0 + 0.5 * segments, tolerance_rad=0.02
            )
            run.ok, run.reason = result.ok, result.reason
        except LinkError as e:
            run.ok, run.reason = False, f"{type(e).__name__}: {e}"
        if c.faults:
            run.reason += "; faults reported: " + ", ".join(
                f"{fault_names(f.fault)} (joint {f.joint}, servo {f.servo_id}, detail {f.detail})"
                for f in c.faults
            )
        run.elapsed_s = time.monotonic() - start
        bar.close()
        try:
            run.status = c.read_status()  # still through the faults
            watch(run.status)
        except LinkError as e:
            run.reason += f"; no status after the run ({e})"
        c.on_status = None
        run.host_counters = c.link.session.all_counters()
        run.host_retransmits = run.host_counters.get("retransmits", 0)
        run.proxy = proxy.counters()
    return run


@dataclass
class BracedRun:
    segments: int
    outcome: str = ""  # braced's final plan status (DONE / FAILED: reason)
    ok: bool = False
    elapsed_s: float = 0.0
    status: controller_status_t | None = None
    link: link_stats_t | None = None  # braced's last BRACE_LINK_STATS
    proxy: dict[str, dict[str, int]] = field(default_factory=dict)
    log: str = ""


def _arm_file(dir: Path) -> Path:
    """data/arm/pincher.yaml with the link runs' fast tiny moves (as FAST for the Python client)."""
    text = (paths.ROOT / "data" / "arm" / "pincher.yaml").read_text()
    text = re.sub(r"amax: [0-9.]+", "amax: 100.0", text)
    text = re.sub(r"jmax: [0-9.]+", "jmax: 2000.0", text)
    out = dir / "arm.yaml"
    out.write_text(text)
    return out


def _tiny_plan(plan_id: int, segments: int) -> plan_t:
    p = plan_t()
    p.utime = time.time_ns() // 1000
    p.plan_id = plan_id
    p.name = f"reliability {segments} tiny segments"
    p.num_joints = 5
    p.joint_names = ["waist", "shoulder", "elbow", "wrist", "gripper"]
    p.segments = []
    for k in range(segments):
        s = segment_t()
        s.segment_id = k
        s.num_joints = 5
        s.position = [STEP_RAD if k % 2 == 0 else -STEP_RAD] + [0.0] * 7
        s.max_velocity, s.max_acceleration, s.max_jerk = [0.0] * 8, [0.0] * 8, [0.0] * 8
        s.min_duration = 0.01
        p.segments.append(s)
    p.num_segments = segments
    p.num_steps, p.step_names, p.step_first_segment = 1, ["tiny moves"], [0]
    return p


# Plans of this many segments: a 2,000-segment plan_t is 314 KB, which LCM sends as one UDP burst
# that the kernel's default receive buffer drops (LCM warns about it on this machine); 100 segments
# (16 KB) arrive. braced numbers the controller's segment ids on from plan to plan, so the firmware's
# segments_done / last_done_segment still check all of them, once and in order.
BRACED_PLAN_SEGMENTS = 100


def run_plan_through_braced(
    emu: Emulator,
    segments: int,
    faults: LinkFaults,
    seed: int,
    timeout_s: float | None = None,
    progress: bool = False,
) -> BracedRun:
    """braced on brace-linkproxy (faults from the first byte) with the emulated controller's 1 s watchdog;
    `segments` tiny segments as consecutive BRACE_PLANs of BRACED_PLAN_SEGMENTS; then braced is stopped
    and the firmware's counters are read over the same faulty line (a new session: STATUS, answered
    reliably)."""
    import lcm  # only this run needs it

    from ..lcm_env import ensure_multicast_route, unique_test_url

    ensure_multicast_route()
    url = unique_test_url()
    braced = BRACED
    run = BracedRun(segments)
    if not braced.exists():
        run.outcome = f"not run: {braced} is missing (make host)"
        return run
    done = threading.Event()
    heard = threading.Event()
    final: list[plan_status_t] = []
    current = [0]  # the plan id being run
    base = [0]  # segments done by the plans before it
    stats: list[link_stats_t] = []
    ready = threading.Event()

    def on_arm(_: str, data: bytes) -> None:
        m = arm_state_t.decode(data)
        if m.link_up and m.controller_state == controller_status_t.STATE_IDLE and m.faults == 0:
            ready.set()

    bar = tqdm(total=segments, desc="braced segments", disable=not progress, unit="seg")

    def on_status(_: str, data: bytes) -> None:
        m = plan_status_t.decode(data)
        if m.plan_id == current[0]:
            heard.set()
            bar.update(max(0, base[0] + m.segments_done - bar.n))
            if m.state in (plan_status_t.DONE, plan_status_t.FAILED, plan_status_t.REJECTED):
                final.append(m)
                done.set()

    lc = lcm.LCM(url)
    lc.subscribe("BRACE_PLAN_STATUS", on_status)
    lc.subscribe("BRACE_LINK_STATS", lambda _, d: stats.append(link_stats_t.decode(d)))
    lc.subscribe("BRACE_ARM_STATE", on_arm)
    stop = threading.Event()
    spin = threading.Thread(
        target=lambda: [lc.handle_timeout(20) for _ in iter(stop.is_set, True)], daemon=True
    )
    spin.start()
    with (
        tempfile.TemporaryDirectory(prefix="brace-rel-") as tmp,
        LinkProxy(emu.link_path, faults, seed=seed) as proxy,
    ):
        log = Path(tmp) / "braced.log"
        with log.open("w") as fh:
            proc = subprocess.Popen(
                braced_command(proxy.path, url, _arm_file(Path(tmp)))
                + ["--connect-timeout", "60", "--ledger", "none"],
                stdout=fh,
                stderr=subprocess.STDOUT,
            )
        try:
            start = time.monotonic()
            ready.wait(60.0)  # braced: link up, controller idle, no faults
            end = start + (timeout_s or 120.0 + 0.5 * segments)
            run.ok, run.outcome = True, "DONE"
            for first in range(0, segments, BRACED_PLAN_SEGMENTS):
                n = min(BRACED_PLAN_SEGMENTS, segments - first)
                current[0], base[0] = 9001 + first // BRACED_PLAN_SEGMENTS, first
                done.clear()
                heard.clear()
                plan = _tiny_plan(current[0], n).encode()
                while not heard.is_set() and time.monotonic() < end:  # a lost datagram: publish again
                    lc.publish("BRACE_PLAN", plan)  # (a repeat is a DUPLICATE)
                    heard.wait(2.0)
                done.wait(max(0.0, end - time.monotonic()))
                f = final[-1] if final and done.is_set() else None
                if f is None or f.state != plan_status_t.DONE:
                    run.ok = False
                    run.outcome = f"plan {current[0] - 9000} of {-(-segments // BRACED_PLAN_SEGMENTS)}: " + (
                        f"state {f.state}: {f.reason}" if f else "no final plan status (timed out)"
                    )
                    break
            run.elapsed_s = time.monotonic() - start
            run.link = stats[-1] if stats else None
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            stop.set()
            spin.join(2)
            bar.close()
            run.log = log.read_text(errors="replace")[-2000:]
        with ControllerClient.open(proxy.path) as c:  # the firmware's own counters, same line
            try:
                hello_through(c)
                run.status = c.read_status()
            except LinkError as e:
                run.outcome += f"; no status after the run ({e})"
        run.proxy = proxy.counters()
    return run


def braced_row(segments: int, seed: int) -> tuple[str, str, str]:
    with Emulator("native") as emu:
        run = run_plan_through_braced(emu, segments, LinkFaults(corrupt=0.01, drop=0.01), seed, progress=True)
    st, ls, p = run.status, run.link, run.proxy
    what = f"link via braced: 1% of bytes corrupted + 1% dropped, both directions, {segments} segments (seed {seed})"
    if st is None:
        return what, f"FAILED ({run.outcome})", run.log[-300:]
    exact = run.ok and st.segments_done == segments and st.last_done_segment == segments
    once = st.segments_done == max(0, st.last_done_segment)
    outcome = (
        "every segment once, in order"
        if exact
        else f"FAILED ({run.outcome}); what ran ran {'once, in order' if once else 'OUT OF ORDER/TWICE'}"
    )
    host = (
        f"braced tx {ls.tx_frames} frames, retransmits {ls.retransmits}, rx crc {ls.rx_crc_errors} cobs "
        f"{ls.rx_cobs_errors}"
        if ls is not None
        else "no BRACE_LINK_STATS"
    )
    detail = (
        f"sent {segments}, executed {st.segments_done}, last {st.last_done_segment}, duplicated "
        f"{max(0, st.segments_done - max(0, st.last_done_segment))}, lost {max(0, segments - st.segments_done)}; "
        f"retransmits braced {ls.retransmits if ls else '?'} / controller {st.retransmits}; {host}; controller "
        f"rejected crc {st.rx_crc_errors}, cobs {st.rx_cobs_errors}, size {st.rx_size_errors}, out of order "
        f"{st.rx_out_of_order}; {run.elapsed_s:.1f} s (start to DONE); line: corrupted "
        f"{p['to_controller']['corrupted']} / {p['to_host']['corrupted']}, dropped {p['to_controller']['dropped']} / "
        f"{p['to_host']['dropped']} (to controller / to host)"
    )
    return what, outcome, detail


# ---- bus faults --------------------------------------------------------------------------------


@dataclass(frozen=True)
class BusFault:
    name: str
    inject: dict[str, Any]  # the simulator's {"cmd": "fault", ...} request (without "cmd")
    fault: int  # the FAULT_* bit the controller must report
    joint: int  # ... naming this joint (index) and its servo
    error_bits: int = 0  # AX-12 error bits that must be set in the report (0: none expected)

    @property
    def servo_id(self) -> int:
        return int(self.inject["id"])


BUS_FAULTS = (
    BusFault(
        "lost replies (servo 2 answers nothing)",
        {"id": 2, "kind": "drop", "prob": 1.0},
        S.FAULT_SERVO_MISSING,
        1,
    ),
    BusFault(
        "corrupted checksums (every reply of servo 2)",
        {"id": 2, "kind": "corrupt", "prob": 1.0},
        S.FAULT_BUS_TIMEOUT,
        1,
    ),
    BusFault("servo 4 unplugged mid-move", {"id": 4, "kind": "disconnect"}, S.FAULT_SERVO_MISSING, 3),
    BusFault(
        "overload on joint 3 (blocked mid-move)", {"id": 3, "kind": "block"}, S.FAULT_SERVO_ALARM, 2, 0x20
    ),
    BusFault(
        "low voltage (servo 1 supply 5.0 V)",
        {"id": 1, "kind": "voltage", "v": 5.0},
        S.FAULT_SERVO_ALARM,
        0,
        0x01,
    ),
)
MOVE = [0.8, -0.8, 0.8, -0.8, 0.8]


@dataclass
class BusResult:
    fault: BusFault
    ok: bool = False
    reason: str = ""
    report_s: float = float("nan")  # injection -> controller_fault_t at the host
    reaction_s: float = float("nan")  # injection -> first status in STOPPING or FAULT
    still_s: float = float("nan")  # injection -> first status with every answering joint still
    reported: Any = None  # the controller_fault_t
    final: controller_status_t | None = None
    recovered: bool = False


def _moving(st: controller_status_t) -> bool:
    # commanded motion under way (the simulated servos' Present Speed reads 0 between goal updates
    # whenever a servo has caught up with its goal, so velocity is no reliable sign of motion)
    return st.state == S.STATE_RUNNING and st.segment_progress > 0.15


def measure_bus_fault(emu: Emulator, fault: BusFault, timeout_s: float = 6.0) -> BusResult:
    """Start a 3 s move, inject the fault mid-move, time the report and the stop, check what the
    controller said, then clear the fault in the simulator and CLEAR_FAULTS and move again."""
    res = BusResult(fault)
    sim = SimControl(emu.control_path)
    try:
        with ControllerClient.open(emu.link_path) as c:
            c.hello()
            ready(c)
            c.queue_segment(c.segment(MOVE, min_duration=3.0))
            c.command(command_t.START)
            c.wait_status(5.0, _moving)
            t0 = time.monotonic()

            def watch(st: controller_status_t) -> None:
                now = time.monotonic() - t0
                if st.state in (S.STATE_STOPPING, S.STATE_FAULT) and res.reaction_s != res.reaction_s:
                    res.reaction_s = now
                if (
                    st.faults & fault.fault
                    and st.state == S.STATE_FAULT
                    and res.still_s != res.still_s
                    and all(abs(st.velocity[i]) < STILL_RAD_S for i in range(st.num_joints) if st.servo_ok[i])
                ):
                    res.still_s = now

            c.on_status = watch
            sim(cmd="fault", **fault.inject)
            end = t0 + timeout_s
            while time.monotonic() < end and (res.reported is None or res.still_s != res.still_s):
                c.pump(0.005)
                if res.reported is None:
                    match = [f for f in c.faults if f.fault == fault.fault]
                    if match:
                        res.reported = match[0]
                        res.report_s = time.monotonic() - t0
            c.on_status = None
            res.final = c.status
            if res.reported is None:
                res.reason = (
                    f"no {fault_names(fault.fault)} reported within {timeout_s:g} s "
                    f"(reported: {[fault_names(f.fault) for f in c.faults]})"
                )
                return res
            f = res.reported
            if (
                f.joint != fault.joint
                or f.servo_id != fault.servo_id
                or (f.error_bits & fault.error_bits) != fault.error_bits
            ):
                res.reason = (
                    f"reported joint {f.joint} servo {f.servo_id} bits {f.error_bits:#x}, expected "
                    f"joint {fault.joint} servo {fault.servo_id} bits {fault.error_bits:#x}"
                )
                return res
            if res.still_s != res.still_s:
                res.reason = f"motion did not stop within {timeout_s:g} s"
                return res
            # recovery
            sim(cmd="clear", id=fault.servo_id)
            c.command(command_t.CLEAR_FAULTS)
            st = c.wait_status(3.0, lambda s: s.faults == 0 and all(s.servo_ok[: s.num_joints]))
            c.command(command_t.TORQUE_ON)
            back = c.run_segments([c.segment([0.0] * st.num_joints)], timeout_s=15.0, tolerance_rad=0.02)
            res.recovered = back.ok
            res.ok = back.ok
            res.reason = "recovered" if back.ok else f"no recovery after CLEAR_FAULTS: {back.reason}"
    finally:
        sim.close()
    return res


def bus_rows(mode: str = "native") -> list[tuple[str, str, str]]:
    rows = []
    for fault in BUS_FAULTS:
        with Emulator(mode) as emu:
            r = measure_bus_fault(emu, fault)
        f = r.reported
        said = (
            (
                f"{fault_names(f.fault)}, joint {f.joint}, servo {f.servo_id}, bits {f.error_bits:#04x}, "
                f"detail {f.detail}"
            )
            if f is not None
            else "nothing"
        )
        rows.append(
            (
                f"bus ({mode}): {fault.name}",
                f"reported {r.report_s * 1e3:.0f} ms, stopping {r.reaction_s * 1e3:.0f} ms, "
                f"still {r.still_s * 1e3:.0f} ms after injection",
                f"{said}; {r.reason}",
            )
        )
    return rows


# ---- process faults ----------------------------------------------------------------------------

# The host of the watchdog run: a separate process (so it can be killed), mid-move when it prints MOVING.
HOST_SCRIPT = """
import sys
from brace import command_t, controller_status_t as S
from brace_tools.link.client import ControllerClient
from brace_tools.bench.reliability import LONG_MOVE, ready, stock_config
try:
    c = ControllerClient.open(sys.argv[1])
except Exception as e:
    print("FAILED", e, flush=True)
    raise
with c:
    try:
        c.hello()
        c.configure(stock_config(watchdog_ms=int(sys.argv[2])))
        ready(c)
        c.queue_segment(c.segment(LONG_MOVE, min_duration=4.0))
        c.command(command_t.START)
        c.wait_status(5.0, lambda s: s.state == S.STATE_RUNNING and s.segment_progress > 0.1)
    except Exception as e:  # say why on stdout: the caller reads it as the reason
        print("FAILED", type(e).__name__, e, flush=True)
        raise
    print("MOVING", flush=True)
    while True:
        c.pump(0.02)
"""
LONG_MOVE = [1.5, -1.5, 1.5, -1.5, 1.5]


@dataclass
class WatchdogResult:
    watchdog_ms: int
    still_s: float = float("nan")  # host killed -> every simulated servo at rest
    faults: int = 0  # what the controller shows to the next host
    short_of_target_rad: float = 0.0  # it stopped; it did not finish the move
    reason: str = ""


def _sim_positions(sim: SimControl) -> list[float]:
    return [float(sv["position"]) for sv in sim(cmd="state")["servos"]]


def _sim_moving(sim: SimControl, dt_s: float = 0.02) -> bool:
    """Whether any simulated servo moves more than half a position unit in dt_s."""
    a = _sim_positions(sim)
    time.sleep(dt_s)
    b = _sim_positions(sim)
    return max(abs(x - y) for x, y in zip(a, b)) > 0.5


def measure_host_killed(emu: Emulator, watchdog_ms: int = 200, timeout_s: float = 5.0) -> WatchdogResult:
    """Kill the host (SIGKILL) mid-move; time until the simulated servos are at rest (the
    controller's watchdog stops the arm); then a new host sees FAULT_WATCHDOG."""
    res = WatchdogResult(watchdog_ms)
    host = subprocess.Popen(
        [sys.executable, "-c", HOST_SCRIPT, emu.link_path, str(watchdog_ms)],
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
        # at rest: no servo moves half a unit over 100 ms (five 20 ms samples, so a simulator that
        # was not scheduled for a moment is not taken for a stopped arm); the time is the window's start
        window: list[tuple[float, list[float]]] = []
        while time.monotonic() - t0 < timeout_s:
            window = (window + [(time.monotonic(), _sim_positions(sim))])[-6:]
            if (
                len(window) == 6
                and window[-1][0] - window[0][0] >= 0.1
                and all(max(abs(a - b) for a, b in zip(pos, window[0][1])) < 0.5 for _, pos in window[1:])
            ):
                res.still_s = window[0][0] - t0
                break
            time.sleep(0.02)
        else:
            res.reason = f"the servos were still moving {timeout_s:g} s after the host was killed"
            return res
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
        c.wait_status(5.0, _moving)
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


def process_rows() -> list[tuple[str, str, str]]:
    rows = []
    for wd in (200, 500):
        with Emulator("native") as emu:
            r = measure_host_killed(emu, wd)
        rows.append(
            (
                f"process: host killed mid-move, watchdog {wd} ms",
                f"servos at rest {r.still_s * 1e3:.0f} ms after the kill",
                f"{r.reason}; {r.short_of_target_rad:.2f} rad short of the target",
            )
        )
    with Emulator("native") as emu:
        r = measure_controller_restart(emu)
    after = r.after
    rows.append(
        (
            "process: controller restarted mid-move",
            f"host told after {r.detect_s * 1e3:.0f} ms",
            f"{r.how}; boot_id {r.boot_ids[0]:#x} -> {r.boot_ids[1]:#x}; after hello: state "
            f"{after.state if after else '?'}, queue {after.queue_depth if after else '?'}, "
            f"segments_done {after.segments_done if after else '?'} (the plan is not resumed)",
        )
    )
    return rows


# ---- the benchmark -----------------------------------------------------------------------------

LINK_CASES = (  # (what, faults): the rates read per frame and per byte
    ("1% of frames corrupted + 1% dropped", LinkFaults(corrupt=0.01, drop=0.01, unit="frame")),
    ("1% of bytes corrupted + 1% dropped", LinkFaults(corrupt=0.01, drop=0.01)),
)


def link_rows(segments: int, seed: int) -> list[tuple[str, str, str]]:
    rows = []
    for what, faults in LINK_CASES:
        with Emulator("native") as emu:
            run = run_segments_through_proxy(emu, segments, faults, seed, progress=True)
            after = run.status
            if after is None:  # the link went down: ask the controller directly what ran
                with ControllerClient.open(emu.link_path) as c:
                    c.hello()
                    after = run.status = c.wait_status(2.0)
        exact = (
            run.ok
            and after.segments_done == segments
            and after.last_done_segment == segments
            and run.in_order
        )
        once = after.segments_done == max(0, after.last_done_segment) and run.in_order
        outcome = (
            "every segment once, in order"
            if exact
            else f"FAILED ({run.reason.split(';')[0]}); what ran ran {'once, in order' if once else 'OUT OF ORDER/TWICE'}"
        )
        p = run.proxy
        rows.append(
            (
                f"link: {what}, both directions, {segments} segments (seed {seed})",
                outcome,
                f"{run.summary()}; line: corrupted {p['to_controller']['corrupted']} / {p['to_host']['corrupted']}, "
                f"dropped {p['to_controller']['dropped']} / {p['to_host']['dropped']} (to controller / to host)",
            )
        )
    return rows


def fuzz_rows(summary: Path = FUZZ_SUMMARY, what: str = "fuzzing") -> list[tuple[str, str, str]]:
    if not summary.exists():
        return [(what, "not run", "run make fuzz (FUZZ_SECONDS=60) first; make test runs 10 s per target")]
    data = json.loads(summary.read_text())
    when = time.strftime("%Y-%m-%d %H:%M", time.gmtime(data["utime"] / 1e6))
    rows = []
    for t in data["targets"]:
        rows.append(
            (
                f"fuzz_{t['target']} ({data['seconds_per_target']:g} s, {when} UTC)",
                f"{t['executions']:,} executions, {t['crashes']} crashes",
                f"corpus {t['corpus']}, regression inputs replayed {t['regressions']}",
            )
        )
    return rows


def host_fuzz_rows() -> list[tuple[str, str, str]]:
    """The host's file-parser targets (host/fuzz/) of the last `make fuzz` or `make fuzz-host`."""
    return fuzz_rows(HOST_FUZZ_SUMMARY, "fuzzing the host's file parsers")


def run(
    segments: int = 2000, seed: int = 1, parts: tuple[str, ...] = ("link", "braced", "bus", "process", "fuzz")
) -> list[tuple[str, str, str]]:
    rows: list[tuple[str, str, str]] = []
    if "link" in parts:
        rows += link_rows(segments, seed)
    if "braced" in parts:
        rows.append(braced_row(segments, seed))
    if "bus" in parts:
        rows += bus_rows()
    if "process" in parts:
        rows += process_rows()
    if "fuzz" in parts:
        rows += fuzz_rows() + host_fuzz_rows()
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m brace_tools.bench.reliability",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--segments", type=int, default=2000, help="segments in the link run (default 2000)")
    p.add_argument("--seed", type=int, default=1, help="link proxy seed (default 1)")
    p.add_argument("--parts", default="link,braced,bus,process,fuzz", help="comma-separated subset")
    args = p.parse_args(argv)
    if args.segments < 1:
        p.error("--segments must be at least 1")
    print(format_table(HEADER, run(args.segments, args.seed, tuple(args.parts.split(",")))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
