"""brace-traj's waypoint form: the firmware's motion state machine run tick by tick from the command
line, as tests and benches use it."""

from __future__ import annotations

import json
import subprocess

import pytest

from brace_tools.paths import FIRMWARE_HOST_BUILD

BRACE_TRAJ = FIRMWARE_HOST_BUILD / "brace-traj"
LIMITS = {"vmax": [4.0, 4.0, 2.0], "amax": [20.0, 20.0, 10.0], "jmax": [200.0, 200.0, 100.0]}


def run_tool(*lines: dict) -> tuple[int, list[dict], str]:
    if not BRACE_TRAJ.exists():
        pytest.skip(f"{BRACE_TRAJ} is not built (make -C firmware)")
    proc = subprocess.run(
        [str(BRACE_TRAJ)],
        input="\n".join(json.dumps(x) for x in lines) + "\n",
        capture_output=True,
        text=True,
    )
    return proc.returncode, [json.loads(s) for s in proc.stdout.splitlines()], proc.stderr


def corner_path() -> dict:
    """Out along joint 0, round a corner onto joint 1, joint 2 turning throughout."""
    wp = [[0.1 * k, 0.0, 0.02 * k] for k in range(1, 5)] + [
        [0.4, 0.1 * k, 0.08 + 0.02 * k] for k in range(1, 5)
    ]
    return {"q0": [0.0, 0.0, 0.0], "waypoints": wp, "tolerance": 0.02, "dt": 0.005, **LIMITS}


def test_waypoint_motion_passes_every_waypoint_within_tolerance_and_limits() -> None:
    move = corner_path()
    rc, (out,), _ = run_tool(move)
    assert rc == 0
    for name in ("vmax", "amax", "jmax"):
        key = {"vmax": "max_abs_v", "amax": "max_abs_a", "jmax": "max_abs_j"}[name]
        assert all(got <= lim * (1 + 1e-4) for got, lim in zip(out[key], move[name]))
    assert len(out["waypoint_error"]) == len(move["waypoints"]) - 1
    assert max(out["waypoint_error"]) <= move["tolerance"]
    assert min(out["pass_speed"]) > 0.05  # it never stops at a waypoint
    t_end, *q_end = out["samples"][-1]
    assert t_end == pytest.approx(out["duration"])
    assert q_end == pytest.approx(move["waypoints"][-1], abs=1e-5)
    dt = move["dt"]
    for (t0, *q0), (t1, *q1) in zip(out["samples"], out["samples"][1:]):
        assert t1 - t0 == pytest.approx(dt, rel=1e-6)
        assert all(abs(b - a) <= v * dt * (1 + 1e-4) + 1e-6 for a, b, v in zip(q0, q1, move["vmax"]))


def test_waypoint_motion_is_faster_than_each_waypoint_at_rest() -> None:
    move = corner_path()
    stops = []
    start = move["q0"]
    for q in move["waypoints"]:
        stops.append({"q0": start, "q1": q, "dt": move["dt"], **LIMITS})
        start = q
    rc, outs, _ = run_tool(move, *stops)
    assert rc == 0
    flowing, stop_and_go = outs[0]["duration"], sum(o["duration"] for o in outs[1:])
    assert flowing < 0.9 * stop_and_go


def test_each_waypoints_own_limits_bind_its_segment() -> None:
    move = corner_path()
    slow = [[0.3, 1.0, 0.5] if k < 4 else LIMITS["vmax"] for k in range(len(move["waypoints"]))]
    rc, (base, limited), _ = run_tool(move, {**move, "vmax_each": slow})
    assert rc == 0
    # the four segments along joint 0 run at up to 0.3 rad/s, the rest keep the motion's limits
    assert base["max_abs_v"][0] > 0.5
    assert limited["max_abs_v"][0] <= 0.3 * (1 + 1e-4)
    assert limited["duration"] > base["duration"]
    assert max(limited["waypoint_error"]) <= move["tolerance"]


@pytest.mark.parametrize(
    ("change", "says"),
    [
        ({"tolerance": 0.2}, "waypoint 0 refused: BAD_TOLERANCE"),
        ({"tolerance": -1}, "BAD_TOLERANCE"),
        ({"waypoints": [[0.1, 0.0, 0.0]]}, "at least 2 waypoints"),
        ({"q1": [1, 1, 1]}, "key 'q1': not with waypoints"),
        ({"waypoints": [[0.1, 0.0, 0.0]] * 17}, "more waypoints than the controller's queue holds"),
        ({"waypoints": [[0.1, 0.0], [0.2, 0.0]]}, "array length differs from q0"),
        ({"vmax_each": [[1.0, 1.0, 1.0]]}, "key 'vmax_each': needs one row per waypoint"),
        ({"jmax_each": [[100.0, 0.0, 100.0]] * 8}, "key 'jmax_each': every limit must be > 0"),
    ],
)
def test_bad_waypoint_motion_gets_one_error_line_naming_it(change: dict, says: str) -> None:
    move = {**corner_path(), **change}
    rc, (out,), err = run_tool(move)
    assert rc == 1
    assert says in out["error"]
    assert err.startswith("brace: error: line 1: move rejected (") and says in err
