"""Every link message type through encode -> frame -> unframe -> decode, in both directions, between
the C codec (firmware/build/host/brace-link-codec) and the Python codec (brace_tools.link)."""

from __future__ import annotations

import json
import random
import struct
import subprocess
from pathlib import Path
from typing import Any

import pytest

from brace_tools import paths
from brace_tools.link import (
    FLAG_DATA,
    FLAG_DATAGRAM,
    FLAG_RESET,
    TYPES,
    Frame,
    FrameDecoder,
    LinkType,
    decode_frame,
    decode_message,
    encode_frame,
    encode_message,
    new_message,
)

CODEC = paths.FIRMWARE_HOST_BUILD / "brace-link-codec"
VECTORS = json.loads((paths.VECTORS / "frames.json").read_text())


@pytest.fixture(scope="module")
def codec() -> Path:
    if not CODEC.exists():
        subprocess.run(["make", "-s", "-C", str(paths.FIRMWARE), "build/host/brace-link-codec"], check=True)
    assert CODEC.exists(), f"{CODEC} was not built"
    return CODEC


def run(codec: Path, *args: str, data: bytes = b"") -> subprocess.CompletedProcess[bytes]:
    return subprocess.run([str(codec), *args], input=data, capture_output=True, timeout=30)


# ---- the sample pattern of brace-link-codec (documented in protocol/vectors/README.md) ----------


def _store(typename: str, v: int) -> Any:
    if typename == "int8_t":
        return ((v & 0xFF) ^ 0x80) - 0x80
    if typename == "byte":
        return v & 0xFF
    if typename == "int16_t":
        return v
    if typename == "int32_t":
        return v * 65537
    if typename == "int64_t":
        return v * 4294967297
    if typename == "float":
        return v / 4.0
    raise AssertionError(typename)


def sample_message(lt: LinkType) -> Any:
    msg = new_message(lt.cls)
    i = 0
    for name, typename, dims in zip(lt.cls.__slots__, lt.cls.__typenames__, lt.cls.__dimensions__):
        count = dims[0] if dims else 1
        values = []
        for _ in range(count):
            n = (lt.index + 1) * 1000 + i
            values.append(_store(typename, n if i % 2 == 0 else -n))
            i += 1
        if not dims:
            setattr(msg, name, values[0])
        elif typename == "byte":
            setattr(msg, name, bytes(values))
        else:
            setattr(msg, name, values)
    return msg


def sample_header(lt: LinkType) -> tuple[int, int, int]:
    if lt.name == "hello_t":
        return 0, 0x80, FLAG_DATA | FLAG_RESET
    if lt.name == "controller_status_t":
        return 0, 0x80 + lt.index, FLAG_DATAGRAM
    return lt.index, 0x80 + lt.index, FLAG_DATA


def fields(msg: Any) -> dict[str, Any]:
    out = {}
    for name in msg.__slots__:
        v = getattr(msg, name)
        out[name] = list(v) if isinstance(v, (bytes, bytearray, list, tuple)) else v
    return out


def random_message(lt: LinkType, rnd: random.Random) -> Any:
    """Any value each field can hold (floats rounded to float32 first, so they survive exactly)."""
    msg = new_message(lt.cls)
    bits = {"int8_t": 8, "int16_t": 16, "int32_t": 32, "int64_t": 64}
    for name, typename, dims in zip(lt.cls.__slots__, lt.cls.__typenames__, lt.cls.__dimensions__):

        def one() -> Any:
            if typename == "byte":
                return rnd.randrange(256)
            if typename == "float":
                return struct.unpack(">f", struct.pack(">f", rnd.uniform(-1e6, 1e6)))[0]
            b = bits[typename]
            return rnd.randrange(-(1 << (b - 1)), 1 << (b - 1))

        if not dims:
            setattr(msg, name, one())
        elif typename == "byte":
            setattr(msg, name, bytes(one() for _ in range(dims[0])))
        else:
            setattr(msg, name, [one() for _ in range(dims[0])])
    return msg


# ---- C -> Python ---------------------------------------------------------------------------------


