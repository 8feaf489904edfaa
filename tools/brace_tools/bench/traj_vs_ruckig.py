"""Trajectory quality vs Ruckig: random 6-joint rest-to-rest moves with the same limits, planned by
the firmware's code (all moves through one ``brace-traj`` process) and by PyPI ``ruckig``
(``Synchronization.Time``) side by side; duration ratio, limit violations and time per plan.

Every move's inputs are rounded to float32 first, so both planners solve exactly the same problem
(the firmware plans in single precision).

Limit checks, the same for both planners:
  * analytic: brace-traj's max_abs_v/a/j (the plan's own v, a, j on a fine grid plus every phase
    boundary) and, for Ruckig, the extremes of its per-phase polynomials; a move violates when any
    joint exceeds a limit by more than ``ANALYTIC_REL_TOL`` (float rounding).
  * sampled: first and second divided differences of the position samples on the dt grid (by the
    mean value theorem they never exceed the true max |v| and |a|), with a tolerance for float32
    position rounding; plus arrival at the target at T.
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import ruckig
from tqdm import tqdm

from brace_tools.bench import format_table
from brace_tools.paths import FIRMWARE_HOST_BUILD

LOG = logging.getLogger("brace_tools.bench.traj_vs_ruckig")

HEADER = ("trajectories vs Ruckig", "brace", "ruckig", "target")
DOFS = 6
BRACE_TRAJ = FIRMWARE_HOST_BUILD / "brace-traj"
ANALYTIC_REL_TOL = 1e-5
POS_EPS = 1e-6  # rad: float32 rounding of positions up to ~3 rad (a few ulps)
ARRIVAL_TOL = 1e-5  # rad
RATIO_TARGET = 1.02

# Random limits: AX-12-like joints and well beyond, so that vmax-limited, amax-limited and
# jerk-only profiles all occur.
Q_RANGE = (-2.6, 2.6)  # rad (AX-12: +-150 deg)
V_RANGE = (0.3, 6.0)  # rad/s
A_RANGE = (1.0, 40.0)  # rad/s^2
J_RANGE = (5.0, 400.0)  # rad/s^3


@dataclass
class Move:
    q0: np.ndarray
    q1: np.ndarray
    vmax: np.ndarray
    amax: np.ndarray
    jmax: np.ndarray

    def to_json(self, dt: float) -> str:
        return json.dumps(
            {
                "q0": self.q0.tolist(),
                "q1": self.q1.tolist(),
                "vmax": self.vmax.tolist(),
                "amax": self.amax.tolist(),
                "jmax": self.jmax.tolist(),
                "dt": dt,
            }
        )


@dataclass
class Result:
    duration: float
    times: np.ndarray  # sample times
    positions: np.ndarray  # (samples, dofs)
    max_v: np.ndarray
    max_a: np.ndarray
    max_j: np.ndarray
    plan_us: float


def random_moves(count: int, seed: int, dofs: int = DOFS) -> list[Move]:
    """count moves, inputs rounded to float32 (then held as float64, exactly representable)."""
    rng = np.random.default_rng(seed)

    def draw(lo: float, hi: float, log: bool = False) -> np.ndarray:
        x = np.exp(rng.uniform(np.log(lo), np.log(hi), dofs)) if log else rng.uniform(lo, hi, dofs)
        return x.astype(np.float32).astype(np.float64)

    return [
        Move(
            draw(*Q_RANGE),
            draw(*Q_RANGE),
            draw(*V_RANGE, log=True),
            draw(*A_RANGE, log=True),
            draw(*J_RANGE, log=True),
        )
        for _ in range(count)
    ]


def run_brace(moves: list[Move], dt: float, exe: Path = BRACE_TRAJ) -> tuple[list[Result], float]:
    """All moves through one brace-traj process; returns the results and the process wall time (s)."""
    if not exe.exists():
        raise FileNotFoundError(f"{exe} not found")
    stdin = "\n".join(m.to_json(dt) for m in moves) + "\n"
    t0 = time.perf_counter()
    proc = subprocess.run([str(exe)], input=stdin, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"brace-traj exited {proc.returncode}: {proc.stderr.strip()[:500]}")
    lines = proc.stdout.splitlines()
    if len(lines) != len(moves):
        raise RuntimeError(f"brace-traj printed {len(lines)} lines for {len(moves)} moves")
    results = []
    for line in lines:
        out = json.loads(line)
        samples = np.asarray(out["samples"], dtype=np.float64)
        results.append(
            Result(
                out["duration"],
                samples[:, 0],
                samples[:, 1:],
                np.asarray(out["max_abs_v"]),
                np.asarray(out["max_abs_a"]),
                np.asarray(out["max_abs_j"]),
                out["plan_time_us"],
            )
        )
    return results, wall


def _ruckig_extremes(traj: ruckig.Trajectory, dofs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact max |v|, |a|, |j| per joint from Ruckig's piecewise-constant-jerk phases."""
    mv, ma, mj = np.zeros(dofs), np.zeros(dofs), np.zeros(dofs)
    for section in traj.profiles:
        for i, prof in enumerate(section):
            parts = [
                (prof.brake.t, prof.brake.j, prof.brake.v, prof.brake.a),
                (prof.t, prof.j, prof.v, prof.a),
            ]
            for ts, js, vs, as_ in parts:
                for k, (tk, jk) in enumerate(zip(ts, js)):
                    if tk <= 0.0:
                        continue
                    vk, ak = vs[k], as_[k]
                    cand = [abs(vk), abs(vk + ak * tk + 0.5 * jk * tk * tk)]
                    if jk != 0.0 and 0.0 < -ak / jk < tk:  # a crosses zero inside: v extreme
                        tau = -ak / jk
                        cand.append(abs(vk + ak * tau + 0.5 * jk * tau * tau))
                    mv[i] = max(mv[i], *cand)
                    ma[i] = max(ma[i], abs(ak), abs(ak + jk * tk))
                    mj[i] = max(mj[i], abs(jk))
    return mv, ma, mj


