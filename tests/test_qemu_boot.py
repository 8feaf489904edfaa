"""The STM32F405 HAL and board support, booted for real: build/stm32f405/brace-fw-selftest.elf under
`qemu-system-arm -M netduinoplus2`, USART1 (host link) and USART2 (AX-12 bus) on Unix sockets.

The self-test (firmware/board/stm32f405/selftest.c) prints a banner, times 200 control ticks at
200 Hz, then forwards link bytes to the bus (hal_bus_write: TC, echo discard) and bus bytes to the
link. These tests check what it prints and the byte path both ways, with a bus peer that echoes
(as a real single-wire half-duplex line does) and one that does not (QEMU models no HDSEL).
"""

from __future__ import annotations

import re
import shutil
import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FIRMWARE = ROOT / "firmware"
SELFTEST_ELF = FIRMWARE / "build" / "stm32f405" / "brace-fw-selftest.elf"
QEMU = shutil.which("qemu-system-arm")

pytestmark = pytest.mark.skipif(QEMU is None, reason="qemu-system-arm is not installed")

BANNER = re.compile(
    rb"brace-selftest clock=(?P<clock>[a-z-]+) sysclk=(?P<sysclk>\d+) dwt=(?P<dwt>[01]) "
    rb"boot_id=(?P<boot_id>[0-9a-f]{8}) boots=(?P<boots>\d+) faults=(?P<faults>\d+) "
    rb"last_fault=(?P<exc>\d+)@(?P<pc>[0-9a-f]{8})\r\n"
)
TICKS = re.compile(
    rb"ticks=(?P<ticks>\d+) missed=(?P<missed>\d+) us=(?P<us>\d+) "
    rb"cycles=(?P<cycles>\d+)\r\n"
)
FORWARDING = b"forwarding\r\n"

# AX-12 protocol 1.0 PING of ID 1 and the status reply, from the ROBOTIS e-Manual.
PING_1 = bytes.fromhex("FFFF010201FB")
PING_1_STATUS = bytes.fromhex("FFFF010200FC")
# READ temperature of ID 1 and its reply (e-Manual example).
READ_TEMP = bytes.fromhex("FFFF0104022B01CC")
READ_TEMP_STATUS = bytes.fromhex("FFFF01030020DB")


class Drained:
    """One end of a QEMU socket chardev. A thread reads everything the guest sends (a peer that
    stops reading freezes the guest) and, when echo is set, sends it straight back."""

    def __init__(self, sock: socket.socket, echo: bool = False) -> None:
        self.sock = sock
        self.echo = echo
        self.data = bytearray()
        self.cond = threading.Condition()
        self.closed = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while True:
            try:
                chunk = self.sock.recv(4096)
            except OSError:
                chunk = b""
            if not chunk:
                with self.cond:
                    self.closed = True
                    self.cond.notify_all()
                return
            if self.echo:
                self.sock.sendall(chunk)
            with self.cond:
                self.data += chunk
                self.cond.notify_all()

    def send(self, data: bytes) -> None:
        self.sock.sendall(data)

    def wait_for(self, pred: Callable[[bytes], bool], timeout: float) -> bytes:
        """Waits until pred(all bytes received so far) holds; returns them."""
        deadline = time.monotonic() + timeout
        with self.cond:
            while not pred(bytes(self.data)):
                left = deadline - time.monotonic()
                if left <= 0 or self.closed:
                    raise AssertionError(f"timed out; received so far: {bytes(self.data)!r}")
                self.cond.wait(left)
            return bytes(self.data)

    def take(self) -> bytes:
        with self.cond:
            out = bytes(self.data)
            self.data.clear()
            return out


def connect_unix(path: Path, proc: subprocess.Popen[bytes], timeout: float = 10.0) -> socket.socket:
    deadline = time.monotonic() + timeout
    while True:
        if proc.poll() is not None:
            raise AssertionError(f"qemu exited early: {proc.stderr.read().decode() if proc.stderr else ''}")
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            s.connect(str(path))
            return s
        except OSError:
            s.close()
            if time.monotonic() > deadline:
                raise
            time.sleep(0.02)


class Board:
    def __init__(self, proc: subprocess.Popen[bytes], link: Drained, bus: Drained, started: float) -> None:
        self.proc, self.link, self.bus, self.started = proc, link, bus, started


def qemu_command(elf: Path, link_sock: Path, bus_sock: Path, icount: bool = False) -> list[str]:
    """The command line a launcher uses: first -serial is USART1 (link), second USART2 (bus).
    wait=on on both: QEMU starts the guest only once both peers are connected, so nothing the
    firmware sends early is lost; connect in this order (link, then bus)."""
    cmd = [
        str(QEMU),
        "-M",
        "netduinoplus2",
        "-nographic",
        "-monitor",
        "none",
        "-chardev",
        f"socket,id=link,path={link_sock},server=on,wait=on",
        "-chardev",
        f"socket,id=bus,path={bus_sock},server=on,wait=on",
        "-serial",
        "chardev:link",
        "-serial",
        "chardev:bus",
        "-kernel",
        str(elf),
    ]
    if icount:
        cmd[1:1] = ["-icount", "shift=0"]
    return cmd


@pytest.fixture(scope="session")
def selftest_elf() -> Path:
    subprocess.run(["make", "-s", "-C", str(FIRMWARE), "selftest"], check=True)
    assert SELFTEST_ELF.is_file()
    return SELFTEST_ELF


