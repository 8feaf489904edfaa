"""The link types of protocol/LINK.md, in its order, over the lcm-gen Python classes (package brace).

Fingerprints come from each class's _get_packed_fingerprint(); every link type has fixed-size arrays
only, so each has one encoded size and a payload of any other size is refused.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any

from brace import (
    command_t,
    controller_fault_t,
    controller_status_t,
    hello_t,
    joint_config_t,
    link_ack_t,
    segment_t,
)

from .frame import FINGERPRINT_SIZE, MAX_PAYLOAD

_ORDER = (hello_t, joint_config_t, segment_t, command_t, link_ack_t, controller_status_t, controller_fault_t)


@dataclass(frozen=True)
class LinkType:
    index: int  # position in LINK.md (and in hello_t.type_fingerprint)
    name: str  # "segment_t"
    cls: type
    packed: bytes  # the 8-byte big-endian fingerprint the encoding starts with
    size: int  # encoded size, fingerprint included

    @property
    def fingerprint(self) -> int:
        """The fingerprint as LCM's int64 (what hello_t.type_fingerprint holds)."""
        return struct.unpack(">q", self.packed)[0]


_PRIMITIVE_SIZE = {
    "int8_t": 1,
    "byte": 1,
    "boolean": 1,
    "int16_t": 2,
    "int32_t": 4,
    "int64_t": 8,
    "float": 4,
    "double": 8,
}


def _encoded_size(cls: type) -> int:
    """Fingerprint plus body, from the declaration (every dimension of a link type is a constant)."""
    size = FINGERPRINT_SIZE
    for typename, dims in zip(cls.__typenames__, cls.__dimensions__):
        count = 1
        for d in dims or ():
            if not isinstance(d, int):
                raise TypeError(f"{cls.__name__}: variable-length array, not a link type")
            count *= d
        size += _PRIMITIVE_SIZE[typename] * count
    return size


def _link_type(index: int, cls: type) -> LinkType:
    return LinkType(index, cls.__name__, cls, cls._get_packed_fingerprint(), _encoded_size(cls))


def new_message(cls: type) -> Any:
    """A zeroed instance of a link type. (lcm-gen's Python __init__ leaves byte arrays as b"", which
    would encode short; this fills them with zeros of the declared length.)"""
    msg = cls()
    for name, typename, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        if typename == "byte" and dims:
            setattr(msg, name, bytes(dims[0]))
    return msg


TYPES: tuple[LinkType, ...] = tuple(_link_type(i, c) for i, c in enumerate(_ORDER))
BY_NAME: dict[str, LinkType] = {t.name: t for t in TYPES}
BY_PACKED: dict[bytes, LinkType] = {t.packed: t for t in TYPES}
BY_CLASS: dict[type, LinkType] = {t.cls: t for t in TYPES}
assert all(t.size <= MAX_PAYLOAD for t in TYPES), "a link type outgrew the frame"


class MessageError(ValueError):
    """A payload was refused; reason is "size", "unknown_type" or "decode" (LINK.md names)."""

    def __init__(self, reason: str, detail: str, fingerprint: bytes = b"") -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.fingerprint = fingerprint


def type_of(msg: Any) -> LinkType:
    try:
        return BY_CLASS[type(msg)]
    except KeyError:
        raise TypeError(f"{type(msg).__name__} is not a link type") from None


def encode_message(msg: Any) -> bytes:
    """LCM encoding of a link message (fingerprint first)."""
    data = msg.encode()
    if len(data) != type_of(msg).size:
        raise ValueError(
            f"{type(msg).__name__} encoded to {len(data)} bytes, not {type_of(msg).size} "
            "(an array field has the wrong length)"
        )
    return data


def decode_message(payload: bytes) -> tuple[LinkType, Any]:
    """Find the type by fingerprint and decode; raises MessageError."""
    if len(payload) < FINGERPRINT_SIZE or len(payload) > MAX_PAYLOAD:
        raise MessageError("size", f"{len(payload)}-byte payload")
    packed = bytes(payload[:FINGERPRINT_SIZE])
    ltype = BY_PACKED.get(packed)
    if ltype is None:
        raise MessageError("unknown_type", f"fingerprint {packed.hex()}", packed)
    if len(payload) != ltype.size:
        raise MessageError(
            "decode", f"{ltype.name} is {ltype.size} bytes, payload has {len(payload)}", packed
        )
    try:
        return ltype, ltype.cls.decode(bytes(payload))
    except (ValueError, struct.error) as exc:
        raise MessageError("decode", f"{ltype.name}: {exc}", packed) from None


def fingerprints() -> list[int]:
    """This build's fingerprint list, in LINK.md order, as int64 values."""
    return [t.fingerprint for t in TYPES]


def fill_fingerprints(hello: hello_t) -> hello_t:
    """Set hello.num_types and hello.type_fingerprint (padded with 0 to hello_t.MAX_TYPES)."""
    fps = fingerprints()
    hello.num_types = len(fps)
    hello.type_fingerprint = fps + [0] * (hello_t.MAX_TYPES - len(fps))
    return hello
