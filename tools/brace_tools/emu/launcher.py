"""Start the AX-12 bus simulator and an emulated controller (native process or the real ELF under
QEMU), and stop every child on exit. Used by `brace-emu`, the tests and `make demo`."""

from __future__ import annotations

import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import tty
from collections.abc import Sequence
from pathlib import Path
from typing import IO

from .. import paths
from .bridge import Pump

log = logging.getLogger(__name__)
# The simulated servos and the controller (native, or the ELF in QEMU, whose guest sleeps in WFI
# between ticks and so takes only what it computes) stand in for hardware that a busy host computer
# never deschedules: at a higher priority (when allowed: root) a loaded machine does not stall them
# for 100+ ms, which a real bus never sees and which reads as servos gone missing.
HARDWARE_STAND_INS = frozenset({"ax12sim", "firmware", "qemu"})
HARDWARE_NICE = -10

QEMU = "qemu-system-arm"
START_TIMEOUT_S = 20.0
# The host watchdog for an emulated controller (the board's default is 200 ms): the emulated
# firmware boots with it (firmware/hal/hal.h, hal_watchdog_default_ms), and hosts that upload a
# configuration use it too (braced --watchdog-ms, stock_config), because on a shared virtual
# machine any of the processes can be descheduled for 100-250 ms (README, "Timing in emulation").
EMULATED_WATCHDOG_MS = 1000


class EmulatorError(RuntimeError):
    """The emulated controller could not be started (the message says why and what to do)."""


def qemu_available() -> bool:
    return shutil.which(QEMU) is not None


def _venv_command(name: str) -> str:
    """A console script of this venv (next to the running interpreter), else from PATH."""
    candidate = Path(sys.executable).parent / name
    return str(candidate) if candidate.exists() else name


def _read_line_with(proc: subprocess.Popen, prefix: str, timeout: float, what: str) -> str:
    """Wait for the child's stdout line `PREFIX=value`; return value."""
    assert proc.stdout is not None
    result: list[str] = []

    def reader() -> None:
        for raw in proc.stdout:  # type: ignore[union-attr]
            line = raw.decode(errors="replace").strip()
            if line.startswith(prefix + "=") and not result:
                result.append(line.split("=", 1)[1])
            else:
                log.debug("%s: %s", what, line)

    threading.Thread(target=reader, name=f"{what}-stdout", daemon=True).start()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if result:
            return result[0]
        if proc.poll() is not None:
            raise EmulatorError(f"{what} exited with status {proc.returncode} before printing {prefix}=")
        time.sleep(0.01)
    raise EmulatorError(f"{what} printed no {prefix}= line within {timeout:.0f} s")


