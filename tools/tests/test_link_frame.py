"""Python link frames: streaming decode through garbage, oversized input, every single-bit error."""

from __future__ import annotations

import random

import pytest

from brace_tools.link import (
    FLAG_DATA,
    FLAG_DATAGRAM,
    FLAG_MORE,
    Frame,
    FrameDecoder,
    cobs_decode,
    cobs_encode,
    encode_frame,
)
from brace_tools.link.frame import MAX_PAYLOAD, MAX_WIRE


def _frames() -> list[Frame]:
    rnd = random.Random(7)
    out = [Frame(0, 5, 0), Frame(0, 7, 0x02), Frame(0, 0, 0x04)]
    for i in range(40):
        payload = bytes(rnd.randrange(256) for _ in range(rnd.randrange(8, MAX_PAYLOAD + 1)))
        out.append(Frame(i, 255 - i, FLAG_DATA if i % 3 else FLAG_DATAGRAM, payload))
    return out


def test_streaming_decoder_finds_every_frame_between_garbage_fed_byte_by_byte() -> None:
    rnd = random.Random(11)
    frames = _frames()
    stream = bytearray()
    for f in frames:
        stream += bytes(rnd.randrange(1, 256) for _ in range(rnd.randrange(0, 40))) + b"\x00"
        stream += encode_frame(f)
    dec = FrameDecoder()
    got = []
    for b in stream:
        got += dec.feed(bytes([b]))
    assert got == frames
    assert dec.counters["frames"] == len(frames)


def test_streaming_decoder_counts_oversized_input_once_and_resynchronises() -> None:
    dec = FrameDecoder()
    assert dec.feed(b"\x55" * 2000) == []
    assert dec.counters["size"] == 1
    f = Frame(1, 2, FLAG_DATA, bytes(range(1, 30)))
    assert dec.feed(b"\x00" + encode_frame(f)) == [f]
    assert dec.counters["size"] == 1


def test_largest_frame_is_328_bytes_on_the_wire_and_accepted() -> None:
    f = Frame(9, 8, FLAG_DATA, bytes((i % 255) + 1 for i in range(MAX_PAYLOAD)))
    wire = encode_frame(f)
    assert len(wire) == MAX_WIRE
    assert FrameDecoder().feed(wire) == [f]


def test_no_single_bit_error_is_accepted() -> None:
    f = Frame(3, 1, FLAG_DATA, bytes(range(0, 60)))
    wire = encode_frame(f)
    for bit in range((len(wire) - 1) * 8):
        bad = bytearray(wire)
        bad[bit // 8] ^= 1 << (bit % 8)
        dec = FrameDecoder()
        assert dec.feed(b"\x00" + bytes(bad) + b"\x00") == [], bit


@pytest.mark.parametrize(
    "frame",
    [
        Frame(0, 0, 0x20),
        Frame(0, 0, FLAG_MORE),
        Frame(0, 0, FLAG_DATA),
        Frame(0, 0, FLAG_DATAGRAM | FLAG_MORE, b"x" * 8),
        Frame(0, 0, FLAG_DATAGRAM, b"x" * 7),
        Frame(0, 0, 0, b"x" * 8),
        Frame(0, 0, FLAG_DATA | FLAG_DATAGRAM, b"x" * 8),
        Frame(0, 0, FLAG_DATA, b"x" * (MAX_PAYLOAD + 1)),
        Frame(256, 0, 0),
    ],
)
def test_encoder_refuses_invalid_frames(frame: Frame) -> None:
    with pytest.raises(ValueError):
        encode_frame(frame)


def test_cobs_round_trips_every_length_up_to_700() -> None:
    rnd = random.Random(3)
    for n in range(700):
        data = bytes(rnd.choice((0, rnd.randrange(1, 256))) for _ in range(n))
        enc = cobs_encode(data)
        assert 0 not in enc and len(enc) <= n + n // 254 + 1
        assert cobs_decode(enc) == data


def test_a_data_fragment_may_be_one_byte() -> None:
    wire = encode_frame(Frame(3, 1, FLAG_DATA | FLAG_MORE, b"x"))
    assert FrameDecoder().feed(wire) == [Frame(3, 1, FLAG_DATA | FLAG_MORE, b"x")]
