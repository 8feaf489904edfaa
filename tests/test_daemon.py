"""braced end to end: the real daemon, the emulated controller (native firmware + AX-12 simulator)
and LCM on loopback, each test on its own LCM port."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import lcm
import pytest
from conftest import start_emulator

from brace import (
    arm_state_t,
    command_t,
    controller_status_t,
    fault_t,
    hello_t,
    link_stats_t,
    plan_status_t,
    plan_t,
    segment_t,
)
from brace_tools import paths
from brace_tools.emu import EMULATED_WATCHDOG_MS, Emulator
from brace_tools.lcm_env import ensure_multicast_route, unique_test_url

BRACED = paths.HOST_BUILD / "braced"
PS = plan_status_t
TOLERANCE = 2 * 0.00511326929  # two AX-12 position units, rad
CHANNELS = {
    "BRACE_PLAN_STATUS": plan_status_t,
    "BRACE_ARM_STATE": arm_state_t,
    "BRACE_FAULT": fault_t,
    "BRACE_LINK_STATS": link_stats_t,
}

pytestmark = pytest.mark.timeout(120)


def moving(m: arm_state_t) -> bool:
    return m.num_joints > 0 and abs(m.velocity[0]) > 0.1


class Bus:
    """LCM on one URL: publishes, and records every braced channel in a background thread."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.lc = lcm.LCM(url)
        self.msgs: dict[str, list[tuple[float, Any]]] = defaultdict(list)
        self.lock = threading.Lock()
        for ch in CHANNELS:
            self.lc.subscribe(ch, self._on)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _on(self, channel: str, data: bytes) -> None:
        msg = CHANNELS[channel].decode(data)
        with self.lock:
            self.msgs[channel].append((time.monotonic(), msg))

    def _spin(self) -> None:
        while not self._stop:
            self.lc.handle_timeout(20)

    def close(self) -> None:
        self._stop = True
        self._thread.join(2)

    def publish(self, channel: str, msg: Any) -> None:
        self.lc.publish(channel, msg if isinstance(msg, bytes) else msg.encode())

    def get(self, channel: str, since: float = 0.0) -> list[Any]:
        with self.lock:
            return [m for t, m in self.msgs[channel] if t >= since]

    def wait(self, channel: str, predicate: Callable[[Any], bool], timeout: float, since: float = 0.0) -> Any:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for m in self.get(channel, since):
                if predicate(m):
                    return m
            time.sleep(0.02)
        raise AssertionError(
            f"no matching {channel} within {timeout} s; last: {self.get(channel, since)[-3:]}"
        )

    def statuses(self, plan_id: int) -> list[plan_status_t]:
        return [m for m in self.get("BRACE_PLAN_STATUS") if m.plan_id == plan_id]

    def final(self, plan_id: int, timeout: float) -> plan_status_t:
        return self.wait(
            "BRACE_PLAN_STATUS", lambda m: m.plan_id == plan_id and m.state in (PS.DONE, PS.FAILED), timeout
        )


class Daemon:
    def __init__(self, port: str, url: str, *args: str) -> None:
        self.log = tempfile.NamedTemporaryFile(prefix="braced-", suffix=".log", delete=False)
        self.proc = subprocess.Popen(
            [str(BRACED), "--port", port, "--lcm-url", url, *args], stdout=self.log, stderr=subprocess.STDOUT
        )

    def output(self) -> str:
        return Path(self.log.name).read_text(errors="replace")

    def stop(self, sig: int = signal.SIGTERM) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


@pytest.fixture
def url() -> str:
    ensure_multicast_route()
    if not BRACED.exists():
        pytest.fail(f"{BRACED} is missing; run make host")
    return unique_test_url()


@pytest.fixture
def bus(url: str) -> Iterator[Bus]:
    b = Bus(url)
    try:
        yield b
    finally:
        b.close()


@pytest.fixture
def emu() -> Iterator[Emulator]:
    e = start_emulator("native")
    try:
        yield e
    finally:
        e.stop()