def test_c_sample_frames_decode_in_python_to_the_documented_pattern(codec: Path) -> None:
    out = run(codec, "sample")
    assert out.returncode == 0, out.stderr
    dec = FrameDecoder()
    frames = dec.feed(out.stdout)
    assert len(frames) == len(TYPES) and dec.counters["frames"] == len(TYPES)
    for lt, f in zip(TYPES, frames):
        ltype, msg = decode_message(f.payload)
        assert ltype is lt
        assert (f.seq, f.ack, f.flags) == sample_header(lt)
        assert fields(msg) == fields(sample_message(lt)), lt.name


def test_c_sample_matches_python_encoding_byte_for_byte(codec: Path) -> None:
    want = b"".join(
        encode_frame(Frame(*sample_header(lt), encode_message(sample_message(lt)))) for lt in TYPES
    )
    assert run(codec, "sample").stdout == want


# ---- Python -> C ---------------------------------------------------------------------------------


def test_python_encoded_pattern_passes_the_c_field_check(codec: Path) -> None:
    wire = b"\x00".join(
        encode_frame(Frame(*sample_header(lt), encode_message(sample_message(lt)))) for lt in TYPES
    )
    out = run(codec, "check", data=wire)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.decode().split("\n")[:-1] == [f"ok {lt.name}" for lt in TYPES]


def test_c_check_notices_a_single_changed_field(codec: Path) -> None:
    lt = TYPES[2]  # segment_t
    msg = sample_message(lt)
    msg.position = list(msg.position)
    msg.position[3] += 0.25
    out = run(codec, "check", data=encode_frame(Frame(*sample_header(lt), encode_message(msg))))
    assert out.returncode == 1 and out.stdout.startswith(b"mismatch segment_t payload byte")


# ---- both directions, any values -------------------------------------------------------------------


@pytest.mark.parametrize("lt", TYPES, ids=[t.name for t in TYPES])
def test_random_messages_survive_python_to_c_to_python_with_every_field_equal(
    codec: Path, lt: LinkType
) -> None:
    rnd = random.Random(1000 + lt.index)
    msgs = [random_message(lt, rnd) for _ in range(40)]
    flags = FLAG_DATAGRAM if lt.name == "controller_status_t" else FLAG_DATA
    sent = [
        Frame(0 if flags == FLAG_DATAGRAM else i, (7 * i) & 0xFF, flags, encode_message(m))
        for i, m in enumerate(msgs)
    ]
    wire = b"".join(encode_frame(f) for f in sent)
    out = run(codec, "--stats", "echo", data=wire)
    assert out.returncode == 0, out.stderr
    assert out.stdout == wire  # C re-encoded every message byte for byte
    back = FrameDecoder().feed(out.stdout)
    assert [(f.seq, f.ack, f.flags) for f in back] == [(f.seq, f.ack, f.flags) for f in sent]
    for f, m in zip(back, msgs):
        ltype, got = decode_message(f.payload)
        assert ltype is lt and fields(got) == fields(m)
    assert json.loads(out.stderr)["echoed"] == len(msgs)


def test_vector_frames_echo_through_c_unchanged(codec: Path) -> None:
    wire = b"".join(bytes.fromhex(c["wire"]) for c in VECTORS["frames"])
    out = run(codec, "echo", data=wire)
    assert out.returncode == 0 and out.stdout == wire
    for case, f in zip(VECTORS["frames"], FrameDecoder().feed(out.stdout)):
        if "fields" in case:
            assert fields(decode_message(f.payload)[1]) == case["fields"], case["name"]


def test_c_echo_drops_corrupt_frames_and_counts_each_reason(codec: Path) -> None:
    cases = [c for c in VECTORS["rejects"] if c["stream"]]
    good = encode_frame(Frame(0, 9, 0))
    wire = b"".join(bytes.fromhex(c["stuffed"]) + b"\x00" + good for c in cases)
    out = run(codec, "--stats", "echo", data=wire)
    assert out.returncode == 0
    stats = json.loads(out.stderr)
    for reason in ("size", "cobs", "crc", "flags", "unknown_type", "decode"):
        # brace-link-codec counts a whole message shorter than a fingerprint (v2's message_size: a
        # valid one-fragment DATA frame) with the other undecodable messages
        want = {reason, "message_size"} if reason == "decode" else {reason}
        assert stats[reason] == sum(c["reason"] in want for c in cases), reason
    assert out.stdout == good * len(cases)  # only the pure acks between them came back
    for f in FrameDecoder().feed(out.stdout):
        assert decode_frame(encode_frame(f)[:-1]) == f