def run_ruckig(moves: list[Move], dt: float, progress: bool = True) -> list[Result]:
    """Plan each move with Ruckig (time synchronisation) and sample it on the same grid as brace-traj."""
    otg = ruckig.Ruckig(DOFS)
    results = []
    for m in tqdm(moves, desc="ruckig", unit="move", disable=not progress):
        inp = ruckig.InputParameter(DOFS)
        inp.current_position = m.q0.tolist()
        inp.current_velocity = [0.0] * DOFS
        inp.current_acceleration = [0.0] * DOFS
        inp.target_position = m.q1.tolist()
        inp.target_velocity = [0.0] * DOFS
        inp.target_acceleration = [0.0] * DOFS
        inp.max_velocity = m.vmax.tolist()
        inp.max_acceleration = m.amax.tolist()
        inp.max_jerk = m.jmax.tolist()
        inp.synchronization = ruckig.Synchronization.Time
        traj = ruckig.Trajectory(DOFS)
        t0 = time.perf_counter()
        res = otg.calculate(inp, traj)
        plan_us = (time.perf_counter() - t0) * 1e6
        if res not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise RuntimeError(f"ruckig failed with {res}")
        T = traj.duration
        times = np.append(np.arange(0.0, T, dt), T) if T > 0 else np.zeros(1)
        pos = np.array([traj.at_time(float(t))[0] for t in times])
        mv, ma, mj = _ruckig_extremes(traj, DOFS)
        results.append(Result(T, times, pos, mv, ma, mj, plan_us))
    return results


def analytic_violation(r: Result, m: Move) -> bool:
    tol = 1.0 + ANALYTIC_REL_TOL
    return bool(
        np.any(r.max_v > m.vmax * tol) or np.any(r.max_a > m.amax * tol) or np.any(r.max_j > m.jmax * tol)
    )


def sampled_violation(r: Result, m: Move, dt: float) -> bool:
    """Divided differences of the positions on the uniform part of the grid exceed vmax or amax."""
    h = np.diff(r.times)
    uniform = np.abs(h - dt) <= 1e-6 * dt
    q = r.positions
    n = int(np.argmin(uniform)) if not uniform.all() else len(h)  # the grid is uniform up to the final sample
    if n >= 1:
        v = np.diff(q[: n + 1], axis=0) / dt
        if np.any(np.abs(v) > m.vmax * (1.0 + 1e-4) + 2.0 * POS_EPS / dt):
            return True
    if n >= 2:
        a = np.diff(q[: n + 1], n=2, axis=0) / (dt * dt)
        if np.any(np.abs(a) > m.amax * (1.0 + 1e-4) + 4.0 * POS_EPS / (dt * dt)):
            return True
    return False


def arrival_failure(r: Result, m: Move) -> bool:
    return bool(
        abs(r.times[-1] - r.duration) > 1e-6 * max(1.0, r.duration)
        or np.any(np.abs(r.positions[-1] - m.q1) > ARRIVAL_TOL)
    )


def worst_ratio(r: Result, m: Move) -> float:
    return float(max(np.max(r.max_v / m.vmax), np.max(r.max_a / m.amax), np.max(r.max_j / m.jmax)))


