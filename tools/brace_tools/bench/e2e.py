"""End to end: image -> plan published by `brace run` on the bundled demo scene (1280x800),
plan published -> first motion on the emulated arm, BRACE_ARM_STATE publish rate and the link's
request -> link_ack round trip as braced measures it (BRACE_LINK_STATS), on the native emulated
controller and on the real ELF under QEMU, in the same run."""

from __future__ import annotations

import json
import statistics
import tempfile
import threading
import time
from contextlib import ExitStack
from pathlib import Path

import lcm

from brace import arm_state_t, link_stats_t, plan_status_t, plan_t, segment_t

from .. import demo, lcm_env, paths
from ..arm_file import joint_names, servo_ids
from ..emu import Emulator, qemu_available
from ..emu.braced import braced_command

HEADER = ("end to end", "native controller", "QEMU controller", "target")


def prepared_inputs(out: Path) -> tuple[Path, Path]:
    bg, calib = out / "bg.yml", out / "calib.yml"
    demo.run_cli(
        [
            demo.BRACE,
            "bg",
            "train",
            "--images",
            str(demo.BACKGROUND / "[0-9]*.png"),
            "--masks",
            demo.BACKGROUND / "fov.png",
            "-o",
            bg,
        ],
        "brace bg train",
    )
    scene = json.loads((demo.SCENE / "scene.json").read_text())
    demo.run_cli(
        [
            demo.BRACE,
            "calib",
            "fit",
            "--pairs",
            demo.calibration_pairs(scene, out),
            "--method",
            "homography",
            "-o",
            calib,
        ],
        "brace calib fit",
    )
    return bg, calib


def image_to_plan_runs(out: Path, bg: Path, calib: Path, url: str, runs: int) -> list[dict[str, float]]:
    """Each run's stage timings (run.json's timings_ms, ms)."""
    timings = []
    for k in range(runs):
        demo.run_cli(
            [
                demo.BRACE,
                "run",
                "--scene",
                demo.SCENE,
                "--bg",
                bg,
                "--calib",
                calib,
                "--lcm-url",
                url,
                "--out",
                out / f"run{k}",
            ],
            "brace run",
        )
        timings.append(json.loads((out / f"run{k}" / "run.json").read_text())["timings_ms"])
    return timings


# The stages between the image and the published plan, as brace run names them in run.json; the
# planner's own stages are reported apart (issue 13 works on them).
VISION_STAGES = (
    "load inputs",
    "background subtraction",
    "components and contours",
    "plan: scene from components",
)
PLANNER_STAGES = ("plan: planner search", "plan: simulation check", "plan: arm motions")
OUTPUT_STAGES = ("publish plan",)


def breakdown(timings: list[dict[str, float]]) -> tuple[str, str]:
    """The median of every stage: (the stages outside the planner with the loads' parts, the planner's)."""

    def med(key: str) -> float:
        return statistics.median(t.get(key, 0.0) for t in timings)

    loads = ", ".join(
        f"{k.removeprefix('load: ')} {med(k):.1f}" for k in timings[0] if k.startswith("load: ")
    )
    parts = [f"{k} {med(k):.1f}" + (f" ({loads})" if k == "load inputs" else "") for k in VISION_STAGES]
    parts += [f"{k} {med(k):.1f}" for k in OUTPUT_STAGES]
    rest = sum(med(k) for k in VISION_STAGES + OUTPUT_STAGES)
    planner = sum(med(k) for k in PLANNER_STAGES)
    return (
        f"{rest:.1f} = " + " + ".join(parts),
        f"{planner:.1f} = " + " + ".join(f"{k.removeprefix('plan: ')} {med(k):.1f}" for k in PLANNER_STAGES),
    )


class Recorder:
    def __init__(self, url: str) -> None:
        self.lc = lcm.LCM(url)
        self.states: list[tuple[float, arm_state_t]] = []
        self.stats: list[link_stats_t] = []
        self.status: list[plan_status_t] = []
        self.lc.subscribe(
            "BRACE_ARM_STATE", lambda c, d: self.states.append((time.monotonic(), arm_state_t.decode(d)))
        )
        self.lc.subscribe("BRACE_LINK_STATS", lambda c, d: self.stats.append(link_stats_t.decode(d)))
        self.lc.subscribe("BRACE_PLAN_STATUS", lambda c, d: self.status.append(plan_status_t.decode(d)))
        self._stop = False
        self._t = threading.Thread(target=self._spin, daemon=True)
        self._t.start()

    def _spin(self) -> None:
        while not self._stop:
            self.lc.handle_timeout(10)

    def close(self) -> None:
        self._stop = True
        self._t.join(2)


def one_segment_plan(plan_id: int, target: list[float]) -> plan_t:
    p = plan_t()
    p.utime = time.time_ns() // 1000
    p.plan_id = plan_id
    p.name = "bench"
    p.num_joints = len(target)
    p.joint_names = joint_names(demo.ARM)
    s = segment_t()
    s.utime = p.utime
    s.segment_id = 0
    s.plan_id = plan_id & 0x7FFFFFFF
    s.num_joints = len(target)
    s.position = target + [0.0] * (8 - len(target))
    s.max_velocity = [0.0] * 8
    s.max_acceleration = [0.0] * 8
    s.max_jerk = [0.0] * 8
    s.min_duration = 0.5
    p.num_segments = 1
    p.segments = [s]
    p.num_steps = 0
    p.step_names = []
    p.step_first_segment = []
    return p


