"""A plan.json's arm motions as the controller runs them, and how far the fingertip strays from the
planned path.

Every motion of the plan (a waypoint motion: consecutive segments with waypoint 0, 1, .. and a blend
tolerance; else a lone rest-to-rest segment) goes through ``brace-traj``, the firmware's own
trajectory code and motion state machine built for the host, at the control tick. Forward kinematics
of the arm file (the links and joints ``brace plan`` used) turns each tick's goals into the
fingertip centre, which is compared with the planned path: the polyline through the planner's own
fingertip centres of the motion from where it starts (plan.json's ``fingertip_mm`` of each waypoint
sent and ``path_mm``, the planned points between that were left out, every 2.5 mm at most). The
transit to the first approach pose of a move has no planned path (it is free motion above the
table) and is timed but not checked.
"""

from __future__ import annotations

import json
import math
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .paths import FIRMWARE_HOST_BUILD

BRACE_TRAJ = FIRMWARE_HOST_BUILD / "brace-traj"
DT = 0.005  # s, the controller's 200 Hz tick


class PlanFlowError(RuntimeError):
    """The plan, the arm file or brace-traj cannot give a fingertip path (the message says which)."""


@dataclass
class ArmFk:
    """The fingertip centre of a top-down arm: the forward kinematics brace plan's IK inverts
    (host/src/arm/kinematics.cpp: waist about +z from +y, shoulder, elbow, wrist pitching forward)."""

    base_height: float
    upper_arm: float
    forearm: float
    hand: float
    index: dict[str, int]  # waist, shoulder, elbow, wrist -> joint index

    @classmethod
    def load(cls, arm_file: Path) -> ArmFk:
        doc = yaml.safe_load(Path(arm_file).read_text())
        links = doc.get("links") if isinstance(doc, dict) else None
        if not isinstance(links, dict):
            raise PlanFlowError(f"{arm_file} has no links: (a URDF arm file); pass an arm file with links")
        names = [j.get("name") for j in doc.get("joints", [])]
        index = {}
        for n in ("waist", "shoulder", "elbow", "wrist"):
            if n not in names:
                raise PlanFlowError(f"{arm_file} has no joint '{n}'; the fingertip needs it")
            index[n] = names.index(n)
        return cls(*(float(links[k]) for k in ("base_height", "upper_arm", "forearm", "hand")), index)

    def fingertip(self, q: np.ndarray) -> np.ndarray:
        """Fingertip centres (arm frame, m) of joint vectors q (rows)."""
        q = np.atleast_2d(q)
        w, s = q[:, self.index["waist"]], q[:, self.index["shoulder"]]
        a2, a3 = s + q[:, self.index["elbow"]], s + q[:, self.index["elbow"]] + q[:, self.index["wrist"]]
        r = self.upper_arm * np.sin(s) + self.forearm * np.sin(a2) + self.hand * np.sin(a3)
        z = self.base_height + self.upper_arm * np.cos(s) + self.forearm * np.cos(a2) + self.hand * np.cos(a3)
        return np.stack([-r * np.sin(w), r * np.cos(w), z], axis=1)


def table_mm(plan: dict[str, Any], p_arm: np.ndarray) -> np.ndarray:
    """Arm frame (m) -> the plan's table frame (mm), z unchanged but in mm."""
    base = plan["arm"]["base"]
    c, s = math.cos(base["theta"]), math.sin(base["theta"])
    x, y = p_arm[:, 0] * 1000, p_arm[:, 1] * 1000
    return np.stack([c * x - s * y + base["x_mm"], s * x + c * y + base["y_mm"], p_arm[:, 2] * 1000], axis=1)


def motions(plan: dict[str, Any]) -> list[list[int]]:
    """The plan's segments grouped as the controller runs them: a waypoint motion's segments
    together (up to the one with blend tolerance 0), every other segment alone."""
    out: list[list[int]] = []
    for i, s in enumerate(plan["segments"]):
        if s.get("waypoint", 0) > 0 and out:
            out[-1].append(i)
        else:
            out.append([i])
    return out


def step_of(plan: dict[str, Any], i: int) -> tuple[str, bool]:
    """The name of segment i's step, and whether i is its first segment."""
    name, first = "", False
    for st in plan.get("steps", []):
        if st["first_segment"] <= i:
            name, first = st["name"], st["first_segment"] == i
    return name, first


