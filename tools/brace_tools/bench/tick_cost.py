"""Cost of one control tick of the real firmware ELF for 6 joints, counted on the Cortex-M4 build
under QEMU (`qemu-system-arm -M netduinoplus2 -icount shift=0`).

With -icount shift=0 virtual time advances 1 ns per instruction, and SysTick counts the 168 MHz core
clock, so one SysTick count is 1/0.168 instructions. The firmware times its tick's compute part
(trajectory evaluation, goal packet, safety checks; bus waits and telemetry encoding are I/O) with
hal_cycles(), which under QEMU is SysTick-derived (DWT CYCCNT on the real chip), and reports it in
every controller_status_t (tick_cycles_last, tick_cycles_max); it times accepting a segment (the link
handler's checks, a waypoint motion's among them, and queueing) the same way (accept_cycles_max,
read after the lone segments and again after the motions). Waypoint motions (8 waypoints each,
flowing from one segment into the next: two plans evaluated per tick while they overlap, the next
planned in the tick it starts) are measured on their own. The budget is 3,400 cycles (20 us at
168 MHz); instructions are what QEMU can count, cycles per instruction on the real chip are about 1
from flash with the ART accelerator.
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys

from brace import command_t, joint_config_t

from ..emu import Emulator, qemu_available
from ..link.client import ControllerClient, blank
from . import format_table

HEADER = ("control tick cost (6 joints, Cortex-M4 ELF under QEMU -icount)", "brace", "budget", "target")
COUNTS_PER_INSTRUCTION = 0.168
BUDGET_CYCLES = 3400
JOINTS = 6
CONFIGURE_TIMEOUT_S = 120.0
MOTION_TOLERANCE = 0.02  # rad


def six_joint_config() -> joint_config_t:
    cfg = blank(joint_config_t)
    cfg.num_joints = JOINTS
    cfg.servo_id = bytes(range(1, JOINTS + 1)) + bytes(8 - JOINTS)
    cfg.center = [512] * 8
    cfg.direction = [1] * 8
    cfg.min_position = [-2.5] * 8
    cfg.max_position = [2.5] * 8
    cfg.max_velocity = [4.0] * 8
    cfg.max_acceleration = [20.0] * 8
    cfg.max_jerk = [200.0] * 8
    cfg.control_hz, cfg.telemetry_hz, cfg.watchdog_ms = 200, 100, 500
    cfg.estop_mode, cfg.return_delay, cfg.status_return_level = 0, 0, 1
    return cfg


def random_motion(rng: random.Random, start: list[float]) -> list[list[float]]:
    """8 waypoints 0.1 rad apart in a random direction (a slide), within the joints' range."""
    step = [rng.uniform(-1.0, 1.0) for _ in range(JOINTS)]
    norm = max(abs(x) for x in step)
    return [[max(-2.0, min(2.0, q + 0.1 * k * d / norm)) for q, d in zip(start, step)] for k in range(1, 9)]


def run_motions(c: ControllerClient, rng: random.Random, motions: int) -> None:
    for _ in range(motions):
        start = list(c.read_status().goal[:JOINTS])
        segments = c.motion(random_motion(rng, start), start, MOTION_TOLERANCE)
        result = c.run_segments(segments, timeout_s=60.0, tolerance_rad=0.05)
        if not result.ok:
            raise RuntimeError(f"waypoint motion failed under QEMU: {result.reason}")


def measure(moves: int, seed: int, motions: int) -> tuple[list[int], list[int], int, int, tuple[int, int]]:
    """Per tick while moving (lone segments, then waypoint motions), the slowest tick, the tick count,
    and the slowest segment acceptance after the lone segments and after the motions."""
    rng = random.Random(seed)
    moving: list[int] = []
    flowing: list[int] = []
    with Emulator("qemu", ids=range(1, JOINTS + 1), icount=True) as emu:
        with ControllerClient.open(emu.link_path) as c:
            c.hello(timeout_s=10.0)
            # setting up 6 servos takes about 1 s of guest time, which -icount stretches to 5-30 s
            c.configure(six_joint_config(), timeout_s=CONFIGURE_TIMEOUT_S)
            c.command(command_t.TORQUE_ON)
            c.on_status = lambda st: moving.append(st.tick_cycles_last) if st.segment_progress > 0 else None
            for _ in range(moves):
                q = [rng.uniform(-1.0, 1.0) for _ in range(JOINTS)]
                result = c.run_segments([c.segment(q)], timeout_s=30.0, tolerance_rad=0.05)
                if not result.ok:
                    raise RuntimeError(f"move failed under QEMU: {result.reason}")
            lone_accept = c.read_status().accept_cycles_max
            c.on_status = lambda st: flowing.append(st.tick_cycles_last) if st.segment_progress > 0 else None
            run_motions(c, rng, motions)
            st = c.read_status()
    return moving, flowing, st.tick_cycles_max, st.ticks, (lone_accept, st.accept_cycles_max)


def run(moves: int = 5, seed: int = 3, motions: int = 3) -> list[tuple[str, ...]]:
    if not qemu_available():
        raise RuntimeError("qemu-system-arm is not installed (make setup installs it)")
    samples, flowing, worst, ticks, accept = measure(moves, seed, motions)
    if not samples or not flowing:
        raise RuntimeError("no telemetry was received while moving")
    to_insn = lambda counts: counts / COUNTS_PER_INSTRUCTION  # noqa: E731
    median = to_insn(statistics.median(samples))
    p99 = to_insn(sorted(samples)[int(0.99 * (len(samples) - 1))])
    mx = to_insn(worst)
    flow_median = to_insn(statistics.median(flowing))
    flow_p99 = to_insn(sorted(flowing)[int(0.99 * (len(flowing) - 1))])
    ok = lambda v: f"<= {BUDGET_CYCLES}" + (" ok" if v <= BUDGET_CYCLES else " MISSED")  # noqa: E731
    return [
        ("ticks sampled while moving", f"{len(samples)} of {ticks}", "", ""),
        ("instructions per tick, median", f"{median:.0f}", f"{BUDGET_CYCLES}", ok(median)),
        ("instructions per tick, 99th percentile", f"{p99:.0f}", f"{BUDGET_CYCLES}", ok(p99)),
        ("waypoint motions: ticks sampled while moving", f"{len(flowing)}", "", ""),
        (
            "waypoint motions: instructions per tick, median",
            f"{flow_median:.0f}",
            f"{BUDGET_CYCLES}",
            ok(flow_median),
        ),
        (
            "waypoint motions: instructions per tick, 99th percentile",
            f"{flow_p99:.0f}",
            f"{BUDGET_CYCLES}",
            ok(flow_p99),
        ),
        ("waypoint motions: instructions per tick, max sampled", f"{to_insn(max(flowing)):.0f}", "", ""),
        ("accepting a segment (link handler), max: lone segments", f"{to_insn(accept[0]):.0f}", "", ""),
        (
            "accepting a segment (link handler), max: with waypoint motions",
            f"{to_insn(accept[1]):.0f}",
            "",
            "",
        ),
        (
            "instructions per tick, max since boot (incl. planning a segment)",
            f"{mx:.0f}",
            f"{BUDGET_CYCLES}",
            "(planning happens once per segment)",
        ),
    ]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m brace_tools.bench.tick_cost",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--moves", type=int, default=5)
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--motions", type=int, default=3, help="waypoint motions of 8 waypoints")
    args = p.parse_args(argv)
    print(format_table(HEADER, run(args.moves, args.seed, args.motions)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
