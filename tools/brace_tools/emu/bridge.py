"""Byte pumps between file descriptors (QEMU's socket chardevs <-> ptys).

Every peer of QEMU must keep reading its socket: QEMU's UART model blocks the whole guest, clock
included, while its chardev cannot take a byte, so a guest whose output is not drained freezes.
A pump therefore reads both directions all the time. Towards a host that does not read (a full
pty), it drops what does not fit at once, as a USB-serial adapter does when its buffer overflows;
the link protocol recovers what mattered. Towards QEMU it waits a bounded time for room.
"""

from __future__ import annotations

import errno
import logging
import os
import selectors
import threading
import time

log = logging.getLogger(__name__)
# A lossy destination still gets 2 ms to take what it was sent: a loaded machine's pty is full for a
# moment while the kernel passes earlier bytes on, and that must not lose bytes the host will read.
LOSSY_ATTEMPTS = 5
# One pass of the loop is bounded (a write retries at most 1000 x 0.5 ms); this is for a machine
# loaded far beyond that, where a 2 s limit was seen to pass with the thread still copying.
STOP_TIMEOUT_S = 30.0


class Pump(threading.Thread):
    """Copy bytes both ways between pairs of fds until stopped."""

    def __init__(
        self,
        pairs: list[tuple[int, int]],
        name: str = "pump",
        lossy: frozenset[int] = frozenset(),
        nice: int | None = None,
    ) -> None:
        """lossy: destination fds that get what fits and lose the rest (a host side's pty).
        nice: the thread's own priority, when allowed (root): a pump standing in for a wire."""
        super().__init__(name=name, daemon=True)
        self._pairs = pairs
        self._lossy = lossy
        self._nice = nice
        self._stop_r, self._stop_w = os.pipe()
        self.bytes = {}  # (src, dst) -> count
        self.dropped = {}  # dst -> bytes lost because dst was full

    def stop(self) -> None:
        """Return only once the thread is gone: the caller then closes the pumped fds, and a pump
        still running would copy stale bytes into whatever reuses those fd numbers."""
        try:
            os.write(self._stop_w, b"x")
        except OSError:
            pass
        self.join(timeout=STOP_TIMEOUT_S)
        if self.is_alive():
            raise RuntimeError(f"{self.name} did not stop within {STOP_TIMEOUT_S:g} s; its fds stay open")
        for fd in (self._stop_r, self._stop_w):
            try:
                os.close(fd)
            except OSError:
                pass

    def run(self) -> None:
        if self._nice is not None and os.geteuid() == 0:
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), self._nice)  # this thread only
        sel = selectors.DefaultSelector()
        routes: dict[int, list[int]] = {}
        for a, b in self._pairs:
            routes.setdefault(a, []).append(b)
            routes.setdefault(b, []).append(a)
        for fd in routes:
            os.set_blocking(fd, False)
            sel.register(fd, selectors.EVENT_READ)
        sel.register(self._stop_r, selectors.EVENT_READ)
        while True:
            for key, _ in sel.select(timeout=1.0):
                src = key.fd
                if src == self._stop_r:
                    return
                try:
                    data = os.read(src, 65536)
                except BlockingIOError:
                    continue
                except OSError as e:
                    if e.errno == errno.EIO:  # pty whose other side is closed: nothing to read yet
                        continue
                    log.debug("pump: read from fd %d failed: %s", src, e)
                    sel.unregister(src)
                    continue
                if not data:
                    sel.unregister(src)
                    continue
                for dst in routes[src]:
                    left = self._write(dst, data, attempts=LOSSY_ATTEMPTS if dst in self._lossy else 1000)
                    self.bytes[(src, dst)] = self.bytes.get((src, dst), 0) + len(data) - left
                    if left:
                        self.dropped[dst] = self.dropped.get(dst, 0) + left

    @staticmethod
    def _write(fd: int, data: bytes, attempts: int) -> int:
        """Write data, retrying a full fd up to attempts times 0.5 ms apart; returns bytes not written."""
        view = memoryview(data)
        for attempt in range(attempts):  # bounded: a stuck peer loses bytes rather than freezing the guest
            if not view:
                return 0
            try:
                n = os.write(fd, view)
                view = view[n:]
            except BlockingIOError:
                if attempt + 1 < attempts:
                    time.sleep(0.0005)
            except OSError:
                return len(view)
        return len(view)