@pytest.fixture
def link(emu: Emulator, tmp_path: Path) -> Path:
    """A stable device name (what the udev rule gives a real controller) pointing at the emulator's pty."""
    p = tmp_path / "brace-controller"
    os.symlink(emu.link_path, p)
    return p


def wait_ready(bus: Bus, timeout: float = 10.0, since: float = 0.0) -> arm_state_t:
    return bus.wait(
        "BRACE_ARM_STATE",
        lambda m: m.link_up and m.controller_state == controller_status_t.STATE_IDLE and m.faults == 0,
        timeout,
        since,
    )


@pytest.fixture
def daemon(link: Path, url: str, bus: Bus) -> Iterator[Daemon]:
    d = Daemon(str(link), url)
    try:
        wait_ready(bus)
        yield d
    finally:
        rc = d.stop()
        assert rc == 0, d.output()


def make_plan(plan_id: int, targets: list[list[float]], min_duration: float = 0.0) -> plan_t:
    p = plan_t()
    p.utime = int(time.time() * 1e6)
    p.plan_id = plan_id
    p.name = f"test plan {plan_id}"
    p.num_joints = len(targets[0])
    p.joint_names = [f"j{i}" for i in range(p.num_joints)]
    p.segments = []
    for i, q in enumerate(targets):
        s = segment_t()
        s.segment_id = i  # braced maps these to consecutive controller ids
        s.num_joints = len(q)
        s.position = list(q) + [0.0] * (8 - len(q))
        s.max_velocity = [0.0] * 8
        s.max_acceleration = [0.0] * 8
        s.max_jerk = [0.0] * 8
        s.min_duration = min_duration
        p.segments.append(s)
    p.num_segments = len(p.segments)
    p.num_steps = 1
    p.step_names = ["move"]
    p.step_first_segment = [0]
    return p


ZIGZAG = [
    [0.3, -0.2, 0.2, 0.1, 0.0],
    [-0.2, 0.3, -0.1, 0.2, 0.1],
    [0.1, 0.1, 0.1, -0.1, 0.2],
    [0.25, -0.15, 0.05, 0.15, -0.05],
    [0.0, 0.2, -0.2, 0.0, 0.1],
    [0.2, 0.0, 0.1, 0.1, 0.0],
]
LONG = [[1.5, -1.5, 1.2, -1.2, 0.8]]


def at(state: arm_state_t, target: list[float], tol: float = TOLERANCE) -> bool:
    return all(abs(p - q) <= tol for p, q in zip(state.position, target))


# ---- tests ------------------------------------------------------------------------------------------


def test_plan_executes_accepted_executing_done_with_joints_at_goal(daemon: Daemon, bus: Bus) -> None:
    plan = make_plan(1001, ZIGZAG)
    bus.publish("BRACE_PLAN", plan)
    done = bus.final(1001, 40)
    assert done.state == PS.DONE, done.reason
    states = [m.state for m in bus.statuses(1001)]
    assert states[0] == PS.ACCEPTED and PS.EXECUTING in states and states[-1] == PS.DONE
    assert states.index(PS.EXECUTING) < states.index(PS.DONE)
    assert done.segments_done == len(ZIGZAG) == done.num_segments and done.progress == 1.0
    progress = [m.progress for m in bus.statuses(1001) if m.state == PS.EXECUTING]
    assert progress == sorted(progress) and len(set(progress)) >= 3
    t0 = time.monotonic()
    time.sleep(0.3)
    last = bus.get("BRACE_ARM_STATE", t0)[-1]
    assert at(last, ZIGZAG[-1]), (last.position, ZIGZAG[-1])
    assert last.joint_names == ["j0", "j1", "j2", "j3", "j4"]


