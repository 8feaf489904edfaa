"""Fault injection effects on the bus (link faults) and the model (physical faults)."""

import pytest
from ax12sim_helpers import make_bus, send

from brace_tools.ax12sim.bus import packet
from brace_tools.ax12sim.faults import FaultError, apply_fault, parse_spec

PING = packet(1, 1)
OK = packet(1, 0)


def test_drop_count_drops_exactly_the_next_n_replies():
    bus = make_bus()
    apply_fault(bus.servo(1), "drop", {"count": 2})
    assert [send(bus, PING) for _ in range(3)] == [b"", b"", OK]
    assert bus.stats.dropped == 2


def test_dropped_reply_still_executes_the_instruction():
    bus = make_bus()
    apply_fault(bus.servo(1), "drop", {"count": 1})
    assert send(bus, packet(1, 3, bytes([25, 1]))) == b""
    assert bus.servo(1).get("LED") == 1


def test_drop_probability_drops_about_that_fraction():
    bus = make_bus(seed=7)
    apply_fault(bus.servo(1), "drop", {"prob": 0.3})
    answered = sum(1 for _ in range(2000) if send(bus, PING))
    assert 0.65 * 2000 < answered < 0.75 * 2000


def test_delay_postpones_the_reply():
    bus = make_bus()
    apply_fault(bus.servo(1), "delay", {"ms": 5, "count": 1})
    first, second = bus.feed(PING, 1.0), bus.feed(PING, 2.0)
    assert first[0].at == pytest.approx(1.005) and second[0].at == pytest.approx(2.0)


def test_corrupt_inverts_the_checksum():
    bus = make_bus()
    apply_fault(bus.servo(1), "corrupt", {"count": 1})
    assert send(bus, PING) == OK[:-1] + bytes([OK[-1] ^ 0xFF])
    assert send(bus, PING) == OK


def test_disconnected_servo_neither_answers_nor_executes():
    bus = make_bus(ids=(1, 2))
    apply_fault(bus.servo(1), "disconnect", {})
    assert send(bus, PING) == b""
    bus.feed(packet(0xFE, 3, bytes([25, 1])), 0.0)
    assert bus.servo(1).get("LED") == 0 and bus.servo(2).get("LED") == 1
    apply_fault(bus.servo(1), "reconnect", {})
    assert send(bus, PING) == OK


def test_low_voltage_fault_sets_the_input_voltage_bit_in_status():
    bus = make_bus()
    apply_fault(bus.servo(1), "voltage", {"v": 5.0})
    assert send(bus, PING) == packet(1, 0x01)
    apply_fault(bus.servo(1), "clear", {})
    assert send(bus, PING) == OK


def test_temperature_fault_sets_overheating_and_shuts_down_torque():
    bus = make_bus()
    apply_fault(bus.servo(1), "temperature", {"c": 80})
    assert send(bus, PING) == packet(1, 0x04)
    assert bus.servo(1).get("TORQUE_LIMIT") == 0


def test_bad_fault_requests_are_rejected_with_a_reason():
    s = make_bus().servo(1)
    with pytest.raises(FaultError, match="unknown fault kind"):
        apply_fault(s, "melt", {})
    with pytest.raises(FaultError, match="outside"):
        apply_fault(s, "drop", {"prob": 2})
    with pytest.raises(FaultError, match="not"):
        apply_fault(s, "block", {"where": 3})


def test_parse_spec_reads_id_and_parameters():
    assert parse_spec("3:prob=0.2,count=1") == ("3", {"prob": "0.2", "count": "1"})
    assert parse_spec("all") == ("all", {})
    with pytest.raises(FaultError):
        parse_spec("x:prob=1")
    with pytest.raises(FaultError):
        parse_spec("3:prob")


def test_delay_probability_delays_about_that_fraction():
    bus = make_bus(seed=3)
    apply_fault(bus.servo(1), "delay", {"ms": 2, "prob": 0.25})
    delayed = sum(1 for k in range(2000) if bus.feed(PING, float(k))[0].at > k)
    assert 0.2 * 2000 < delayed < 0.3 * 2000
