"""brace plan's approaches, slides and retreats are waypoint motions that flow: run through the
firmware's own trajectory code (brace-traj) tick by tick, the fingertip (forward kinematics of the
arm file) stays within 0.5 mm of the planned path, and the plan takes less time than the same plan
stop-and-go."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from brace_tools.paths import DATA, HOST_BUILD
from brace_tools.plan_flow import fk_agreement_mm, motions, run_plan, step_of

BRACE = Path(os.environ.get("BRACE_BIN", HOST_BUILD / "brace"))
ARM = DATA / "arm" / "reactor.yaml"
MAX_DEVIATION_MM = 0.5  # issue 15


def plan(scene: str, out: Path, *extra: str) -> dict:
    proc = subprocess.run(
        [str(BRACE), "plan", str(DATA / "scenes" / scene), "-o", str(out), *extra],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def demo_plans(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, dict]:
    d = tmp_path_factory.mktemp("flow")
    return plan("demo", d / "flow.json"), plan("demo", d / "stop.json", "--stop-and-go")


def test_demo_plan_sends_every_approach_slide_and_retreat_as_a_waypoint_motion(demo_plans) -> None:
    flow, stop = demo_plans
    flowing = [g for g in motions(flow) if len(g) > 1]
    kinds = sorted({step_of(flow, g[0])[0].split()[0] for g in flowing})
    assert kinds == ["approach", "retreat", "slide"], kinds
    # every segment of a way down, a slide or a way up flows on, unless its straight joint line
    # needs no waypoint in between (one segment for the step)
    in_motion = {i for g in flowing for i in g}
    for i in range(len(flow["segments"])):
        step, first = step_of(flow, i)
        alone = (i + 1 == len(flow["segments"]) or step_of(flow, i + 1)[1]) and first
        if step.split()[0] in ("slide", "retreat") or (step.startswith("approach") and not first):
            assert i in in_motion or alone, (i, step)
    for g in flowing:
        segs = [flow["segments"][i] for i in g]
        assert [s["waypoint"] for s in segs] == list(range(len(g))) and len(g) <= 16
        assert all(s["blend_tolerance"] > 0 for s in segs[:-1]) and segs[-1]["blend_tolerance"] == 0
        assert segs[0]["start_position"] == flow["segments"][g[0] - 1]["position"]
    # stop-and-go: every segment alone, as before waypoint motions
    assert all(len(g) == 1 for g in motions(stop))
    assert all(s["blend_tolerance"] == 0 for s in stop["segments"])


def test_forward_kinematics_here_agrees_with_the_planners_fingertips(demo_plans) -> None:
    for p in demo_plans:
        assert fk_agreement_mm(p, ARM) < 1e-3


def test_demo_fingertip_stays_within_half_a_mm_of_the_planned_path(demo_plans) -> None:
    flow, stop = demo_plans
    runs = run_plan(flow, ARM)
    checked = [r for r in runs if r.checked]
    worst = max(checked, key=lambda r: r.deviation_mm)
    assert worst.deviation_mm <= MAX_DEVIATION_MM, (worst.step, worst.deviation_mm)
    # and flowing is faster than stopping at every waypoint, on the same plan
    flow_s = sum(r.duration for r in runs)
    stop_s = sum(r.duration for r in run_plan(stop, ARM))
    assert flow_s < 0.9 * stop_s, (flow_s, stop_s)


@pytest.mark.parametrize("scene", ["s003", "s006", "s009", "s011", "demo-pincher"])
def test_generated_scene_fingertip_stays_within_half_a_mm_of_the_planned_path(
    scene: str, tmp_path: Path
) -> None:
    # the 4-DOF Pincher's slides are waist slides: arcs about the base, not straight lines
    arm = DATA / "arm" / "pincher.yaml" if scene.endswith("pincher") else ARM
    extra = ("--arm", str(arm), "--place-arm") if scene.endswith("pincher") else ()
    p = plan(scene.split("-")[0], tmp_path / "plan.json", *extra)
    runs = [r for r in run_plan(p, arm) if r.checked]
    assert any(len(r.segments) > 1 for r in runs)
    worst = max(runs, key=lambda r: r.deviation_mm)
    assert worst.deviation_mm <= MAX_DEVIATION_MM, (worst.step, worst.deviation_mm)
