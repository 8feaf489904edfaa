"""Make LCM's UDP multicast (udpm) work on this machine, on loopback if nothing else.

LCM udpm needs a route for its multicast group. A machine without a network (a container, a laptop
offline) has none, and every publish fails. `ensure_multicast_route()` checks with
`ip route get 239.255.76.67` and, when there is no route, adds `224.0.0.0/4 dev lo` and turns
multicast on for lo (as root), else raises LcmEnvError saying what to run.

    python -m brace_tools.lcm_env          # check, fix if root, print the result
"""

from __future__ import annotations

import argparse
import logging
import os
import random
import subprocess
import sys

log = logging.getLogger(__name__)

LCM_GROUP = "239.255.76.67"
FIX_COMMANDS = [
    ["ip", "route", "add", "224.0.0.0/4", "dev", "lo"],
    ["ip", "link", "set", "lo", "multicast", "on"],
]


class LcmEnvError(RuntimeError):
    """LCM multicast cannot work here; the message says what to run."""


def has_multicast_route(group: str = LCM_GROUP) -> bool:
    try:
        out = subprocess.run(["ip", "route", "get", group], capture_output=True, text=True, timeout=5)
    except FileNotFoundError as e:
        raise LcmEnvError("the ip command is missing (iproute2); run make setup") from e
    return out.returncode == 0 and bool(out.stdout.strip())


def ensure_multicast_route(group: str = LCM_GROUP) -> None:
    """Return when a multicast route exists (adding one on lo as root); LcmEnvError otherwise."""
    if has_multicast_route(group):
        return
    if os.geteuid() != 0:
        cmds = " && ".join("sudo " + " ".join(c) for c in FIX_COMMANDS)
        raise LcmEnvError(f"no route for LCM multicast group {group} (no network?); run: {cmds}")
    for cmd in FIX_COMMANDS:
        log.info("running %s", " ".join(cmd))
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0 and "File exists" not in res.stderr:
            raise LcmEnvError(f"{' '.join(cmd)} failed ({res.stderr.strip()}); add a multicast route by hand")
    if not has_multicast_route(group):
        raise LcmEnvError(f"still no route for {group} after adding one on lo; check `ip route`")


def unique_test_url(rng: random.Random | None = None) -> str:
    """An LCM URL on loopback (ttl=0) with a random port, so parallel tests never hear each other."""
    port = (rng or random.SystemRandom()).randint(20000, 60000)
    return f"udpm://{LCM_GROUP}:{port}?ttl=0"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m brace_tools.lcm_env",
        description="Check (and as root fix) the multicast route LCM udpm needs.",
    )
    parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        ensure_multicast_route()
    except LcmEnvError as e:
        print(f"brace: error: {e}", file=sys.stderr)
        return 1
    log.info("LCM multicast route for %s: ok", LCM_GROUP)
    return 0


if __name__ == "__main__":
    sys.exit(main())
