"""Waypoint motions: random 6-joint paths through waypoints run by the firmware's motion state machine
(all through one ``brace-traj`` process, at the 200 Hz tick), against the same waypoints reached one
at a time at rest (stop-and-go, ``brace-traj`` moves) and against PyPI ``toppra`` (TOPP-RA: the
time-optimal parametrisation of a cubic spline through the same waypoints under the same velocity
and acceleration limits, rest to rest; it has no jerk limit, so it is a lower bound rather than a
peer). Limit violations are counted from brace-traj's per-tick velocity, acceleration and jerk;
a waypoint is missed when no tick comes within the tolerance of it or the arm rests there.
"""

from __future__ import annotations

import argparse
import json
import logging
import random
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

from ..paths import FIRMWARE_HOST_BUILD
from . import format_table

HEADER = ("waypoint motions (6 joints, random paths)", "brace", "stop-and-go", "target")
BRACE_TRAJ = FIRMWARE_HOST_BUILD / "brace-traj"
JOINTS = 6
WAYPOINTS = 6
TOLERANCE = 0.02  # rad
DT = 0.005
LIMITS = {"vmax": [4.0] * JOINTS, "amax": [20.0] * JOINTS, "jmax": [200.0] * JOINTS}
REL = 1e-4  # float rounding on a limit
log = logging.getLogger(__name__)


def random_path(rng: random.Random) -> tuple[list[float], list[list[float]]]:
    """A start and WAYPOINTS waypoints, each 0.05-0.3 rad (largest joint) from the one before."""
    q = [rng.uniform(-1.0, 1.0) for _ in range(JOINTS)]
    start, out = list(q), []
    for _ in range(WAYPOINTS):
        d = [rng.uniform(-1.0, 1.0) for _ in range(JOINTS)]
        scale = rng.uniform(0.05, 0.3) / max(abs(x) for x in d)
        q = [max(-2.0, min(2.0, a + scale * b)) for a, b in zip(q, d)]
        out.append(list(q))
    return start, out


def brace_runs(paths: list[tuple[list[float], list[list[float]]]], tool: Path) -> list[dict]:
    """Per path: the flowing motion's line, then one rest-to-rest line per leg."""
    lines = []
    for start, wps in paths:
        lines.append({"q0": start, "waypoints": wps, "tolerance": TOLERANCE, "dt": DT, **LIMITS})
        for a, b in zip([start] + wps, wps):
            lines.append({"q0": a, "q1": b, "dt": DT, **LIMITS})
    proc = subprocess.run(
        [str(tool)], input="\n".join(json.dumps(x) for x in lines) + "\n", capture_output=True, text=True
    )
    if proc.returncode != 0:
        raise RuntimeError(f"brace-traj exited {proc.returncode}: {proc.stderr.strip()[:500]}")
    return [json.loads(s) for s in proc.stdout.splitlines()]


def toppra_duration(start: list[float], wps: list[list[float]]) -> float:
    import toppra as ta  # noqa: PLC0415 (optional until this benchmark runs)
    import toppra.algorithm as algo  # noqa: PLC0415
    import toppra.constraint as constraint  # noqa: PLC0415

    ta.setup_logging("WARNING")
    pts = np.array([start] + wps)
    chord = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(pts, axis=0)).max(axis=1))])
    path = ta.SplineInterpolator(chord / chord[-1], pts)
    v = np.array([[-x, x] for x in LIMITS["vmax"]])
    a = np.array([[-x, x] for x in LIMITS["amax"]])
    cons = [constraint.JointVelocityConstraint(v), constraint.JointAccelerationConstraint(a)]
    traj = algo.TOPPRA(cons, path, parametrizer="ParametrizeConstAccel").compute_trajectory(0, 0)
    if traj is None:
        raise RuntimeError("TOPP-RA found no parametrisation")
    return float(traj.duration)


def violations(out: dict) -> bool:
    return any(
        got > lim * (1 + REL)
        for key, name in (("max_abs_v", "vmax"), ("max_abs_a", "amax"), ("max_abs_j", "jmax"))
        for got, lim in zip(out[key], LIMITS[name])
    )


def pct(values: list[float], q: float) -> float:
    return sorted(values)[int(q * (len(values) - 1))]


def run(paths: int = 200, seed: int = 1, tool: Path = BRACE_TRAJ) -> list[tuple[str, ...]]:
    if not tool.exists():
        raise RuntimeError(f"{tool} is missing (the native firmware tools are not built); run make build")
    rng = random.Random(seed)
    cases = [random_path(rng) for _ in range(paths)]
    outs = iter(brace_runs(cases, tool))
    flow, stop, topp, topp_rest, bad, missed = [], [], [], [], 0, 0
    for start, wps in cases:
        motion = next(outs)
        legs = [next(outs) for _ in wps]
        if "error" in motion or any("error" in leg for leg in legs):
            raise RuntimeError(f"brace-traj refused a path: {motion.get('error') or legs}")
        flow.append(motion["duration"])
        stop.append(sum(leg["duration"] for leg in legs))
        topp.append(toppra_duration(start, wps))
        # TOPP-RA stopping at every waypoint too: what resting costs without a jerk limit
        topp_rest.append(sum(toppra_duration(a, [b]) for a, b in zip([start] + wps, wps)))
        bad += violations(motion) + sum(violations(leg) for leg in legs)
        missed += sum(
            e > TOLERANCE or s <= 0.0 for e, s in zip(motion["waypoint_error"], motion["pass_speed"])
        )
    r_flow = [f / t for f, t in zip(flow, topp)]
    r_stop = [s / t for s, t in zip(stop, topp)]
    vs_stop = [f / s for f, s in zip(flow, stop)]
    return [
        ("paths (6 waypoints each, tolerance 0.02 rad)", f"{paths}", f"{paths}", ""),
        (
            "duration / TOPP-RA, median",
            f"{statistics.median(r_flow):.2f}",
            f"{statistics.median(r_stop):.2f}",
            "<= 1.25",
        ),
        ("duration / TOPP-RA, 95th percentile", f"{pct(r_flow, 0.95):.2f}", f"{pct(r_stop, 0.95):.2f}", ""),
        ("duration / stop-and-go, median", f"{statistics.median(vs_stop):.2f}", "1", ""),
        (
            "TOPP-RA at rest at every waypoint / TOPP-RA, median",
            "",
            f"{statistics.median([r / t for r, t in zip(topp_rest, topp)]):.2f}",
            "",
        ),
        (
            "duration / TOPP-RA at rest at every waypoint, median",
            f"{statistics.median([f / r for f, r in zip(flow, topp_rest)]):.2f}",
            f"{statistics.median([s / r for s, r in zip(stop, topp_rest)]):.2f}",
            "",
        ),
        ("paths over a limit (v, a, j per tick)", f"{bad}", "", "0"),
        ("waypoints missed or passed at rest", f"{missed}", "", "0"),
    ]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m brace_tools.bench.waypoints_vs_toppra",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--paths", type=int, default=200)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--brace-traj", type=Path, default=BRACE_TRAJ, help=f"the tool (default {BRACE_TRAJ})")
    args = p.parse_args(argv)
    try:
        print(format_table(HEADER, run(args.paths, args.seed, args.brace_traj)))
    except RuntimeError as e:
        print(
            f"brace: error: waypoint benchmark failed ({e}); run brace-traj by hand on a path",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