def test_plan_of_one_waypoint_motion_flows_through_braced_and_is_done(daemon: Daemon, bus: Bus) -> None:
    t0 = time.monotonic()
    time.sleep(0.2)
    here = list(bus.get("BRACE_ARM_STATE", t0)[-1].position[:5])
    slide = [[here[0] + 0.06 * k, here[1] - 0.04 * k] + here[2:] for k in range(1, 9)]
    plan = make_plan(1004, slide)
    for k, seg in enumerate(plan.segments):
        seg.waypoint = k
        seg.blend_tolerance = 0.025 if k + 1 < len(slide) else 0.0
    plan.segments[0].start_position = here + [0.0] * 3  # within the tolerance of the controller's goal
    bus.publish("BRACE_PLAN", plan)
    done = bus.final(1004, 40)
    assert done.state == PS.DONE, done.reason
    assert done.segments_done == len(slide) == done.num_segments
    time.sleep(0.3)
    assert at(bus.get("BRACE_ARM_STATE", t0)[-1], slide[-1])
    # the fields reach the controller: a tolerance beyond half a move is its refusal, nothing runs
    back = make_plan(1005, slide[::-1][1:] + [here])
    for k, seg in enumerate(back.segments):
        seg.waypoint = k
        seg.blend_tolerance = 0.2 if k + 1 < len(back.segments) else 0.0
    back.segments[0].start_position = list(slide[-1]) + [0.0] * 3
    bus.publish("BRACE_PLAN", back)
    refused = bus.final(1005, 40)
    assert refused.state != PS.DONE and "BAD_TOLERANCE" in refused.reason, refused.reason


def test_arm_state_is_published_at_50_hz_or_more(daemon: Daemon, bus: Bus) -> None:
    t0 = time.monotonic()
    time.sleep(2.0)
    n = len(bus.get("BRACE_ARM_STATE", t0))
    assert n / 2.0 >= 50, f"{n / 2.0:.1f} Hz"
    stats = bus.wait("BRACE_LINK_STATS", lambda m: m.connected and m.rtt_ms_mean > 0, 3)
    assert stats.rx_frames > 0 and stats.tx_frames > 0 and stats.rtt_ms_max >= stats.rtt_ms_mean


def test_duplicate_plan_id_is_acknowledged_and_not_executed_again(daemon: Daemon, bus: Bus) -> None:
    bus.publish("BRACE_PLAN", make_plan(2002, ZIGZAG[:3]))
    assert bus.final(2002, 30).state == PS.DONE
    time.sleep(0.3)
    before = bus.get("BRACE_ARM_STATE")[-1]
    t0 = time.monotonic()
    bus.publish("BRACE_PLAN", make_plan(2002, [[0.8, 0.8, 0.8, 0.8, 0.8]]))  # same id, other content
    dup = bus.wait("BRACE_PLAN_STATUS", lambda m: m.plan_id == 2002 and m.state == PS.DUPLICATE, 5, t0)
    assert "not executed again" in dup.reason
    time.sleep(1.5)
    after = bus.get("BRACE_ARM_STATE")[-1]
    assert at(after, before.position) and at(after, ZIGZAG[2])
    # accepted once (an ACCEPTED with nothing acknowledged yet; later ones report segments acknowledged)
    acceptances = [m for m in bus.statuses(2002) if m.state == PS.ACCEPTED and m.segments_acked == 0]
    assert len(acceptances) == 1
    # the link still works: a new id runs
    bus.publish("BRACE_PLAN", make_plan(2003, ZIGZAG[3:4]))
    assert bus.final(2003, 30).state == PS.DONE


def test_second_plan_while_one_runs_is_rejected_with_a_reason(daemon: Daemon, bus: Bus) -> None:
    bus.publish("BRACE_PLAN", make_plan(2101, LONG, min_duration=3.0))
    bus.wait("BRACE_PLAN_STATUS", lambda m: m.plan_id == 2101 and m.state == PS.EXECUTING, 10)
    bus.publish("BRACE_PLAN", make_plan(2102, ZIGZAG[:1]))
    rej = bus.wait("BRACE_PLAN_STATUS", lambda m: m.plan_id == 2102, 5)
    assert rej.state == PS.REJECTED and "2101 is executing" in rej.reason
    assert bus.final(2101, 30).state == PS.DONE


