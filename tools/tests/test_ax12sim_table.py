"""The control table is parsed from firmware/core/ax12_table.h (the one source of truth)."""

import pytest

from brace_tools.ax12sim.control_table import TableError, load_table, parse_header


def test_table_has_every_emanual_field_at_its_address():
    t = load_table()
    # Addresses and sizes of the AX-12A e-Manual control table.
    expected = {
        "MODEL_NUMBER": (0, 2),
        "FIRMWARE_VERSION": (2, 1),
        "ID": (3, 1),
        "BAUD_RATE": (4, 1),
        "RETURN_DELAY_TIME": (5, 1),
        "CW_ANGLE_LIMIT": (6, 2),
        "CCW_ANGLE_LIMIT": (8, 2),
        "TEMPERATURE_LIMIT": (11, 1),
        "MIN_VOLTAGE_LIMIT": (12, 1),
        "MAX_VOLTAGE_LIMIT": (13, 1),
        "MAX_TORQUE": (14, 2),
        "STATUS_RETURN_LEVEL": (16, 1),
        "ALARM_LED": (17, 1),
        "SHUTDOWN": (18, 1),
        "TORQUE_ENABLE": (24, 1),
        "LED": (25, 1),
        "CW_COMPLIANCE_MARGIN": (26, 1),
        "CCW_COMPLIANCE_MARGIN": (27, 1),
        "CW_COMPLIANCE_SLOPE": (28, 1),
        "CCW_COMPLIANCE_SLOPE": (29, 1),
        "GOAL_POSITION": (30, 2),
        "MOVING_SPEED": (32, 2),
        "TORQUE_LIMIT": (34, 2),
        "PRESENT_POSITION": (36, 2),
        "PRESENT_SPEED": (38, 2),
        "PRESENT_LOAD": (40, 2),
        "PRESENT_VOLTAGE": (42, 1),
        "PRESENT_TEMPERATURE": (43, 1),
        "REGISTERED": (44, 1),
        "MOVING": (46, 1),
        "LOCK": (47, 1),
        "PUNCH": (48, 2),
    }
    assert {f.name: (f.addr, f.size) for f in t.fields} == expected
    assert t.end == 50


def test_table_defaults_are_the_emanual_initial_values():
    t = load_table()
    d = {f.name: f.default for f in t.fields}
    assert (d["MODEL_NUMBER"], d["ID"], d["BAUD_RATE"], d["RETURN_DELAY_TIME"]) == (12, 1, 1, 250)
    assert (d["CW_ANGLE_LIMIT"], d["CCW_ANGLE_LIMIT"], d["TEMPERATURE_LIMIT"]) == (0, 1023, 70)
    assert (d["MIN_VOLTAGE_LIMIT"], d["MAX_VOLTAGE_LIMIT"], d["MAX_TORQUE"]) == (60, 140, 1023)
    assert (d["STATUS_RETURN_LEVEL"], d["ALARM_LED"], d["SHUTDOWN"]) == (2, 36, 36)
    assert (d["CW_COMPLIANCE_MARGIN"], d["CW_COMPLIANCE_SLOPE"], d["PUNCH"]) == (1, 32, 32)
    assert d["GOAL_POSITION"] is None and d["TORQUE_LIMIT"] is None


def test_table_instructions_and_error_bits_come_from_the_header():
    t = load_table()
    assert t.instructions == {
        "PING": 1,
        "READ": 2,
        "WRITE": 3,
        "REG_WRITE": 4,
        "ACTION": 5,
        "RESET": 6,
        "SYNC_WRITE": 0x83,
    }
    assert t.errors == {
        "INPUT_VOLTAGE": 1,
        "ANGLE_LIMIT": 2,
        "OVERHEATING": 4,
        "RANGE": 8,
        "CHECKSUM": 16,
        "OVERLOAD": 32,
        "INSTRUCTION": 64,
    }
    assert t.const("RPM_PER_SPEED_UNIT") == pytest.approx(0.111)
    assert t.iconst("BROADCAST_ID") == 0xFE


def test_every_error_bit_has_its_name_from_the_header():
    t = load_table()
    assert sorted(t.error_names) == sorted(t.errors.values())
    assert t.error_names[t.errors["OVERLOAD"]] == "overload"
    assert t.error_names[t.errors["INPUT_VOLTAGE"]] == "input voltage"
    assert all(name for name in t.error_names.values())


def test_parse_header_rejects_overlapping_rows():
    text = (
        "#define AX12_CONTROL_TABLE(X) \\\n"
        "    X(A, 0, 2, R, EEPROM, 0, 0, 0) \\\n"
        "    X(B, 1, 1, RW, EEPROM, 0, 0, 1)\n"
        "enum { AX12_TABLE_END = 50 };\n"
    )
    with pytest.raises(TableError, match="overlaps"):
        parse_header(text)


def test_parse_header_rejects_a_header_without_the_macro():
    with pytest.raises(TableError, match="AX12_CONTROL_TABLE"):
        parse_header("#define AX12_INST_PING 0x01\n")