def run(
    moves: int = 1000, seed: int = 1, dt: float = 0.005, brace_traj: Path = BRACE_TRAJ, progress: bool = True
) -> list[tuple[str, str, str, str]]:
    """The benchmark: rows of (metric, brace, ruckig, target)."""
    cases = random_moves(moves, seed)
    LOG.info("planning %d moves with %s", moves, brace_traj)
    brace, wall = run_brace(cases, dt, brace_traj)
    rk = run_ruckig(cases, dt, progress)
    ratios = [b.duration / r.duration for b, r in zip(brace, rk) if r.duration > 0]
    med, worst = statistics.median(ratios), max(ratios)

    def count(fn, results: list[Result], *extra) -> int:
        return sum(1 for r, m in zip(results, cases) if fn(r, m, *extra))

    def ok(good: bool) -> str:
        return "ok" if good else "MISSED"

    viol = {
        name: (count(fn, brace, *extra), count(fn, rk, *extra))
        for name, fn, extra in (
            ("analytic", analytic_violation, ()),
            ("sampled", sampled_violation, (dt,)),
            ("arrival", arrival_failure, ()),
        )
    }
    worst_b = max(worst_ratio(r, m) for r, m in zip(brace, cases))
    worst_r = max(worst_ratio(r, m) for r, m in zip(rk, cases))
    b_us = [r.plan_us for r in brace]
    r_us = [r.plan_us for r in rk]
    return [
        (f"moves (6 joints, seed {seed}, dt {dt:g} s)", str(moves), str(moves), ""),
        (
            "duration ratio brace/ruckig, median",
            f"{med:.7f}",
            "1",
            f"<= {RATIO_TARGET} {ok(med <= RATIO_TARGET)}",
        ),
        (
            "duration ratio brace/ruckig, max",
            f"{worst:.7f}",
            "1",
            f"<= {RATIO_TARGET} {ok(worst <= RATIO_TARGET)}",
        ),
        (
            f"moves over a limit, analytic v/a/j (rel tol {ANALYTIC_REL_TOL:g})",
            str(viol["analytic"][0]),
            str(viol["analytic"][1]),
            f"0 {ok(viol['analytic'][0] == 0)}",
        ),
        (
            "moves over a limit, sampled positions (divided differences)",
            str(viol["sampled"][0]),
            str(viol["sampled"][1]),
            f"0 {ok(viol['sampled'][0] == 0)}",
        ),
        (
            f"moves not at target at T (> {ARRIVAL_TOL:g} rad)",
            str(viol["arrival"][0]),
            str(viol["arrival"][1]),
            f"0 {ok(viol['arrival'][0] == 0)}",
        ),
        (
            "worst peak / limit over v, a, j",
            f"{worst_b:.7f}",
            f"{worst_r:.7f}",
            f"<= 1 + {ANALYTIC_REL_TOL:g}",
        ),
        (
            "time per plan, median (us)",
            f"{statistics.median(b_us):.2f}",
            f"{statistics.median(r_us):.2f}",
            "",
        ),
        (
            "time per plan, 99th percentile (us)",
            f"{np.percentile(b_us, 99):.2f}",
            f"{np.percentile(r_us, 99):.2f}",
            "",
        ),
        ("brace-traj process per move incl. sampling + JSON (us)", f"{wall / moves * 1e6:.0f}", "", ""),
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m brace_tools.bench.traj_vs_ruckig",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--moves", type=int, default=1000, help="random 6-joint moves (default 1000)")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    ap.add_argument("--dt", type=float, default=0.005, help="sample period in s (default 0.005, 200 Hz)")
    ap.add_argument("--brace-traj", type=Path, default=BRACE_TRAJ, help=f"the tool (default {BRACE_TRAJ})")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("-v", "--verbose", action="store_true", help="log diagnostics")
    args = ap.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(name)s: %(message)s"
    )
    if args.moves < 1 or not args.dt > 0:
        ap.error("--moves must be >= 1 and --dt > 0")
    try:
        rows = run(args.moves, args.seed, args.dt, args.brace_traj, progress=not args.no_progress)
    except FileNotFoundError as e:
        print(
            f"brace: error: cannot run the trajectory benchmark ({e}); build it with make -C firmware host",
            file=sys.stderr,
        )
        return 1
    except RuntimeError as e:
        print(
            f"brace: error: trajectory benchmark failed ({e}); run brace-traj by hand on the moves",
            file=sys.stderr,
        )
        return 1
    print(format_table(HEADER, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