def controller_metrics(mode: str, out: Path, trials: int) -> dict[str, float]:
    url = lcm_env.unique_test_url()
    with ExitStack() as stack:
        emu = stack.enter_context(Emulator(mode, servo_ids(demo.ARM)))
        rec = Recorder(url)
        stack.callback(rec.close)
        braced = demo.start(stack, braced_command(emu.link_path, url, demo.ARM), f"braced-{mode}", out)
        demo.wait_for_log(out, f"braced-{mode}", "ready", braced, 30.0)
        pub = lcm.LCM(url)
        latencies = []
        for k in range(trials):
            time.sleep(0.5)
            start_states = len(rec.states)
            # a small move of every joint of the demo's arm, the waist back and forth
            target = [0.3 * (1 if k % 2 == 0 else -1), 0.2, 0.4, 0.2] + [0.1] * (
                len(joint_names(demo.ARM)) - 4
            )
            plan_id = int(time.time_ns() // 1000)
            t0 = time.monotonic()
            pub.publish("BRACE_PLAN", one_segment_plan(plan_id, target).encode())
            first = None
            end = t0 + 10
            while time.monotonic() < end and first is None:
                for t, m in rec.states[start_states:]:
                    if (
                        t >= t0
                        and m.num_joints
                        and any(
                            abs(m.velocity[j]) > 0.05
                            or abs(m.goal[j] - rec.states[start_states - 1][1].goal[j]) > 1e-3
                            for j in range(m.num_joints)
                        )
                    ):
                        first = t
                        break
                time.sleep(0.002)
            if first is not None:
                latencies.append((first - t0) * 1000)
            while time.monotonic() < end and not any(
                s.plan_id == plan_id and s.state in (s.DONE, s.FAILED) for s in rec.status
            ):
                time.sleep(0.02)
        window = [t for t, _ in rec.states if t > rec.states[-1][0] - 3.0]
        rate = (len(window) - 1) / (window[-1] - window[0]) if len(window) > 1 else 0.0
        rtt = [s.rtt_ms_mean for s in rec.stats if s.rtt_ms_mean > 0]
        rtt_max = max((s.rtt_ms_max for s in rec.stats), default=float("nan"))
    return {
        "first_motion_ms": statistics.median(latencies) if latencies else float("nan"),
        "state_hz": rate,
        "rtt_ms": statistics.median(rtt) if rtt else float("nan"),
        "rtt_max_ms": rtt_max,
    }


def run(runs: int = 10, trials: int = 5) -> list[tuple[str, ...]]:
    lcm_env.ensure_multicast_route()
    with tempfile.TemporaryDirectory(prefix="brace-bench-e2e-") as tmp:
        return _rows(Path(tmp), runs, trials)


def _rows(out: Path, runs: int, trials: int) -> list[tuple[str, ...]]:
    bg, calib = prepared_inputs(out)
    plan_runs = image_to_plan_runs(out, bg, calib, lcm_env.unique_test_url(), runs)
    plan_ms = [t["image -> plan published"] for t in plan_runs]
    outside_planner, planner_share = breakdown(plan_runs)
    native = controller_metrics("native", out, trials)
    qemu = (
        controller_metrics("qemu", out, trials) if qemu_available() and paths.FIRMWARE_ELF.exists() else None
    )

    def q(key: str, fmt: str = "{:.1f}") -> str:
        return fmt.format(qemu[key]) if qemu else "qemu-system-arm missing"

    med = statistics.median(plan_ms)
    return [
        (
            f"image -> plan published, demo scene 1280x800 (median of {runs}, ms)",
            f"{med:.1f}",
            "(host only)",
            "<= 30" + (" ok" if med <= 30 else " MISSED"),
        ),
        ("image -> plan published, worst (ms)", f"{max(plan_ms):.1f}", "", ""),
        (
            "image -> plan published, CPU time of brace run (median, ms; the wall times wait for the cores)",
            f"{statistics.median(t.get('image -> plan published, CPU', 0.0) for t in plan_runs):.1f}",
            "",
            "",
        ),
        ("image -> plan: stages outside the planner (medians, ms)", outside_planner, "", ""),
        ("image -> plan: the planner's share (medians, ms)", planner_share, "", ""),
        (
            f"plan published -> first motion (median of {trials}, ms)",
            f"{native['first_motion_ms']:.1f}",
            q("first_motion_ms"),
            "",
        ),
        ("BRACE_ARM_STATE rate (Hz)", f"{native['state_hz']:.1f}", q("state_hz"), ">= 50"),
        (
            "link round trip request -> link_ack, median of 1 s means (ms)",
            f"{native['rtt_ms']:.2f}",
            q("rtt_ms", "{:.2f}"),
            "",
        ),
        ("link round trip, worst (ms)", f"{native['rtt_max_ms']:.2f}", q("rtt_max_ms", "{:.2f}"), ""),
    ]


def main(argv: list[str] | None = None) -> int:
    import argparse
    import sys

    from . import format_table

    p = argparse.ArgumentParser(prog="python -m brace_tools.bench.e2e", description=__doc__)
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--trials", type=int, default=5)
    args = p.parse_args(argv)
    print(format_table(HEADER, run(args.runs, args.trials)))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
