"""The same run of tiny segments as link_run, through braced: braced on brace-linkproxy (faults
from the first byte) sends consecutive BRACE_PLANs of tiny segments to the emulated controller, and
the firmware's own counters are read at the end over the same faulty line."""

from __future__ import annotations

import re
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import lcm
from tqdm import tqdm

from brace import arm_state_t, controller_status_t, fault_t, link_stats_t, plan_status_t, plan_t, segment_t

from .. import paths
from ..emu import Emulator
from ..emu.braced import BRACED, braced_command
from ..lcm_env import ensure_multicast_route, unique_test_url
from ..link.client import ControllerClient, LinkError
from ..linkproxy import LinkFaults, LinkProxy
from .controller_setup import hello_through
from .link_run import STEP_RAD


@dataclass
class BracedRun:
    segments: int
    outcome: str = ""  # braced's final plan status (DONE / FAILED: reason)
    ok: bool = False
    elapsed_s: float = 0.0
    status: controller_status_t | None = None
    link: link_stats_t | None = None  # braced's last BRACE_LINK_STATS
    stats: list[link_stats_t] = field(default_factory=list)  # every BRACE_LINK_STATS (one a second)
    proxy: dict[str, dict[str, int]] = field(default_factory=dict)
    log: str = ""
    totals: dict[str, int] = field(default_factory=dict)  # braced's exit line: what it sent and rejected
    connect_s: float = 0.0  # start to the controller ready (link up, idle)
    stats_at_ready: int = 0  # how many BRACE_LINK_STATS had arrived when the controller was ready
    faults: list[str] = field(default_factory=list)  # BRACE_FAULT messages, "<s after start>: <text>"

    @property
    def executed(self) -> int:
        return self.status.segments_done if self.status else 0

    @property
    def duplicated(self) -> int:
        st = self.status
        return max(0, st.segments_done - max(0, st.last_done_segment)) if st else 0

    @property
    def exact(self) -> bool:
        """Every segment ran once, in order (the firmware's own counters)."""
        st = self.status
        return bool(
            self.ok and st and st.segments_done == self.segments and st.last_done_segment == self.segments
        )


_TOTALS = re.compile(
    r"link totals: tx (?P<tx_frames>\d+) frames, rx (?P<rx_frames>\d+) frames, retransmits (?P<retransmits>\d+), "
    r"STATUS requests (?P<status_requests>\d+), KEEPALIVE requests (?P<keepalives>\d+), "
    r"rx crc errors (?P<rx_crc_errors>\d+), rx cobs errors (?P<rx_cobs_errors>\d+), reconnects (?P<reconnects>\d+)"
)


def parse_totals(log: str) -> dict[str, int]:
    """braced's exit line (`braced: link totals: ...`) as numbers; {} when it did not print one."""
    found = list(_TOTALS.finditer(log))
    return {k: int(v) for k, v in found[-1].groupdict().items()} if found else {}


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
    plan_segments: int = BRACED_PLAN_SEGMENTS,
    braced_args: tuple[str, ...] = (),
) -> BracedRun:
    """braced on brace-linkproxy (faults from the first byte) with the emulated controller's 1 s watchdog;
    `segments` tiny segments as consecutive BRACE_PLANs of `plan_segments`; then braced is stopped
    and the firmware's counters are read over the same faulty line (a new session: STATUS, answered
    reliably). `braced_args` are added to braced's command line."""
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
    controller_idle = threading.Event()

    def on_arm(_: str, data: bytes) -> None:
        m = arm_state_t.decode(data)
        if m.link_up and m.controller_state == controller_status_t.STATE_IDLE and m.faults == 0:
            controller_idle.set()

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
    t0 = time.monotonic()
    lc.subscribe(
        "BRACE_FAULT",
        lambda _, d: run.faults.append(f"{time.monotonic() - t0:.1f} s: {fault_t.decode(d).message}"),
    )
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
                + ["--connect-timeout", "60", "--ledger", "none", *braced_args],
                stdout=fh,
                stderr=subprocess.STDOUT,
            )
        try:
            start = time.monotonic()
            controller_idle.wait(60.0)  # braced: link up, controller idle, no faults
            run.connect_s = time.monotonic() - start
            run.stats_at_ready = len(stats)
            end = start + (timeout_s or 120.0 + 0.5 * segments)
            run.ok, run.outcome = True, "DONE"
            for first in range(0, segments, plan_segments):
                n = min(plan_segments, segments - first)
                current[0], base[0] = 9001 + first // plan_segments, first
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
                    run.outcome = f"plan {current[0] - 9000} of {-(-segments // plan_segments)}: " + (
                        f"state {f.state}: {f.reason}" if f else "no final plan status (timed out)"
                    )
                    break
            run.elapsed_s = time.monotonic() - start
            run.link = stats[-1] if stats else None
            run.stats = list(stats)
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
            text = log.read_text(errors="replace")
            run.totals = parse_totals(text)
            run.log = text[-8000:]
        with ControllerClient.open(proxy.path) as c:  # the firmware's own counters, same line
            try:
                hello_through(c)
                run.status = c.read_status()
            except LinkError as e:
                run.outcome += f"; no status after the run ({e})"
        run.proxy = proxy.counters()
    return run
