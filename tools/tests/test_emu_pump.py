"""The QEMU link pump: a host that stops reading its pty must not freeze the guest (QEMU blocks the
guest while its chardev socket is full), so bytes for a full pty are dropped and counted, while the
socket side keeps being drained."""

from __future__ import annotations

import os
import select
import socket
import time
import tty
from collections.abc import Iterator
from contextlib import contextmanager

from brace_tools.emu.bridge import Pump


@contextmanager
def pump_between_socket_and_pty(lossy: bool) -> Iterator[tuple[Pump, socket.socket, int, int]]:
    """(pump, the guest's end of the socket, pty master the pump writes, pty slave the host reads)"""
    guest, pump_end = socket.socketpair()
    master, slave = os.openpty()
    tty.setraw(slave)
    pump = Pump(
        [(pump_end.fileno(), master)], name="test-pump", lossy=frozenset({master}) if lossy else frozenset()
    )
    pump.start()
    try:
        yield pump, guest, master, slave
    finally:
        pump.stop()
        assert not pump.is_alive()  # else it could write into the next test's reused fd numbers
        for s in (guest, pump_end):
            s.close()
        os.close(master)
        os.close(slave)


def _send_for(guest: socket.socket, seconds: float, chunk: bytes) -> int:
    """Send as the guest would, without ever waiting more than 50 ms for room; bytes sent."""
    guest.settimeout(0.05)
    sent = 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            sent += guest.send(chunk)
        except TimeoutError:
            break  # the guest would be frozen here
    return sent


def test_a_host_that_does_not_read_loses_bytes_but_never_blocks_the_guest() -> None:
    with pump_between_socket_and_pty(lossy=True) as (pump, guest, master, slave):
        chunk = bytes(range(256)) * 4
        sent = _send_for(guest, 1.0, chunk)
        time.sleep(0.1)
        # far more than a pty and a socket buffer hold together went through without a stall
        assert sent > 4 * 1024 * 1024, sent
        dropped = pump.dropped.get(master, 0)
        assert dropped > 0
        # what was not dropped is in the pty, in order, for the host to read when it wakes up
        got = b""
        os.set_blocking(slave, False)
        try:
            while True:
                got += os.read(slave, 65536)
        except BlockingIOError:
            pass
        assert 0 < len(got) <= sent - dropped
        assert got[:256] == bytes(range(256))


def test_a_pump_that_waits_for_the_host_would_freeze_the_guest() -> None:
    """The contrast: without dropping, the guest's sends stall once the pty is full."""
    with pump_between_socket_and_pty(lossy=False) as (_, guest, _, _):
        sent = _send_for(guest, 1.0, bytes(1024))
        assert sent < 4 * 1024 * 1024, sent


def test_the_pump_copies_both_ways_without_loss_while_the_host_reads() -> None:
    with pump_between_socket_and_pty(lossy=True) as (pump, guest, master, slave):
        payload = os.urandom(1000)
        for _ in range(50):  # 1 kB at a time, each read before the next: a host keeping up with a link
            guest.sendall(payload)
            got = b""
            while len(got) < len(payload):
                ready, _, _ = select.select([slave], [], [], 2.0)
                assert ready, f"only {len(got)} of {len(payload)} bytes arrived"
                got += os.read(slave, 65536)
            assert got == payload
        assert pump.dropped.get(master, 0) == 0
        os.write(slave, b"host says hello")
        guest.settimeout(2)
        assert guest.recv(100) == b"host says hello"
