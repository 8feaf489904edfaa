"""The emulated controller (native and the real ELF under QEMU) against the AX-12 simulator:
handshake, bus scan, trajectories, stop/estop, watchdog, servo faults and recovery."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import pytest
from conftest import SimControl, start_emulator

from brace import command_t, controller_status_t, hello_t
from brace_tools.emu import EMULATED_WATCHDOG_MS
from brace_tools.link.client import (
    POSITION_UNIT_RAD,
    STATE_NAMES,
    ControllerClient,
    LinkError,
    RequestRefused,
    fault_names,
)
from brace_tools.link.session import HandshakeError

S = controller_status_t
TWO_UNITS = 2 * POSITION_UNIT_RAD


def keep_alive(client: ControllerClient, seconds: float) -> None:
    """Wait while the link stays alive (keepalives go out; a plain sleep would trip the watchdog)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        client.pump(0.02)


def positions(st: controller_status_t) -> list[float]:
    return list(st.position[: st.num_joints])


def test_handshake_reports_protocol_and_every_simulated_servo(client: ControllerClient) -> None:
    h = client.hello_reply
    assert h.protocol_version == hello_t.PROTOCOL_VERSION
    assert h.num_joints == 5
    assert list(h.servo_id[:5]) == [1, 2, 3, 4, 5]
    assert list(h.servo_found[:5]) == [1, 1, 1, 1, 1]
    st = client.wait_status(2.0)
    assert st.state == S.STATE_IDLE and st.faults == 0


@pytest.mark.parametrize("variant", ["native", "qemu"])
def test_bus_scan_finds_exactly_the_simulated_ids(variant: str) -> None:
    emu = start_emulator(variant, ids=(1, 2, 4))
    try:
        with ControllerClient.open(emu.link_path) as c:
            h = c.hello()
            assert list(h.servo_found[:5]) == [1, 1, 0, 1, 0]
            st = c.wait_status(2.0)
            assert st.faults & S.FAULT_SERVO_MISSING
            assert list(st.servo_ok[:5]) == [1, 1, 0, 1, 0]
    finally:
        emu.stop()


def test_multi_waypoint_trajectory_ends_within_two_units(client: ControllerClient) -> None:
    client.command(command_t.TORQUE_ON)
    waypoints = [[0.4, -0.3, 0.2, 0.8, 0.1], [-0.5, 0.6, -0.4, 0.0, 0.3], [0.1, 0.2, 0.3, -0.6, -0.2]]
    segments = []
    for k, q in enumerate(waypoints):
        seg = client.segment(q)
        seg.segment_id = k + 1
        segments.append(seg)
    result = client.run_segments(segments, timeout_s=20.0, tolerance_rad=TWO_UNITS)
    assert result.ok, result.reason
    st = result.status
    assert st.segments_done == 3 and st.last_done_segment == 3
    for got, want in zip(positions(st), waypoints[-1]):
        assert abs(got - want) <= TWO_UNITS


def test_joints_arrive_together(client: ControllerClient) -> None:
    """Very different distances per joint: the commanded goals all reach their targets in the same
    tick, and the simulated servos within a few ticks of each other."""
    client.command(command_t.TORQUE_ON)
    target = [1.2, 0.05, -0.6, 0.3, -1.0]
    trace: list[tuple[float, list[float], list[float]]] = []
    client.on_status = lambda st: trace.append((st.utime / 1e6, list(st.goal[:5]), positions(st)))
    result = client.run_segments([client.segment(target)], timeout_s=20.0)
    client.on_status = None
    assert result.ok, result.reason

    def first_time(series_index: int, joint: int, tol: float) -> float:
        for t, goal, pos in trace:
            value = (goal, pos)[series_index][joint]
            if abs(value - target[joint]) <= tol:
                return t
        return math.inf

    goal_arrivals = [first_time(0, j, 1e-4) for j in range(5)]
    pos_arrivals = [first_time(1, j, TWO_UNITS) for j in range(5)]
    assert all(math.isfinite(t) for t in goal_arrivals + pos_arrivals)
    telemetry_period = 1.0 / 100
    assert max(goal_arrivals) - min(goal_arrivals) <= 1.5 * telemetry_period
    assert max(pos_arrivals) - min(pos_arrivals) <= 0.15
    # and they were actually moving for a while (not a jump)
    assert max(goal_arrivals) - trace[0][0] > 0.2


