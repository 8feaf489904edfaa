"""The host of the watchdog measurement, run as its own process so that it can be killed mid-move:
it configures the controller with the given watchdog, starts LONG_MOVE, prints MOVING once the move
is under way and then keeps the link alive until it is killed. Anything that fails is printed as
`FAILED ...` on stdout, which the caller reads as the reason.

    python -m brace_tools.harness.moving_host LINK_PATH WATCHDOG_MS
"""

from __future__ import annotations

import sys

from brace import command_t, controller_status_t

from ..link.client import ControllerClient
from .controller_setup import ready, stock_config

S = controller_status_t
LONG_MOVE = [1.5, -1.5, 1.5, -1.5, 1.5]


def start_long_move(c: ControllerClient, watchdog_ms: int) -> None:
    c.hello()
    c.configure(stock_config(watchdog_ms=watchdog_ms))
    ready(c)
    c.queue_segment(c.segment(LONG_MOVE, min_duration=4.0))
    c.command(command_t.START)
    c.wait_status(5.0, lambda s: s.state == S.STATE_RUNNING and s.segment_progress > 0.1)


def main(argv: list[str]) -> None:
    link_path, watchdog_ms = argv[0], int(argv[1])
    try:
        c = ControllerClient.open(link_path)
    except Exception as e:
        print("FAILED", e, flush=True)
        raise
    with c:
        try:
            start_long_move(c, watchdog_ms)
        except Exception as e:  # say why on stdout: the caller reads it as the reason
            print("FAILED", type(e).__name__, e, flush=True)
            raise
        print("MOVING", flush=True)
        while True:
            c.pump(0.02)


if __name__ == "__main__":
    main(sys.argv[1:])
