"""brace-linkproxy: put a faulty line between a host and the controller's link.

    brace-linkproxy --target /dev/pts/7 --corrupt 0.01 --drop 0.01 --seed 3
prints PROXY=<pty path> (point the host there, e.g. brace-link --port), runs until SIGINT/SIGTERM,
then prints the counters of both directions as one JSON line (COUNTERS={...}) and exits 0.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
from collections.abc import Callable

from .faults import LinkFaults
from .proxy import DIRECTIONS, LinkProxy, ProxyError


def _number_in(lo: float, hi: float, what: str) -> Callable[[str], float]:
    """argparse type: a float within lo..hi."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v:g} is not {what} ({lo:g}..{hi:g})")
        return v

    return parse


_probability = _number_in(0.0, 1.0, "a probability")
_delay_ms = _number_in(0.0, 10_000.0, "a delay in ms")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="brace-linkproxy", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--target", required=True, help="the controller's link: pty or serial device path")
    for name, what in (
        ("drop", "lose a byte"),
        ("corrupt", "replace a byte by another value"),
        ("duplicate", "send a byte twice"),
        ("reorder", "swap a byte with the next"),
        ("delay", "stall the line --delay-ms before a byte"),
    ):
        p.add_argument(
            f"--{name}",
            type=_probability,
            default=0.0,
            metavar="P",
            help=f"probability per byte to {what} (default 0)",
        )
    p.add_argument("--delay-ms", type=_delay_ms, default=5.0, help="stall length (default 5 ms)")
    p.add_argument(
        "--unit",
        choices=("byte", "frame"),
        default="byte",
        help="what a probability applies to: each byte (default) or each 0x00-delimited frame",
    )
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1): same seed, same faults")
    p.add_argument(
        "--direction",
        choices=DIRECTIONS,
        default="both",
        help="which direction gets the faults (default both)",
    )
    p.add_argument("-v", "--verbose", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="brace-linkproxy: %(message)s"
    )
    faults = LinkFaults(
        drop=args.drop,
        corrupt=args.corrupt,
        duplicate=args.duplicate,
        reorder=args.reorder,
        delay=args.delay,
        delay_ms=args.delay_ms,
        unit=args.unit,
    )
    proxy = LinkProxy(args.target, faults, seed=args.seed, direction=args.direction)
    try:
        proxy.start()
    except ProxyError as e:
        print(f"brace: error: {e}", file=sys.stderr)
        return 1
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    print(f"PROXY={proxy.path}", flush=True)
    try:
        while not done.wait(0.2):
            pass
    finally:
        counters = proxy.counters()
        proxy.stop()
    print("COUNTERS=" + json.dumps(counters), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
