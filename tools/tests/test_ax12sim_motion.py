"""Motion, load, thermal model and alarms in simulated time (no wall clock)."""

import pytest

from brace_tools.ax12sim import motion
from brace_tools.ax12sim.control_table import load_table
from brace_tools.ax12sim.servo import Servo

T = load_table()
OVERLOAD, OVERHEAT, VOLTAGE = (T.errors[k] for k in ("OVERLOAD", "OVERHEATING", "INPUT_VOLTAGE"))


def w2(v: int) -> bytes:
    return v.to_bytes(2, "little")


def run(s: Servo, until: float, step: float = 0.01) -> None:
    t = s.last_t or 0.0
    while t < until - 1e-12:
        t = min(until, t + step)
        s.advance(t)


def moving_servo(speed: int, goal: int, start: float = 512.0) -> Servo:
    s = Servo(T, 1, position=start)
    s.advance(0.0)
    assert s.write(24, b"\x01") == 0
    assert s.write(32, w2(speed)) == 0
    assert s.write(30, w2(goal)) == 0
    return s


def test_joint_moves_at_commanded_speed_and_stops_on_goal():
    # speed 100 = 11.1 rpm = 66.6 deg/s = 227.3 units/s; 512 -> 800 is 288 units: 1.267 s
    s = moving_servo(100, 800)
    rate = 100 * 0.111 * 6 * 1024 / 300
    run(s, 0.5)
    assert s.get("PRESENT_POSITION") == pytest.approx(512 + 0.5 * rate, abs=1.5)
    assert s.get("MOVING") == 1
    assert s.get("PRESENT_SPEED") == pytest.approx(100, abs=1)  # CCW: no direction bit
    run(s, 288 / rate - 0.05)
    assert s.get("MOVING") == 1
    run(s, 288 / rate + 0.05)
    assert s.get("PRESENT_POSITION") == 800 and s.get("MOVING") == 0
    assert s.get("PRESENT_SPEED") == 0


def test_speed_zero_means_maximum_speed():
    s = moving_servo(0, 1000, start=0.0)
    max_rate = 1023 * 0.111 * 6 * 1024 / 300  # ~114 rpm
    run(s, 0.2)
    assert s.phys.position == pytest.approx(0.2 * max_rate, rel=0.01)


def test_clockwise_motion_sets_the_direction_bit_of_present_speed():
    s = moving_servo(200, 100)
    run(s, 0.1)
    assert s.get("PRESENT_SPEED") & 0x400 and s.get("PRESENT_SPEED") & 0x3FF == pytest.approx(200, abs=1)


def test_no_motion_without_torque_enable():
    s = Servo(T, 1)
    s.advance(0.0)
    s.write(30, w2(900))
    run(s, 1.0)
    assert s.get("PRESENT_POSITION") == 512


def test_blocked_joint_loads_up_trips_overload_and_shuts_down_torque():
    s = moving_servo(300, 900)
    s.phys.set_block(600)
    run(s, 0.5)
    assert s.get("PRESENT_POSITION") == 600
    assert s.get("PRESENT_LOAD") & 0x3FF >= 1000  # pushing CCW at full torque
    assert s.conditions() & OVERLOAD == 0
    run(s, 1.7)
    assert s.conditions() & OVERLOAD
    assert s.get("TORQUE_LIMIT") == 0  # default Shutdown includes overload
    run(s, 5.0)
    assert s.conditions() & OVERLOAD  # latched until Torque Limit is written
    assert s.get("PRESENT_LOAD") == 0
    s.phys.clear_block()
    assert s.write(34, w2(1023)) == 0
    run(s, 5.1)
    assert s.conditions() & OVERLOAD == 0
    run(s, 7.0)
    assert s.get("PRESENT_POSITION") == 900


def test_overload_without_shutdown_bit_follows_the_condition():
    s = moving_servo(300, 900)
    s.write(18, b"\x04")  # Shutdown: overheating only
    s.phys.set_block(600)
    run(s, 1.6)
    assert s.conditions() & OVERLOAD and s.get("TORQUE_LIMIT") == 1023
    s.phys.clear_block()
    run(s, 1.7)
    assert s.conditions() & OVERLOAD == 0


def test_low_torque_limit_stalls_against_friction():
    s = moving_servo(300, 900)
    s.write(34, w2(40))  # ~4 % < friction
    run(s, 0.5)
    assert s.get("PRESENT_POSITION") == 512


def test_pushing_heats_the_servo_until_overheating_shuts_it_down():
    s = moving_servo(300, 900)
    s.write(18, b"\x04")  # overheating only: no overload stop
    s.phys.set_block(600)
    t = 0.0
    while not s.conditions() & OVERHEAT and t < 300.0:
        t += 0.1
        s.advance(t)
    assert 20.0 < t < 120.0  # tens of seconds at full push
    assert s.get("PRESENT_TEMPERATURE") > 70 and s.get("TORQUE_LIMIT") == 0
    s.phys.clear_block()
    run(s, 600.0, step=1.0)  # cools toward ambient
    assert s.conditions() & OVERHEAT == 0
    assert s.get("TORQUE_LIMIT") == 0  # stays off until written
    assert s.write(34, w2(1023)) == 0
    run(s, 605.0)
    assert s.get("PRESENT_POSITION") == 900


def test_low_voltage_sets_input_voltage_error():
    s = Servo(T, 1)
    s.phys.voltage = 5.5
    s.advance(0.0)
    assert s.get("PRESENT_VOLTAGE") == 55 and s.conditions() & VOLTAGE
    s.phys.voltage = 12.0
    s.advance(0.1)
    assert s.conditions() & VOLTAGE == 0


def test_wheel_mode_turns_continuously():
    s = Servo(T, 1)
    s.advance(0.0)
    s.write(6, bytes(4))
    s.write(24, b"\x01")
    s.write(32, w2(512))  # ~50 % CCW
    run(s, 1.0)
    assert s.get("MOVING") == 1
    assert abs(s.phys.velocity) == pytest.approx(
        0.5 * motion.joint_speed_units_per_s(0, 0.111, 1023), rel=0.01
    )


def test_long_gap_is_integrated_in_bounded_steps():
    s = moving_servo(100, 800)
    s.advance(3600.0)  # an hour in one call: no hang
    assert s.get("PRESENT_POSITION") == 800
