"""A simulated serial line between a host and a controller Session, for choosing link parameters.

Both ends are the real Python Sessions (the same protocol as the C code); the line is simulated in
virtual time at a given baud rate (10 bit times per byte), and each byte is corrupted or dropped
with the given probabilities, independently in each direction. The host sends `requests` messages
one at a time, like ControllerClient.request (send, wait for the answer); the controller answers
each with a link_ack_t and sends a controller_status_t datagram every `telemetry_ms` (line time
included). Reported: requests per second, mean and worst round trip, retransmissions.

    python -m brace_tools.link.linesim --fragments 16,20,24,32,48,320 --corrupt 0.01 --drop 0.01
"""

from __future__ import annotations

import argparse
import heapq
import logging
import random
import sys
from dataclasses import dataclass

from tqdm import tqdm

from brace import command_t, controller_status_t, hello_t, link_ack_t, segment_t

from .frame import MAX_PAYLOAD
from .session import FRAGMENT_MIN, EventKind, Session
from .types import fill_fingerprints, new_message

log = logging.getLogger("linesim")


@dataclass
class SimResult:
    fragment: int
    requests: int
    answered: int
    handshake_s: float  # until the host was in session
    seconds: float  # from the first request to the last answer
    mean_rtt_ms: float
    max_rtt_ms: float
    host_retransmits: int
    controller_retransmits: int
    link_down: bool

    @property
    def per_second(self) -> float:
        return self.answered / self.seconds if self.seconds > 0 else 0.0


class _Line:
    """One direction: bytes queue up behind each other at the baud rate; each byte may be corrupted or
    dropped on the way."""

    def __init__(self, baud: int, corrupt: float, drop: float, rnd: random.Random) -> None:
        self.byte_us = 10_000_000 / baud
        self.corrupt, self.drop, self.rnd = corrupt, drop, rnd
        self.free_at = 0.0

    def send(self, data: bytes, now_us: float) -> list[tuple[float, bytes]]:
        """Arrival times of the bytes that survive (corrupted ones altered)."""
        out = []
        t = max(now_us, self.free_at)
        for b in data:
            t += self.byte_us
            r = self.rnd.random()
            if r < self.drop:
                continue
            if r < self.drop + self.corrupt:
                b = (b + self.rnd.randrange(1, 256)) & 0xFF
            out.append((t, bytes([b])))
        self.free_at = t
        return out


