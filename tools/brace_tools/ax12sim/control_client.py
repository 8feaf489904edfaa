"""Client of brace-ax12sim's --control socket (JSON lines; commands in control.py): how tests and
benchmarks inject faults and read the simulated servos' state."""

from __future__ import annotations

import json
import socket
import time
from typing import Any


class SimControl:
    """`SimControl(path)(cmd="fault", id=3, kind="block")` -> the simulator's answer (a dict)."""

    def __init__(self, path: str, connect_timeout_s: float = 10.0) -> None:
        deadline = time.monotonic() + connect_timeout_s
        while True:
            self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                self.sock.connect(path)
                break
            except OSError:
                self.sock.close()
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)
        self.file = self.sock.makefile("rwb")

    def __call__(self, **req: Any) -> dict[str, Any]:
        """Send one request; RuntimeError if the simulator refuses it."""
        self.file.write(json.dumps(req).encode() + b"\n")
        self.file.flush()
        answer = json.loads(self.file.readline())
        if not answer.get("ok"):
            raise RuntimeError(f"simulator refused {req}: {answer}")
        return answer

    def close(self) -> None:
        self.file.close()
        self.sock.close()

    def __enter__(self) -> SimControl:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
