"""Bus faults injected through the simulator's control socket mid-move (lost replies, corrupted
checksums, a servo unplugged, overload on one joint, low voltage): the time from injection to the
controller's report (controller_fault_t) and to motion stopped, what the report names, and recovery
after CLEAR_FAULTS."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from brace import command_t, controller_status_t

from ..ax12sim.control_client import SimControl
from ..emu import Emulator
from ..link.client import ControllerClient, fault_names
from .controller_setup import move_under_way, ready

S = controller_status_t
STILL_RAD_S = 0.05  # "motion stopped": every joint slower than this


@dataclass(frozen=True)
class BusFault:
    name: str
    inject: dict[str, Any]  # the simulator's {"cmd": "fault", ...} request (without "cmd")
    fault: int  # the FAULT_* bit the controller must report
    joint: int  # ... naming this joint (index) and its servo
    error_bits: int = 0  # AX-12 error bits that must be set in the report (0: none expected)

    @property
    def servo_id(self) -> int:
        return int(self.inject["id"])


BUS_FAULTS = (
    BusFault(
        "lost replies (servo 2 answers nothing)",
        {"id": 2, "kind": "drop", "prob": 1.0},
        S.FAULT_SERVO_MISSING,
        1,
    ),
    BusFault(
        "corrupted checksums (every reply of servo 2)",
        {"id": 2, "kind": "corrupt", "prob": 1.0},
        S.FAULT_BUS_TIMEOUT,
        1,
    ),
    BusFault("servo 4 unplugged mid-move", {"id": 4, "kind": "disconnect"}, S.FAULT_SERVO_MISSING, 3),
    BusFault(
        "overload on joint 3 (blocked mid-move)", {"id": 3, "kind": "block"}, S.FAULT_SERVO_ALARM, 2, 0x20
    ),
    BusFault(
        "low voltage (servo 1 supply 5.0 V)",
        {"id": 1, "kind": "voltage", "v": 5.0},
        S.FAULT_SERVO_ALARM,
        0,
        0x01,
    ),
)
MOVE = [0.8, -0.8, 0.8, -0.8, 0.8]


@dataclass
class BusResult:
    fault: BusFault
    ok: bool = False
    reason: str = ""
    report_s: float = float("nan")  # injection -> controller_fault_t at the host
    reaction_s: float = float("nan")  # injection -> first status in STOPPING or FAULT
    still_s: float = float("nan")  # injection -> first status with every answering joint still
    reported: Any = None  # the controller_fault_t
    final: controller_status_t | None = None
    recovered: bool = False


def measure_bus_fault(emu: Emulator, fault: BusFault, timeout_s: float = 6.0) -> BusResult:
    """Start a 3 s move, inject the fault mid-move, time the report and the stop, check what the
    controller said, then clear the fault in the simulator and CLEAR_FAULTS and move again."""
    res = BusResult(fault)
    sim = SimControl(emu.control_path)
    try:
        with ControllerClient.open(emu.link_path) as c:
            c.hello()
            ready(c)
            c.queue_segment(c.segment(MOVE, min_duration=3.0))
            c.command(command_t.START)
            c.wait_status(5.0, move_under_way)
            t0 = time.monotonic()

            def watch(st: controller_status_t) -> None:
                now = time.monotonic() - t0
                if st.state in (S.STATE_STOPPING, S.STATE_FAULT) and res.reaction_s != res.reaction_s:
                    res.reaction_s = now
                if (
                    st.faults & fault.fault
                    and st.state == S.STATE_FAULT
                    and res.still_s != res.still_s
                    and all(abs(st.velocity[i]) < STILL_RAD_S for i in range(st.num_joints) if st.servo_ok[i])
                ):
                    res.still_s = now

            c.on_status = watch
            sim(cmd="fault", **fault.inject)
            end = t0 + timeout_s
            while time.monotonic() < end and (res.reported is None or res.still_s != res.still_s):
                c.pump(0.005)
                if res.reported is None:
                    match = [f for f in c.faults if f.fault == fault.fault]
                    if match:
                        res.reported = match[0]
                        res.report_s = time.monotonic() - t0
            c.on_status = None
            res.final = c.status
            if res.reported is None:
                res.reason = (
                    f"no {fault_names(fault.fault)} reported within {timeout_s:g} s "
                    f"(reported: {[fault_names(f.fault) for f in c.faults]})"
                )
                return res
            f = res.reported
            if (
                f.joint != fault.joint
                or f.servo_id != fault.servo_id
                or (f.error_bits & fault.error_bits) != fault.error_bits
            ):
                res.reason = (
                    f"reported joint {f.joint} servo {f.servo_id} bits {f.error_bits:#x}, expected "
                    f"joint {fault.joint} servo {fault.servo_id} bits {fault.error_bits:#x}"
                )
                return res
            if res.still_s != res.still_s:
                res.reason = f"motion did not stop within {timeout_s:g} s"
                return res
            # recovery
            sim(cmd="clear", id=fault.servo_id)
            c.command(command_t.CLEAR_FAULTS)
            st = c.wait_status(3.0, lambda s: s.faults == 0 and all(s.servo_ok[: s.num_joints]))
            c.command(command_t.TORQUE_ON)
            back = c.run_segments([c.segment([0.0] * st.num_joints)], timeout_s=15.0, tolerance_rad=0.02)
            res.recovered = back.ok
            res.ok = back.ok
            res.reason = "recovered" if back.ok else f"no recovery after CLEAR_FAULTS: {back.reason}"
    finally:
        sim.close()
    return res
