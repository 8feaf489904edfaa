"""Control table rules of one simulated servo (defaults, write checks, REG_WRITE, alarms)."""

from brace_tools.ax12sim.control_table import load_table
from brace_tools.ax12sim.servo import Servo

T = load_table()
RANGE, ANGLE, INSTR = T.errors["RANGE"], T.errors["ANGLE_LIMIT"], T.errors["INSTRUCTION"]


def servo(**kw) -> Servo:
    return Servo(T, 1, **kw)


def test_power_on_goal_is_present_position_and_torque_limit_is_max_torque():
    s = servo(position=300.0)
    assert s.get("PRESENT_POSITION") == 300 and s.get("GOAL_POSITION") == 300
    assert s.get("TORQUE_LIMIT") == s.get("MAX_TORQUE") == 1023
    assert s.get("MODEL_NUMBER") == 12 and s.get("TORQUE_ENABLE") == 0


def test_max_torque_takes_effect_in_torque_limit_only_after_power_cycle():
    s = servo()
    assert s.write(14, (511).to_bytes(2, "little")) == 0
    assert s.get("TORQUE_LIMIT") == 1023
    s.power_on()
    assert s.get("TORQUE_LIMIT") == 511


def test_write_to_read_only_field_is_a_range_error_and_stores_nothing():
    s = servo()
    before = bytes(s.mem)
    assert s.write(36, b"\x00\x01") == RANGE  # Present Position
    assert s.write(0, b"\x0d\x00") == RANGE  # Model Number
    assert s.write(44, b"\x01") == RANGE  # Registered
    assert bytes(s.mem) == before


def test_write_to_reserved_address_is_a_range_error():
    s = servo()
    assert s.write(10, b"\x00") == RANGE
    assert s.write(19, b"\x00") == RANGE


def test_write_of_half_a_two_byte_field_is_a_range_error():
    s = servo()
    assert s.write(30, b"\x10") == RANGE
    assert s.write(31, b"\x01") == RANGE


def test_write_out_of_field_range_is_a_range_error():
    s = servo()
    assert s.write(3, b"\xfe") == RANGE  # ID 254
    assert s.write(16, b"\x03") == RANGE  # Status Return Level 3
    assert s.write(34, (1024).to_bytes(2, "little")) == RANGE
    assert s.write(32, (1024).to_bytes(2, "little")) == RANGE  # joint mode: speed <= 1023


def test_multi_field_write_is_checked_whole():
    s = servo()
    data = (600).to_bytes(2, "little") + (2000).to_bytes(2, "little")  # goal ok, speed bad
    assert s.write(30, data) == RANGE
    assert s.get("GOAL_POSITION") == 512


def test_goal_outside_angle_limits_is_an_angle_limit_error():
    s = servo()
    assert s.write(6, (200).to_bytes(2, "little") + (800).to_bytes(2, "little")) == 0
    assert s.write(30, (900).to_bytes(2, "little")) == ANGLE
    assert s.get("GOAL_POSITION") == 512
    assert s.write(30, (800).to_bytes(2, "little")) == 0


def test_wheel_mode_accepts_speed_with_direction_bit():
    s = servo()
    assert s.write(6, bytes(4)) == 0
    assert s.wheel_mode()
    assert s.write(32, (1024 + 300).to_bytes(2, "little")) == 0


def test_reg_write_with_an_error_is_not_registered():
    s = servo()
    assert s.reg_write(36, b"\x00\x00") == RANGE
    assert s.get("REGISTERED") == 0 and s.action() == INSTR


def test_reset_restores_factory_eeprom_and_id_1():
    s = Servo(T, 7)
    s.write(5, b"\x00")
    s.factory_reset()
    assert s.id == 1 and s.get("RETURN_DELAY_TIME") == 250


def test_range_error_triggers_shutdown_only_if_its_bit_is_set():
    s = servo()
    s.write(36, b"\x00\x00")
    assert s.get("TORQUE_LIMIT") == 1023  # default Shutdown 36: not Range
    s.write(18, bytes([36 | RANGE]))
    s.write(36, b"\x00\x00")
    assert s.get("TORQUE_LIMIT") == 0


def test_status_return_level_and_return_delay_come_from_the_table():
    s = servo()
    assert abs(s.return_delay_s() - 500e-6) < 1e-12
    assert s.replies_to(T.instructions["WRITE"])
    s.write(16, b"\x00")
    assert s.replies_to(T.instructions["PING"]) and not s.replies_to(T.instructions["READ"])