def test_stop_mid_plan_halts_the_arm_and_reports_failed(daemon: Daemon, bus: Bus) -> None:
    bus.publish("BRACE_PLAN", make_plan(3003, LONG, min_duration=4.0))
    bus.wait("BRACE_ARM_STATE", moving, 10)
    cmd = command_t()
    cmd.utime = int(time.time() * 1e6)
    cmd.op = command_t.STOP
    t_stop = time.monotonic()
    bus.publish("BRACE_COMMAND", cmd)
    failed = bus.final(3003, 5)
    assert failed.state == PS.FAILED and "stopped by BRACE_COMMAND STOP" in failed.reason
    rest = bus.wait(
        "BRACE_ARM_STATE",
        lambda m: (
            m.controller_state == controller_status_t.STATE_IDLE and all(abs(v) < 0.05 for v in m.velocity)
        ),
        5,
        t_stop,
    )
    stopping_time = time.monotonic() - t_stop
    assert stopping_time < 2.0  # a controlled stop within the joints' limits, not the rest of the move
    assert abs(rest.position[0] - LONG[0][0]) > 0.3  # it stopped short of the goal
    t0 = time.monotonic()
    time.sleep(1.0)
    assert at(bus.get("BRACE_ARM_STATE", t0)[-1], rest.position, 0.02)


def test_daemon_restart_mid_plan_resumes_nothing(link: Path, url: str, bus: Bus, tmp_path: Path) -> None:
    ledger = str(tmp_path / "plan_ledger")
    first = Daemon(str(link), url, "--ledger", ledger)
    try:
        wait_ready(bus)
        bus.publish("BRACE_PLAN", make_plan(4004, LONG + ZIGZAG[:2], min_duration=3.0))
        bus.wait("BRACE_ARM_STATE", moving, 10)
    finally:
        first.stop(signal.SIGKILL)  # a crash: no clean stop
    t0 = time.monotonic()
    second = Daemon(str(link), url, "--ledger", ledger)
    try:
        bus.wait("BRACE_ARM_STATE", lambda m: m.link_up, 10, t0)
        notice = bus.wait(
            "BRACE_FAULT", lambda m: "not resumed" in m.message or "watchdog" in m.message, 5, t0
        )
        assert notice.message
        rest = bus.wait(
            "BRACE_ARM_STATE",
            lambda m: (
                m.link_up
                and all(abs(v) < 0.05 for v in m.velocity)
                and m.controller_state in (controller_status_t.STATE_IDLE, controller_status_t.STATE_FAULT)
            ),
            10,
            t0,
        )
        time.sleep(1.0)
        later = bus.get("BRACE_ARM_STATE")[-1]
        assert at(later, rest.position, 0.02)  # not moving again
        assert abs(later.position[0] - LONG[0][0]) > 0.3  # the plan was not finished
        assert later.controller_state != controller_status_t.STATE_RUNNING
        # nothing about plan 4004 comes from the new daemon, and it works: clear, run a new plan
        assert not [m for m in bus.get("BRACE_PLAN_STATUS", t0) if m.plan_id == 4004]
        # a sender retrying the interrupted plan after the crash: the ledger file says it was accepted
        t1 = time.monotonic()
        bus.publish("BRACE_PLAN", make_plan(4004, LONG + ZIGZAG[:2], min_duration=3.0))
        dup = bus.wait("BRACE_PLAN_STATUS", lambda m: m.plan_id == 4004, 5, t1)
        assert dup.state == PS.DUPLICATE and "not executed again" in dup.reason
        assert "plan ledger" in second.output() and "(1 plan ids)" in second.output()
        cmd = command_t()
        cmd.op = command_t.CLEAR_FAULTS
        bus.publish("BRACE_COMMAND", cmd)
        wait_ready(bus, 5, time.monotonic())
        bus.publish("BRACE_PLAN", make_plan(4005, ZIGZAG[:1]))
        assert bus.final(4005, 30).state == PS.DONE
    finally:
        assert second.stop() == 0, second.output()


