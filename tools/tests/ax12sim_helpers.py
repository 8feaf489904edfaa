"""Shared helpers for the ax12sim tests (not a test module)."""

from __future__ import annotations

from brace_tools.ax12sim.bus import Bus
from brace_tools.ax12sim.control_table import load_table
from brace_tools.ax12sim.servo import Servo


def h(text: str) -> bytes:
    """Bytes from a manual-style hex string 'FF FF 01 02 01 FB'."""
    return bytes.fromhex(text)


def make_bus(ids=(1,), **kw) -> Bus:
    t = load_table()
    return Bus(t, [Servo(t, i) for i in ids], **kw)


def send(bus: Bus, text_or_bytes, now: float = 0.0) -> bytes:
    """Feed a packet at `now`; return every status byte that comes back (echo excluded)."""
    data = h(text_or_bytes) if isinstance(text_or_bytes, str) else text_or_bytes
    return b"".join(o.data for o in bus.feed(data, now) if o.what != "echo")