def long_move(client: ControllerClient) -> list[float]:
    client.command(command_t.TORQUE_ON)
    target = [2.0, -2.0, 1.5, -1.5, 1.0]
    seg = client.segment(target, min_duration=4.0)
    client.queue_segment(seg)
    client.command(command_t.START)
    client.wait_status(3.0, lambda st: st.state == S.STATE_RUNNING and st.segment_progress > 0.05)
    return target


def test_stop_decelerates_to_rest_short_of_the_target(client: ControllerClient) -> None:
    target = long_move(client)
    client.command(command_t.STOP)
    st = client.wait_status(3.0, lambda s: s.state == S.STATE_IDLE)
    keep_alive(client, 0.3)  # let it settle; the host stays alive (watchdog)
    st = client.wait_status(1.0)
    assert st.faults == 0
    assert st.queue_depth == 0
    assert all(abs(v) < 0.05 for v in st.velocity[:5])
    assert abs(st.position[0] - target[0]) > 0.3  # it stopped, it did not finish the move


def test_estop_holds_position_and_refuses_motion(client: ControllerClient) -> None:
    long_move(client)
    client.command(command_t.ESTOP)
    st = client.wait_status(1.0, lambda s: s.state == S.STATE_ESTOP)
    assert st.faults & S.FAULT_ESTOP
    keep_alive(client, 0.3)  # let it settle; the host stays alive (watchdog)
    held = client.wait_status(1.0)
    assert all(abs(v) < 0.1 for v in held.velocity[:5])
    with pytest.raises(RequestRefused, match="FAULTED"):
        client.queue_segment(client.segment([0.0] * 5))
    client.command(command_t.CLEAR_FAULTS)
    assert client.wait_status(1.0, lambda s: s.faults == 0).state == S.STATE_IDLE


def test_watchdog_stops_motion_when_host_goes_silent(client: ControllerClient) -> None:
    target = long_move(client)
    # Nothing sent until the fault report arrives: under QEMU on a loaded host the guest's clock
    # (counted SysTick periods) was seen to run at a third of the wall clock, and a keepalive sent
    # before the guest's watchdog time has passed would feed it.
    with client.quiet():
        fault = client.wait_fault(S.FAULT_WATCHDOG, timeout_s=10 * EMULATED_WATCHDOG_MS / 1000)
    assert fault.detail == EMULATED_WATCHDOG_MS  # the boot configuration's
    st = client.wait_status(2.0, lambda s: (s.faults & S.FAULT_WATCHDOG) != 0 and s.state == S.STATE_FAULT)
    keep_alive(client, 0.3)  # let it settle; the host stays alive (watchdog)
    st = client.wait_status(1.0)
    assert all(abs(v) < 0.05 for v in st.velocity[:5])
    assert abs(st.position[0] - target[0]) > 0.3


def rounded(values: Sequence[float]) -> list[float]:
    return [round(v, 3) for v in values]


def what_was_seen(client: ControllerClient, sim: SimControl) -> str:
    """The controller's last status and fault reports and the simulated servos, for a failure message."""
    st = client.status
    said = (
        "no status"
        if st is None
        else f"state {STATE_NAMES.get(st.state, st.state)}, faults {fault_names(st.faults)}, fault joint "
        f"{st.fault_joint}, error bits {st.fault_error_bits:#04x}; positions {rounded(positions(st))}, "
        f"goals {rounded(st.goal[: st.num_joints])}, loads {rounded(st.load[: st.num_joints])}"
    )
    reports = "; ".join(
        f"{fault_names(f.fault)} joint {f.joint} servo {f.servo_id} bits {f.error_bits:#04x} detail {f.detail}"
        for f in client.faults
    )
    servos = "; ".join(
        f"servo {s['id']}: errors {s['errors']:#04x}, position {s['position']}, goal {s['goal']}, load "
        f"{s['present_load']}, torque limit {s['torque_limit']}, blocked {s['blocked']}"
        for s in sim(cmd="state")["servos"]
    )
    return f"controller: {said}; fault reports: {reports or 'none'}; simulator: {servos}"


