"""brace-send-plan: publish a plan (JSON) on BRACE_PLAN and, unless --no-wait, follow
BRACE_PLAN_STATUS until the plan is done (exit 0) or failed/rejected/duplicate (exit 1).

plan.json:
    {"version": 1, "plan_id": 17, "name": "pen into cap", "joint_names": ["base", ...],
     "segments": [{"position": [...], "max_velocity": [...], "max_acceleration": [...],
                   "max_jerk": [...], "min_duration": 0.5, "waypoint": 0, "blend_tolerance": 0.0,
                   "start_position": [...]}, ...],
     "steps": [{"name": "approach", "first_segment": 0}, ...]}
Limits may be left out (0 = the arm's); plan_id defaults to the current time in microseconds. The
waypoint fields (segment_t.lcm) may be left out too: a lone rest-to-rest segment.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from pathlib import Path
from typing import Any

import lcm
from tqdm import tqdm

from brace import plan_status_t, plan_t, segment_t

log = logging.getLogger(__name__)
MAX_JOINTS = 8
STATE_NAMES = {v: k for k, v in vars(plan_status_t).items() if k.isupper() and isinstance(v, int)}


class PlanError(ValueError):
    """plan.json is not a usable plan (the message names the field)."""


def _floats(values: Any, n: int, where: str, default: float | None = None) -> list[float]:
    if values is None and default is not None:
        return [default] * MAX_JOINTS
    if not isinstance(values, list) or len(values) != n:
        raise PlanError(f"{where} must be a list of {n} numbers")
    out = []
    for v in values:
        if not isinstance(v, (int, float)) or not math.isfinite(v):
            raise PlanError(f"{where} must hold finite numbers")
        out.append(float(v))
    return out + [0.0] * (MAX_JOINTS - n)


def plan_from_json(doc: dict[str, Any]) -> plan_t:
    if not isinstance(doc, dict):
        raise PlanError("the file must hold one JSON object")
    if doc.get("version", 1) != 1:
        raise PlanError(f"version {doc.get('version')} is not supported (1 is)")
    segs = doc.get("segments")
    if not isinstance(segs, list) or not segs:
        raise PlanError("segments must be a non-empty list")
    names = doc.get("joint_names")
    n = len(names) if isinstance(names, list) else len(segs[0].get("position", []))
    if not 1 <= n <= MAX_JOINTS:
        raise PlanError(f"a plan needs 1..{MAX_JOINTS} joints, not {n}")
    p = plan_t()
    p.utime = time.time_ns() // 1000
    p.plan_id = int(doc.get("plan_id", p.utime))
    p.name = str(doc.get("name", ""))
    p.num_joints = n
    p.joint_names = [str(x) for x in names] if isinstance(names, list) else [f"j{i}" for i in range(n)]
    p.segments = []
    for i, s in enumerate(segs):
        where = f"segments[{i}]"
        if not isinstance(s, dict):
            raise PlanError(f"{where} must be an object")
        seg = segment_t()
        seg.utime = p.utime
        seg.segment_id = i
        seg.plan_id = p.plan_id & 0x7FFFFFFF
        seg.num_joints = n
        seg.position = _floats(s.get("position"), n, f"{where}.position")
        seg.max_velocity = _floats(s.get("max_velocity"), n, f"{where}.max_velocity", 0.0)
        seg.max_acceleration = _floats(s.get("max_acceleration"), n, f"{where}.max_acceleration", 0.0)
        seg.max_jerk = _floats(s.get("max_jerk"), n, f"{where}.max_jerk", 0.0)
        seg.min_duration = float(s.get("min_duration", 0.0))
        # a waypoint motion (brace plan's approach, slide, retreat) flows through its waypoints
        seg.waypoint = s.get("waypoint", 0)
        if not isinstance(seg.waypoint, int) or not 0 <= seg.waypoint < 2**15:
            raise PlanError(f"{where}.waypoint must be an integer 0..32767")
        seg.blend_tolerance = _floats([s.get("blend_tolerance", 0.0)], 1, f"{where}.blend_tolerance")[0]
        seg.start_position = _floats(s.get("start_position"), n, f"{where}.start_position", 0.0)
        p.segments.append(seg)
    p.num_segments = len(p.segments)
    steps = doc.get("steps", [])
    p.num_steps = len(steps)
    p.step_names = [str(st.get("name", "")) for st in steps]
    p.step_first_segment = [int(st.get("first_segment", 0)) for st in steps]
    return p


def follow(lc: lcm.LCM, plan: plan_t, timeout_s: float) -> plan_status_t | None:
    """Wait for the final status of plan (DONE, FAILED, DUPLICATE, REJECTED); None on timeout."""
    final: list[plan_status_t] = []
    bar = tqdm(total=plan.num_segments, unit="segment", desc=f"plan {plan.plan_id}", file=sys.stderr)

    def on_status(_channel: str, data: bytes) -> None:
        st = plan_status_t.decode(data)
        if st.plan_id != plan.plan_id:
            return
        bar.n = st.segments_done
        bar.set_postfix_str(STATE_NAMES.get(st.state, str(st.state)).lower())
        if st.state in (
            plan_status_t.DONE,
            plan_status_t.FAILED,
            plan_status_t.DUPLICATE,
            plan_status_t.REJECTED,
        ):
            final.append(st)

    sub = lc.subscribe("BRACE_PLAN_STATUS", on_status)
    lc.publish("BRACE_PLAN", plan.encode())
    end = time.monotonic() + timeout_s
    while not final and time.monotonic() < end:
        lc.handle_timeout(50)
    lc.unsubscribe(sub)
    bar.close()
    return final[0] if final else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="brace-send-plan",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("plan", type=Path, help="plan.json (format: see the module docstring / README)")
    ap.add_argument("--lcm-url", default=None, help="LCM provider (default: $LCM_DEFAULT_URL)")
    ap.add_argument("--plan-id", type=int, default=None, help="override the file's plan_id")
    ap.add_argument("--no-wait", action="store_true", help="publish and exit without following the status")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds to wait for the end (default 600)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        plan = plan_from_json(json.loads(args.plan.read_text()))
    except OSError as e:
        print(f"brace: error: cannot read {args.plan} ({e.strerror}); check the path", file=sys.stderr)
        return 1
    except (json.JSONDecodeError, PlanError, TypeError, ValueError) as e:
        print(f"brace: error: {args.plan} is not a plan ({e}); see brace-send-plan --help", file=sys.stderr)
        return 1
    if args.plan_id is not None:
        plan.plan_id = args.plan_id
    lc = lcm.LCM(args.lcm_url) if args.lcm_url else lcm.LCM()
    if args.no_wait:
        lc.publish("BRACE_PLAN", plan.encode())
        log.info("published plan %d (%d segments) on BRACE_PLAN", plan.plan_id, plan.num_segments)
        return 0
    st = follow(lc, plan, args.timeout)
    if st is None:
        print(
            f"brace: error: no final BRACE_PLAN_STATUS for plan {plan.plan_id} within {args.timeout:g} s "
            "(is braced running on this LCM URL?); check braced and --lcm-url",
            file=sys.stderr,
        )
        return 1
    name = STATE_NAMES.get(st.state, str(st.state))
    if st.state != plan_status_t.DONE:
        print(
            f"brace: error: plan {plan.plan_id} {name.lower()} ({st.reason or 'no reason given'}); "
            "fix the cause and publish it under a new plan_id",
            file=sys.stderr,
        )
        return 1
    log.info("plan %d done: %d segments", plan.plan_id, st.segments_done)
    return 0


if __name__ == "__main__":
    sys.exit(main())
