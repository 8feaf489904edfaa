"""Bus faults through the simulator's control socket, mid-move: lost replies, corrupted checksums, a
servo unplugged, overload on one joint, low voltage. Each stops the motion, is reported over the link
(controller_fault_t with the servo and the cause), and the arm moves again after the fault is gone
and CLEAR_FAULTS. Times from injection to report and to rest are printed (and benchmarked)."""

from __future__ import annotations

import pytest
from conftest import start_emulator

from brace_tools.harness.bus_faults import BUS_FAULTS, BusFault, measure_bus_fault
from brace_tools.link.client import fault_names


@pytest.mark.parametrize("fault", BUS_FAULTS, ids=lambda f: f.name.split(" (")[0].replace(" ", "_"))
def test_bus_fault_stops_motion_is_reported_with_servo_and_cause_and_clears(
    variant: str, fault: BusFault
) -> None:
    emu = start_emulator(variant)
    try:
        r = measure_bus_fault(emu, fault)
    finally:
        emu.stop()
    assert r.reported is not None, r.reason
    assert r.reported.servo_id == fault.servo_id and r.reported.joint == fault.joint, r.reason
    assert r.still_s == r.still_s, r.reason
    assert r.reaction_s <= r.still_s
    assert r.ok, r.reason
    print(
        f"\n{variant} {fault.name}: {fault_names(r.reported.fault)} reported {r.report_s * 1e3:.0f} ms, "
        f"stopping {r.reaction_s * 1e3:.0f} ms, still {r.still_s * 1e3:.0f} ms after injection"
    )
