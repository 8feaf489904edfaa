"""The proxy process: a new pty for the host, the controller's link pty (or serial device) as the
target, and a thread moving bytes both ways through ByteFaults. Python API:

    with LinkProxy(emu.link_path, LinkFaults(corrupt=0.01, drop=0.01), seed=1) as proxy:
        ControllerClient.open(proxy.path) ...
        proxy.counters()   # {"to_controller": {...}, "to_host": {...}}
"""

from __future__ import annotations

import errno
import logging
import os
import select
import termios
import threading
import time
import tty

from .faults import ByteFaults, LinkFaults

log = logging.getLogger(__name__)
DIRECTIONS = ("both", "to-controller", "to-host")
MAX_BACKLOG = 1 << 20  # bytes a stalled peer may owe before the proxy drops (and counts) them


class ProxyError(RuntimeError):
    """The proxy could not start (the message says why and what to do)."""


def _open_target(path: str) -> int:
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError as e:
        raise ProxyError(
            f"cannot open the controller link {path} ({e.strerror}); "
            "check --target (brace-emu prints LINK=<path>)"
        ) from e
    try:
        tty.setraw(fd)
    except termios.error:
        pass  # not a tty (a fifo or socket file in tests): raw mode does not apply
    return fd


class LinkProxy:
    def __init__(
        self, target: str, faults: LinkFaults = LinkFaults(), seed: int = 1, direction: str = "both"
    ) -> None:
        if direction not in DIRECTIONS:
            raise ValueError(f"direction must be one of {', '.join(DIRECTIONS)}, not {direction!r}")
        self.target = target
        self.direction = direction
        self.seed = seed
        clean = LinkFaults()
        self.to_controller = ByteFaults(faults if direction in ("both", "to-controller") else clean, seed)
        self.to_host = ByteFaults(faults if direction in ("both", "to-host") else clean, seed + 1)
        self.path = ""
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop_r = self._stop_w = -1
        self._target_fd = self._master = self._slave = -1
        self.overflow_drops = 0

    # ---- lifecycle ------------------------------------------------------------------------------
    def start(self) -> LinkProxy:
        self._target_fd = _open_target(self.target)
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        self._stop_r, self._stop_w = os.pipe()
        self._start_thread()
        log.info("link proxy %s <-> %s (seed %d)", self.path, self.target, self.seed)
        return self

    def _start_thread(self) -> None:
        self._thread = threading.Thread(target=self._run, name="linkproxy", daemon=True)
        self._thread.start()

    def _stop_thread(self) -> None:
        if self._thread is not None:
            os.write(self._stop_w, b"x")
            self._thread.join(timeout=3)
            self._thread = None
            os.read(self._stop_r, 64)

    def retarget(self, target: str) -> None:
        """Point the proxy at another controller link (a restarted emulator has a new pty) while the
        host keeps its port open, as a host on a real serial line would across a controller reset.
        Bytes in flight to the old controller are lost, as they would be in a reset."""
        self._stop_thread()
        new_fd = _open_target(target)
        os.close(self._target_fd)
        self._target_fd, self.target = new_fd, target
        self._start_thread()

    def stop(self) -> None:
        self._stop_thread()
        for fd in (self._stop_r, self._stop_w, self._target_fd, self._master, self._slave):
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._stop_r = self._stop_w = self._target_fd = self._master = self._slave = -1

    def __enter__(self) -> LinkProxy:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ---- control --------------------------------------------------------------------------------
    def set_faults(self, faults: LinkFaults) -> None:
        """Change the rates of the faulty direction(s) while running (e.g. clean handshake first)."""
        with self._lock:
            if self.direction in ("both", "to-controller"):
                self.to_controller.faults = faults
            if self.direction in ("both", "to-host"):
                self.to_host.faults = faults

    def counters(self) -> dict[str, dict[str, int]]:
        with self._lock:
            return {
                "to_controller": self.to_controller.counters.as_dict(),
                "to_host": self.to_host.counters.as_dict(),
            }

    # ---- the pump -------------------------------------------------------------------------------
    def _run(self) -> None:
        routes = {
            self._master: (self.to_controller, self._target_fd),
            self._target_fd: (self.to_host, self._master),
        }
        backlog = {self._target_fd: bytearray(), self._master: bytearray()}
        quiet_since = {id(self.to_controller): 0.0, id(self.to_host): 0.0}
        while True:
            now = time.monotonic()
            with self._lock:
                due = [f.next_release() for f, _ in routes.values()]
            timeouts = [max(0.0, d - now) for d in due if d is not None]
            writers = [fd for fd, buf in backlog.items() if buf]
            timeout = min(timeouts + [0.05]) if not writers else 0.002
            readable, writable, _ = select.select([self._stop_r, *routes], writers, [], timeout)
            if self._stop_r in readable:
                return
            now = time.monotonic()
            for src in readable:
                try:
                    data = os.read(src, 65536)
                except BlockingIOError:
                    continue
                except OSError as e:
                    if e.errno == errno.EIO:  # pty with nobody on the other side yet
                        time.sleep(0.005)
                        continue
                    log.warning("link proxy: read failed: %s", e)
                    return
                faults, _ = routes[src]
                with self._lock:
                    faults.feed(data, now)
                quiet_since[id(faults)] = now
            with self._lock:
                for faults, dst in routes.values():
                    if now - quiet_since[id(faults)] > 0.002:
                        faults.flush_held(now)
                    out = faults.take(now)
                    if out:
                        buf = backlog[dst]
                        if len(buf) + len(out) > MAX_BACKLOG:
                            self.overflow_drops += len(out)
                        else:
                            buf += out
            for dst, buf in backlog.items():
                if buf:
                    try:
                        n = os.write(dst, buf)
                        del buf[:n]
                    except BlockingIOError:
                        pass
                    except OSError as e:
                        if e.errno != errno.EIO:
                            log.warning("link proxy: write failed: %s", e)
                        buf.clear()
