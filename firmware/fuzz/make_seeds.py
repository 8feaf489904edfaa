#!/usr/bin/env python3
"""Seed corpora for the libFuzzer targets, generated at build time from protocol/vectors/frames.json
(never committed). Usage: make_seeds.py FRAMES_JSON OUT_DIR -> OUT_DIR/<target>/<name>.

AX-12 status packets are not in the link vectors: they are built here from the e-Manual packet rule
(FF FF ID LEN ERR PARAMS CHECKSUM, LEN = params + 2, CHECKSUM = ~(ID + LEN + ERR + params) & 0xFF)."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

TARGETS = ("link_rx", "link_frame", "link_message", "link_session", "ax12_parser", "controller")


def ax12_status(servo_id: int, error: int, params: bytes) -> bytes:
    body = bytes([servo_id, len(params) + 2, error]) + params
    return b"\xff\xff" + body + bytes([~sum(body) & 0xFF])


def seeds(vectors: dict) -> dict[str, dict[str, bytes]]:
    out: dict[str, dict[str, bytes]] = {t: {} for t in TARGETS}
    index = {bytes.fromhex(t["fingerprint"]): t["index"] for t in vectors["link_types"]}
    wires = []
    for f in vectors["frames"]:
        wire = bytes.fromhex(f["wire"])
        wires.append(wire)
        out["link_rx"][f["name"]] = wire
        out["link_frame"][f["name"]] = b"\x00" + wire[:-1]
        payload = bytes.fromhex(f["payload"])
        if len(payload) >= 8 and payload[:8] in index:
            out["link_message"][f["name"]] = bytes([index[payload[:8]]]) + payload[8:]
            body = payload[8:][:255]
            if index[payload[:8]] in (1, 2, 3):  # what a host sends: a controller script record
                out["controller"][f["name"]] = (
                    bytes([0, index[payload[:8]], len(body)]) + body + b"\x02\x07\x03\x05"
                )
        if payload:
            out["link_message"][f["name"] + "_raw"] = b"\xff" + payload
    for r in vectors["rejects"]:
        stuffed = bytes.fromhex(r["stuffed"])
        out["link_rx"]["reject_" + r["name"]] = stuffed + b"\x00"
        out["link_frame"]["reject_" + r["name"]] = b"\x00" + stuffed
    out["link_rx"]["all_frames"] = b"".join(wires)
    for s in vectors["sessions"]:
        stream = b"".join(bytes.fromhex(st["wire"]) for st in s["steps"])
        out["link_rx"]["session_" + s["name"]] = stream
        out["link_session"]["session_" + s["name"]] = b"\x3f" + stream  # one chunk of up to 505 bytes
    for c in vectors.get("fragmented", []):  # v2: whole fragmented messages as a sender emits them
        sent = bytes.fromhex(c["sent"])
        out["link_rx"]["fragmented_" + c["name"]] = sent
        out["link_session"]["fragmented_" + c["name"]] = b"".join(
            b"\x48" + sent[k : k + 65] for k in range(0, len(sent), 65)
        )  # 65-byte chunks, 8 ms apart
    for p in vectors.get("host_payloads", []):
        out["link_message"]["host_" + p["type"]] = b"\xff" + bytes.fromhex(p["payload"])
    # AX-12: a PING answer, READ answers of 2 and 8 bytes, an alarm, a bad checksum, noise before a packet
    ping = ax12_status(1, 0, b"")
    read2 = ax12_status(3, 0, bytes([0x00, 0x02]))
    read8 = ax12_status(5, 0, bytes([0x00, 0x02, 0x00, 0x00, 0x20, 0x00, 0x78, 0x20]))
    alarm = ax12_status(2, 0x20, b"")
    bad = bytearray(read2)
    bad[-1] ^= 0x5A
    out["ax12_parser"].update(
        {
            "ping": ping,
            "read2": read2,
            "read8": read8,
            "overload": alarm,
            "bad_checksum": bytes(bad),
            "noise_then_ping": b"\x00\xff\x13\x7e" + ping,
            "stream": ping + read2 + bytes(bad) + read8 + alarm,
        }
    )
    # controller: torque on, a segment, start, ticks, silence (watchdog), clear faults
    cmd = next(bytes.fromhex(f["payload"]) for f in vectors["frames"] if f["name"] == "command_keepalive")
    seg = next(bytes.fromhex(f["payload"]) for f in vectors["frames"] if f["name"] == "segment")

    def command(op: int) -> bytes:
        body = bytearray(cmd[8:])
        body[8] = op  # command_t: utime (8 bytes), then op
        return bytes([0, 3, len(body)]) + bytes(body)

    segment_rec = bytes([0, 2, len(seg) - 8]) + seg[8:]
    out["controller"]["run"] = (
        command(1) + segment_rec + command(3) + b"\x02\x07" * 20 + b"\x03\xff" + b"\x02\x01" + command(8)
    )
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("vectors", type=Path)
    p.add_argument("out", type=Path)
    args = p.parse_args(argv)
    try:
        vectors = json.loads(args.vectors.read_text())
    except (OSError, ValueError) as e:
        print(f"brace: error: cannot read {args.vectors} ({e}); run from the repository", file=sys.stderr)
        return 1
    for target, files in seeds(vectors).items():
        d = args.out / target
        d.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            tmp = d / f".{name}.tmp"
            tmp.write_bytes(data)
            os.replace(tmp, d / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
