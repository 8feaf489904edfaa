"""Python link session: host and controller Sessions back to back (loss, corruption, duplication,
reordering, window, RTO, NAK, handshake, peer reset, link down) and the session vectors."""

from __future__ import annotations

import json
import os
import random
from collections.abc import Callable

import pytest

from brace import command_t, controller_status_t, hello_t, link_ack_t, segment_t
from brace_tools import paths
from brace_tools.link import (
    FLAG_DATAGRAM,
    FLAG_NAK,
    FLAG_RESET,
    TYPES,
    EventKind,
    FrameDecoder,
    NoSession,
    PortLink,
    Session,
    WindowFull,
    decode_message,
    fill_fingerprints,
    new_message,
)
from brace_tools.link.session import (
    ACK_DELAY_US,
    FRAGMENT_MIN,
    LINK_DOWN_US,
    RTO_CONTROLLER_US,
    RTO_HOST_US,
    TX_MESSAGES,
    HandshakeError,
    check_hello,
    schema_id,
    with_check,
)

V = json.loads((paths.VECTORS / "frames.json").read_text())
Fate = Callable[[int], str]  # frame number -> "deliver" | "drop" | "corrupt" | "dup" | "hold"


def _deliver(_: int) -> str:
    return "deliver"


class Channel:
    def __init__(self, fate: Fate = _deliver) -> None:
        self.fate = fate
        self.n = 0
        self.held: bytes | None = None

    def carry(self, data: bytes) -> list[bytes]:
        out: list[bytes] = []
        frames = [p + b"\x00" for p in data.split(b"\x00")[:-1] if p]  # (senders put 0x00 before a frame too)
        for fr in frames:
            what = self.fate(self.n)
            self.n += 1
            if what == "hold" and self.held is None:
                self.held = fr
                continue
            if what == "deliver" or what == "hold":
                out.append(fr)
            elif what == "corrupt":
                bad = bytearray(fr)
                bad[len(bad) // 2] = (bad[len(bad) // 2] ^ 0x10) or 0x10
                out.append(bytes(bad))
            elif what == "dup":
                out += [fr, fr]
            if self.held is not None:
                out.append(self.held)
                self.held = None
        if not frames and self.held is not None:
            out.append(self.held)
            self.held = None
        return out


class Pair:
    """A host and a controller Session wired back to back; the controller answers hellos and,
    optionally, commands with a link_ack_t."""

    def __init__(self, h2c: Fate = _deliver, c2h: Fate = _deliver, answer_commands: bool = False) -> None:
        self.now = 1_000_000
        self.host = Session(is_host=True)
        self.ctl = Session(is_host=False)
        self.to_ctl = Channel(h2c)
        self.to_host = Channel(c2h)
        self.answer_commands = answer_commands
        self.ctl_args: list[int] = []
        self.ctl_hellos = 0
        self.host_events: list = []
        self.answers = 0

    def _ctl_events(self, events: list) -> None:
        for ev in events:
            if ev.is_hello_reset:
                self.ctl_hellos += 1
                self.ctl.send_hello(fill_fingerprints(_hello(hello_t.ROLE_CONTROLLER)), self.now)
            elif ev.kind is EventKind.MESSAGE and isinstance(ev.msg, command_t):
                self.ctl_args.append(ev.msg.arg)
                if self.answer_commands and self.ctl.can_send(link_ack_t()):
                    ack = new_message(link_ack_t)
                    ack.request_seq = ev.seq - 256 if ev.seq > 127 else ev.seq
                    self.ctl.send(ack, self.now)
                    self.answers += 1

    def step(self, dt: int = 100) -> None:
        self.now += dt
        self.host_events += self.host.poll(self.now)
        self._ctl_events(self.ctl.poll(self.now))
        for fr in self.to_ctl.carry(self.host.take_tx()):
            self._ctl_events(self.ctl.receive(fr, self.now))
        for fr in self.to_host.carry(self.ctl.take_tx()):
            self.host_events += self.host.receive(fr, self.now)

    def run(self, us: int, dt: int = 100) -> None:
        end = self.now + us
        while self.now < end:
            self.step(dt)

    def handshake(self) -> None:
        self.host.send_hello(fill_fingerprints(_hello(hello_t.ROLE_HOST)), self.now)
        end = self.now + 2_000_000
        while not (self.host.in_session and self.ctl.in_session) and self.now < end:
            self.step(100)
        self.run(5000)  # the pure acks of both hellos
        assert self.host.in_session and self.ctl.in_session

    def stream(self, n: int, max_us: int = 60_000_000) -> None:
        sent = 0
        end = self.now + max_us
        while (sent < n or not self.host.idle) and self.now < end:
            while sent < n and self.host.can_send(command_t()):
                self.host.send(_command(sent), self.now)
                sent += 1
            self.run(200)
        assert sent == n and self.host.idle


def _hello(role: int) -> hello_t:
    h = new_message(hello_t)
    h.role = role
    h.protocol_version = hello_t.PROTOCOL_VERSION
    h.boot_id = 77
    return h


def _command(arg: int) -> command_t:
    c = command_t()
    c.op = command_t.KEEPALIVE
    c.arg = arg
    return c


def _random(p: float, seed: int, kinds: tuple[str, ...]) -> Fate:
    rnd = random.Random(seed)
    return lambda _: rnd.choice(kinds) if rnd.random() < p else "deliver"


def test_handshake_puts_both_ends_in_session_and_releases_both_hellos() -> None:
    p = Pair()
    p.handshake()
    k = p.host.fragments_of(TYPES[0].size + 4)  # each hello: 210 + 4 bytes in 16-byte fragments
    assert k == 14
    assert (p.host.tx_seq, p.host.rx_expected, p.ctl.tx_seq, p.ctl.rx_expected) == (k, k, k, k)
    assert p.host.idle and p.ctl.idle
    hellos = [e for e in p.host_events if e.is_hello_reset]
    assert len(hellos) == 1 and hellos[0].msg.role == hello_t.ROLE_CONTROLLER
    check_hello(hellos[0].msg)


def test_lost_host_hello_fragments_are_resent_one_by_one() -> None:
    p = Pair(h2c=lambda i: "drop" if i < 14 else "deliver")  # the whole first hello (14 frames) is lost
    p.host.send_hello(_hello(hello_t.ROLE_HOST), p.now)
    p.run(16 * RTO_HOST_US, 500)
    assert p.host.in_session and p.ctl.in_session and p.ctl_hellos == 1
    assert p.host.counters["retransmits"] == 14 and p.host.idle and p.ctl.idle


def test_controller_answer_fragments_that_come_first_are_kept_and_the_first_is_naked() -> None:
    p = Pair(c2h=lambda i: "drop" if i == 0 else "deliver")
    p.host.send_hello(_hello(hello_t.ROLE_HOST), p.now)
    p.run(2 * RTO_CONTROLLER_US)
    assert p.host.in_session and p.ctl.counters["retransmits"] == 1
    assert p.host.counters["rx_buffered"] >= 13 and p.host.counters["tx_naks"] >= 1 and p.ctl.idle


def test_fragmented_status_messages_cross_a_lossy_link_once_in_order() -> None:
    p = Pair(_random(0.25, 21, ("drop",)), _random(0.25, 22, ("drop", "corrupt", "hold")))
    p.handshake()
    sent = 0
    end = p.now + 60_000_000
    while (sent < 40 or not p.ctl.idle) and p.now < end:
        if sent < 40 and p.ctl.can_send(controller_status_t()):
            st = new_message(controller_status_t)
            st.utime = sent
            p.ctl.send(st, p.now)
            sent += 1
        p.run(1000)
    got = [e.msg.utime for e in p.host_events if isinstance(e.msg, controller_status_t)]
    assert got == list(range(40))
    assert p.host.counters["rx_buffered"] > 0 and p.ctl.counters["retransmits"] > 0


@pytest.mark.parametrize("case", V["fragmented"], ids=[c["name"] for c in V["fragmented"]])
def test_sender_fragments_every_vector_message_byte_exact(case: dict) -> None:
    s = Session(is_host=False, fragment=case["fragment"])
    s.in_session = s.rx_open = True
    s.tx_seq, s.rx_expected = case["first_seq"], case["ack"]
    _, msg = decode_message(bytes.fromhex(case["payload"]))
    if case["first_flags"] & FLAG_RESET:
        s.send_hello(msg, 0)
    else:
        s.send(msg, 0)
    assert s.take_tx().hex() == case["sent"]
    assert len(s.unacked) == len(case["frames"])


def test_message_whose_fragments_do_not_fit_is_refused_whole() -> None:
    p = Pair()
    p.handshake()
    p.host.set_fragment(24)  # the numbers below
    for _ in range(2):  # 2 x 13 fragments: 6 slots left, a segment_t needs 7
        p.host.send(new_message(controller_status_t), p.now)
    tx_seq = p.host.tx_seq
    assert not p.host.can_send(segment_t()) and p.host.can_send(command_t())
    with pytest.raises(WindowFull):
        p.host.send(new_message(segment_t), p.now)
    assert p.host.tx_seq == tx_seq
    p.run(3000)
    assert p.host.can_send(segment_t())


def test_fragment_size_is_bounded_by_the_window_and_the_payload() -> None:
    assert FRAGMENT_MIN == 16
    for bad in (15, 321):
        with pytest.raises(ValueError):
            Session(fragment=bad)
    assert Session(fragment=16).fragments_of(TYPES[5].size + 4) == 19
    assert Session(fragment=320).fragments_of(TYPES[5].size) == 1


@pytest.mark.parametrize(
    "name,h2c,c2h",
    [
        ("loss", _random(0.25, 1, ("drop",)), _random(0.25, 2, ("drop",))),
        ("corruption", _random(0.3, 3, ("corrupt",)), _random(0.3, 4, ("corrupt",))),
        ("duplication", _random(1.0, 5, ("dup",)), _random(1.0, 6, ("dup",))),
        ("reordering", _random(0.5, 7, ("hold",)), _deliver),
        (
            "everything",
            _random(0.4, 8, ("drop", "corrupt", "dup", "hold")),
            _random(0.4, 9, ("drop", "corrupt", "dup", "hold")),
        ),
    ],
)
def test_commands_arrive_exactly_once_in_order_over_a_bad_channel(name: str, h2c: Fate, c2h: Fate) -> None:
    p = Pair(h2c, c2h, answer_commands=True)
    p.handshake()
    p.stream(120)
    end = p.now + 10_000_000  # the answers still in flight (RTOs back off)
    while not p.ctl.idle and p.now < end:
        p.run(10 * RTO_CONTROLLER_US, 500)
    assert p.ctl_args == list(range(120)), name
    acks = [e for e in p.host_events if e.kind is EventKind.MESSAGE and isinstance(e.msg, link_ack_t)]
    assert len(acks) == p.answers and p.ctl.idle


def test_corruption_is_counted_by_reason_at_the_receiver() -> None:
    # one frame in three at random: resends leave in bursts, and a fixed period would hit the same
    # frame of every burst
    rnd = random.Random(3)
    p = Pair(h2c=lambda i: "corrupt" if rnd.random() < 1 / 3 else "deliver")
    p.handshake()
    p.stream(30)
    c = p.ctl.all_counters()
    assert c["rx_crc_errors"] + c["rx_cobs_errors"] + c["rx_size_errors"] + c["rx_flags_errors"] > 0


def test_window_takes_32_frames_of_at_most_8_messages_until_acknowledged() -> None:
    p = Pair()
    p.handshake()
    p.host.set_fragment(24)  # the numbers below
    for i in range(TX_MESSAGES):
        p.host.send(_command(i), p.now)
    with pytest.raises(WindowFull):
        p.host.send(_command(99), p.now)
    p.run(3000)
    for _ in range(3):  # 3 x 9 fragments (199 bytes with the check)
        p.host.send(new_message(segment_t), p.now)
    with pytest.raises(WindowFull):
        p.host.send(new_message(segment_t), p.now)
    p.host.send(_command(100), p.now)  # 27 frames + a command's (25 bytes: 2 at 24)
    assert len(p.host.unacked) == 27 + p.host.fragments_of(TYPES[3].size + 4)
    p.run(3000)
    assert p.host.idle and p.ctl_args == list(range(TX_MESSAGES)) + [100]


def test_lost_frame_is_resent_unchanged_at_the_rto_and_not_before() -> None:
    p = Pair()
    p.handshake()
    p.host.set_fragment(32)  # a command in one frame
    p.host.send(_command(9), p.now)
    first = p.host.take_tx()  # lost
    t0 = p.now
    p.host.poll(t0 + RTO_HOST_US - 1)
    assert p.host.take_tx() == b""
    p.host.poll(t0 + RTO_HOST_US)
    assert p.host.take_tx() == first and p.host.counters["retransmits"] == 1


def test_nak_makes_the_sender_resend_exactly_the_missing_frame() -> None:
    p = Pair()
    p.handshake()
    p.host.set_fragment(32)  # a command in one frame
    for i in range(3):
        p.host.send(_command(i), p.now)
    frames = [f + b"\x00" for f in p.host.take_tx().split(b"\x00")[:-1] if f]
    for fr in frames[1:]:  # the first is lost
        p._ctl_events(p.ctl.receive(fr, p.now))
    reply = p.ctl.take_tx()
    nak = FrameDecoder().feed(reply)
    first = frames and FrameDecoder().feed(frames[0])[0].seq
    assert [(f.flags, f.ack) for f in nak] == [(FLAG_NAK, first)]  # the missing one
    assert p.ctl.counters["rx_buffered"] == 2
    p.host.receive(reply, p.now)
    assert p.host.counters["retransmits"] == 1
    resent = p.host.take_tx()
    assert [f.seq for f in FrameDecoder().feed(resent)] == [first]
    p._ctl_events(p.ctl.receive(resent, p.now))
    assert p.ctl_args == [0, 1, 2]


def test_timeout_resends_every_frame_that_waited_an_rto_on_a_damaging_line() -> None:
    p = Pair()
    p.handshake()
    p.host.set_fragment(32)  # a command in one frame
    for i in range(3):
        p.host.send(_command(i), p.now)
    lost = p.host.unacked
    p.host.take_tx()  # all three lost
    p.host.send(_command(3), p.now + RTO_HOST_US // 2)  # half an RTO later: not due yet
    p.host.take_tx()
    p.host.receive(b"\x05\x11\x22\x33\x44\x00", p.now + RTO_HOST_US)  # the line damages frames
    p.ctl.ack_now()  # the controller is there: heard within the RTO
    p.host.receive(p.ctl.take_tx(), p.now + RTO_HOST_US)
    p.host.poll(p.now + RTO_HOST_US)
    assert [f.seq for f in FrameDecoder().feed(p.host.take_tx())] == lost
    assert p.host.counters["retransmits"] == 3


def test_timeout_resends_only_the_oldest_to_a_slow_peer_on_a_clean_line() -> None:
    p = Pair()
    p.handshake()
    p.host.set_fragment(32)
    for i in range(3):
        p.host.send(_command(i), p.now)
    p.host.take_tx()
    p.ctl.ack_now()  # heard, but the line damaged nothing (QEMU: late acks, telemetry flowing)
    p.host.receive(p.ctl.take_tx(), p.now + RTO_HOST_US)
    p.host.poll(p.now + RTO_HOST_US)
    assert p.host.counters["retransmits"] == 1


def test_timeout_probes_a_silent_peer_with_the_oldest_frame_only() -> None:
    p = Pair()
    p.handshake()
    p.host.set_fragment(32)
    for i in range(3):
        p.host.send(_command(i), p.now)
    oldest = p.host.unacked[0]
    p.host.take_tx()  # all three lost, and nothing from the controller (busy, or gone)
    p.host.poll(p.now + 2 * RTO_HOST_US)
    assert [f.seq for f in FrameDecoder().feed(p.host.take_tx())] == [oldest]
    assert p.host.counters["retransmits"] == 1


def test_pure_ack_leaves_before_the_two_millisecond_deadline() -> None:
    p = Pair()
    p.handshake()
    p.host.send(_command(1), p.now)
    p.ctl.receive(p.host.take_tx(), p.now)
    assert p.ctl.take_tx() == b""
    t = p.now
    while True:
        t += 10
        p.ctl.poll(t)
        out = p.ctl.take_tx()
        if out:
            break
    assert t - p.now < ACK_DELAY_US
    assert [(f.flags, f.ack, f.payload) for f in FrameDecoder().feed(out)] == [(0, p.ctl.rx_expected, b"")]


def test_datagram_is_delivered_without_acknowledgement() -> None:
    p = Pair()
    p.handshake()
    st = new_message(controller_status_t)
    st.utime = 5
    p.ctl.send_datagram(st)
    tx_before = p.host.counters["tx_frames"]
    p.run(5000)
    got = [e for e in p.host_events if isinstance(e.msg, controller_status_t)]
    assert len(got) == 1 and got[0].flags == FLAG_DATAGRAM and got[0].msg.utime == 5
    assert p.host.counters["tx_frames"] == tx_before and p.host.rx_expected == 14  # after the 14-frame hello


def test_host_reports_peer_reset_and_never_resends_to_a_rebooted_controller() -> None:
    p = Pair()
    p.handshake()
    p.ctl = Session(is_host=False)  # reboot
    p.host.send(_command(1), p.now)
    p.run(3000)
    resets = [e for e in p.host_events if e.kind is EventKind.PEER_RESET]
    assert len(resets) == 1 and resets[0].flags == FLAG_RESET
    assert not p.host.in_session and p.host.idle and p.ctl_args == []
    with pytest.raises(NoSession):
        p.host.send(_command(2), p.now)
    p.handshake()
    p.stream(3)
    assert p.ctl_args == [0, 1, 2]


def test_link_down_after_link_down_us_without_progress() -> None:
    p = Pair(h2c=lambda _: "drop", c2h=lambda _: "drop")
    p.host.in_session = p.host.rx_open = True  # a session whose peer went silent
    p.host.send(_command(1), p.now)
    sent = p.now
    while not any(e.kind is EventKind.LINK_DOWN for e in p.host_events) and p.now < sent + 2 * LINK_DOWN_US:
        p.step(1000)
    downs = [e for e in p.host_events if e.kind is EventKind.LINK_DOWN]
    assert len(downs) == 1 and LINK_DOWN_US <= p.now - sent < LINK_DOWN_US + RTO_HOST_US + 1000
    # a silent peer gets the oldest frame only, once per RTO (a probe, no backoff)
    assert p.host.counters["retransmits"] == LINK_DOWN_US // RTO_HOST_US
    assert not p.host.in_session and p.host.idle


def test_undecodable_in_order_frame_is_acknowledged_and_reported() -> None:
    from brace_tools.link import Frame, encode_frame

    p = Pair()
    p.handshake()
    seq = p.ctl.rx_expected
    message = with_check(bytes.fromhex("0123456789abcdef") + b"12345678")
    events = p.ctl.receive(encode_frame(Frame(seq, 1, 1, message)), p.now)
    assert [(e.kind, e.error) for e in events] == [(EventKind.BAD_MESSAGE, "unknown_type")]
    assert p.ctl.rx_expected == seq + 1 and p.ctl.counters["rx_unknown_type"] == 1
    broken = message[:-1] + bytes([message[-1] ^ 1])  # a wrong message check: not even decoded
    events = p.ctl.receive(encode_frame(Frame(seq + 1, 1, 1, broken)), p.now)
    assert [(e.kind, e.error) for e in events] == [(EventKind.BAD_MESSAGE, "crc")]
    assert p.ctl.counters["rx_msg_check_errors"] == 1 and p.ctl.counters["rx_unknown_type"] == 1


def test_check_hello_names_both_versions_and_schemas_on_mismatch() -> None:
    theirs = fill_fingerprints(_hello(hello_t.ROLE_CONTROLLER))
    check_hello(theirs)
    theirs.protocol_version = hello_t.PROTOCOL_VERSION + 1
    theirs.type_fingerprint = list(theirs.type_fingerprint)
    theirs.type_fingerprint[2] ^= 1
    with pytest.raises(HandshakeError) as err:
        check_hello(theirs)
    msg = str(err.value)
    ours = schema_id(fill_fingerprints(_hello(0)).type_fingerprint[:7])
    assert (
        f"link protocol {hello_t.PROTOCOL_VERSION + 1}" in msg
        and f"this host speaks {hello_t.PROTOCOL_VERSION}" in msg
    )
    assert f"schema {ours}" in msg
    assert len(ours) == 4 and schema_id(theirs.type_fingerprint[:7]) != ours


@pytest.mark.parametrize("case", V["sessions"], ids=[c["name"] for c in V["sessions"]])
def test_session_vector_outcomes_replies_and_counters(case: dict) -> None:
    s = Session(is_host=case["role"] == "host")
    s.in_session = s.rx_open = case["in_session"]
    s.rx_expected = case["rx_expected"]
    for st in case["steps"]:
        before = dict(s.counters)
        events = s.receive(bytes.fromhex(st["wire"]), 0)
        kinds = [e.kind for e in events]
        outcome = {
            "deliver": kinds == [EventKind.MESSAGE] * st["messages"],
            "fragment": not kinds,
            "bad_message": kinds == [EventKind.BAD_MESSAGE],
            "duplicate": s.counters["rx_duplicates"] == before["rx_duplicates"] + 1 and not kinds,
            "order": s.counters["rx_out_of_order"] == before["rx_out_of_order"] + 1 and not kinds,
            "no_session": not kinds,
            "peer_reset": kinds == [EventKind.PEER_RESET],
        }[st["outcome"]]
        assert outcome, st
        assert s.rx_expected == st["rx_expected"]
        sent = [{"seq": f.seq, "ack": f.ack, "flags": f.flags} for f in FrameDecoder().feed(s.take_tx())]
        assert sent == st["tx_now"]
    s.poll(ACK_DELAY_US)
    sent = [{"seq": f.seq, "ack": f.ack, "flags": f.flags} for f in FrameDecoder().feed(s.take_tx())]
    assert sent == case["tx_after_ack_delay"]
    for name, n in case["counters"].items():
        assert s.counters[name] == n


def test_port_link_handshakes_with_a_controller_over_a_pty() -> None:
    """PortLink over a real pty, with a controller Session on the other side in this thread."""
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    tty.setraw(master)
    try:
        link = PortLink(master)
        ctl = Session(is_host=False)
        link.session.send_hello(fill_fingerprints(_hello(hello_t.ROLE_HOST)), link.clock())
        link._flush()
        import time

        deadline = time.monotonic() + 2
        while not link.session.in_session and time.monotonic() < deadline:
            os.set_blocking(slave, False)
            try:
                data = os.read(slave, 4096)
            except BlockingIOError:
                data = b""
            for ev in ctl.receive(data, link.clock()):
                if ev.is_hello_reset:
                    ctl.send_hello(fill_fingerprints(_hello(hello_t.ROLE_CONTROLLER)), link.clock())
            os.write(slave, ctl.take_tx()) if ctl.in_session else None
            link.pump(0.01)
        assert link.session.in_session
        ev = link.wait_for(lambda e: e.is_hello_reset, 0.1)
        assert ev is not None and ev.msg.role == hello_t.ROLE_CONTROLLER
    finally:
        os.close(master)
        os.close(slave)


def test_retransmit_timeout_does_not_back_off() -> None:
    h = Session(is_host=True, rto_us=1000)
    h.send_hello(new_message(hello_t), 0)
    resent = []
    for t in range(0, 5001, 100):
        before = h.counters["retransmits"]
        h.poll(t)
        if h.counters["retransmits"] != before:
            resent.append(t)
    assert resent == [1000, 2000, 3000, 4000, 5000]
    assert h.rto_us == 1000