class Emulator:
    """Simulator + controller. `with Emulator(mode="native") as emu: open(emu.link_path)`.

    mode: "native" (firmware/build/host/brace-fw-emu), "qemu" (firmware/build/stm32f405/brace-fw.elf
    under qemu-system-arm -M netduinoplus2) or "auto" (qemu where installed, else native).
    """

    def __init__(
        self,
        mode: str = "auto",
        ids: Sequence[int] = (1, 2, 3, 4, 5),
        sim_args: Sequence[str] = (),
        fw_args: Sequence[str] = (),
        log_dir: str | None = None,
        icount: bool = False,
    ) -> None:
        if mode == "auto":
            mode = "qemu" if qemu_available() and paths.FIRMWARE_ELF.exists() else "native"
        if mode not in ("native", "qemu"):
            raise ValueError(f"mode must be native, qemu or auto, not {mode!r}")
        self.mode = mode
        self.ids = list(ids)
        self.sim_args = list(sim_args)
        self.fw_args = list(fw_args)
        self.icount = icount
        self._tmp = tempfile.mkdtemp(prefix="brace-emu-")
        self.log_dir = Path(log_dir) if log_dir else Path(self._tmp)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.control_path = os.path.join(self._tmp, "sim-control.sock")
        self.link_path = ""
        self.bus_path = ""
        self._procs: list[tuple[str, subprocess.Popen]] = []
        self._logs: list[IO[bytes]] = []
        self._pumps: list[Pump] = []
        self._fds: list[int] = []
        self._socks: list[socket.socket] = []

    # ---- lifecycle ------------------------------------------------------------------------------
    def __enter__(self) -> Emulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> Emulator:
        try:
            if self.mode == "native":
                self._start_simulator(["--pty"])
                self._start_native()
            else:
                self._start_qemu()
        except BaseException:
            self.stop()
            raise
        return self

    def stop(self) -> None:
        for pump in self._pumps:
            pump.stop()
        self._pumps.clear()
        for _name, proc in reversed(self._procs):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        for name, proc in reversed(self._procs):
            try:
                proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                log.warning("%s did not stop on SIGTERM; killing it", name)
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(timeout=3)
        self._procs.clear()
        for s in self._socks:
            s.close()
        self._socks.clear()
        for fd in self._fds:
            try:
                os.close(fd)
            except OSError:
                pass
        self._fds.clear()
        for f in self._logs:
            f.close()
        self._logs.clear()
        shutil.rmtree(self._tmp, ignore_errors=True)

    def alive(self) -> bool:
        return bool(self._procs) and all(p.poll() is None for _, p in self._procs)

    def process(self, name: str) -> subprocess.Popen:
        for n, p in self._procs:
            if n == name:
                return p
        raise KeyError(name)

    # ---- children -------------------------------------------------------------------------------
    def _spawn(self, name: str, argv: list[str]) -> subprocess.Popen:
        if name in HARDWARE_STAND_INS and os.geteuid() == 0:
            argv = ["nice", "-n", str(HARDWARE_NICE), *argv]
        log.info("starting %s: %s", name, " ".join(argv))
        err = open(self.log_dir / f"{name}.log", "wb")
        self._logs.append(err)
        proc = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=err, stdin=subprocess.DEVNULL, start_new_session=True
        )
        self._procs.append((name, proc))
        return proc

    def _start_simulator(self, where: list[str]) -> None:
        argv = [
            _venv_command("brace-ax12sim"),
            *where,
            "--ids",
            ",".join(map(str, self.ids)),
            "--control",
            self.control_path,
            *self.sim_args,
        ]
        sim = self._spawn("ax12sim", argv)
        self.bus_path = _read_line_with(sim, "BUS", START_TIMEOUT_S, "brace-ax12sim")

    def _start_native(self) -> None:
        exe = paths.FIRMWARE_HOST_BUILD / "brace-fw-emu"
        if not exe.exists():
            raise EmulatorError(f"{exe} is missing (the native firmware is not built); run make build")
        fw = self._spawn("firmware", [str(exe), "--bus", self.bus_path, "--link", "pty", *self.fw_args])
        self.link_path = _read_line_with(fw, "LINK", START_TIMEOUT_S, "brace-fw-emu")

    def _start_qemu(self) -> None:
        if not qemu_available():
            raise EmulatorError(f"{QEMU} is not installed; run make setup (or use --native)")
        elf = paths.FIRMWARE_ELF
        if not elf.exists():
            raise EmulatorError(f"{elf} is missing (the STM32 firmware is not built); run make build")
        link_sock = os.path.join(self._tmp, "link.sock")
        bus_sock = os.path.join(self._tmp, "bus.sock")
        argv = [
            QEMU,
            "-M",
            "netduinoplus2",
            "-kernel",
            str(elf),
            "-display",
            "none",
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
        ]
        if self.icount:
            argv += ["-icount", "shift=0"]
        qemu = self._spawn("qemu", argv)
        # QEMU accepts its chardev clients in order: first the host link (pumped to a pty for the
        # host), then USART2, to which the simulator connects directly (one hop less per bus reply).
        link = self._connect(link_sock, qemu)
        self._wait_for_path(bus_sock, qemu)
        self._start_simulator(["--connect", f"unix:{bus_sock}"])
        master, slave = os.openpty()
        tty.setraw(slave)
        self._fds += [master, slave]  # keep the slave open: a host closing it must not hang up the pty
        self.link_path = os.ttyname(slave)
        pump = Pump(
            [(link.fileno(), master)], name="qemu-link-pump", lossy=frozenset({master}), nice=HARDWARE_NICE
        )
        pump.start()
        self._pumps.append(pump)

    def _wait_for_path(self, path: str, qemu: subprocess.Popen) -> None:
        deadline = time.monotonic() + START_TIMEOUT_S
        while not os.path.exists(path):
            if qemu.poll() is not None:
                raise EmulatorError(
                    f"qemu exited with status {qemu.returncode}; see {self.log_dir / 'qemu.log'}"
                )
            if time.monotonic() > deadline:
                raise EmulatorError(f"qemu did not create {path} within {START_TIMEOUT_S:.0f} s")
            time.sleep(0.02)

    def _connect(self, path: str, qemu: subprocess.Popen) -> socket.socket:
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if qemu.poll() is not None:
                raise EmulatorError(
                    f"qemu exited with status {qemu.returncode}; see {self.log_dir / 'qemu.log'}"
                )
            if os.path.exists(path):
                s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
                try:
                    s.connect(path)
                    self._socks.append(s)
                    return s
                except OSError:
                    s.close()
            time.sleep(0.02)
        raise EmulatorError(f"qemu did not open {path} within {START_TIMEOUT_S:.0f} s")
