"""What happens to each byte of one direction of the link: pure, seeded, clock passed in.

Every byte meets the faults in this order, each with its own probability:
  drop       the byte is lost
  corrupt    the byte is replaced by a different value (XOR with a random non-zero mask)
  duplicate  the byte is sent twice
  reorder    the byte is held back and sent after the next byte (adjacent swap)
  delay      the line stalls for delay_ms before this byte (bytes behind it wait too: a serial line
             keeps its order; reorder is the only fault that changes it)

With unit="frame" the same faults apply per link frame (the bytes up to and including each 0x00
delimiter) instead of per byte: a dropped frame is lost whole, a corrupted frame has one of its
bytes (never the delimiter) replaced, a duplicated or reordered frame is repeated or swapped whole.
Bytes of an unfinished frame wait for its delimiter (or until flush_held, when the line is quiet).
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import asdict, dataclass, fields

UNITS = ("byte", "frame")


@dataclass(frozen=True)
class LinkFaults:
    drop: float = 0.0
    corrupt: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    delay: float = 0.0
    delay_ms: float = 5.0
    unit: str = "byte"  # "byte" or "frame": what one probability applies to

    def __post_init__(self) -> None:
        if self.unit not in UNITS:
            raise ValueError(f"unit must be one of {', '.join(UNITS)}, not {self.unit!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "unit":
                continue
            if f.name == "delay_ms":
                if not 0.0 <= v <= 10_000.0:
                    raise ValueError(f"delay_ms={v:g} is outside 0..10000")
            elif not 0.0 <= v <= 1.0:
                raise ValueError(f"{f.name}={v:g} is not a probability (0..1)")

    @property
    def any(self) -> bool:
        return any(getattr(self, n) > 0 for n in ("drop", "corrupt", "duplicate", "reorder", "delay"))


@dataclass
class FaultCounters:
    bytes_in: int = 0
    bytes_out: int = 0
    units_in: int = 0  # bytes, or frames with unit="frame"
    dropped: int = 0
    corrupted: int = 0
    duplicated: int = 0
    reordered: int = 0
    delayed: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


KINDS = ("drop", "corrupt", "duplicate", "delay", "reorder")


class ByteFaults:
    """One direction. feed(data, now_s) takes bytes in; take(now_s) returns the bytes due by now_s.

    Per byte, each fault hits independently with its probability (a dropped byte meets no other
    fault). Rather than draw a random number for every fault of every byte, the distance to each
    fault's next hit is drawn from the geometric distribution (the same process, memoryless), so a
    megabyte a second costs little CPU, which matters when the proxy shares a process with the host.
    """

    def __init__(self, faults: LinkFaults, seed: int) -> None:
        self.rng = random.Random(seed)
        self.counters = FaultCounters()
        self._queue: deque[tuple[float, bytes]] = deque()  # (release time, bytes), times monotonic
        self._held: bytes | None = None  # a unit waiting to be swapped with the next
        self._partial = bytearray()  # unit="frame": bytes before the delimiter
        self._last_release = 0.0
        self.faults = faults

    @property
    def faults(self) -> LinkFaults:
        return self._faults

    @faults.setter
    def faults(self, faults: LinkFaults) -> None:
        self._faults = faults
        self._countdown = {k: self._gap(getattr(faults, k)) for k in KINDS}

    def _gap(self, p: float) -> float:
        """Bytes that pass before the next hit of a fault of probability p (0: the next byte)."""
        if p <= 0.0:
            return math.inf
        if p >= 1.0:
            return 0
        return int(math.log(1.0 - self.rng.random()) / math.log(1.0 - p))

    def _push(self, unit: bytes, now_s: float, stall_s: float = 0.0) -> None:
        if not unit:
            return
        release = max(now_s, self._last_release) + stall_s
        self._last_release = release
        self._queue.append((release, unit))

    def _emit(self, unit: bytes, now_s: float, stall_s: float = 0.0) -> None:
        """Send a unit (a byte, a clean run of bytes, a frame); a held unit goes out after its first unit."""
        if self._held is not None and unit:
            first = unit[:1] if self._faults.unit == "byte" else unit
            self._push(first, now_s, stall_s)
            self._push(self._held, now_s)
            self._held = None
            self._push(unit[len(first) :], now_s)
        else:
            self._push(unit, now_s, stall_s)

    def _hit(self, unit: bytes, hits: set[str], now_s: float) -> None:
        """Apply the faults in hits to one unit (a byte, or a frame)."""
        c = self.counters
        if "drop" in hits:
            c.dropped += 1
            return
        if "corrupt" in hits:
            body = len(unit) - 1 if len(unit) > 1 and unit[-1] == 0 else len(unit)  # never the delimiter
            at = self.rng.randrange(body) if body > 1 else 0
            b = bytearray(unit)
            b[at] ^= self.rng.randrange(1, 256)
            unit = bytes(b)
            c.corrupted += 1
        stall = 0.0
        if "delay" in hits:
            stall = self._faults.delay_ms / 1000.0
            c.delayed += 1
        copies = 1
        if "duplicate" in hits:
            copies = 2
            c.duplicated += 1
        if "reorder" in hits and self._held is None:
            self._held = unit * copies  # goes out after the next unit
            c.reordered += 1
            return
        self._emit(unit * copies, now_s, stall)

    def _unit_faults(self) -> set[str]:
        """Per-unit Bernoulli draws (unit="frame": few units, no need for countdowns)."""
        return {
            k for k in KINDS if getattr(self._faults, k) > 0 and self.rng.random() < getattr(self._faults, k)
        }

    def feed(self, data: bytes, now_s: float) -> None:
        self.counters.bytes_in += len(data)
        if self._faults.unit == "frame":
            for byte in data:
                self._partial.append(byte)
                if byte == 0:
                    unit = bytes(self._partial)
                    self._partial.clear()
                    self.counters.units_in += 1
                    self._hit(unit, self._unit_faults(), now_s)
            return
        self.counters.units_in += len(data)
        cd = self._countdown
        i, n = 0, len(data)
        while i < n:
            k = min(cd.values())
            if k >= n - i:  # no fault in the rest of this chunk
                self._emit(data[i:], now_s)
                for kind in cd:
                    cd[kind] -= n - i
                return
            k = int(k)
            self._emit(data[i : i + k], now_s)
            i += k
            hits = set()
            for kind in cd:
                cd[kind] -= k
                if cd[kind] == 0:
                    hits.add(kind)
                    cd[kind] = self._gap(getattr(self._faults, kind)) + 1  # counts from this byte
            for kind in cd:
                cd[kind] -= 1  # this byte has passed every fault
            self._hit(data[i : i + 1], hits, now_s)
            i += 1

    def flush_held(self, now_s: float) -> None:
        """The line went quiet: release a unit held for a swap and an unfinished frame as they are."""
        if self._held is not None:
            self._push(self._held, now_s)
            self._held = None
        if self._partial:
            self._push(bytes(self._partial), now_s)
            self._partial.clear()

    def next_release(self) -> float | None:
        return self._queue[0][0] if self._queue else None

    def take(self, now_s: float) -> bytes:
        out = bytearray()
        while self._queue and self._queue[0][0] <= now_s:
            out += self._queue.popleft()[1]
        self.counters.bytes_out += len(out)
        return bytes(out)
