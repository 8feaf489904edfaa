"""Reliability benchmark (`make bench`): what the emulated controller does under faults.

- Link: the native emulated controller behind brace-linkproxy at 1% byte corruption and 1% byte
  drops (both directions, seeded, from the first byte: handshake included); a long run of tiny
  segments through ControllerClient.run_segments, and the same as one BRACE_PLAN through braced;
  segments sent, executed (the firmware's segments_done / last_done_segment, read at the end over the
  same faulty line with STATUS, which link v2 answers reliably), duplicated, lost, and the
  retransmissions and rejected frames on both ends.
- Rates: 300 tiny segments through braced at 0%, 1% + 1%, 2% + 2% and 3% + 3% byte faults.
- Quiet: a clean line through braced, native and QEMU: retransmits and the worst request -> ack
  round trip during 60 s of motion.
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
import statistics
import sys
import time
from pathlib import Path

from .. import paths
from ..emu import Emulator
from ..harness.braced_run import run_plan_through_braced
from ..harness.bus_faults import BUS_FAULTS, measure_bus_fault
from ..harness.link_run import run_segments_through_proxy
from ..harness.process_faults import measure_controller_restart, measure_host_killed
from ..link.client import ControllerClient, fault_names
from ..linkproxy import LinkFaults
from . import format_table

HEADER = ("reliability", "outcome", "detail")
FUZZ_SUMMARY = paths.FIRMWARE / "build" / "fuzz" / "summary.json"
HOST_FUZZ_SUMMARY = paths.ROOT / "host" / "build-fuzz" / "summary.json"


# ---- link ------------------------------------------------------------------------------------------

LINK_CASES = (  # (what, faults): 1% corruption + 1% drops, read per frame and per byte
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


# Byte-fault rates of the graceful-link runs (corrupted + dropped per byte, each direction): the
# issue-18 cases, 300 tiny segments as 10 BRACE_PLANs through braced.
LINK_RATES = (0.0, 0.01, 0.02, 0.03)
RATE_PLAN_SEGMENTS = 30


def braced_rate_row(segments: int, seed: int, rate: float, timeout_s: float = 600.0) -> tuple[str, str, str]:
    """One rate through braced: executed / lost / duplicated / time / retransmits / requests."""
    faults = LinkFaults(corrupt=rate, drop=rate)
    with Emulator("native") as emu:
        run = run_plan_through_braced(
            emu, segments, faults, seed, timeout_s=timeout_s, progress=True, plan_segments=RATE_PLAN_SEGMENTS
        )
    st, t, p = run.status, run.totals, run.proxy
    what = (
        f"link via braced: {rate:.0%} of bytes corrupted + {rate:.0%} dropped, both directions, {segments} "
        f"segments as {-(-segments // RATE_PLAN_SEGMENTS)} plans (seed {seed})"
    )
    outcome = "every segment once, in order" if run.exact else f"FAILED ({run.outcome})"
    if not run.exact and run.faults:
        outcome += "; BRACE_FAULT: " + " | ".join(run.faults[:2])
    executed = f"executed {st.segments_done}, last {st.last_done_segment}" if st else "executed ? (no status)"
    detail = (
        f"{executed}, lost {max(0, segments - run.executed) if st else '?'}, duplicated {run.duplicated}; "
        f"{run.elapsed_s:.1f} s (connected after {run.connect_s:.1f} s); retransmits braced "
        f"{t.get('retransmits', '?')} / controller {st.retransmits if st else '?'}; braced sent "
        f"{t.get('status_requests', '?')} STATUS, {t.get('keepalives', '?')} KEEPALIVE, "
        f"{t.get('tx_frames', '?')} frames; reconnects {t.get('reconnects', '?')}; line: corrupted "
        f"{p['to_controller']['corrupted']} / {p['to_host']['corrupted']}, dropped {p['to_controller']['dropped']} / "
        f"{p['to_host']['dropped']} (to controller / to host)"
    )
    return what, outcome, detail


def braced_rate_rows(
    segments: int, seed: int, rates: tuple[float, ...] = LINK_RATES
) -> list[tuple[str, str, str]]:
    return [braced_rate_row(segments, seed, r) for r in rates]


# A good line: long enough for 60 s of motion after the joint configuration (tiny segments ~45 ms).
QUIET_SEGMENTS = 1400


def quiet_row(mode: str, segments: int = QUIET_SEGMENTS, seed: int = 1) -> tuple[str, str, str]:
    """A clean line through braced: retransmits and the worst request -> ack round trip during motion
    (braced's once-a-second BRACE_LINK_STATS from the second after the controller was ready), and what
    the connection and configuration before it cost."""
    with Emulator(mode) as emu:
        run = run_plan_through_braced(emu, segments, LinkFaults(), seed, progress=True, plan_segments=100)
    what = f"good line via braced, {mode}: {segments} tiny segments, 0% faults"
    motion = run.stats[run.stats_at_ready + 1 :]
    if not run.exact or len(motion) < 2:
        return what, f"FAILED ({run.outcome}; {len(motion)} s of link statistics in motion)", run.log[-300:]
    before = motion[0].retransmits - (run.stats[0].retransmits if run.stats else 0)
    during = motion[-1].retransmits - motion[0].retransmits
    worst = max(s.rtt_ms_max for s in motion)
    mean = statistics.fmean(s.rtt_ms_mean for s in motion if s.rtt_ms_mean > 0)
    outcome = f"{during} retransmits in {len(motion) - 1} s of motion, worst round trip {worst:.1f} ms"
    detail = (
        f"every segment once, in order; round trip mean {mean:.1f} ms; connected after {run.connect_s:.1f} s, "
        f"{before} retransmits up to the first second of motion (hello + joint configuration); "
        f"{run.elapsed_s:.1f} s in all"
    )
    return what, outcome, detail


# ---- bus faults --------------------------------------------------------------------------------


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
    segments: int = 2000,
    seed: int = 1,
    parts: tuple[str, ...] = ("link", "braced", "rates", "quiet", "bus", "process", "fuzz"),
    rate_segments: int = 300,
    rates: tuple[float, ...] = LINK_RATES,
) -> list[tuple[str, str, str]]:
    rows: list[tuple[str, str, str]] = []
    if "rates" in parts:
        rows += braced_rate_rows(rate_segments, seed, rates)
    if "quiet" in parts:
        rows += [quiet_row(m) for m in ("native", "qemu")]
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
    p.add_argument(
        "--parts", default="link,braced,rates,quiet,bus,process,fuzz", help="comma-separated subset"
    )
    p.add_argument(
        "--rate-segments", type=int, default=300, help="segments per rate in part rates (default 300)"
    )
    p.add_argument(
        "--rates",
        default=",".join(f"{r:g}" for r in LINK_RATES),
        help="byte-fault rates of part rates, corrupted = dropped, each direction (default 0,0.01,0.02,0.03)",
    )
    args = p.parse_args(argv)
    if args.segments < 1 or args.rate_segments < 1:
        p.error("--segments and --rate-segments must be at least 1")
    try:
        rates = tuple(float(r) for r in args.rates.split(","))
    except ValueError:
        p.error(f"--rates {args.rates!r} is not a comma-separated list of numbers (e.g. 0,0.02)")
    rows = run(args.segments, args.seed, tuple(args.parts.split(",")), args.rate_segments, rates)
    print(format_table(HEADER, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
