"""Process faults on the controller side: the host killed mid-move (the firmware's watchdog stops the
arm within its configured time) and the controller restarted mid-move (the host client learns of it:
a RESET answer, then a new boot_id, and nothing of the old plan runs)."""

from __future__ import annotations

import pytest

from brace import controller_status_t as S
from brace_tools.emu import Emulator
from brace_tools.harness.process_faults import measure_controller_restart, measure_host_killed

# stop plan from full speed with the stock limits (~0.2 s) + the keepalive period + telemetry jitter
STOP_BUDGET_S = 0.6


@pytest.mark.parametrize("watchdog_ms", [200, 500])
def test_host_killed_mid_move_watchdog_stops_the_arm_within_its_configured_time(watchdog_ms: int) -> None:
    with Emulator("native") as emu:
        r = measure_host_killed(emu, watchdog_ms)
    assert r.still_s == r.still_s, r.reason
    assert r.faults & S.FAULT_WATCHDOG, r.reason
    # not before the watchdog (less the up to 50 ms since the host's last keepalive), and soon after it
    assert watchdog_ms / 1000 - 0.06 <= r.still_s <= watchdog_ms / 1000 + STOP_BUDGET_S, r.still_s
    assert r.short_of_target_rad > 0.3  # it stopped; it did not finish the 4 s move
    print(f"\nwatchdog {watchdog_ms} ms: servos at rest {r.still_s * 1e3:.0f} ms after the host was killed")


def test_controller_restart_mid_move_is_detected_by_the_host_and_the_plan_is_not_resumed() -> None:
    with Emulator("native") as emu:
        r = measure_controller_restart(emu)
    assert r.detect_s == r.detect_s, r.reason
    assert "reset" in r.how  # PEER_RESET: the new controller has no session
    assert r.detect_s < 1.0
    assert r.boot_ids[0] != r.boot_ids[1]  # and the next hello names another boot
    after = r.after
    assert after.state == S.STATE_IDLE and after.queue_depth == 0 and after.segments_done == 0
    assert after.active_segment == -1
    print(f"\ncontroller restart: host told after {r.detect_s * 1e3:.0f} ms ({r.how})")