def test_overload_on_one_joint_stops_motion_and_names_the_servo(
    client: ControllerClient, sim: SimControl
) -> None:
    client.command(command_t.TORQUE_ON)
    sim(cmd="fault", id=3, kind="block")
    client.queue_segment(client.segment([0.5, 0.5, 1.5, 0.5, 0.5], min_duration=3.0))
    client.command(command_t.START)
    try:
        st = client.wait_status(8.0, lambda s: (s.faults & S.FAULT_SERVO_ALARM) != 0)
    except LinkError:
        pytest.fail(f"no overload alarm within 8 s; {what_was_seen(client, sim)}")
    assert st.fault_joint == 2, what_was_seen(client, sim)
    assert st.fault_error_bits & 0x20, what_was_seen(client, sim)  # overload
    fault = client.wait_fault(S.FAULT_SERVO_ALARM)
    assert fault.servo_id == 3 and fault.error_bits & 0x20, what_was_seen(client, sim)
    st = client.wait_status(3.0, lambda s: s.state == S.STATE_FAULT)
    keep_alive(client, 0.3)  # let it settle; the host stays alive (watchdog)
    st = client.wait_status(1.0)
    assert all(abs(v) < 0.05 for v in st.velocity[:5])
    # recovery: remove the obstruction, clear (restores the torque limit), move again
    sim(cmd="fault", id=3, kind="unblock")
    client.command(command_t.CLEAR_FAULTS)
    client.wait_status(1.0, lambda s: s.faults == 0)
    client.command(command_t.TORQUE_ON)
    result = client.run_segments([client.segment([0.0, 0.0, 0.3, 0.0, 0.0])], timeout_s=15.0)
    assert result.ok, result.reason


def test_disconnected_servo_is_reported_and_recovers_after_clear(
    client: ControllerClient, sim: SimControl
) -> None:
    sim(cmd="fault", id=4, kind="disconnect")
    st = client.wait_status(5.0, lambda s: (s.faults & S.FAULT_SERVO_MISSING) != 0)
    assert st.fault_joint == 3
    assert st.servo_ok[3] == 0
    fault = client.wait_fault(S.FAULT_SERVO_MISSING)
    assert fault.servo_id == 4
    sim(cmd="fault", id=4, kind="reconnect")
    client.command(command_t.CLEAR_FAULTS)
    st = client.wait_status(2.0, lambda s: s.faults == 0 and s.servo_ok[3] == 1)
    client.command(command_t.TORQUE_ON)
    result = client.run_segments([client.segment([0.2, 0.2, 0.2, 0.2, 0.2])], timeout_s=15.0)
    assert result.ok, result.reason


def test_target_outside_joint_limits_is_refused_naming_the_joint(client: ControllerClient) -> None:
    with pytest.raises(RequestRefused) as e:
        client.queue_segment(client.segment([0.0, 0.0, 0.0, 3.0, 0.0]))
    assert e.value.ack.code == e.value.ack.JOINT_LIMIT
    assert e.value.ack.joint == 3
    assert abs(e.value.ack.value - 3.0) < 1e-6


def test_controller_announcing_another_protocol_is_refused_naming_both_versions() -> None:
    emu = start_emulator("native", fw_args=["--announce-protocol", "7"])
    try:
        with ControllerClient.open(emu.link_path) as c:
            ours = hello_t.PROTOCOL_VERSION
            with pytest.raises(
                HandshakeError, match=rf"controller speaks link protocol 7 .* this host speaks {ours}"
            ):
                c.hello()
    finally:
        emu.stop()
