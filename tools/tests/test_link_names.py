"""The names the link client prints come from their definitions: the generated LCM classes and the
AX-12 error bits of firmware/core/ax12_table.h."""

from brace import controller_status_t, link_ack_t
from brace_tools.ax12sim.control_table import load_table
from brace_tools.link.client import ACK_NAMES, FAULT_NAMES, STATE_NAMES, fault_names, servo_error_names


def test_every_ack_state_and_fault_constant_has_its_name() -> None:
    assert ACK_NAMES[link_ack_t.QUEUE_FULL] == "QUEUE_FULL"
    assert STATE_NAMES[controller_status_t.STATE_ESTOP] == "estop"
    assert (
        fault_names(controller_status_t.FAULT_WATCHDOG | controller_status_t.FAULT_LIMIT) == "watchdog,limit"
    )
    assert len(set(FAULT_NAMES.values())) == len(FAULT_NAMES)


def test_servo_error_names_follow_the_header_and_number_an_unknown_bit() -> None:
    table = load_table()
    for bit, name in table.error_names.items():
        assert servo_error_names(bit) == name
    assert servo_error_names(table.errors["OVERHEATING"] | table.errors["OVERLOAD"]) == "overheating,overload"
    assert servo_error_names(0x80) == "bit 7"
    assert servo_error_names(0) == "none"
