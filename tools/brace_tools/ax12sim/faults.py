"""Fault injection: what can go wrong between the bus and one servo, and in the servo itself.

Link faults (ServoFaults) act on status packets: drop, delay, corrupt the checksum (each by a
probability or for the next N replies), or disconnect the servo (it neither hears nor answers).
Physical faults act on the servo's model: block the joint (an obstacle -> load, overload), supply
voltage (low voltage -> Input Voltage error) and temperature.

The same fault kinds are used by the CLI flags (`--drop 3:prob=0.2`) and by the control interface
(`{"cmd": "fault", "id": 3, "kind": "drop", "prob": 0.2}`).
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from brace_tools.ax12sim.servo import Servo

LINK_KINDS = ("drop", "delay", "corrupt", "disconnect", "reconnect")
PHYSICAL_KINDS = ("block", "unblock", "voltage", "temperature")
KINDS = LINK_KINDS + PHYSICAL_KINDS + ("clear",)

# kind -> accepted parameters
PARAMS: dict[str, tuple[str, ...]] = {
    "drop": ("prob", "count"),
    "delay": ("ms", "count", "prob"),
    "corrupt": ("prob", "count"),
    "disconnect": (),
    "reconnect": (),
    "block": ("pos",),
    "unblock": (),
    "voltage": ("v",),
    "temperature": ("c",),
    "clear": (),
}


class FaultError(ValueError):
    """A fault request that cannot be applied (unknown kind, bad parameter)."""


@dataclass
class ServoFaults:
    drop_prob: float = 0.0
    drop_count: int = 0
    delay_s: float = 0.0
    delay_count: int | None = None  # None: every reply while delay_s > 0 (or by delay_prob)
    delay_prob: float = 0.0  # > 0: each reply is delayed with this probability
    corrupt_prob: float = 0.0
    corrupt_count: int = 0
    disconnected: bool = False

    def describe(self) -> dict[str, Any]:
        return {k: v for k, v in vars(self).items() if v not in (0, 0.0, None, False)}


@dataclass(frozen=True)
class ReplyFate:
    drop: bool
    delay_s: float
    corrupt: bool


def _take(count: int, prob: float, rng: random.Random) -> tuple[bool, int]:
    """Whether the fault hits this reply, and the remaining count."""
    if count > 0:
        return True, count - 1
    return (prob > 0 and rng.random() < prob), 0


def reply_fate(f: ServoFaults, rng: random.Random) -> ReplyFate:
    """Decide (and consume counts for) what happens to one status packet."""
    drop, f.drop_count = _take(f.drop_count, f.drop_prob, rng)
    if drop:
        return ReplyFate(True, 0.0, False)
    delay = 0.0
    if f.delay_s > 0 and f.delay_count is not None:
        if f.delay_count > 0:
            delay, f.delay_count = f.delay_s, f.delay_count - 1
    elif f.delay_s > 0 and (f.delay_prob <= 0 or rng.random() < f.delay_prob):
        delay = f.delay_s
    corrupt, f.corrupt_count = _take(f.corrupt_count, f.corrupt_prob, rng)
    return ReplyFate(False, delay, corrupt)


def _number(params: dict[str, Any], key: str, lo: float, hi: float) -> float:
    try:
        v = float(params[key])
    except (TypeError, ValueError) as e:
        raise FaultError(f"{key}={params[key]!r} is not a number") from e
    if not lo <= v <= hi:
        raise FaultError(f"{key}={v:g} is outside {lo:g}..{hi:g}")
    return v


def _count(params: dict[str, Any]) -> int:
    return int(_number(params, "count", 0, 1e9))


def apply_fault(servo: Servo, kind: str, params: dict[str, Any]) -> None:
    """Apply one fault to one servo; raises FaultError for an unknown kind or bad parameters."""
    if kind not in PARAMS:
        raise FaultError(f"unknown fault kind {kind!r} (known: {', '.join(KINDS)})")
    extra = set(params) - set(PARAMS[kind])
    if extra:
        raise FaultError(
            f"{kind} takes {', '.join(PARAMS[kind]) or 'no parameters'}, not {', '.join(sorted(extra))}"
        )
    f, p = servo.faults, servo.phys
    if kind in ("drop", "corrupt"):
        if not params:
            raise FaultError(f"{kind} needs prob=P or count=N")
        prob = _number(params, "prob", 0, 1) if "prob" in params else 0.0
        count = _count(params) if "count" in params else 0
        if kind == "drop":
            f.drop_prob, f.drop_count = prob, count
        else:
            f.corrupt_prob, f.corrupt_count = prob, count
    elif kind == "delay":
        if "ms" not in params:
            raise FaultError("delay needs ms=MILLISECONDS")
        f.delay_s = _number(params, "ms", 0, 10_000) / 1000.0
        f.delay_count = _count(params) if "count" in params else None
        f.delay_prob = _number(params, "prob", 0, 1) if "prob" in params else 0.0
    elif kind == "disconnect":
        f.disconnected = True
    elif kind == "reconnect":
        f.disconnected = False
    elif kind == "block":
        p.set_block(_number(params, "pos", 0, 1023) if "pos" in params else None)
    elif kind == "unblock":
        p.clear_block()
    elif kind == "voltage":
        if "v" not in params:
            raise FaultError("voltage needs v=VOLTS")
        p.voltage = _number(params, "v", 0, 25.5)
    elif kind == "temperature":
        if "c" not in params:
            raise FaultError("temperature needs c=CELSIUS")
        p.temperature = _number(params, "c", -40, 200)
    elif kind == "clear":
        servo.faults = ServoFaults()
        p.clear_block()
        p.voltage = servo.voltage


def parse_spec(spec: str) -> tuple[str, dict[str, str]]:
    """CLI fault spec 'ID[:key=value,...]' (ID may be 'all') -> (target, params)."""
    target, _, rest = spec.partition(":")
    target = target.strip()
    if not target or not (target == "all" or target.isdigit()):
        raise FaultError(f"{spec!r}: start with a servo ID or 'all'")
    params: dict[str, str] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        if not eq or not key or not value:
            raise FaultError(f"{spec!r}: {item!r} is not key=value")
        params[key.strip()] = value.strip()
    return target, params
