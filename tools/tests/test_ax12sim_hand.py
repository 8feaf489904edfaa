"""A hand guiding the arm: the control interface's `hand` command moves a joint whose torque is off
(a paired joint's two servos together), and a servo whose torque is on holds (simulated time)."""

import pytest
from ax12sim_helpers import make_bus

from brace_tools.ax12sim.control import handle


class _Sim:
    """What control.handle needs of the runner: the bus and a clock the test sets."""

    def __init__(self, bus) -> None:  # noqa: ANN001
        self.bus, self.t = bus, 0.0

    def now(self) -> float:
        return self.t


def _at(sim: _Sim, t: float, ident: int) -> dict:
    sim.t = t
    answer = handle(sim, {"cmd": "state", "id": ident})
    assert answer["ok"], answer
    return answer["servos"][0]


def test_a_hand_moves_a_free_joint_at_its_speed_and_lets_go_on_the_target() -> None:
    sim = _Sim(make_bus(ids=(1,)))
    assert handle(sim, {"cmd": "hand", "id": 1, "pos": 612, "speed": 100})["ok"]
    half = _at(sim, 0.5, 1)
    assert half["position"] == pytest.approx(562, abs=1) and half["hand"]
    assert half["present_speed"] > 0  # the servo reports the motion it feels
    done = _at(sim, 2.0, 1)
    assert done["position"] == pytest.approx(612, abs=1e-6) and not done["hand"]
    assert done["present_speed"] == 0 and done["torque_enable"] == 0


def test_a_servo_with_torque_on_refuses_the_hand_naming_the_fix() -> None:
    bus = make_bus(ids=(1,))
    sim = _Sim(bus)
    assert bus.servo(1).write(24, b"\x01") == 0  # torque on
    answer = handle(sim, {"cmd": "hand", "id": 1, "pos": 700})
    assert not answer["ok"] and "torque on" in answer["error"] and "TORQUE_OFF" in answer["error"]
    assert _at(sim, 1.0, 1)["position"] == pytest.approx(512)


def test_torque_coming_on_mid_move_makes_the_hand_let_go() -> None:
    bus = make_bus(ids=(1,))
    sim = _Sim(bus)
    assert handle(sim, {"cmd": "hand", "id": 1, "pos": 800, "speed": 100})["ok"]
    moved = _at(sim, 0.5, 1)["position"]
    assert bus.servo(1).write(30, int(moved).to_bytes(2, "little")) == 0  # goal where it is
    assert bus.servo(1).write(24, b"\x01") == 0
    held = _at(sim, 2.0, 1)
    assert not held["hand"] and held["position"] == pytest.approx(int(moved), abs=1)


def test_a_hand_moves_both_servos_of_a_paired_joint() -> None:
    bus = make_bus(ids=(2, 3))
    bus.couple(2, 3)
    sim = _Sim(bus)
    assert handle(sim, {"cmd": "hand", "id": 3, "pos": 411, "speed": 400})["ok"]
    b = _at(sim, 1.0, 3)
    a = _at(sim, 1.0, 2)
    assert b["position"] == pytest.approx(411, abs=1e-6)
    assert a["position"] + b["position"] == pytest.approx(1023)


@pytest.mark.parametrize(
    ("req", "says"),
    [
        ({"cmd": "hand", "id": 1}, "pos=N"),
        ({"cmd": "hand", "id": 1, "pos": 2000}, "0..1023"),
        ({"cmd": "hand", "id": 1, "pos": 500, "speed": 0}, "units/s"),
        ({"cmd": "hand", "id": 9, "pos": 500}, "no servo with ID 9"),
    ],
)
def test_bad_hand_requests_are_refused(req: dict, says: str) -> None:
    answer = handle(_Sim(make_bus(ids=(1,))), req)
    assert not answer["ok"] and says in answer["error"]