def start_board(elf: Path, echo: bool, tmp: Path, icount: bool = False) -> Board:
    link_sock, bus_sock = tmp / "link.sock", tmp / "bus.sock"
    proc = subprocess.Popen(
        qemu_command(elf, link_sock, bus_sock, icount),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    link = Drained(connect_unix(link_sock, proc))
    bus = Drained(connect_unix(bus_sock, proc), echo=echo)
    return Board(proc, link, bus, time.monotonic())


def stop_board(board: Board) -> None:
    board.proc.terminate()
    try:
        board.proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        board.proc.kill()
        board.proc.wait()
    board.link.sock.close()
    board.bus.sock.close()


@pytest.fixture()
def tmp_sock_dir() -> Iterator[Path]:
    # Unix socket paths are limited to ~107 bytes: keep them short.
    with tempfile.TemporaryDirectory(prefix="brace-qemu-") as d:
        yield Path(d)


@pytest.fixture(params=[False, True], ids=["bus-without-echo", "bus-with-echo"])
def board(request: pytest.FixtureRequest, selftest_elf: Path, tmp_sock_dir: Path) -> Iterator[Board]:
    b = start_board(selftest_elf, bool(request.param), tmp_sock_dir)
    try:
        b.link.wait_for(lambda d: FORWARDING in d, timeout=20)
        yield b
    finally:
        stop_board(b)


@pytest.fixture()
def booting(selftest_elf: Path, tmp_sock_dir: Path) -> Iterator[Board]:
    b = start_board(selftest_elf, False, tmp_sock_dir)
    try:
        yield b
    finally:
        stop_board(b)


def test_selftest_boots_with_emulated_clock_and_no_fault(booting: Board) -> None:
    out = booting.link.wait_for(lambda d: BANNER.search(d) is not None, timeout=20)
    m = BANNER.search(out)
    assert m is not None
    # QEMU has no RCC: the clock polls time out and the firmware knows it runs on QEMU's 168 MHz.
    assert m["clock"] == b"emulated"
    assert int(m["sysclk"]) == 168_000_000
    assert m["dwt"] == b"0"  # QEMU models no DWT: cycles come from SysTick
    assert int(m["faults"]) == 0 and int(m["exc"]) == 0
    assert int(m["boots"]) >= 1
    assert m["boot_id"] != b"00000000"


def test_control_tick_and_micros_follow_wall_clock(booting: Board) -> None:
    out = booting.link.wait_for(lambda d: BANNER.search(d) is not None, timeout=20)
    t_banner = time.monotonic()
    out = booting.link.wait_for(lambda d: TICKS.search(d) is not None, timeout=20)
    t_ticks = time.monotonic()
    m = TICKS.search(out)
    assert m is not None
    ticks, missed, us, cycles = (int(m[k]) for k in ("ticks", "missed", "us", "cycles"))
    assert ticks == 200
    assert missed <= 2  # a loaded host may delay the guest a little
    # 200 ticks at 200 Hz = 1 s by hal_micros, and the same by SysTick counts at 168 MHz.
    assert 995_000 <= us <= 1_010_000, us
    assert abs(cycles / 168 - us) < 2_000, (cycles, us)
    # ... and by the host's clock (without -icount SysTick follows wall-clock time): this fails if
    # the firmware assumed the wrong core clock (16 MHz would make it 10x too fast).
    assert 0.7 <= t_ticks - t_banner <= 2.0, t_ticks - t_banner


def test_link_bytes_go_out_on_the_bus_and_the_reply_comes_back(board: Board) -> None:
    board.link.take()
    for request, reply in ((PING_1, PING_1_STATUS), (READ_TEMP, READ_TEMP_STATUS), (PING_1, PING_1_STATUS)):
        board.link.send(request)
        board.bus.wait_for(lambda d, r=request: d == r, timeout=5)
        board.bus.take()
        board.bus.send(reply)
        # The echo of our own bytes (if the peer sent one) is discarded, the reply is not touched,
        # though it starts with the same bytes as the request (FF FF 01 ...).
        got = board.link.wait_for(lambda d, r=reply: len(d) >= len(r), timeout=5)
        time.sleep(0.05)
        got = board.link.take()
        assert got == reply


def test_bus_bytes_reach_the_link_unprompted(board: Board) -> None:
    board.link.take()
    payload = bytes(range(1, 200))
    board.bus.send(payload)
    got = board.link.wait_for(lambda d: len(d) >= len(payload), timeout=5)
    assert got == payload


def test_a_burst_longer_than_one_read_crosses_intact(board: Board) -> None:
    """A 259-byte packet (the longest AX-12 packet) crosses intact, over several bus writes."""
    board.link.take()
    packet = bytes([0xFF, 0xFF, 0x01, 0xFF]) + bytes((i * 7) & 0xFF for i in range(255))
    board.link.send(packet)
    got = board.bus.wait_for(lambda d: len(d) >= len(packet), timeout=5)
    assert got == packet
    time.sleep(0.1)
    assert board.link.take() == b""  # nothing of the echo leaked back to the host


def test_cycle_count_under_icount_is_instruction_time(selftest_elf: Path, tmp_sock_dir: Path) -> None:
    """Groundwork for the tick-cost benchmark: with -icount shift=0 virtual time is 1 ns per
    instruction, so 1 s of ticks is 168e6 SysTick counts whatever the host speed."""
    b = start_board(selftest_elf, False, tmp_sock_dir, icount=True)
    try:
        out = b.link.wait_for(lambda d: TICKS.search(d) is not None, timeout=60)
    finally:
        stop_board(b)
    m = TICKS.search(out)
    assert m is not None
    assert int(m["ticks"]) == 200 and int(m["missed"]) == 0
    assert 995_000 <= int(m["us"]) <= 1_005_000
    assert abs(int(m["cycles"]) - 168_000_000) < 1_000_000
