"""Control interface for tests: JSON lines over a Unix stream socket (`--control PATH`).

One JSON object per line in, one per line out: {"ok": true, ...} or {"ok": false, "error": "..."}.
Commands (IDs are the servos' present IDs; "id" may be "all" where a fault is applied):
  {"cmd": "ping"}
  {"cmd": "state"}                      every servo's state (position, load, temperature, errors...)
  {"cmd": "state", "id": 3}
  {"cmd": "fault", "id": 3, "kind": "drop", "prob": 0.5}     kinds and parameters: faults.PARAMS
  {"cmd": "clear", "id": 3}             clear every fault of servo 3 ("id" omitted: all servos)
  {"cmd": "read", "id": 3, "addr": 36, "len": 2}            raw control table bytes, no rules
  {"cmd": "power_cycle", "id": 3}       power the servo off and on (RAM defaults, Lock released)
  {"cmd": "slip", "id": 3, "units": 40} a paired servo's horn slips on its spline (--pair)
  {"cmd": "hand", "id": 3, "pos": 600, "speed": 200}   a hand moves the free joint (torque off)
                                        until servo 3 reads pos, at speed units/s (default 200)
  {"cmd": "stats"}                      bus counters
  {"cmd": "quit"}                       stop the simulator (exit 0)
"""

from __future__ import annotations

import json
import logging
import os
import socket
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

from brace_tools.ax12sim import faults as faultmod

if TYPE_CHECKING:
    from brace_tools.ax12sim.runner import Simulator
    from brace_tools.ax12sim.servo import Servo

log = logging.getLogger("brace.ax12sim.control")
MAX_LINE = 65536


class CommandError(ValueError):
    pass


def _servos(sim: Simulator, req: dict[str, Any], default_all: bool) -> list[Servo]:
    ident = req.get("id", "all" if default_all else None)
    if ident is None:
        raise CommandError("missing 'id'")
    if ident == "all":
        return list(sim.bus.servos)
    if not isinstance(ident, int) or isinstance(ident, bool):
        raise CommandError(f"'id' must be an integer or \"all\", not {ident!r}")
    found = [s for s in sim.bus.servos if s.id == ident]
    if not found:
        raise CommandError(f"no servo with ID {ident}")
    return found


def _slip(sim: Simulator, req: dict[str, Any]) -> dict[str, Any]:
    """A paired servo's horn slips on its spline by `units` (the pair then disagrees by that much)."""
    (s,) = _servos(sim, req, False)[:1]
    units = req.get("units")
    if not isinstance(units, (int, float)) or isinstance(units, bool) or not -1023 <= units <= 1023:
        raise CommandError("slip needs units=N (raw position units, -1023..1023)")
    coupling = sim.bus.coupling_of(s)
    if coupling is None:
        raise CommandError(f"servo {s.id} is not paired (start the simulator with --pair)")
    coupling.slip(s, float(units))
    return {"ok": True, "servos": [s.state()]}


def _hand(sim: Simulator, req: dict[str, Any]) -> dict[str, Any]:
    """A hand moves a joint whose torque is off (a paired joint's both servos), as a user guiding the arm."""
    (s,) = _servos(sim, req, False)[:1]
    pos, speed = req.get("pos"), req.get("speed", 200)
    if not isinstance(pos, (int, float)) or isinstance(pos, bool) or not 0 <= pos <= 1023:
        raise CommandError("hand needs pos=N (raw position units, 0..1023)")
    if not isinstance(speed, (int, float)) or isinstance(speed, bool) or not 0 < speed <= 10000:
        raise CommandError("hand speed is units/s, 0 < speed <= 10000")
    coupling = sim.bus.coupling_of(s)
    held = [x for x in ((coupling.a, coupling.b) if coupling else (s,)) if x.command().torque_on]
    if held:
        raise CommandError(
            f"servo {held[0].id} holds its position (torque on): a hand cannot move it; send TORQUE_OFF first"
        )
    if coupling is not None:
        coupling.push(s, float(pos), float(speed))
    else:
        s.phys.hand = (float(pos), float(speed))
    return {"ok": True, "servos": [s.state()]}