def test_controller_restart_mid_plan_fails_the_plan_and_reconnects(
    url: str, bus: Bus, tmp_path: Path
) -> None:
    link = tmp_path / "brace-controller"
    emu = start_emulator("native")
    os.symlink(emu.link_path, link)
    d = Daemon(str(link), url)
    emu2: Emulator | None = None
    try:
        wait_ready(bus)
        bus.publish("BRACE_PLAN", make_plan(5005, LONG, min_duration=4.0))
        bus.wait("BRACE_ARM_STATE", moving, 10)
        os.unlink(link)  # the device disappears (udev removes the name), then the controller dies
        emu.stop()
        failed = bus.final(5005, 5)
        assert failed.state == PS.FAILED and "interrupted" in failed.reason, failed.reason
        bus.wait("BRACE_ARM_STATE", lambda m: not m.link_up, 3)
        time.sleep(0.5)
        emu2 = start_emulator("native")
        tmp = tmp_path / "new-link"
        os.symlink(emu2.link_path, tmp)
        os.replace(tmp, link)  # the device reappears under its stable name
        t0 = time.monotonic()
        wait_ready(bus, 10, t0)
        stats = bus.wait("BRACE_LINK_STATS", lambda m: m.connected and m.reconnects == 1, 5, t0)
        assert stats.reconnects == 1
        assert bus.wait("BRACE_FAULT", lambda m: "reset" in m.message, 2).source == "link"
        assert not [m for m in bus.get("BRACE_PLAN_STATUS", t0) if m.plan_id == 5005]  # never resumed
        bus.publish("BRACE_PLAN", make_plan(5006, ZIGZAG[:1]))
        assert bus.final(5006, 30).state == PS.DONE
    finally:
        rc = d.stop()
        emu.stop()
        if emu2:
            emu2.stop()
    assert rc == 0, d.output()


def test_firmware_protocol_mismatch_is_refused_naming_both_versions(url: str) -> None:
    emu = start_emulator("native", fw_args=["--announce-protocol", "7"])
    try:
        d = Daemon(emu.link_path, url)
        rc = d.proc.wait(timeout=15)
        out = d.output()
    finally:
        emu.stop()
    assert rc == 1
    assert "brace: error: controller speaks link protocol 7 with schema" in out
    assert f"this host speaks {hello_t.PROTOCOL_VERSION} with schema" in out and "(make flash)" in out


def test_junk_on_brace_plan_is_rejected_and_counted_while_the_daemon_keeps_working(
    daemon: Daemon, bus: Bus
) -> None:
    good = make_plan(6006, ZIGZAG[:2])
    raw = good.encode()
    absurd = bytearray(raw)
    # num_segments of a 5-joint plan sits after fingerprint, utime, plan_id, name, num_joints, 5 names
    off = 8 + 8 + 8 + 4 + len(good.name) + 1 + 4 + 5 * (4 + 3)
    assert int.from_bytes(absurd[off : off + 4], "big") == 2
    absurd[off : off + 4] = (0x7FFFFFF0).to_bytes(4, "big")
    junk = [
        b"",
        b"\x00" * 3,
        os.urandom(200),
        raw[:40],
        bytes(absurd),
        b"\xff" * 60_000,
    ]  # fragmented; bigger may exceed the kernel UDP buffer
    for j in junk:
        bus.publish("BRACE_PLAN", j)
    t0 = time.monotonic()
    stats = bus.wait("BRACE_LINK_STATS", lambda m: m.rejected_messages == len(junk), 5)
    assert stats.connected
    assert not bus.get("BRACE_PLAN_STATUS")  # junk has no plan id to answer
    bad = make_plan(6007, [[float("nan")] * 5])
    bus.publish("BRACE_PLAN", bad)
    rej = bus.wait("BRACE_PLAN_STATUS", lambda m: m.plan_id == 6007, 5)
    assert rej.state == PS.REJECTED and "not finite" in rej.reason
    bus.publish("BRACE_PLAN", good)
    assert bus.final(6006, 30).state == PS.DONE
    assert len(bus.get("BRACE_ARM_STATE", t0)) > 50


