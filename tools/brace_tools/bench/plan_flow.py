"""The demo plan with waypoint motions against the same plan stop-and-go (``brace plan
--stop-and-go``: every waypoint a rest-to-rest segment, as before waypoint motions), side by side:
execution time and the fingertip's largest deviation from the planned path, both from the
firmware's own trajectory code (``brace-traj``, at the 200 Hz tick, from every joint at 0) and the
arm file's forward kinematics (``brace_tools.plan_flow``); and the deviation on a few bundled scenes.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from ..paths import DATA, HOST_BUILD
from ..plan_flow import MotionRun, PlanFlowError, run_plan
from . import format_table

HEADER = ("demo plan (reactor arm)", "waypoint motions", "stop-and-go", "target")
BRACE = HOST_BUILD / "brace"
ARM = DATA / "arm" / "reactor.yaml"
SCENES = ("s003", "s006", "s009", "s011")


def plan(scene: str, out: Path, *extra: str) -> dict:
    if not BRACE.exists():
        raise RuntimeError(f"{BRACE} is missing; run make build")
    proc = subprocess.run(
        [str(BRACE), "plan", str(DATA / "scenes" / scene), "-o", str(out), *extra],
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"brace plan {scene} failed: {proc.stderr.strip()[-300:]}")
    return json.loads(out.read_text())


def _time(runs: list[MotionRun], kind: str = "") -> float:
    return sum(r.duration for r in runs if r.step.startswith(kind))


def _deviation(runs: list[MotionRun]) -> float:
    return max(r.deviation_mm for r in runs if r.checked)


def run(scenes: tuple[str, ...] = SCENES) -> list[tuple[str, ...]]:
    with tempfile.TemporaryDirectory() as d:
        try:
            flowing = plan("demo", Path(d) / "flow.json")
            flow, at_rest = run_plan(flowing, ARM), run_plan(flowing, ARM, alone=True)
            stop = run_plan(plan("demo", Path(d) / "stop.json", "--stop-and-go"), ARM)
            others = [_deviation(run_plan(plan(s, Path(d) / f"{s}.json"), ARM)) for s in scenes]
        except PlanFlowError as e:
            raise RuntimeError(str(e)) from e
    tf, ts = _time(flow), _time(stop)
    rows = [
        (
            "motions (of them waypoint motions)",
            f"{len(flow)} ({sum(len(r.segments) > 1 for r in flow)})",
            f"{len(stop)} (0)",
            "",
        ),
        ("execution time, s", f"{tf:.2f}", f"{ts:.2f}", ""),
        ("execution time / stop-and-go", f"{tf / ts:.2f}", "1", "<= 0.60"),
        ("same waypoints and limits, each reached at rest, s", f"{_time(at_rest):.2f}", "", ""),
    ]
    for kind in ("approach", "slide", "retreat"):
        rows.append((f"  of it {kind} steps, s", f"{_time(flow, kind):.2f}", f"{_time(stop, kind):.2f}", ""))
    rows += [
        (
            "fingertip off the planned path, max, mm",
            f"{_deviation(flow):.3f}",
            f"{_deviation(stop):.3f}",
            "<= 0.5",
        ),
        (f"same, scenes {', '.join(scenes)}, max, mm", f"{max(others):.3f}", "", "<= 0.5"),
    ]
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m brace_tools.bench.plan_flow",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.parse_args(argv)
    try:
        print(format_table(HEADER, run()))
    except RuntimeError as e:
        print(
            f"brace: error: plan flow benchmark failed ({e}); run brace plan on the demo by hand",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