def handle(sim: Simulator, req: Any) -> dict[str, Any]:
    """Execute one request; never raises for a bad request (the answer says what is wrong)."""
    try:
        if not isinstance(req, dict) or not isinstance(req.get("cmd"), str):
            raise CommandError('a request is an object with a "cmd" string')
        cmd = req["cmd"]
        sim.bus.advance(sim.now())
        if cmd == "ping":
            return {"ok": True}
        if cmd == "state":
            return {"ok": True, "servos": [s.state() for s in _servos(sim, req, True)]}
        if cmd == "fault":
            kind = req.get("kind")
            params = {k: v for k, v in req.items() if k not in ("cmd", "id", "kind")}
            targets = _servos(sim, req, False)
            for s in targets:
                faultmod.apply_fault(s, str(kind), params)
            return {"ok": True, "servos": [s.state() for s in targets]}
        if cmd == "clear":
            targets = _servos(sim, req, True)
            for s in targets:
                faultmod.apply_fault(s, "clear", {})
            return {"ok": True}
        if cmd == "read":
            (s,) = _servos(sim, req, False)[:1]
            addr, length = req.get("addr"), req.get("len", 1)
            if (
                not isinstance(addr, int)
                or not isinstance(length, int)
                or addr < 0
                or length < 1
                or addr + length > len(s.mem)
            ):
                raise CommandError(f"addr/len must lie inside the table (0..{len(s.mem) - 1})")
            return {"ok": True, "data": list(s.mem[addr : addr + length])}
        if cmd == "slip":
            return _slip(sim, req)
        if cmd == "hand":
            return _hand(sim, req)
        if cmd == "power_cycle":
            for s in _servos(sim, req, True):
                s.power_on()
            return {"ok": True}
        if cmd == "stats":
            return {"ok": True, "stats": asdict(sim.bus.stats)}
        if cmd == "quit":
            sim.stop()
            return {"ok": True}
        raise CommandError(f"unknown cmd {cmd!r}")
    except (CommandError, faultmod.FaultError) as e:
        return {"ok": False, "error": str(e)}


class ControlServer:
    """Listening Unix socket plus its clients; the runner polls the file descriptors."""

    def __init__(self, path: str) -> None:
        self.path = path
        if os.path.exists(path):
            os.unlink(path)
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.bind(path)
        self.sock.listen(8)
        self.sock.setblocking(False)
        self.clients: dict[int, tuple[socket.socket, bytearray]] = {}

    def accept(self) -> socket.socket | None:
        try:
            conn, _ = self.sock.accept()
        except BlockingIOError:
            return None
        conn.setblocking(False)
        self.clients[conn.fileno()] = (conn, bytearray())
        return conn

    def service(self, fd: int, sim: Simulator) -> bool:
        """Read from client `fd`, answer complete lines; False once the client is gone (the
        caller then unregisters it and calls drop)."""
        conn, buf = self.clients[fd]
        try:
            data = conn.recv(4096)
        except BlockingIOError:
            return True
        except OSError:
            data = b""
        if not data:
            return False
        buf.extend(data)
        if len(buf) > MAX_LINE and b"\n" not in buf:
            self._send(conn, {"ok": False, "error": "request line too long"})
            buf.clear()
        while b"\n" in buf:
            line, _, rest = bytes(buf).partition(b"\n")
            buf[:] = rest
            if not line.strip():
                continue
            try:
                req = json.loads(line)
            except (json.JSONDecodeError, UnicodeDecodeError) as e:
                answer: dict[str, Any] = {"ok": False, "error": f"not JSON: {e}"}
            else:
                answer = handle(sim, req)
            log.debug("control %s -> %s", line[:200], answer.get("ok"))
            self._send(conn, answer)
        return True

    @staticmethod
    def _send(conn: socket.socket, answer: dict[str, Any]) -> None:
        conn.setblocking(True)
        try:
            conn.sendall((json.dumps(answer) + "\n").encode())
        except OSError:
            pass
        finally:
            conn.setblocking(False)

    def drop(self, fd: int) -> None:
        conn, _ = self.clients.pop(fd)
        conn.close()

    def close(self) -> None:
        for fd in list(self.clients):
            self.drop(fd)
        self.sock.close()
        try:
            os.unlink(self.path)
        except OSError:
            pass