def test_flood_of_junk_and_other_version_plans_is_counted_and_the_daemon_stays_responsive(
    daemon: Daemon, bus: Bus
) -> None:
    """2,000 messages on BRACE_PLAN in about a second: plans of another schema version (fingerprint
    changed, plan id 6106 inside), random bytes, 20 kB blobs. Each one received is refused and counted, none is answered or executed, BRACE_ARM_STATE keeps its rate throughout, and a
    good plan runs afterwards."""
    good = make_plan(6106, ZIGZAG[:2])
    other_version = bytearray(good.encode())
    other_version[7] ^= 0x01  # the fingerprint: what a plan_t with a changed field would carry
    blob = b"\xff" * 20_000
    before = bus.wait("BRACE_LINK_STATS", lambda m: True, 5).rejected_messages
    t0 = time.monotonic()
    sent = 0
    for i in range(2000):
        bus.publish("BRACE_PLAN", (bytes(other_version), os.urandom(1 + i % 300), blob)[i % 3])
        sent += 1
        if i % 20 == 19:
            time.sleep(0.01)  # ~2,000 messages/s, 13 MB/s
    time.sleep(2.5)  # the daemon publishes BRACE_LINK_STATS once a second: the last one has the total
    stats = bus.get("BRACE_LINK_STATS")[-1]
    counted = stats.rejected_messages - before
    # refused and counted, each one braced received: LCM's UDP on loopback may drop a few per cent of a
    # flood before the daemon sees them (measured 1,896..1,905 of 2,000)
    assert 0.9 * sent <= counted <= sent, (counted, sent)
    assert stats.connected
    assert not bus.statuses(6106)  # the other version's plan id is never answered
    states = bus.get("BRACE_ARM_STATE", t0)
    assert len(states) >= 0.5 * 100 * (
        time.monotonic() - t0
    )  # --state-hz 100: at least half of it, flood included
    bus.publish("BRACE_PLAN", good)
    assert bus.final(6106, 30).state == PS.DONE


ARM_YAML = (
    """version: 1
name: five AX-12
joints:
"""
    + "".join(
        f"""  - {{name: {n}, id: {i + 1}, center: 512, direction: 1, min: -2.0, max: 2.0,
     vmax: 3.0, amax: 15.0, jmax: 150.0}}
"""
        for i, n in enumerate(["base", "shoulder", "elbow", "wrist", "gripper"])
    )
    + """gripper: {joint: gripper, closed_at: -0.6666666666666666, opening_per_rad: 0.03}
"""
)


@pytest.mark.parametrize("watchdog_ms, trips", [(300, True), (1500, False)])
def test_watchdog_ms_replaces_the_arm_files_value(
    link: Path, url: str, bus: Bus, tmp_path: Path, watchdog_ms: int, trips: bool
) -> None:
    """braced --watchdog-ms reaches the controller: braced frozen (SIGSTOP, a host that stalls) for
    0.7 s trips a 300 ms watchdog, named with its value, and not a 1.5 s one."""
    arm = tmp_path / "arm.yaml"
    arm.write_text(ARM_YAML)
    d = Daemon(str(link), url, "--arm", str(arm), "--watchdog-ms", str(watchdog_ms))
    try:
        wait_ready(bus)
        t0 = time.monotonic()
        d.proc.send_signal(signal.SIGSTOP)
        time.sleep(0.7)
        d.proc.send_signal(signal.SIGCONT)
        bus.wait("BRACE_ARM_STATE", lambda m: m.link_up, 5, t0 + 0.7)
        time.sleep(0.5)
        faults = [m.message for m in bus.get("BRACE_FAULT", t0)]
        if trips:
            assert any(f"for {watchdog_ms} ms" in m for m in faults), faults
        else:
            assert not any("watchdog" in m for m in faults), faults
    finally:
        d.proc.send_signal(signal.SIGCONT)
        assert d.stop() == 0, d.output()