def _line(plan: dict[str, Any], group: list[int], q0: list[float]) -> dict[str, Any]:
    seg = [plan["segments"][i] for i in group]
    n = plan["num_joints"]
    # the controller's configured limits bound every segment's: at least the largest of the motion's
    lim = {
        k: [max(s[k][j] for s in seg) for j in range(n)]
        for k in ("max_velocity", "max_acceleration", "max_jerk")
    }
    line: dict[str, Any] = {"q0": q0, "vmax": lim["max_velocity"], "amax": lim["max_acceleration"]}
    line.update({"jmax": lim["max_jerk"], "dt": DT})
    if len(group) == 1:
        line.update({"q1": seg[0]["position"][:n], "min_duration": seg[0].get("min_duration", 0.0)})
    else:
        line.update({"waypoints": [s["position"][:n] for s in seg], "tolerance": seg[0]["blend_tolerance"]})
        # each segment's own limits, as braced sends them
        for key, name in (
            ("vmax_each", "max_velocity"),
            ("amax_each", "max_acceleration"),
            ("jmax_each", "max_jerk"),
        ):
            line[key] = [s[name][:n] for s in seg]
    return line


@dataclass
class MotionRun:
    segments: list[int]
    step: str
    duration: float  # s
    checked: bool  # False: a transit with no planned path
    deviation_mm: float = 0.0  # the farthest tick's fingertip from the planned path
    samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))  # [t, q...] per tick


def _polyline_distance(p: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance of each point of p to the polyline through line's points (all mm)."""
    best = np.full(len(p), np.inf)
    for a, b in zip(line[:-1], line[1:]) if len(line) > 1 else [(line[0], line[0])]:
        d = b - a
        L = float(d @ d)
        u = np.clip(((p - a) @ d) / L, 0.0, 1.0) if L > 0 else np.zeros(len(p))
        best = np.minimum(best, np.linalg.norm(p - (a + u[:, None] * d), axis=1))
    return best


def run_plan(
    plan: dict[str, Any],
    arm_file: Path,
    q_start: list[float] | None = None,
    tool: Path = BRACE_TRAJ,
    alone: bool = False,
) -> list[MotionRun]:
    """Every motion of the plan through brace-traj, from q_start (default: every joint at 0, where
    the simulated servos start), with the fingertip's deviation from the planned path. alone: every
    segment on its own, at rest at each waypoint (stop-and-go on the same waypoints)."""
    if not tool.exists():
        raise PlanFlowError(f"{tool} is missing; build it with make -C firmware host")
    fk = ArmFk.load(arm_file)
    n = plan["num_joints"]
    groups = [[i] for i in range(len(plan["segments"]))] if alone else motions(plan)
    q0 = list(q_start) if q_start is not None else [0.0] * n
    lines = []
    for g in groups:
        lines.append(_line(plan, g, q0))
        q0 = plan["segments"][g[-1]]["position"][:n]
    proc = subprocess.run(
        [str(tool)], input="".join(json.dumps(x) + "\n" for x in lines), capture_output=True, text=True
    )
    answers = [json.loads(x) for x in proc.stdout.splitlines()]
    if proc.returncode != 0 or len(answers) != len(lines):
        bad = next((f"motion {i}: {a['error']}" for i, a in enumerate(answers) if "error" in a), proc.stderr)
        raise PlanFlowError(f"brace-traj refused the plan ({bad.strip()[:300]})")
    runs = []
    for k, (g, ans) in enumerate(zip(groups, answers)):
        step, first = step_of(plan, g[0])
        samples = np.array(ans["samples"], dtype=float)
        transit = k == 0 or (first and step.startswith("approach"))
        run = MotionRun(g, step, float(ans["duration"]), not transit, 0.0, samples)
        if run.checked:
            path = np.array(planned_path(plan, g))
            run.deviation_mm = float(
                _polyline_distance(table_mm(plan, fk.fingertip(samples[:, 1:])), path).max()
            )
        runs.append(run)
    return runs


def planned_path(plan: dict[str, Any], group: list[int]) -> list[list[float]]:
    """The planned fingertip path of segments `group` (table mm): from where the first starts through
    every planned point (the waypoints sent, and between them those left out: path_mm)."""
    out = [plan["segments"][group[0] - 1]["fingertip_mm"]]
    for i in group:
        out += plan["segments"][i].get("path_mm", []) + [plan["segments"][i]["fingertip_mm"]]
    return out


def fk_agreement_mm(plan: dict[str, Any], arm_file: Path) -> float:
    """The largest distance between this module's fingertip at a segment's target and the planner's
    planned fingertip there: the forward kinematics here and brace plan's IK agree when it is ~0."""
    fk = ArmFk.load(arm_file)
    q = np.array([s["position"][: plan["num_joints"]] for s in plan["segments"]])
    want = np.array([s["fingertip_mm"] for s in plan["segments"]])
    return float(np.linalg.norm(table_mm(plan, fk.fingertip(q)) - want, axis=1).max())
