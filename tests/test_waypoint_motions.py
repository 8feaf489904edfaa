"""Waypoint motions on the emulated controller (native and the real ELF under QEMU) against the AX-12
simulator: a motion flows through its waypoints without stopping and ends on the last; a bad one is
refused with its waypoint index and nothing of it moves."""

from __future__ import annotations

import time

import pytest

from brace import command_t, controller_status_t, link_ack_t
from brace_tools.link.client import POSITION_UNIT_RAD, ControllerClient, RequestRefused

TWO_UNITS = 2 * POSITION_UNIT_RAD
TOLERANCE = 0.02


def slide() -> list[list[float]]:
    """Ten waypoints 0.06 rad apart on the waist while the shoulder turns back and the wrist holds."""
    return [[0.06 * k, -0.04 * k, 0.3, 0.0, 0.0] for k in range(1, 11)]


def goals_now(client: ControllerClient) -> list[float]:
    st = client.read_status()
    return list(st.goal[: st.num_joints])


def test_waypoint_motion_flows_through_its_waypoints_and_ends_on_the_last(client: ControllerClient) -> None:
    client.command(command_t.TORQUE_ON)
    waypoints = slide()
    motion = client.motion(waypoints, goals_now(client), TOLERANCE)
    trace: list[tuple[float, list[float]]] = []
    client.on_status = lambda st: trace.append((st.utime / 1e6, list(st.goal[: st.num_joints])))
    result = client.run_segments(motion, timeout_s=30.0, tolerance_rad=TWO_UNITS)
    client.on_status = None
    assert result.ok, result.reason
    st = result.status
    assert st.segments_done >= len(waypoints) and st.last_done_segment == motion[-1].segment_id
    assert max(abs(g - w) for g, w in zip(st.position[:5], waypoints[-1])) <= TWO_UNITS
    # the commanded goal passes each intermediate waypoint within the tolerance, still moving
    # (telemetry comes every 10 ms of controller time; the speed is the goal's change around it)
    for w in waypoints[:-1]:
        i = min(range(1, len(trace) - 1), key=lambda k: max(abs(g - x) for g, x in zip(trace[k][1], w)))
        (t0, g0), (t1, g1) = trace[i - 1], trace[i + 1]
        assert max(abs(g - x) for g, x in zip(trace[i][1], w)) <= TOLERANCE + 0.01
        assert abs(g1[0] - g0[0]) / (t1 - t0) > 0.05, f"at rest near waypoint {w}"


def test_bad_waypoint_motion_is_refused_with_its_index_and_nothing_moves(client: ControllerClient) -> None:
    client.command(command_t.TORQUE_ON)
    start = goals_now(client)
    waypoints = slide()
    waypoints[3][1] = 9.0  # beyond the shoulder's limit
    motion = client.motion(waypoints, start, TOLERANCE)
    client.command(command_t.START)
    with pytest.raises(RequestRefused) as refused:
        for seg in motion:
            client.queue_segment(seg)
    ack = refused.value.ack
    assert ack.code == link_ack_t.JOINT_LIMIT and ack.waypoint == 3 and ack.joint == 1
    assert "at waypoint 3" in str(refused.value)
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        client.pump(0.02)
    st = client.read_status()
    assert st.queue_depth == 0 and st.active_segment == -1
    assert list(st.goal[:5]) == pytest.approx(start, abs=1e-6)
    assert st.state == controller_status_t.STATE_RUNNING
    # the controller expects the motion again from its waypoint 0, with the same id
    assert client.next_segment_id == motion[0].segment_id
    fixed = client.motion(slide()[:3], start, TOLERANCE)
    result = client.run_segments(fixed, timeout_s=30.0, tolerance_rad=TWO_UNITS)
    assert result.ok, result.reason