def test_arm_file_is_uploaded_and_brace_send_plan_runs_a_plan_to_the_end(
    link: Path, url: str, bus: Bus, tmp_path: Path
) -> None:
    arm = tmp_path / "arm.yaml"
    arm.write_text(ARM_YAML)
    d = Daemon(str(link), url, "--arm", str(arm), "--watchdog-ms", str(EMULATED_WATCHDOG_MS))
    try:
        ready = wait_ready(bus)
        assert ready.joint_names == ["base", "shoulder", "elbow", "wrist", "gripper"]
        target = [0.2, -0.1, 0.3, 0.0, 0.5]
        plan = {
            "version": 1,
            "plan_id": 7007,
            "name": "cli",
            "joint_names": ready.joint_names,
            "segments": [{"position": [0.1] * 5, "min_duration": 0.2}, {"position": target}],
            "steps": [{"name": "move", "first_segment": 0}],
        }
        (tmp_path / "plan.json").write_text(json.dumps(plan))
        send = [str(Path(sys.executable).parent / "brace-send-plan"), "--lcm-url", url]
        res = subprocess.run([*send, str(tmp_path / "plan.json")], capture_output=True, text=True, timeout=60)
        assert res.returncode == 0, res.stderr
        time.sleep(0.3)
        last = bus.get("BRACE_ARM_STATE")[-1]
        assert at(last, target)
        assert abs(last.gripper_opening - (0.02 + 0.03 * last.position[4])) < 1e-6
        # plan.json's waypoint fields reach the controller: a motion flows on from where the arm is
        plan["plan_id"] = 7009
        wps = [[0.2 + 0.05 * k, -0.1, 0.3, 0.0, 0.5] for k in range(1, 4)]
        plan["segments"] = [
            {"position": q, "waypoint": k, "blend_tolerance": 0.02 if k < 2 else 0.0}
            for k, q in enumerate(wps)
        ]
        plan["segments"][0]["start_position"] = target
        (tmp_path / "flow.json").write_text(json.dumps(plan))
        res = subprocess.run([*send, str(tmp_path / "flow.json")], capture_output=True, text=True, timeout=60)
        assert res.returncode == 0, res.stderr
        time.sleep(0.3)
        assert at(bus.get("BRACE_ARM_STATE")[-1], wps[-1])
        plan["plan_id"] = 7010
        plan["segments"][0]["start_position"] = [0.0] * 5  # not where the arm is: refused, nothing runs
        (tmp_path / "astray.json").write_text(json.dumps(plan))
        res = subprocess.run(
            [*send, str(tmp_path / "astray.json")], capture_output=True, text=True, timeout=60
        )
        assert res.returncode == 1 and "BAD_START" in res.stderr, res.stderr
        # a target outside the arm file's limits is rejected before anything moves; the CLI exits 1
        plan["plan_id"] = 7008
        plan["segments"] = [{"position": [2.5, 0, 0, 0, 0]}]
        (tmp_path / "bad.json").write_text(json.dumps(plan))
        res = subprocess.run([*send, str(tmp_path / "bad.json")], capture_output=True, text=True, timeout=60)
        assert res.returncode == 1 and "rejected" in res.stderr and "outside the joint's limits" in res.stderr
    finally:
        assert d.stop() == 0, d.output()


def test_sigint_stops_the_arm_before_exiting(daemon: Daemon, bus: Bus) -> None:
    bus.publish("BRACE_PLAN", make_plan(8008, LONG, min_duration=4.0))
    bus.wait("BRACE_ARM_STATE", moving, 10)
    assert daemon.stop(signal.SIGINT) == 0
    failed = bus.final(8008, 3)
    assert failed.state == PS.FAILED and "shutting down" in failed.reason
    assert "arm stopped" in daemon.output()


