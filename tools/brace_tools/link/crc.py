"""CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor): the link frame check."""

from __future__ import annotations

POLY = 0x1021
INIT = 0xFFFF


def _make_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        reg = byte << 8
        for _ in range(8):
            reg = ((reg << 1) ^ POLY) if reg & 0x8000 else (reg << 1)
        table.append(reg & 0xFFFF)
    return tuple(table)


_TABLE = _make_table()


def crc16_update(crc: int, data: bytes) -> int:
    """Continue a CRC over data (start with INIT)."""
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ _TABLE[((crc >> 8) ^ b) & 0xFF]
    return crc


def crc16(data: bytes) -> int:
    """CRC of a whole buffer: crc16(b"123456789") == 0x29B1."""
    return crc16_update(INIT, data)
