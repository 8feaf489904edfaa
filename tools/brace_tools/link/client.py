"""A host-side client of the arm controller over the link: handshake, requests answered by
link_ack_t, telemetry, faults, keepalives, and whole moves. The hands of `brace-link` and of the
integration tests; single-threaded (everything happens inside pump loops)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import serial

from brace import (
    command_t,
    controller_fault_t,
    controller_status_t,
    hello_t,
    joint_config_t,
    link_ack_t,
    segment_t,
)
from brace_tools.ax12sim.control_table import load_table

from .frame import FLAG_DATA
from .session import LINK_DOWN_US, Event, EventKind, HandshakeError, LinkError, PortLink, Session
from .types import fill_fingerprints

KEEPALIVE_S = 0.05  # LINK.md: the host sends something at least every 50 ms
BAD_MESSAGE_RETRIES = 2  # request(): a BAD_MESSAGE answer is asked again this often
STATUS_POLL_S = 0.25  # wait_done asks for a status (STATUS, answered reliably) when telemetry is this old
# A controller message rejected whole (its CRC-32 failed: frames that passed CRC-16 by chance) may have
# been the answer we wait for; its frames were acknowledged, so nothing resends it. A request still
# unanswered this long after such a rejection is sent again (an answer in flight arrives well within it).
LOST_ANSWER_GRACE_S = 1.0


# A request is unanswered only after both its frames and its answer's frames could have been resent
# until their senders gave up (LINK_DOWN_US each): a shorter wait reports a request lost while the
# link is still repairing it.
REQUEST_TIMEOUT_S = 2 * LINK_DOWN_US / 1e6 + 0.5
POSITION_UNIT_RAD = math.radians(300.0 / 1024.0)  # one AX-12 position unit
DEFAULT_TOLERANCE_RAD = 2 * POSITION_UNIT_RAD

ACK_NAMES = {v: k for k, v in vars(link_ack_t).items() if k.isupper() and isinstance(v, int)}
STATE_NAMES = {
    v: k[len("STATE_") :].lower() for k, v in vars(controller_status_t).items() if k.startswith("STATE_")
}
FAULT_NAMES = {
    v: k[len("FAULT_") :].lower() for k, v in vars(controller_status_t).items() if k.startswith("FAULT_")
}
AX12_ERROR_NAMES = load_table().error_names  # bit -> name, from firmware/core/ax12_table.h


def blank(cls: type) -> Any:
    """A message with every fixed-size byte array zero-filled (lcm-gen leaves them b"", which does
    not encode)."""
    msg = cls()
    for name, typ, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        if typ == "byte" and dims and isinstance(dims[0], int):
            setattr(msg, name, bytes(dims[0]))
    return msg


def _fingerprint_of(cls: type) -> int:
    """The LCM fingerprint of a message class as link_ack_t.request_type carries it (int64)."""
    return int.from_bytes(cls._get_packed_fingerprint(), "big", signed=True)


def fault_names(bits: int) -> str:
    return ",".join(name for value, name in sorted(FAULT_NAMES.items()) if bits & value) or "none"


def servo_error_names(bits: int) -> str:
    """The AX-12 error bits set in `bits`, lowest first ("bit 7" for one the table does not name)."""
    set_bits = [1 << i for i in range(8) if bits & (1 << i)]
    return ",".join(AX12_ERROR_NAMES.get(b, f"bit {b.bit_length() - 1}") for b in set_bits) or "none"


class RequestRefused(LinkError):
    """The controller answered a request with a link_ack_t code other than OK."""

    def __init__(self, ack: link_ack_t, what: str) -> None:
        self.ack = ack
        code = ACK_NAMES.get(ack.code, str(ack.code))
        joint = f" (joint {ack.joint}, value {ack.value:.4g})" if ack.joint >= 0 else ""
        value = f" (value {ack.value:.4g})" if ack.joint < 0 and ack.value != 0 else ""
        waypoint = f" at waypoint {ack.waypoint}" if ack.waypoint >= 0 else ""
        super().__init__(f"controller refused {what}{waypoint}: {code}{joint}{value}")


@dataclass
class MoveResult:
    ok: bool
    reason: str
    status: controller_status_t | None
    elapsed_s: float
    max_error_rad: float = float("nan")


@dataclass
class ControllerClient:
    """Open with ControllerClient.open(path); call hello() first."""

    port: serial.Serial
    link: PortLink
    hello_reply: hello_t | None = None
    status: controller_status_t | None = None
    statuses: int = 0
    faults: list[controller_fault_t] = field(default_factory=list)
    next_segment_id: int = 1
    _last_tx: float = 0.0
    on_status: Callable[[controller_status_t], None] | None = None
    _keepalive_seqs: set[int] = field(default_factory=set)  # keepalives pump() sent, ack not yet seen
    reliable_status: controller_status_t | None = None  # the last status that came as DATA (STATUS)
    bad_message_retries: int = 0  # requests sent again after BAD_MESSAGE
    lost_answers: int = 0  # requests sent again because a controller message was rejected whole
    _status_at: float = 0.0  # when self.status last changed
    _quiet: bool = False  # no keepalives: see quiet()

    @classmethod
    def open(cls, path: str, fragment: int | None = None) -> ControllerClient:
        """fragment: payload bytes per DATA frame this host sends (default session.FRAGMENT_HOST)."""
        try:
            port = serial.Serial(path, baudrate=1_000_000, timeout=0, exclusive=False)
        except (serial.SerialException, OSError) as e:
            raise LinkError(f"cannot open {path} ({e}); check --port (brace-emu prints LINK=<path>)") from e
        return cls(port=port, link=PortLink(port.fileno(), Session(is_host=True, fragment=fragment)))

    def close(self) -> None:
        self.port.close()

    def __enter__(self) -> ControllerClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- plumbing ---------------------------------------------------------------------------
    def _absorb(self, events: Iterable[Event]) -> None:
        for ev in events:
            if (
                ev.kind is EventKind.MESSAGE
                and isinstance(ev.msg, link_ack_t)
                and (ev.msg.request_seq & 0xFF) in self._keepalive_seqs
                and ev.msg.request_type == _fingerprint_of(command_t)
                and ev.msg.ref == command_t.KEEPALIVE
            ):
                # the answer to pump()'s own keepalive: nobody waits for it, and left in the event
                # list it would answer a later request whose frame reuses the seq (256 frames on)
                self._keepalive_seqs.discard(ev.msg.request_seq & 0xFF)
                if ev in self.link.events:
                    self.link.events.remove(ev)
            elif ev.kind is EventKind.MESSAGE and isinstance(ev.msg, controller_status_t):
                self.status = ev.msg
                self.statuses += 1
                self._status_at = time.monotonic()
                if ev.flags & FLAG_DATA:
                    self.reliable_status = ev.msg
                if self.on_status:
                    self.on_status(ev.msg)
            elif ev.kind is EventKind.MESSAGE and isinstance(ev.msg, controller_fault_t):
                self.faults.append(ev.msg)

    @contextmanager
    def quiet(self) -> Iterator[None]:
        """No keepalives inside: frames are still acknowledged, as a real link layer would, but the
        host sends nothing of its own (a host gone silent, or a controller busy setting up servos)."""
        self._quiet = True
        try:
            yield
        finally:
            self._quiet = False

    def pump(self, timeout_s: float = 0.01) -> list[Event]:
        """Process link input for up to timeout_s, keeping the link alive (unless quiet())."""
        if (
            not self._quiet
            and self.hello_reply is not None
            and time.monotonic() - self._last_tx > KEEPALIVE_S
            and self.link.session.can_send(command_t())
        ):
            self._keepalive_seqs.add(self._send(self._command_msg(command_t.KEEPALIVE)))
        events = self.link.pump(timeout_s)
        self._absorb(events)
        if any(ev.kind is EventKind.PEER_RESET for ev in events):
            raise LinkError("the controller has no session (it was reset); say hello again")
        if any(ev.kind is EventKind.LINK_DOWN for ev in events):
            raise LinkError("the link is down (no acknowledgement after repeated retransmissions)")
        return events

    def _send(self, msg: Any) -> int:
        seq = self.link.send(msg)
        self._last_tx = time.monotonic()
        # an answer still queued for this seq belongs to the frame that used it 256 frames ago
        self.link.events = [
            e
            for e in self.link.events
            if not (isinstance(e.msg, link_ack_t) and (e.msg.request_seq & 0xFF) == seq)
        ]
        if not isinstance(msg, command_t) or msg.op != command_t.KEEPALIVE:
            self._keepalive_seqs.discard(seq)
        return seq

    def _wait(self, predicate: Callable[[Event], bool], timeout_s: float) -> Event | None:
        end = time.monotonic() + timeout_s
        last_look = False
        while True:
            for i, ev in enumerate(self.link.events):
                if predicate(ev):
                    return self.link.events.pop(i)
            self.link.events = [
                e
                for e in self.link.events
                if not isinstance(e.msg, (controller_status_t, controller_fault_t))
            ]
            left = end - time.monotonic()
            if left <= 0:
                if last_look:
                    return None
                # one last look at what already arrived: after this process was not scheduled for a
                # while, the answer may be waiting in the port although the deadline has passed
                last_look = True
                left = 0.0
            self.pump(min(left, 0.02))

    # ---- protocol ---------------------------------------------------------------------------
    def hello(self, timeout_s: float = 3.0) -> hello_t:
        h = fill_fingerprints(blank(hello_t))
        h.utime = time.time_ns() // 1000
        h.role = hello_t.ROLE_HOST
        h.protocol_version = hello_t.PROTOCOL_VERSION
        try:
            self.hello_reply = self.link.handshake(h, timeout_s)
        except HandshakeError as e:
            if "no controller hello" in str(e):
                raise HandshakeError(
                    f"{e} on {self.port.port}; is the controller running on this port "
                    "(brace-emu prints LINK=<path>)?"
                ) from e
            raise
        self._last_tx = time.monotonic()
        self.next_segment_id = 1
        self._keepalive_seqs.clear()
        return self.hello_reply

    def request(self, msg: Any, what: str, timeout_s: float | None = None) -> link_ack_t:
        """Send msg and wait for its link_ack_t (default REQUEST_TIMEOUT_S; the link reports a dead
        line sooner, as LINK_DOWN); RequestRefused if the code is not OK.

        BAD_MESSAGE is asked again, up to BAD_MESSAGE_RETRIES times: on a bad line a message can
        arrive broken although every frame's CRC-16 checked (its CRC-32 message check then fails, the
        controller answers BAD_MESSAGE, perhaps naming a garbled type, and nothing was acted upon);
        a message that is really bad is refused again. The same can break the answer on its way back:
        then the request is sent again (LOST_ANSWER_GRACE_S), and a segment the controller already
        took is answered DUPLICATE, which here means accepted (segment ids make resending safe)."""
        timeout_s = REQUEST_TIMEOUT_S if timeout_s is None else timeout_s
        resent_after_loss = False
        for attempt in range(BAD_MESSAGE_RETRIES + 1):
            ev = self._send_and_wait_answer(msg, timeout_s)
            if ev == "lost":
                self.lost_answers += 1
                resent_after_loss = True
                ev = self._send_and_wait_answer(msg, timeout_s)
            if ev == "lost":
                raise LinkError(
                    f"the answer to {what} arrived broken twice (its message check failed): the line "
                    "damages frames; check the cable and the supply"
                )
            if ev is None:
                raise LinkError(f"no answer to {what} within {timeout_s:g} s")
            if ev.msg.code == link_ack_t.BAD_MESSAGE and attempt < BAD_MESSAGE_RETRIES:
                self.bad_message_retries += 1
                continue
            if resent_after_loss and ev.msg.code == link_ack_t.DUPLICATE and isinstance(msg, segment_t):
                return ev.msg
            if ev.msg.code != link_ack_t.OK:
                raise RequestRefused(ev.msg, what)
            return ev.msg
        raise AssertionError("unreachable")

    def _send_and_wait_answer(self, msg: Any, timeout_s: float) -> Event | str | None:
        """The answer's event; "lost" when a controller message was rejected whole and no answer
        came within LOST_ANSWER_GRACE_S after it; None on timeout."""
        fingerprint = _fingerprint_of(type(msg))
        self.link.events = [e for e in self.link.events if e.kind is not EventKind.BAD_MESSAGE]
        seq = self._send(msg)

        def answer_or_rejection(e: Event) -> bool:
            return e.kind is EventKind.BAD_MESSAGE or (
                isinstance(e.msg, link_ack_t)
                and (e.msg.request_seq & 0xFF) == seq
                and (e.msg.request_type == fingerprint or e.msg.code == link_ack_t.BAD_MESSAGE)
            )

        end = time.monotonic() + timeout_s
        give_up = end
        while True:
            ev = self._wait(answer_or_rejection, max(0.0, give_up - time.monotonic()))
            if ev is None:
                return "lost" if give_up < end else None
            if ev.kind is not EventKind.BAD_MESSAGE:
                return ev
            give_up = min(give_up, time.monotonic() + LOST_ANSWER_GRACE_S)

    @staticmethod
    def _command_msg(op: int, arg: int = 0) -> command_t:
        c = command_t()
        c.utime = time.time_ns() // 1000
        c.op = op
        c.arg = arg
        return c

    def command(self, op: int, arg: int = 0, what: str | None = None) -> link_ack_t:
        name = what or next(
            (k.lower() for k, v in vars(command_t).items() if k.isupper() and v == op), str(op)
        )
        return self.request(self._command_msg(op, arg), f"command {name}")

    def configure(self, cfg: joint_config_t, timeout_s: float | None = None) -> link_ack_t:
        """Send the joint configuration and wait for its answer. The controller acknowledges the
        frames, then blocks while it sets up the servos (LINK.md "Handshake"): no keepalive is sent
        meanwhile, as it would wait unacknowledged and the link would be declared down. timeout_s:
        for a controller whose set-up takes long in wall time (the ELF under QEMU -icount)."""
        with self.quiet():
            return self.request(cfg, "joint configuration", timeout_s)

    def read_status(self) -> controller_status_t:
        """The controller's status now, over the reliable stream: STATUS is answered by a
        controller_status_t as DATA ahead of its link_ack_t (LINK.md v2), so this works on a line that
        telemetry datagrams (295 bytes in one frame) rarely cross intact."""
        self.reliable_status = None
        self.command(command_t.STATUS)
        if self.reliable_status is None:
            raise LinkError("STATUS was answered without a status (firmware older than link protocol 2?)")
        return self.reliable_status

    def wait_status(
        self, timeout_s: float = 1.0, predicate: Callable[[controller_status_t], bool] | None = None
    ) -> controller_status_t:
        """The next telemetry frame (matching predicate, if given)."""
        end = time.monotonic() + timeout_s
        seen = self.statuses
        while time.monotonic() < end:
            self.pump(0.02)
            if (
                self.statuses != seen
                and self.status is not None
                and (predicate is None or predicate(self.status))
            ):
                return self.status
        last = self.status
        seen_text = (
            "none received"
            if last is None
            else f"last: state {STATE_NAMES.get(last.state, last.state)}, faults {fault_names(last.faults)}, "
            f"fault joint {last.fault_joint}, servo error bits 0x{last.fault_error_bits:02x}"
        )
        raise LinkError(f"no (matching) controller status within {timeout_s:g} s ({seen_text})")

    def wait_fault(self, fault: int, timeout_s: float = 1.0) -> controller_fault_t:
        """The controller_fault_t reporting fault (a FAULT_* bit), waiting for it if needed."""
        end = time.monotonic() + timeout_s
        while True:
            for f in self.faults:
                if f.fault == fault:
                    return f
            if time.monotonic() >= end:
                raise LinkError(f"no {FAULT_NAMES.get(fault, fault)} fault reported within {timeout_s:g} s")
            self.pump(0.02)

    def segment(
        self,
        positions: Sequence[float],
        min_duration: float = 0.0,
        vmax: Sequence[float] | None = None,
        amax: Sequence[float] | None = None,
        jmax: Sequence[float] | None = None,
        plan_id: int = 0,
    ) -> segment_t:
        s = segment_t()
        s.utime = time.time_ns() // 1000
        s.segment_id = self.next_segment_id
        s.plan_id = plan_id
        s.num_joints = len(positions)
        s.position = [float(x) for x in positions] + [0.0] * (8 - len(positions))
        for name, values in (("max_velocity", vmax), ("max_acceleration", amax), ("max_jerk", jmax)):
            if values is not None:
                setattr(s, name, [float(x) for x in values] + [0.0] * (8 - len(values)))
        s.min_duration = float(min_duration)
        s.start_position = [0.0] * 8
        return s

    def motion(
        self,
        waypoints: Sequence[Sequence[float]],
        start: Sequence[float],
        tolerance_rad: float,
        min_durations: Sequence[float] | None = None,
        plan_id: int = 0,
    ) -> list[segment_t]:
        """A waypoint motion from start (where the previous motion ends) through waypoints: one
        segment per waypoint, consecutive ids, each passed within tolerance_rad (every joint) without
        stopping, the last reached at rest (segment_t.lcm). Queue it with run_segments."""
        out = []
        for k, q in enumerate(waypoints):
            s = self.segment(q, (min_durations or [0.0] * len(waypoints))[k], plan_id=plan_id)
            s.segment_id = self.next_segment_id + k
            s.waypoint = k
            s.blend_tolerance = float(tolerance_rad) if k + 1 < len(waypoints) else 0.0
            if k == 0:
                s.start_position = [float(x) for x in start] + [0.0] * (8 - len(start))
            out.append(s)
        return out

    def queue_segment(self, seg: segment_t) -> link_ack_t:
        try:
            ack = self.request(seg, f"segment {seg.segment_id}")
        except RequestRefused as e:
            if e.ack.code not in (link_ack_t.QUEUE_FULL, link_ack_t.DUPLICATE):
                # the controller dropped what it had of this motion and expects its waypoint 0 again
                self.next_segment_id = seg.segment_id - seg.waypoint
            raise
        self.next_segment_id = seg.segment_id + 1
        return ack

    def run_segments(
        self, segments: Sequence[segment_t], timeout_s: float, tolerance_rad: float = DEFAULT_TOLERANCE_RAD
    ) -> MoveResult:
        """Queue segments with flow control, START, and wait until the last is done and every joint
        is within tolerance of its final target. Torque must be on."""
        start = time.monotonic()
        pending = list(segments)
        last = pending[-1]
        started = False
        while pending:
            ack = self._try_queue(pending[0])
            if ack is None:  # queue full: let the arm work, then retry
                if not started:
                    self.command(command_t.START)
                    started = True
                self.pump(0.05)
                continue
            pending.pop(0)
            if ack.queue_free <= 1 and not started:
                self.command(command_t.START)
                started = True
            if time.monotonic() - start > timeout_s:
                return MoveResult(False, "timed out queueing segments", self.status, time.monotonic() - start)
        if not started:
            self.command(command_t.START)
        return self.wait_done(last, start, timeout_s, tolerance_rad)

    def _try_queue(self, seg: segment_t) -> link_ack_t | None:
        try:
            return self.queue_segment(seg)
        except RequestRefused as e:
            if e.ack.code == link_ack_t.QUEUE_FULL:
                return None
            raise

    def wait_done(self, last: segment_t, start: float, timeout_s: float, tolerance_rad: float) -> MoveResult:
        n = last.num_joints
        target = list(last.position[:n])
        while time.monotonic() - start < timeout_s:
            self.pump(0.02)
            if time.monotonic() - self._status_at > STATUS_POLL_S:
                self.read_status()  # telemetry is not getting through: ask
            st = self.status
            if st is None:
                continue
            if st.faults:
                return MoveResult(
                    False,
                    f"controller fault: {fault_names(st.faults)} (joint {st.fault_joint}, "
                    f"servo error {servo_error_names(st.fault_error_bits)})",
                    st,
                    time.monotonic() - start,
                )
            if st.last_done_segment == last.segment_id:
                err = max(abs(st.position[i] - target[i]) for i in range(n))
                if err <= tolerance_rad:
                    return MoveResult(True, "done", st, time.monotonic() - start, err)
        st = self.status
        err = max(abs(st.position[i] - target[i]) for i in range(n)) if st else float("nan")
        return MoveResult(
            False,
            f"not done within {timeout_s:g} s (max joint error {err:.4f} rad)",
            st,
            time.monotonic() - start,
            err,
        )

    def fileno(self) -> int:
        return self.port.fileno()


def default_timeout_for(segments: Sequence[segment_t]) -> float:
    """A generous bound for a move: 10 s plus the sum of the requested durations, times two."""
    return 10.0 + 2.0 * sum(max(0.0, s.min_duration) for s in segments)