# A Reactor-shaped arm on 8 servos: shoulder on IDs 2 + 3 and elbow on 4 + 5, each second servo
# mounted mirrored (centre 511, direction the opposite of the joint's).
PAIRED_ARM_YAML = (
    """version: 1
name: eight AX-12, two mirrored pairs
joints:
"""
    + "".join(
        f"""  - {{name: {n}, id: {i}, min: -1.5, max: 1.5, vmax: 3.0, amax: 15.0, jmax: 150.0{pair}}}
"""
        for n, i, pair in [
            ("waist", 1, ""),
            ("shoulder", 2, ", pair: {id: 3, center: 511}"),
            ("elbow", 4, ", pair: {id: 5, center: 511}"),
            ("wrist_pitch", 6, ""),
            ("wrist_roll", 7, ""),
            ("gripper", 8, ""),
        ]
    )
    + """control: {pair_tolerance: 0.1}
"""
)


def test_paired_arm_of_8_servos_runs_a_plan_and_a_slipped_horn_names_both_servos(
    url: str, bus: Bus, tmp_path: Path
) -> None:
    """braced -> controller -> simulator with 8 servos: the arm file's pairs reach the controller,
    a plan moves both servos of each pair mirrored, and a horn slipping mid-plan fails the plan with
    a BRACE_FAULT naming the joint and both servos."""
    from brace_tools.ax12sim.control_client import SimControl
    from brace_tools.harness.controller_setup import PAIRED_SIM_ARGS

    emu = start_emulator("native", ids=tuple(range(1, 9)), sim_args=PAIRED_SIM_ARGS)
    arm = tmp_path / "arm.yaml"
    arm.write_text(PAIRED_ARM_YAML)
    d = Daemon(emu.link_path, url, "--arm", str(arm), "--watchdog-ms", str(EMULATED_WATCHDOG_MS))
    sim = SimControl(emu.control_path)
    try:
        ready = wait_ready(bus)
        assert ready.num_joints == 6 and ready.joint_names[1] == "shoulder"
        target = [0.2, 0.4, -0.3, 0.1, -0.2, 0.1]
        plan = make_plan(9001, [target])
        plan.joint_names = list(ready.joint_names)
        bus.publish("BRACE_PLAN", plan)
        done = bus.final(9001, 40)
        assert done.state == PS.DONE, done.reason
        servos = {s["id"]: s for s in sim(cmd="state")["servos"]}
        assert servos[2]["goal"] + servos[3]["goal"] == 1023 and servos[4]["goal"] + servos[5]["goal"] == 1023
        assert abs(servos[2]["position"] - 512 - 0.4 / 0.00511326929) < 2
        t0 = time.monotonic()
        plan = make_plan(9002, [[0.0] * 6], min_duration=3.0)
        plan.joint_names = list(ready.joint_names)
        bus.publish("BRACE_PLAN", plan)
        bus.wait("BRACE_ARM_STATE", lambda m: abs(m.velocity[1]) > 0.05, 10, t0)
        sim(cmd="slip", id=5, units=-40)
        failed = bus.final(9002, 10)
        assert failed.state == PS.FAILED
        faults = [m for m in bus.get("BRACE_FAULT", t0) if m.fault == controller_status_t.FAULT_PAIR_MISMATCH]
        assert faults, [m.message for m in bus.get("BRACE_FAULT", t0)]
        msg = faults[0].message
        assert faults[0].joint == 2 and "joint 2 'elbow'" in msg, msg
        assert ("servo 5" in msg and "paired with servo 4" in msg) or (
            "servo 4" in msg and "servo 5" in msg
        ), msg
    finally:
        sim.close()
        rc = d.stop()
        emu.stop()
        assert rc == 0, d.output()