def simulate(
    fragment: int,
    requests: int = 300,
    corrupt: float = 0.01,
    drop: float = 0.01,
    baud: int = 1_000_000,
    telemetry_ms: float = 10.0,
    seed: int = 1,
    poll_us: int = 500,
    limit_s: float = 600.0,
) -> SimResult:
    """Run `requests` segment_t requests through the simulated line; see the module docstring."""
    rnd = random.Random(seed)
    host, ctl = Session(is_host=True, fragment=fragment), Session(is_host=False, fragment=fragment)
    to_ctl, to_host = _Line(baud, corrupt, drop, rnd), _Line(baud, corrupt, drop, rnd)
    arrivals: list[tuple[float, int, str, bytes]] = []  # (time, order, "ctl"/"host", byte)
    order = 0
    now = 0.0
    answered = 0
    rtts: list[float] = []
    sent_at: float | None = None
    waiting_seq: int | None = None
    next_telemetry = 0.0
    link_down = False
    first_request: float | None = None

    def push(end: str, data: bytes) -> None:
        nonlocal order
        if not data:
            return
        line = to_ctl if end == "ctl" else to_host
        for t, b in line.send(data, now):
            order += 1
            heapq.heappush(arrivals, (t, order, end, b))

    def ctl_events(events: list) -> None:
        for ev in events:
            if ev.is_hello_reset:
                ctl.send_hello(fill_fingerprints(_hello(hello_t.ROLE_CONTROLLER)), int(now))
            elif (
                ev.kind is EventKind.MESSAGE and isinstance(ev.msg, (segment_t, command_t))
            ) or ev.kind is EventKind.BAD_MESSAGE:  # answered too (BAD_MESSAGE), like the controller
                ack = new_message(link_ack_t)
                ack.request_seq = ev.seq - 256 if ev.seq > 127 else ev.seq
                if ctl.can_send(ack):
                    ctl.send(ack, int(now))

    hello = fill_fingerprints(_hello(hello_t.ROLE_HOST))
    host.send_hello(hello, 0)
    status = new_message(controller_status_t)
    next_poll = 0.0
    while answered < requests and now < limit_s * 1e6:
        t_next = min(arrivals[0][0] if arrivals else float("inf"), next_poll)
        now = t_next
        if arrivals and arrivals[0][0] <= now:
            _, _, end, b = heapq.heappop(arrivals)
            if end == "ctl":
                ctl_events(ctl.receive(b, int(now)))
            else:
                for ev in host.receive(b, int(now)):
                    if (
                        ev.kind is EventKind.MESSAGE
                        and isinstance(ev.msg, link_ack_t)
                        and (ev.msg.request_seq & 0xFF) == waiting_seq
                        and sent_at is not None
                    ):
                        rtts.append(now - sent_at)
                        answered += 1
                        waiting_seq = sent_at = None
        else:
            next_poll = now + poll_us
            for ev in host.poll(int(now)):
                if ev.kind is EventKind.LINK_DOWN:
                    link_down = True
            ctl_events(ctl.poll(int(now)))
            if ctl.in_session and now >= next_telemetry:
                next_telemetry = now + telemetry_ms * 1000
                ctl.send_datagram(status)
            if host.in_session and waiting_seq is None and host.can_send(segment_t()):
                waiting_seq = host.send(new_message(segment_t), int(now))
                sent_at = now
                first_request = now if first_request is None else first_request
            if link_down:
                break
        push("ctl", host.take_tx())
        push("host", ctl.take_tx())
    start = first_request if first_request is not None else now
    return SimResult(
        fragment,
        requests,
        answered,
        start / 1e6,
        (now - start) / 1e6,
        1e-3 * sum(rtts) / max(1, len(rtts)),
        1e-3 * max(rtts, default=0.0),
        host.counters["retransmits"],
        ctl.counters["retransmits"],
        link_down,
    )


def _hello(role: int) -> hello_t:
    h = new_message(hello_t)
    h.role = role
    h.protocol_version = hello_t.PROTOCOL_VERSION
    return h


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m brace_tools.link.linesim",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--fragments",
        default="16,20,24,32,48,320",
        help=f"comma-separated fragment sizes to try ({FRAGMENT_MIN}..{MAX_PAYLOAD})",
    )
    p.add_argument("--requests", type=int, default=300, help="requests per run (default 300)")
    p.add_argument(
        "--corrupt", type=float, default=0.01, help="per-byte corruption probability (default 0.01)"
    )
    p.add_argument("--drop", type=float, default=0.01, help="per-byte drop probability (default 0.01)")
    p.add_argument("--baud", type=int, default=1_000_000)
    p.add_argument("--seeds", type=int, default=3, help="runs per fragment size, seeds 1..N (default 3)")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    try:
        sizes = [int(x) for x in args.fragments.split(",")]
    except ValueError:
        p.error(f"--fragments {args.fragments!r} is not a list of integers")
    if any(not FRAGMENT_MIN <= n <= MAX_PAYLOAD for n in sizes) or args.requests < 1:
        p.error(f"fragment sizes must be in {FRAGMENT_MIN}..{MAX_PAYLOAD}, --requests at least 1")
    print(
        "fragment  handshake/s  requests/s  mean RTT/ms  max RTT/ms  retransmits host/controller  link down"
    )
    for n in tqdm(sizes, desc="fragment sizes", disable=not sys.stderr.isatty()):
        runs = [
            simulate(n, args.requests, args.corrupt, args.drop, args.baud, seed=s)
            for s in range(1, args.seeds + 1)
        ]
        rate = sum(r.per_second for r in runs) / len(runs)
        mean = sum(r.mean_rtt_ms for r in runs) / len(runs)
        worst = max(r.max_rtt_ms for r in runs)
        hs = sum(r.handshake_s for r in runs) / len(runs)
        print(
            f"{n:8d}  {hs:11.2f}  {rate:10.1f}  {mean:11.1f}  {worst:10.1f}  "
            f"{sum(r.host_retransmits for r in runs) // len(runs):14d} / {sum(r.controller_retransmits for r in runs) // len(runs):<10d}"
            f"  {sum(r.link_down for r in runs)} of {len(runs)}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
