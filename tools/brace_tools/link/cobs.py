"""Consistent Overhead Byte Stuffing (Cheshire & Baker 1999), as the C codec does it.

The encoder never appends an empty block after a final run of 254 non-zero bytes (the form shown
on Wikipedia); the decoder accepts that form too.
"""

from __future__ import annotations


class CobsError(ValueError):
    """The stuffed bytes are not valid COBS (a 0x00 inside, or a code byte past the end)."""


def cobs_encode(data: bytes) -> bytes:
    """Stuff data so it holds no 0x00 (no delimiter appended)."""
    out = bytearray([0])
    code_at = 0
    code = 1
    for i, b in enumerate(data):
        if b:
            out.append(b)
            code += 1
        if b == 0 or (code == 0xFF and i + 1 < len(data)):
            out[code_at] = code
            code_at = len(out)
            out.append(0)
            code = 1
    out[code_at] = code
    return bytes(out)


def cobs_decode(stuffed: bytes) -> bytes:
    """Undo cobs_encode; raises CobsError on malformed input."""
    out = bytearray()
    i = 0
    n = len(stuffed)
    while i < n:
        code = stuffed[i]
        if code == 0 or i + code > n:
            raise CobsError(
                f"code byte {code:#04x} at offset {i} runs past the end ({n} bytes)"
                if code
                else f"0x00 at offset {i}"
            )
        block = stuffed[i + 1 : i + code]
        if 0 in block:
            raise CobsError(f"0x00 inside the block at offset {i}")
        out += block
        i += code
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)
