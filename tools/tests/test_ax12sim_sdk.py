"""The simulator as a real process on a pty, driven by the ROBOTIS DynamixelSDK (protocol 1.0)
and by its control socket."""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS, GroupSyncWrite, PacketHandler, PortHandler
from dynamixel_sdk import port_handler as sdk_port_handler

from brace_tools.ax12sim.bus import packet

pytestmark = pytest.mark.timeout(60)
SIM = [sys.executable, "-m", "brace_tools.ax12sim.cli"]


class Sim:
    def __init__(self, tmp: Path, *args: str) -> None:
        self.control_path = str(tmp / "ctl.sock")
        self.proc = subprocess.Popen(
            SIM + ["--control", self.control_path, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        ready, _, _ = select.select([self.proc.stdout], [], [], 15)
        assert ready, "simulator printed nothing"
        first = self.proc.stdout.readline().strip()
        assert first.startswith("BUS="), first
        self.bus = first[4:]
        assert self.proc.stdout.readline().strip() == f"CONTROL={self.control_path}"
        self._ctl = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._ctl.connect(self.control_path)
        self._ctl_file = self._ctl.makefile("rw")

    def control(self, **req) -> dict:
        self._ctl_file.write(json.dumps(req) + "\n")
        self._ctl_file.flush()
        answer = json.loads(self._ctl_file.readline())
        return answer

    def stop(self, sig: int = signal.SIGTERM) -> int:
        self._ctl.close()
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=10)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()


@pytest.fixture
def start(tmp_path):
    sims: list[Sim] = []

    def _start(*args: str) -> Sim:
        sims.append(Sim(_dir(len(sims)), *args))
        return sims[-1]

    def _dir(i: int) -> Path:
        d = tmp_path / f"sim{i}"
        d.mkdir()
        return d

    yield _start
    for s in sims:
        assert s.stop() == 0, s.proc.stderr.read()


@pytest.fixture
def sdk(monkeypatch):
    # The SDK waits 2 x 16 ms (an FTDI adapter's latency timer) for a reply; the simulator is a Python
    # process that a loaded CI machine may not schedule that soon. A reply later than the SDK's wait is
    # taken as the answer to the next request (a ping's empty reply read as a model number: IndexError
    # inside the SDK), so give it the allowance of a slow USB adapter instead.
    monkeypatch.setattr(sdk_port_handler, "LATENCY_TIMER", 100)
    ports: list[PortHandler] = []

    def _open(path: str) -> tuple[PortHandler, PacketHandler]:
        port = PortHandler(path)
        assert port.openPort() and port.setBaudRate(1_000_000)
        ports.append(port)
        return port, PacketHandler(1.0)

    yield _open
    for p in ports:
        p.closePort()


def wait_until(pred, timeout: float, step: float = 0.02) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return pred()


def _status_error(answer: tuple[int, int, int]) -> int:
    """The error byte of a READ that was answered, 0 when it was not."""
    _, result, error = answer
    return error if result == COMM_SUCCESS else 0


def test_sdk_ping_finds_exactly_the_simulated_ids(start, sdk):
    sim = start("--pty", "--ids", "1,2,3,4,5")
    port, ph = sdk(sim.bus)
    for i in range(1, 6):
        model, result, error = ph.ping(port, i)
        assert (model, result, error) == (12, COMM_SUCCESS, 0)
    assert ph.ping(port, 6)[1] == COMM_RX_TIMEOUT


def test_sdk_reads_and_writes_1_and_2_byte_fields(start, sdk):
    sim = start("--pty", "--ids", "1")
    port, ph = sdk(sim.bus)
    assert ph.read1ByteTxRx(port, 1, 43) == (32, COMM_SUCCESS, 0)
    assert ph.read2ByteTxRx(port, 1, 14) == (1023, COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, 25, 1) == (COMM_SUCCESS, 0)
    assert ph.read1ByteTxRx(port, 1, 25) == (1, COMM_SUCCESS, 0)
    assert ph.write2ByteTxRx(port, 1, 34, 700) == (COMM_SUCCESS, 0)
    assert ph.read2ByteTxRx(port, 1, 34) == (700, COMM_SUCCESS, 0)


def test_sdk_sees_range_and_angle_limit_error_bits(start, sdk):
    sim = start("--pty", "--ids", "1")
    port, ph = sdk(sim.bus)
    result, error = ph.write2ByteTxRx(port, 1, 36, 100)  # Present Position: read-only
    assert result == COMM_SUCCESS and error == 0x08
    assert "Range" in ph.getRxPacketError(error) or "range" in ph.getRxPacketError(error)
    assert ph.write2ByteTxRx(port, 1, 8, 700) == (COMM_SUCCESS, 0)  # CCW limit 700
    assert ph.write2ByteTxRx(port, 1, 30, 800) == (COMM_SUCCESS, 0x02)


def test_sdk_sync_write_moves_joints_to_goal_at_commanded_speed(start, sdk):
    sim = start("--pty", "--ids", "1,2")
    port, ph = sdk(sim.bus)
    for i in (1, 2):
        assert ph.write1ByteTxRx(port, i, 24, 1) == (COMM_SUCCESS, 0)
    gsw = GroupSyncWrite(port, ph, 30, 4)
    # goal 812 at speed 200 (22.2 rpm = 454.7 units/s): 300 units in 0.66 s
    assert gsw.addParam(1, [812 & 0xFF, 812 >> 8, 200, 0])
    assert gsw.addParam(2, [212 & 0xFF, 212 >> 8, 200, 0])
    t0 = time.monotonic()
    assert gsw.txPacket() == COMM_SUCCESS
    assert wait_until(
        lambda: ph.read1ByteTxRx(port, 1, 46)[0] == 0 and ph.read1ByteTxRx(port, 2, 46)[0] == 0,
        5.0,
        step=0.005,
    )
    elapsed = time.monotonic() - t0
    assert elapsed == pytest.approx(300 / (200 * 0.111 * 20.48), abs=0.1), elapsed
    assert ph.read2ByteTxRx(port, 1, 36) == (812, COMM_SUCCESS, 0)
    assert ph.read2ByteTxRx(port, 2, 36) == (212, COMM_SUCCESS, 0)


def test_blocked_joint_overloads_and_sdk_sees_bit_and_zero_torque_limit(start, sdk):
    sim = start("--pty", "--ids", "1")
    port, ph = sdk(sim.bus)
    assert sim.control(cmd="fault", id=1, kind="block")["ok"]
    ph.write1ByteTxRx(port, 1, 24, 1)
    ph.write2ByteTxRx(port, 1, 30, 900)
    # Poll with a 1-byte READ (Present Temperature), not ping: the SDK's ping is a ping plus a 2-byte
    # READ, and every status packet carries the error byte.
    assert wait_until(lambda: _status_error(ph.read1ByteTxRx(port, 1, 43)) & 0x20, 4.0)
    value, result, error = ph.read2ByteTxRx(port, 1, 34)
    assert (value, result) == (0, COMM_SUCCESS) and error & 0x20
    assert sim.control(cmd="state", id=1)["servos"][0]["torque_limit"] == 0
    assert sim.control(cmd="clear", id=1)["ok"]
    assert ph.write2ByteTxRx(port, 1, 34, 1023) == (COMM_SUCCESS, 0)
    assert wait_until(lambda: ph.read2ByteTxRx(port, 1, 36)[0] == 900, 3.0)


def test_disconnect_and_low_voltage_through_the_control_socket(start, sdk):
    sim = start("--pty", "--ids", "1,2")
    port, ph = sdk(sim.bus)
    assert sim.control(cmd="fault", id=2, kind="disconnect")["ok"]
    assert ph.ping(port, 2)[1] == COMM_RX_TIMEOUT
    assert ph.ping(port, 1)[1] == COMM_SUCCESS
    assert sim.control(cmd="fault", id=2, kind="reconnect")["ok"]
    assert ph.ping(port, 2)[1] == COMM_SUCCESS
    assert sim.control(cmd="fault", id="all", kind="voltage", v=5.5)["ok"]
    assert ph.ping(port, 1)[2] == 0x01
    assert ph.read1ByteTxRx(port, 2, 42) == (55, COMM_SUCCESS, 0x01)


def test_control_socket_rejects_bad_requests_with_a_reason(start):
    sim = start("--pty", "--ids", "1")
    assert sim.control(cmd="fault", id=9, kind="drop", prob=1)["error"] == "no servo with ID 9"
    assert "unknown cmd" in sim.control(cmd="explode")["error"]
    assert sim.control(cmd="read", id=1, addr=0, len=2) == {"ok": True, "data": [12, 0]}
    assert sim.control(cmd="stats")["stats"]["packets"] == 0


def test_drop_and_corrupt_flags_act_from_the_start(start, sdk):
    sim = start("--pty", "--ids", "1,2", "--drop", "1:count=1", "--corrupt", "2:count=1")
    port, ph = sdk(sim.bus)
    assert ph.ping(port, 1)[1] == COMM_RX_TIMEOUT
    assert ph.ping(port, 1)[1] == COMM_SUCCESS
    assert ph.ping(port, 2)[1] != COMM_SUCCESS
    assert ph.ping(port, 2)[1] == COMM_SUCCESS


def _raw(path: str) -> serial.Serial:
    return serial.Serial(path, 1_000_000, timeout=1)


def test_garbage_on_the_bus_does_not_crash_the_simulator(start, sdk):
    sim = start("--pty", "--ids", "1")
    with _raw(sim.bus) as ser:
        ser.write(bytes(range(256)) * 4 + b"\xff\xff\x01\xff\x03" + os.urandom(2000))
        time.sleep(0.25)  # > 100 ms: the parser resynchronises
        ser.reset_input_buffer()
        ser.write(packet(1, 1))
        assert ser.read(6) == packet(1, 0)
    assert sim.proc.poll() is None


def test_echo_flag_returns_the_masters_bytes_first(start):
    sim = start("--pty", "--ids", "1", "--echo")
    with _raw(sim.bus) as ser:
        ser.write(packet(1, 1))
        assert ser.read(12) == packet(1, 1) + packet(1, 0)


def test_no_echo_by_default(start):
    sim = start("--pty", "--ids", "1")
    with _raw(sim.bus) as ser:
        ser.write(packet(1, 1))
        assert ser.read(6) == packet(1, 0)


def _round_trips(ser: serial.Serial, n: int) -> list[float]:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        ser.write(packet(1, 1))
        got = b""
        while len(got) < 6:
            got += ser.read(6 - len(got))
        times.append(time.perf_counter() - t0)
    return sorted(times)


def test_wire_timing_honours_byte_time_and_return_delay(start):
    sim = start("--pty", "--ids", "1", "--wire-timing")
    with _raw(sim.bus) as ser:
        _round_trips(ser, 20)  # warm up
        slow = _round_trips(ser, 200)
        # 12 bytes at 10 us + 500 us Return Delay Time (default 250)
        assert slow[0] >= 620e-6
        ser.write(packet(1, 3, bytes([5, 0])))
        assert ser.read(6) == packet(1, 0)
        fast = _round_trips(ser, 200)
        assert fast[0] >= 120e-6
        # the fastest round trips carry the least scheduling noise
        assert slow[0] - fast[0] == pytest.approx(500e-6, abs=150e-6)


def test_sigint_exits_cleanly(tmp_path):
    sim = Sim(tmp_path, "--pty", "--ids", "1")
    assert sim.stop(signal.SIGINT) == 0
    assert not Path(sim.control_path).exists()


def test_connects_to_a_socket_server_as_qemu_would_offer(tmp_path):
    path = str(tmp_path / "bus.sock")
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(path)
    server.listen(1)
    proc = subprocess.Popen(
        SIM + ["--connect", f"unix:{path}", "--ids", "3"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        server.settimeout(10)
        conn, _ = server.accept()
        conn.settimeout(5)
        assert proc.stdout.readline().strip() == f"BUS=unix:{path}"
        conn.sendall(packet(3, 1))
        assert conn.recv(6) == packet(3, 0)
        conn.close()  # peer gone: the simulator stops by itself
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        server.close()


def test_help_exits_0_and_bad_arguments_exit_2_with_brace_error():
    assert subprocess.run(SIM + ["--help"], capture_output=True).returncode == 0
    bad = subprocess.run(SIM + ["--pty", "--ids", "1,x"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("brace: error:")
    bad = subprocess.run(SIM + ["--pty", "--drop", "1:prob=3"], capture_output=True, text=True)
    assert bad.returncode == 2 and "brace: error: bad fault flag" in bad.stderr
    bad = subprocess.run(SIM + ["--port", "/nonexistent/tty"], capture_output=True, text=True)
    assert bad.returncode == 1 and bad.stderr.startswith("brace: error: cannot open the bus")
