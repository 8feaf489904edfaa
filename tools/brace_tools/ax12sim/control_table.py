"""The AX-12 control table, instruction codes and error bits, parsed from firmware/core/ax12_table.h.

The header is the one source of truth: its AX12_CONTROL_TABLE X-macro rows give each field's
address, size, access, area, default and write range; its AX12_ERROR_BITS rows give each error
bit and its name; its #defines give instructions and unit constants. Nothing here repeats those
numbers or names.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from pathlib import Path

from brace_tools import paths


class TableError(ValueError):
    """The header could not be parsed into a usable control table."""


@dataclass(frozen=True)
class Field:
    """One control table entry. `default` is None where the header says -1 (measured / derived)."""

    name: str
    addr: int
    size: int
    writable: bool
    eeprom: bool
    default: int | None
    lo: int
    hi: int

    @property
    def end(self) -> int:
        return self.addr + self.size


@dataclass(frozen=True)
class ControlTable:
    fields: tuple[Field, ...]
    end: int  # AX12_TABLE_END: first address past the table
    instructions: dict[str, int]  # PING -> 0x01, ...
    errors: dict[str, int]  # INPUT_VOLTAGE -> 0x01, ...
    error_names: dict[int, str]  # 0x01 -> "input voltage", ...
    constants: dict[str, float]  # every other numeric AX12_* define (units, IDs, ...)

    def __post_init__(self) -> None:
        # Lookups by name and by address are on every packet's path (the servo model reads a few
        # dozen fields per update): index them once instead of scanning the rows each time.
        object.__setattr__(self, "_by_name", {f.name: f for f in self.fields})
        by_addr: dict[int, Field] = {}
        for f in self.fields:
            for a in range(f.addr, f.end):
                by_addr.setdefault(a, f)
        object.__setattr__(self, "_by_addr", by_addr)

    def field(self, name: str) -> Field:
        return self._by_name[name]  # type: ignore[attr-defined]

    def field_at(self, addr: int) -> Field | None:
        """The field that covers byte `addr`, or None for a reserved / unlisted address."""
        return self._by_addr.get(addr)  # type: ignore[attr-defined]

    def addr(self, name: str) -> int:
        return self.field(name).addr

    def const(self, name: str) -> float:
        return self.constants[name]

    def iconst(self, name: str) -> int:
        return int(self.constants[name])


_ROW = re.compile(
    r"X\(\s*(\w+)\s*,\s*(-?\d+)\s*,\s*(\d+)\s*,\s*(RW|R)\s*,\s*(EEPROM|RAM)\s*,"
    r"\s*(-?\d+)\s*,\s*(-?\d+)\s*,\s*(-?\d+)\s*\)"
)
_ERROR_ROW = re.compile(r'X\(\s*(\w+)\s*,\s*(0[xX][0-9a-fA-F]+|\d+)\s*,\s*"([^"]*)"\s*\)')
_DEFINE = re.compile(r"^\s*#define\s+AX12_(\w+)\s+(0[xX][0-9a-fA-F]+|-?\d+(?:\.\d+)?)\b", re.M)
_TABLE_END = re.compile(r"AX12_TABLE_END\s*=\s*(\d+)")


def _macro_body(text: str, macro: str) -> str:
    """The continuation lines of `#define <macro>(X) \\ ...`."""
    start = text.find(f"#define {macro}(X)")
    if start < 0:
        raise TableError(f"no '#define {macro}(X)' macro")
    lines = []
    for line in text[start:].splitlines():
        lines.append(line)
        if not line.rstrip().endswith("\\"):
            break
    return "\n".join(lines)


def parse_header(text: str) -> ControlTable:
    """Parse the header text; raises TableError if rows are missing, overlap or are inconsistent."""
    fields = []
    for m in _ROW.finditer(_macro_body(text, "AX12_CONTROL_TABLE")):
        name, addr, size, access, area, default, lo, hi = m.groups()
        d = int(default)
        fields.append(
            Field(
                name,
                int(addr),
                int(size),
                access == "RW",
                area == "EEPROM",
                None if d < 0 else d,
                int(lo),
                int(hi),
            )
        )
    if not fields:
        raise TableError("AX12_CONTROL_TABLE has no X(...) rows")
    m = _TABLE_END.search(text)
    if not m:
        raise TableError("no AX12_TABLE_END")
    end = int(m.group(1))
    used: set[int] = set()
    for f in fields:
        if f.size not in (1, 2):
            raise TableError(f"{f.name}: size {f.size} (only 1 or 2 bytes exist)")
        span = set(range(f.addr, f.end))
        if used & span or f.end > end or f.addr < 0:
            raise TableError(f"{f.name}: address {f.addr}+{f.size} overlaps or leaves the table")
        used |= span
    constants: dict[str, float] = {}
    for m in _DEFINE.finditer(text):
        raw = m.group(2)
        constants[m.group(1)] = float(raw) if "." in raw else float(int(raw, 0))
    instructions = {k[5:]: int(v) for k, v in constants.items() if k.startswith("INST_")}
    rows = _ERROR_ROW.findall(_macro_body(text, "AX12_ERROR_BITS"))
    errors = {ident: int(bit, 0) for ident, bit, _ in rows}
    error_names = {int(bit, 0): name for _, bit, name in rows}
    for need in ("PING", "READ", "WRITE", "REG_WRITE", "ACTION", "RESET", "SYNC_WRITE"):
        if need not in instructions:
            raise TableError(f"no AX12_INST_{need}")
    for need in (
        "INPUT_VOLTAGE",
        "ANGLE_LIMIT",
        "OVERHEATING",
        "RANGE",
        "CHECKSUM",
        "OVERLOAD",
        "INSTRUCTION",
    ):
        if need not in errors:
            raise TableError(f"no AX12_ERROR_BITS row for {need}")
    return ControlTable(tuple(fields), end, instructions, errors, error_names, constants)


@functools.lru_cache(maxsize=4)
def load_table(path: Path | None = None) -> ControlTable:
    """The table from `path` (default: the repository's firmware/core/ax12_table.h)."""
    p = Path(path) if path is not None else paths.AX12_TABLE_HEADER
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise TableError(f"cannot read {p}: {e.strerror}") from e
    return parse_header(text)
