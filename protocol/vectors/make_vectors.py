#!/usr/bin/env python3
"""Write protocol/vectors/frames.json: byte-exact link cases written from protocol/LINK.md.

Independent of the codecs it checks: this script has its own bit-by-bit CRC-16 (CCITT-FALSE, and the
frame check GENIBUS: the same with a final XOR of 0xFFFF, protocol v3) and its
own COBS (split at zeros, 254-byte chunks), written from the spec; only the LCM encoding of the
messages comes from the lcm-gen Python classes (package brace). It never imports brace_tools.

    .venv/bin/python protocol/vectors/make_vectors.py            # rewrite frames.json
    .venv/bin/python protocol/vectors/make_vectors.py --check    # exit 1 if frames.json is stale
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import struct
import sys
import tempfile
from pathlib import Path
from typing import Any

import brace

log = logging.getLogger("make_vectors")
HERE = Path(__file__).resolve().parent
OUT = HERE / "frames.json"

# LINK.md constants, restated here on purpose (not imported from any codec).
DATA, NAK, RESET, DATAGRAM, MORE = 0x01, 0x02, 0x04, 0x08, 0x10
MAX_PAYLOAD = 320
WINDOW = 32  # LINK.md v2: unacknowledged DATA frames per sender
LINK_ORDER = [
    "hello_t",
    "joint_config_t",
    "segment_t",
    "command_t",
    "link_ack_t",
    "controller_status_t",
    "controller_fault_t",
]


# ---- the spec's primitives, written the plain way ----------------------------------------------


def crc_bitwise(data: bytes) -> int:
    """CRC-16/CCITT-FALSE one bit at a time: poly 0x1021, init 0xFFFF, MSB first, no final xor."""
    reg = 0xFFFF
    for byte in data:
        for bit in range(7, -1, -1):
            top = (reg >> 15) & 1
            reg = (reg << 1) & 0xFFFF
            if top ^ ((byte >> bit) & 1):
                reg ^= 0x1021
    return reg


def frame_check(data: bytes) -> int:
    """LINK.md v3 frame check: CRC-16/GENIBUS (CCITT-FALSE with a final XOR of 0xFFFF)."""
    return crc_bitwise(data) ^ 0xFFFF


def crc32_bitwise(data: bytes) -> int:
    """CRC-32 (IEEE 802.3) one bit at a time, reflected: poly 0xEDB88320, init and final xor 0xFFFFFFFF."""
    reg = 0xFFFFFFFF
    for byte in data:
        reg ^= byte
        for _ in range(8):
            reg = (reg >> 1) ^ 0xEDB88320 if reg & 1 else reg >> 1
    return reg ^ 0xFFFFFFFF


def checked(message: bytes) -> bytes:
    """LINK.md v2: a DATA message is its LCM encoding followed by the CRC-32 of it, big-endian."""
    return message + crc32_bitwise(message).to_bytes(4, "big")


def cobs_stuff(data: bytes) -> bytes:
    """COBS by its definition: the data plus a phantom trailing zero is cut at every zero; each piece
    becomes (len+1, piece), pieces over 254 bytes go out as 0xFF blocks of 254 (no implied zero).
    A final piece that is an exact multiple of 254 needs no empty block after it."""
    pieces = data.split(b"\x00")
    out = bytearray()
    for i, piece in enumerate(pieces):
        last = i == len(pieces) - 1
        chunked = False
        while len(piece) >= 254:
            out += b"\xff" + piece[:254]
            piece = piece[254:]
            chunked = True
        if last and chunked and not piece:
            break
        out += bytes([len(piece) + 1]) + piece
    return bytes(out)


def cobs_unstuff(stuffed: bytes) -> bytes | None:
    """Inverse of cobs_stuff; None if malformed (used only to sanity-check the reject cases)."""
    out = bytearray()
    i = 0
    while i < len(stuffed):
        code = stuffed[i]
        if code == 0 or i + code > len(stuffed) or 0 in stuffed[i + 1 : i + code]:
            return None
        out += stuffed[i + 1 : i + code]
        i += code
        if code != 0xFF and i < len(stuffed):
            out.append(0)
    return bytes(out)


def raw_frame(seq: int, ack: int, flags: int, payload: bytes) -> bytes:
    body = bytes([seq, ack, flags]) + payload
    return body + frame_check(body).to_bytes(2, "big")


def wire_of(seq: int, ack: int, flags: int, payload: bytes) -> bytes:
    return cobs_stuff(raw_frame(seq, ack, flags, payload)) + b"\x00"


# ---- messages --------------------------------------------------------------------------------


def make(cls: type, **fields: Any) -> Any:
    msg = cls()
    for k, v in fields.items():
        if k not in cls.__slots__:
            raise KeyError(f"{cls.__name__} has no field {k}")
        setattr(msg, k, v)
    return msg


def fields_of(msg: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in msg.__slots__:
        v = getattr(msg, name)
        if isinstance(v, (bytes, bytearray)):
            v = list(v)
        elif isinstance(v, (list, tuple)):
            v = [fields_of(x) if hasattr(x, "__slots__") else x for x in v]
        out[name] = v
    return out


def fp_int(cls: type) -> int:
    return struct.unpack(">q", cls._get_packed_fingerprint())[0]


FINGERPRINTS = [fp_int(getattr(brace, n)) for n in LINK_ORDER]


def pad(values: list, n: int, fill: Any = 0) -> list:
    return list(values) + [fill] * (n - len(values))


def messages() -> dict[str, Any]:
    """One realistic message per link type (floats exact in float32)."""
    b = brace
    return {
        "hello_host": make(
            b.hello_t,
            utime=1_000_000,
            role=0,
            protocol_version=3,
            firmware_version=0,
            boot_id=0,
            num_types=7,
            type_fingerprint=pad(FINGERPRINTS, 16),
            num_joints=0,
            num_servos=0,
            servo_id=bytes(16),
            servo_joint=[0] * 16,
            servo_found=bytes(16),
            control_hz=0,
            queue_capacity=0,
        ),
        "hello_controller": make(
            b.hello_t,
            utime=52_000_123,
            role=1,
            protocol_version=3,
            firmware_version=(0 << 16) | (1 << 8) | 0,
            boot_id=-559038737,
            num_types=7,
            type_fingerprint=pad(FINGERPRINTS, 16),
            num_joints=6,
            num_servos=8,
            servo_id=bytes(pad([1, 2, 4, 6, 7, 8, 3, 5], 16)),
            servo_joint=pad([0, 1, 2, 3, 4, 5, 1, 2], 16),
            servo_found=bytes(pad([1, 1, 1, 1, 1, 1, 1, 0], 16)),
            control_hz=200,
            queue_capacity=32,
        ),
        "joint_config": make(
            b.joint_config_t,
            utime=1_002_000,
            num_joints=5,
            servo_id=bytes([1, 2, 3, 4, 5, 0, 0, 0]),
            center=pad([512, 512, 512, 512, 512], 8),
            direction=pad([1, -1, 1, 1, -1], 8),
            min_position=pad([-2.5, -1.75, -2.0, -1.5, -0.5], 8, 0.0),
            max_position=pad([2.5, 1.75, 2.0, 1.5, 0.75], 8, 0.0),
            max_velocity=pad([3.0] * 5, 8, 0.0),
            max_acceleration=pad([12.0] * 5, 8, 0.0),
            max_jerk=pad([80.0] * 5, 8, 0.0),
            control_hz=200,
            telemetry_hz=100,
            watchdog_ms=200,
            estop_mode=1,
            return_delay=0,
            status_return_level=1,
            pair_id=bytes([0, 3, 5, 0, 0, 0, 0, 0]),
            pair_center=pad([0, 511, 511], 8),
            pair_direction=pad([0, -1, -1], 8),
            pair_tolerance=0.125,
        ),
        "segment": make(
            b.segment_t,
            utime=1_003_000,
            segment_id=41,
            plan_id=7,
            num_joints=5,
            position=pad([0.25, -0.5, 1.125, -0.75, 0.0625], 8, 0.0),
            max_velocity=pad([1.5] * 5, 8, 0.0),
            max_acceleration=pad([0.0] * 5, 8, 0.0),
            max_jerk=pad([0.0] * 5, 8, 0.0),
            min_duration=0.75,
        ),
        "command_keepalive": make(b.command_t, utime=1_004_000, op=10, arg=0),
        "command_wrap": make(b.command_t, utime=-1, op=3, arg=-2),
        "link_ack_joint_limit": make(
            b.link_ack_t,
            utime=52_010_000,
            request_seq=2,
            request_type=fp_int(b.segment_t),
            ref=41,
            code=2,
            joint=2,
            value=3.25,
            queue_free=31,
        ),
        "status": make(
            b.controller_status_t,
            utime=52_020_000,
            state=2,
            faults=0,
            fault_joint=-1,
            fault_error_bits=0,
            torque_on=1,
            num_joints=5,
            position=pad([0.125, -0.25, 1.0, -0.5, 0.0], 8, 0.0),
            velocity=pad([0.5, -0.25, 0.0, 0.125, 0.0], 8, 0.0),
            load=pad([0.0625, -0.125, 0.25, 0.0, 0.0], 8, 0.0),
            goal=pad([0.25, -0.5, 1.125, -0.75, 0.0625], 8, 0.0),
            temperature=bytes([31, 32, 33, 30, 29, 0, 0, 0]),
            voltage=bytes([118, 118, 119, 117, 118, 0, 0, 0]),
            error_bits=bytes(8),
            servo_ok=bytes([1, 1, 1, 1, 1, 0, 0, 0]),
            queue_depth=3,
            queue_capacity=32,
            active_segment=41,
            segment_progress=0.5,
            segments_done=40,
            last_done_segment=40,
            rx_frames=1200,
            tx_frames=5000,
            rx_crc_errors=1,
            rx_cobs_errors=0,
            rx_size_errors=0,
            rx_duplicates=2,
            rx_out_of_order=1,
            rx_unknown_type=0,
            retransmits=3,
            bus_packets=100000,
            bus_timeouts=4,
            bus_checksum_errors=0,
            bus_retries=4,
            servo_timeouts=pad([0, 1, 0, 3, 0], 8),
            ticks=10400,
            tick_overruns=0,
            tick_cycles_max=91000,
            tick_cycles_last=88000,
            control_hz=200,
        ),
        "fault": make(
            b.controller_fault_t,
            utime=52_030_000,
            fault=2,
            joint=1,
            servo_id=3,
            error_bits=0x20,
            detail=0,
            pair_servo_id=2,
        ),
    }


# ---- the cases ---------------------------------------------------------------------------------


def frame_case(name: str, note: str, seq: int, ack: int, flags: int, msg: Any | None) -> dict[str, Any]:
    payload = msg.encode() if msg is not None else b""
    case: dict[str, Any] = {
        "name": name,
        "note": note,
        "seq": seq,
        "ack": ack,
        "flags": flags,
        "payload": payload.hex(),
        "unstuffed": raw_frame(seq, ack, flags, payload).hex(),
        "wire": wire_of(seq, ack, flags, payload).hex(),
    }
    if msg is not None:
        case["type"] = type(msg).__name__
        case["fields"] = fields_of(msg)
    return case


def frames(m: dict[str, Any]) -> list[dict[str, Any]]:
    return [
        frame_case(
            "hello_host",
            "handshake step 1: host hello, DATA|RESET seq 0",
            0,
            0,
            DATA | RESET,
            m["hello_host"],
        ),
        frame_case(
            "hello_controller",
            "handshake step 2: controller hello, DATA|RESET seq 0 ack 1",
            0,
            1,
            DATA | RESET,
            m["hello_controller"],
        ),
        frame_case("joint_config", "host -> controller DATA", 1, 1, DATA, m["joint_config"]),
        frame_case("segment", "host -> controller DATA", 2, 1, DATA, m["segment"]),
        frame_case("command_keepalive", "host -> controller DATA", 3, 1, DATA, m["command_keepalive"]),
        frame_case("command_seq_255", "sequence numbers are mod 256", 255, 254, DATA, m["command_wrap"]),
        frame_case(
            "link_ack", "controller -> host DATA: JOINT_LIMIT refusal", 1, 3, DATA, m["link_ack_joint_limit"]
        ),
        frame_case("controller_status", "controller -> host DATAGRAM (seq 0)", 0, 4, DATAGRAM, m["status"]),
        frame_case("controller_fault", "controller -> host DATA", 2, 4, DATA, m["fault"]),
        frame_case("pure_ack", "no flags, no payload", 0, 5, 0, None),
        frame_case("nak", "flags NAK, ack = rx_expected", 0, 7, NAK, None),
        frame_case("reset", "controller without a session: flags RESET, no payload", 0, 0, RESET, None),
    ]


MESSAGE_REASONS = ("unknown_type", "decode", "message_size")  # the frame is valid, its message is not


def reject(name: str, reason: str, stuffed: bytes, note: str, stream: bool = True) -> dict[str, Any]:
    return {
        "name": name,
        "reason": reason,
        "level": "message" if reason in MESSAGE_REASONS else "frame",
        "note": note,
        "stuffed": stuffed.hex(),
        "stream": stream,
    }


def rejects(m: dict[str, Any]) -> list[dict[str, Any]]:
    cmd = m["command_keepalive"].encode()
    good = raw_frame(3, 1, DATA, cmd)
    bad_crc = good[:-1] + bytes([good[-1] ^ 0x01])
    flipped = bytearray(good)
    flipped[10] ^= 0x40
    filler = bytes((i % 255) + 1 for i in range(MAX_PAYLOAD))  # no zero bytes
    unknown_fp = bytes.fromhex("0123456789abcdef")
    over_stuffed = cobs_stuff(raw_frame(1, 0, DATA, unknown_fp + filler[8:] + b"\x01"))
    over_unstuffed = cobs_stuff(raw_frame(1, 0, DATA, unknown_fp + bytes(313)))
    assert len(over_unstuffed) == 327 and len(over_stuffed) > 327
    cases = [
        reject("bad_crc_low_byte", "crc", cobs_stuff(bad_crc), "command frame, last CRC byte xor 0x01"),
        reject(
            "bad_crc_payload_bit", "crc", cobs_stuff(bytes(flipped)), "command frame, payload bit flipped"
        ),
        reject("truncated_short", "size", cobs_stuff(bytes([3, 1, 0])), "3 bytes unstuffed (< 5)"),
        reject("truncated_one_byte", "size", bytes([0x02, 0x07]), "1 byte unstuffed"),
        reject(
            "truncated_mid_block",
            "cobs",
            cobs_stuff(good)[:-1],
            "a good frame's last stuffed byte lost: the last code byte runs past the end",
        ),
        reject("cobs_code_past_end", "cobs", bytes([0x09, 0x11, 0x22, 0x33]), "code 9 with 3 bytes left"),
        reject(
            "cobs_zero_inside",
            "cobs",
            bytes([0x04, 0x11, 0x00, 0x33, 0x01]),
            "a 0x00 inside the stuffed frame (only reachable by decoding it directly)",
            stream=False,
        ),
        reject(
            "oversized_stuffed",
            "size",
            over_stuffed,
            f"payload of 321 bytes: {len(over_stuffed)} stuffed bytes before the delimiter (more than 327)",
        ),
        reject(
            "oversized_unstuffed",
            "size",
            over_unstuffed,
            f"payload of 321 bytes with many zeros: {len(over_unstuffed)} stuffed bytes that unstuff to 326 (> 325)",
        ),
        reject("more_without_data", "flags", cobs_stuff(raw_frame(0, 0, MORE, b"")), "MORE (bit 4) alone"),
        reject(
            "more_with_datagram",
            "flags",
            cobs_stuff(raw_frame(0, 1, DATAGRAM | MORE, cmd)),
            "datagrams are never fragmented",
        ),
        reject(
            "reserved_flag_0x20", "flags", cobs_stuff(raw_frame(3, 1, DATA | 0x20, cmd)), "DATA plus bit 5"
        ),
        reject("reserved_flag_0x80", "flags", cobs_stuff(raw_frame(3, 1, 0x81, cmd)), "DATA plus bit 7"),
        reject("data_and_datagram", "flags", cobs_stuff(raw_frame(3, 1, DATA | DATAGRAM, cmd)), "both set"),
        reject("data_without_payload", "flags", cobs_stuff(raw_frame(3, 1, DATA, b"")), "DATA, no payload"),
        reject(
            "datagram_short_payload",
            "flags",
            cobs_stuff(raw_frame(0, 1, DATAGRAM, cmd[:7])),
            "a datagram of 7 payload bytes (a datagram is a whole message: at least its fingerprint)",
        ),
        reject(
            "data_short_message",
            "message_size",
            cobs_stuff(raw_frame(3, 1, DATA, cmd[:7])),
            "a DATA frame of 7 bytes is a valid fragment, but as a whole message (no MORE) it is shorter "
            "than a fingerprint",
        ),
        reject(
            "payload_without_data", "flags", cobs_stuff(raw_frame(0, 1, 0, cmd)), "payload, no DATA/DATAGRAM"
        ),
        reject(
            "unknown_fingerprint",
            "unknown_type",
            cobs_stuff(raw_frame(4, 1, DATA, m["plan_status"].encode())),
            "a good frame carrying plan_status_t (a host-side type, not a link type)",
        ),
        reject(
            "unknown_fingerprint_max_payload",
            "unknown_type",
            cobs_stuff(raw_frame(5, 1, DATA, unknown_fp + filler[8:])),
            "the largest frame (320-byte payload, 328 bytes on the wire) is fine as a frame; its type is unknown",
        ),
        reject(
            "decode_truncated_body",
            "decode",
            cobs_stuff(raw_frame(2, 1, DATA, m["segment"].encode()[:40])),
            "segment_t fingerprint with 32 of its 149 body bytes",
        ),
        reject(
            "decode_trailing_byte",
            "decode",
            cobs_stuff(raw_frame(3, 1, DATA, cmd + b"\x01")),
            "command_t with one byte too many",
        ),
    ]
    for c in cases:  # sanity: each case is what its reason says, by this script's own reading of the spec
        stuffed = bytes.fromhex(c["stuffed"])
        raw = cobs_unstuff(stuffed) if (c["stream"] is False or 0 not in stuffed) else None
        checks = {
            "cobs": raw is None,
            "size": len(stuffed) > 327 or (raw is not None and not 5 <= len(raw) <= 325),
        }
        if c["reason"] in checks:
            assert checks[c["reason"]], c["name"]
        else:
            assert raw is not None and 5 <= len(raw) <= 325, c["name"]
            crc_ok = frame_check(raw[:-2]) == int.from_bytes(raw[-2:], "big")
            assert crc_ok == (c["reason"] != "crc"), c["name"]
    return cases


def cobs_cases() -> list[dict[str, Any]]:
    """Examples from the COBS paper / the Wikipedia article (encoded shown without the delimiter)."""
    seq254 = bytes(range(1, 255))
    pairs = [
        ("empty", b""),
        ("one_zero", b"\x00"),
        ("two_zeros", b"\x00\x00"),
        ("zero_one_zero", b"\x00\x11\x00"),
        ("11_22_00_33", b"\x11\x22\x00\x33"),
        ("11_22_33_44", b"\x11\x22\x33\x44"),
        ("11_00_00_00", b"\x11\x00\x00\x00"),
        ("254_nonzero", seq254),
        ("zero_then_254_nonzero", b"\x00" + seq254),
        ("255_nonzero", bytes(range(1, 256))),
        ("02_to_ff_then_zero", bytes(range(2, 256)) + b"\x00"),
        ("03_to_ff_zero_01", bytes(range(3, 256)) + b"\x00\x01"),
        ("254_nonzero_then_zero", seq254 + b"\x00"),
        ("508_nonzero", seq254 + seq254),
    ]
    known = {  # the published encodings, written out (checked against cobs_stuff below)
        "empty": "01",
        "one_zero": "0101",
        "two_zeros": "010101",
        "zero_one_zero": "01021101",
        "11_22_00_33": "0311220233",
        "11_22_33_44": "0511223344",
        "11_00_00_00": "0211010101",
        "254_nonzero": "ff" + seq254.hex(),
        "zero_then_254_nonzero": "01ff" + seq254.hex(),
        "255_nonzero": "ff" + seq254.hex() + "02ff",
        "02_to_ff_then_zero": "ff" + bytes(range(2, 256)).hex() + "0101",
        "03_to_ff_zero_01": "fe" + bytes(range(3, 256)).hex() + "0201",
    }
    out = []
    for name, data in pairs:
        enc = cobs_stuff(data)
        if name in known:
            assert enc.hex() == known[name], (name, enc.hex())
        assert cobs_unstuff(enc) == data, name
        out.append({"name": name, "decoded": data.hex(), "encoded": enc.hex()})
    return out


def cobs_decode_only() -> list[dict[str, Any]]:
    seq254 = bytes(range(1, 255))
    return [
        {
            "name": "254_nonzero_with_trailing_empty_block",
            "encoded": ("ff" + seq254.hex() + "01"),
            "decoded": seq254.hex(),
            "note": "the other legal form of 254 non-zero bytes (the paper's encoder emits it); decoders accept it",
        },
    ]


def cobs_invalid() -> list[dict[str, Any]]:
    return [
        {"name": "code_past_end", "encoded": "05112233"},
        {"name": "zero_code", "encoded": "001122"},
        {"name": "zero_inside_block", "encoded": "0311000233"},
        {"name": "ff_short", "encoded": "ff" + bytes(range(1, 200)).hex()},
    ]


def crc_cases() -> list[dict[str, Any]]:
    cases = [
        ("check_123456789", b"123456789"),
        ("empty", b""),
        ("A", b"A"),
        ("256_zero_bytes", bytes(256)),
        ("header_only", bytes([0, 5, 0])),
    ]
    out = [{"name": n, "data": d.hex(), "crc": f"{crc_bitwise(d):04x}"} for n, d in cases]
    assert out[0]["crc"] == "29b1" and out[1]["crc"] == "ffff"
    assert out[2]["crc"] == "b915"  # CRC-16/CCITT-FALSE of "A", as published in CRC catalogues
    return out


def frame_crc_cases() -> list[dict[str, Any]]:
    """The v3 frame check (CRC-16/GENIBUS), and why: a frame plus a trailing 0x00 (what a closing
    delimiter turned into 0x01 decodes to) passed the zero-residue CCITT-FALSE and fails GENIBUS."""
    body = bytes([7, 3, DATA]) + bytes(range(1, 17))

    def passes(check: Any, frame: bytes) -> bool:
        return check(frame[:-2]) == int.from_bytes(frame[-2:], "big")

    old = body + crc_bitwise(body).to_bytes(2, "big") + b"\x00"
    new = body + frame_check(body).to_bytes(2, "big") + b"\x00"
    assert passes(crc_bitwise, old) and not passes(frame_check, new)
    cases = [
        ("check_123456789", b"123456789"),
        ("empty", b""),
        ("A", b"A"),
        ("header_only", bytes([0, 5, 0])),
        ("frame_plus_trailing_zero", new[:-2]),
    ]
    out = [{"name": n, "data": d.hex(), "crc": f"{frame_check(d):04x}"} for n, d in cases]
    assert out[0]["crc"] == "d64e" and out[1]["crc"] == "0000"  # CRC-16/GENIBUS check value, as published
    return out


def crc32_cases() -> list[dict[str, Any]]:
    """The message check (CRC-32, IEEE 802.3)."""
    cases = [("check_123456789", b"123456789"), ("empty", b""), ("a", b"a"), ("256_zero_bytes", bytes(256))]
    out = [{"name": n, "data": d.hex(), "crc": f"{crc32_bitwise(d):08x}"} for n, d in cases]
    assert out[0]["crc"] == "cbf43926" and out[1]["crc"] == "00000000"  # the published check value
    assert out[2]["crc"] == "e8b7be43"  # CRC-32 of "a", as published in CRC catalogues
    return out


def fragmented_case(
    name: str, note: str, first_seq: int, ack: int, fragment: int, msg: Any, first_flags: int = 0
) -> dict[str, Any]:
    """LINK.md "Fragments": the message's encoding cut into `fragment`-byte pieces (the last one shorter),
    one DATA frame each with consecutive seq (mod 256); first_flags on the first only, MORE on all but
    the last."""
    payload = msg.encode()
    sent = checked(payload)
    parts = [sent[i : i + fragment] for i in range(0, len(sent), fragment)]
    frames_out = []
    for i, part in enumerate(parts):
        flags = DATA | (first_flags if i == 0 else 0) | (MORE if i < len(parts) - 1 else 0)
        seq = (first_seq + i) & 0xFF
        frames_out.append(
            {
                "seq": seq,
                "ack": ack,
                "flags": flags,
                "payload": part.hex(),
                "wire": wire_of(seq, ack, flags, part).hex(),
            }
        )
    return {
        "name": name,
        "note": note,
        "fragment": fragment,
        "first_seq": first_seq,
        "ack": ack,
        "first_flags": first_flags,
        "type": type(msg).__name__,
        "fields": fields_of(msg),
        "payload": payload.hex(),
        "frames": frames_out,
        "sent": "".join("00" + fr["wire"] for fr in frames_out),
    }  # what a sender emits: 0x00 before each


def fragmented(m: dict[str, Any]) -> list[dict[str, Any]]:
    cases = [
        fragmented_case(
            "segment_24",
            "segment_t (157 bytes + 4 check bytes) in 24-byte fragments: 6 x 24 + 17",
            2,
            1,
            24,
            m["segment"],
        ),
        fragmented_case(
            "hello_controller_24",
            "the controller's hello answer: DATA|RESET|MORE on seq 0 only",
            0,
            8,
            24,
            m["hello_controller"],
            RESET,
        ),
        fragmented_case(
            "status_24_seq_wraps",
            "controller_status_t (291 + 4 bytes) in 13 fragments, seq 250 .. 6",
            250,
            9,
            24,
            m["status"],
        ),
        fragmented_case(
            "link_ack_16",
            "the smallest fragment size (16): 37 + 4 bytes in 3 frames",
            1,
            3,
            16,
            m["link_ack_joint_limit"],
        ),
        fragmented_case(
            "joint_config_320",
            "a fragment size at least the message's: one frame, no MORE (as v1)",
            1,
            1,
            320,
            m["joint_config"],
        ),
    ]
    for c in cases:
        assert bytes.fromhex("".join(fr["payload"] for fr in c["frames"])) == checked(
            bytes.fromhex(c["payload"])
        )
        assert len(c["frames"]) <= WINDOW and (len(c["frames"]) == 1) == (
            c["fragment"] >= len(c["payload"]) // 2 + 4
        )
    return cases


def session_cases(m: dict[str, Any]) -> list[dict[str, Any]]:
    """Receiver behaviour as sequences: feed each step's wire bytes at t = 0; after a step, tx_now lists
    the frames the receiver queued at once (seq, ack, flags); after the last step, poll at
    t = 2000 us (LINK.md's ack deadline) and compare with tx_after_ack_delay."""
    cmd = checked(m["command_keepalive"].encode())  # a whole DATA message: LCM bytes + CRC-32

    def data(seq: int, ack: int = 0) -> str:
        return wire_of(seq, ack, DATA, cmd).hex()

    def f(seq: int, ack: int, flags: int) -> dict[str, int]:
        return {"seq": seq, "ack": ack, "flags": flags}

    def step(
        wire: str, outcome: str, rx_expected: int, tx_now: list | None = None, messages: int | None = None
    ) -> dict[str, Any]:
        if messages is None:
            messages = 1 if outcome == "deliver" else 0
        return {
            "wire": wire,
            "outcome": outcome,
            "rx_expected": rx_expected,
            "tx_now": tx_now or [],
            "messages": messages,
        }

    seg_fragment = -(-(len(m["segment"].encode()) + 4) // 7)  # 7 fragments (with the CRC-32)
    seg = {
        fr["seq"]: fr["wire"] for fr in fragmented_case("", "", 2, 1, seg_fragment, m["segment"])["frames"]
    }  # seq 2..8
    hello = [fr["wire"] for fr in fragmented_case("", "", 0, 0, 24, m["hello_host"], RESET)["frames"]]
    wrap = [fr["wire"] for fr in fragmented_case("", "", 250, 9, 24, m["status"])["frames"]]
    filler = bytes((i % 251) + 1 for i in range(24))
    big = [
        wire_of(
            10 + i,
            0,
            DATA | (MORE if i < 13 else 0),
            (m["segment"].encode()[:8] + filler[8:]) if i == 0 else filler,
        ).hex()
        for i in range(14)
    ]

    return [
        {
            "name": "duplicate_seq",
            "role": "controller",
            "in_session": True,
            "rx_expected": 5,
            "note": "our ack was lost and the host resent: dropped, counted, acknowledged again",
            "steps": [
                step(data(5), "deliver", 6),
                step(data(5), "duplicate", 6),
                step(data(4), "duplicate", 6),
            ],
            "tx_after_ack_delay": [f(0, 6, 0)],
            "counters": {"rx_duplicates": 2, "rx_out_of_order": 0},
        },
        {
            "name": "out_of_order_seq",
            "role": "controller",
            "in_session": True,
            "rx_expected": 5,
            "note": "frame 5 was lost: 6 and 7 are kept (selective repeat) with one NAK asking for 5; the resent "
            "5 delivers 5, 6 and 7 and the cumulative ack jumps to 8",
            "steps": [
                step(data(6), "order", 5, [f(0, 5, NAK)]),
                step(data(7), "order", 5),
                step(data(5), "deliver", 8, messages=3),
            ],
            "tx_after_ack_delay": [f(0, 8, 0)],
            "counters": {"rx_duplicates": 0, "rx_out_of_order": 2},
        },
        {
            "name": "seq_wraps_at_256",
            "role": "host",
            "in_session": True,
            "rx_expected": 255,
            "note": "255 is followed by 0",
            "steps": [step(data(255), "deliver", 0), step(data(0), "deliver", 1)],
            "tx_after_ack_delay": [f(0, 1, 0)],
            "counters": {"rx_duplicates": 0, "rx_out_of_order": 0},
        },
        {
            "name": "duplicate_window_is_128",
            "role": "controller",
            "in_session": True,
            "rx_expected": 200,
            "note": "72 is 128 before 200 (duplicate); 71 is 129 before, i.e. 127 ahead (out of order); the NAK "
            "carries ack 200, so the duplicate needs no separate pure ack",
            "steps": [step(data(72), "duplicate", 200), step(data(71), "order", 200, [f(0, 200, NAK)])],
            "tx_after_ack_delay": [],
            "counters": {"rx_duplicates": 1, "rx_out_of_order": 1},
        },
        {
            "name": "no_session_answers_reset",
            "role": "controller",
            "in_session": False,
            "rx_expected": 0,
            "note": "a controller without a session answers any DATA frame that is not a hello with RESET",
            "steps": [step(data(3, 9), "no_session", 0, [f(0, 0, RESET)])],
            "tx_after_ack_delay": [],
            "counters": {"rx_duplicates": 0, "rx_out_of_order": 0},
        },
        {
            "name": "host_hello_starts_session",
            "role": "controller",
            "in_session": False,
            "rx_expected": 0,
            "note": "the hello is delivered with RESET set and rx_expected becomes 1",
            "steps": [
                step(wire_of(0, 0, DATA | RESET, checked(m["hello_host"].encode())).hex(), "deliver", 1)
            ],
            "tx_after_ack_delay": [f(0, 1, 0)],
            "counters": {"rx_duplicates": 0, "rx_out_of_order": 0},
        },
        {
            "name": "fragments_reassemble_in_order",
            "role": "controller",
            "in_session": True,
            "rx_expected": 2,
            "note": f"segment_t in {seg_fragment}-byte fragments (seq 2..8): nothing is delivered until the fragment without "
            "MORE; every fragment advances rx_expected",
            "steps": [step(seg[q], "fragment", q + 1) for q in range(2, 8)] + [step(seg[8], "deliver", 9)],
            "tx_after_ack_delay": [f(0, 9, 0)],
            "counters": {"rx_duplicates": 0, "rx_out_of_order": 0},
        },
        {
            "name": "fragment_gap_selective_repeat",
            "role": "controller",
            "in_session": True,
            "rx_expected": 2,
            "note": "fragment 4 lost: 5..8 are kept, one NAK asks for 4; the resent 4 completes the message",
            "steps": [
                step(seg[2], "fragment", 3),
                step(seg[3], "fragment", 4),
                step(seg[5], "order", 4, [f(0, 4, NAK)]),
                step(seg[6], "order", 4),
                step(seg[7], "order", 4),
                step(seg[8], "order", 4),
                step(seg[4], "deliver", 9),
            ],
            "tx_after_ack_delay": [f(0, 9, 0)],
            "counters": {"rx_duplicates": 0, "rx_out_of_order": 4},
        },
        {
            "name": "two_gaps_each_naked_once",
            "role": "controller",
            "in_session": True,
            "rx_expected": 2,
            "note": "fragments 3 and 6 lost: NAK 3; the resent 3 delivers 3..5 and, 7 and 8 being held, a NAK "
            "for 6 leaves at once (it carries ack 6); a frame held twice is a duplicate",
            "steps": [
                step(seg[2], "fragment", 3),
                step(seg[4], "order", 3, [f(0, 3, NAK)]),
                step(seg[5], "order", 3),
                step(seg[7], "order", 3),
                step(seg[7], "order", 3),
                step(seg[8], "order", 3),
                step(seg[3], "fragment", 6, [f(0, 6, NAK)]),
                step(seg[6], "deliver", 9),
            ],
            "tx_after_ack_delay": [f(0, 9, 0)],
            "counters": {"rx_duplicates": 1, "rx_out_of_order": 5},
        },
        {
            "name": "oversized_reassembly_dropped_whole",
            "role": "controller",
            "in_session": True,
            "rx_expected": 10,
            "note": "14 fragments of 24 bytes (336 > 320): a size error when the last arrives, nothing delivered, "
            "every frame acknowledged",
            "steps": [step(w, "fragment", 11 + i) for i, w in enumerate(big[:-1])]
            + [step(big[-1], "bad_message", 24)],
            "tx_after_ack_delay": [f(0, 24, 0)],
            "counters": {"rx_duplicates": 0, "rx_out_of_order": 0},
        },
        {
            "name": "seq_wrap_inside_a_fragmented_message",
            "role": "host",
            "in_session": True,
            "rx_expected": 250,
            "note": "controller_status_t in 13 fragments of 24 bytes, seq 250 .. 255, 0 .. 6",
            "steps": [step(w, "fragment", (251 + i) & 0xFF) for i, w in enumerate(wrap[:-1])]
            + [step(wrap[-1], "deliver", 7)],
            "tx_after_ack_delay": [f(0, 7, 0)],
            "counters": {"rx_duplicates": 0, "rx_out_of_order": 0},
        },
        {
            "name": "fragmented_hello_starts_session",
            "role": "controller",
            "in_session": False,
            "rx_expected": 0,
            "note": "a host hello in 24-byte fragments (DATA|RESET|MORE seq 0, then DATA|MORE ...): no RESET answers "
            "to its later fragments; the session starts when the last arrives; the first fragment resent is "
            "a duplicate",
            "steps": [
                step(hello[0], "fragment", 1),
                step(hello[1], "fragment", 2),
                step(hello[0], "duplicate", 2),
            ]
            + [step(w, "fragment", 3 + i) for i, w in enumerate(hello[2:-1])]
            + [step(hello[-1], "deliver", len(hello))],
            "tx_after_ack_delay": [f(0, len(hello), 0)],
            "counters": {"rx_duplicates": 1, "rx_out_of_order": 0},
        },
        {
            "name": "message_check_mismatch_is_not_delivered",
            "role": "controller",
            "in_session": True,
            "rx_expected": 5,
            "note": "a frame whose CRC-16 checks but whose message CRC-32 does not (one bit of the check flipped): "
            "consumed and acknowledged, reported as a bad message, never acted upon",
            "steps": [step(wire_of(5, 0, DATA, cmd[:-1] + bytes([cmd[-1] ^ 0x01])).hex(), "bad_message", 6)],
            "tx_after_ack_delay": [f(0, 6, 0)],
            "counters": {"rx_duplicates": 0, "rx_out_of_order": 0},
        },
        {
            "name": "host_sees_peer_reset",
            "role": "host",
            "in_session": True,
            "rx_expected": 3,
            "note": "a pure RESET frame tells the host the controller lost its session",
            "steps": [step(wire_of(0, 0, RESET, b"").hex(), "peer_reset", 3)],
            "tx_after_ack_delay": [],
            "counters": {"rx_duplicates": 0, "rx_out_of_order": 0},
        },
    ]


def host_payloads() -> list[dict[str, Any]]:
    """LCM payloads of a few host-side types (strings, variable arrays): not link types."""
    b = brace
    msgs = [
        make(
            b.plan_status_t,
            utime=7,
            plan_id=123456789012,
            state=3,
            segments_done=2,
            num_segments=9,
            progress=0.25,
            reason="joint 2 limit",
        ),
        make(
            b.click_t,
            utime=8,
            source="cam0",
            image_width=640,
            image_height=480,
            u=320.5,
            v=100.25,
            button=1,
            key="g",
        ),
    ]
    return [{"type": type(x).__name__, "payload": x.encode().hex(), "fields": fields_of(x)} for x in msgs]


def build() -> dict[str, Any]:
    m = messages()
    m["plan_status"] = make(
        brace.plan_status_t,
        utime=1,
        plan_id=2,
        state=1,
        segments_done=0,
        num_segments=3,
        progress=0.0,
        reason="",
    )
    return {
        "version": 3,
        "generator": "protocol/vectors/make_vectors.py (independent of the codecs; see README.md)",
        "format": "hex strings are lowercase bytes; 'wire' includes the 0x00 delimiter, 'stuffed' does not",
        "crc16": crc_cases(),
        "frame_crc16": frame_crc_cases(),
        "crc32": crc32_cases(),
        "cobs": cobs_cases(),
        "cobs_decode_only": cobs_decode_only(),
        "cobs_invalid": cobs_invalid(),
        "link_types": [
            {"index": i, "type": n, "fingerprint": f"{fp & (2**64 - 1):016x}"}
            for i, (n, fp) in enumerate(zip(LINK_ORDER, FINGERPRINTS))
        ],
        "frames": frames(m),
        "rejects": rejects(m),
        "fragmented": fragmented(m),
        "sessions": session_cases(m),
        "host_payloads": host_payloads(),
    }


def write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="do not write; exit 1 if the file differs")
    ap.add_argument("--out", type=Path, default=OUT, help=f"output file (default {OUT})")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    text = json.dumps(build(), indent=1) + "\n"
    if args.check:
        if not args.out.exists() or args.out.read_text() != text:
            print(
                f"brace: error: {args.out} is stale (it differs from what make_vectors.py writes); "
                "run protocol/vectors/make_vectors.py and commit the result",
                file=sys.stderr,
            )
            return 1
        log.info("%s is up to date", args.out)
        return 0
    write_atomic(args.out, text)
    log.info("wrote %s", args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
