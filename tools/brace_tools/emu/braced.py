"""braced on an emulated controller: its command line, with the emulated controller's watchdog in
place of the arm file's (which is the board's)."""

from __future__ import annotations

from pathlib import Path

from .. import paths
from .launcher import EMULATED_WATCHDOG_MS

BRACED = paths.HOST_BUILD / "braced"


def braced_command(port: str, url: str, arm: Path) -> list[str]:
    """braced on the emulated controller's link `port`, LCM on `url`, the arm file `arm`."""
    return [
        str(BRACED),
        "--port",
        port,
        "--lcm-url",
        url,
        "--arm",
        str(arm),
        "--watchdog-ms",
        str(EMULATED_WATCHDOG_MS),
    ]
