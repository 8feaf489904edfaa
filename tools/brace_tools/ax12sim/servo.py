"""One simulated AX-12: control table memory, write rules, REG_WRITE/ACTION, alarms.

Rules (ROBOTIS e-Manual, AX-12/AX-12A, protocol 1.0; where it is silent, the AX-12 user's manual):
- Power-on: EEPROM fields keep their values, RAM fields take their defaults, Goal Position starts at
  the present position and Torque Limit is copied from Max Torque.
- A write is checked whole before any byte is stored; any failure stores nothing and answers:
  Range Error for an address past the table, a reserved or read-only byte, half of a 2-byte field,
  a value outside the field's range, Moving Speed > 1023 in joint mode, or (Lock = 1) any byte
  outside Torque Enable..Torque Limit (AX-12 manual, example 20); Angle Limit Error for a Goal
  Position outside CW..CCW Angle Limit in joint mode.
- Alarm Shutdown: an error whose bit is set in Shutdown(18) sets Torque Limit to 0; the motor is
  free until Torque Limit is written non-zero (and drops again while the condition persists).
  Overload stays latched until that write when Shutdown covers it.
- Status packets report the errors of the instruction plus the present conditions
  (input voltage, overheating, overload).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from brace_tools.ax12sim import motion
from brace_tools.ax12sim.control_table import ControlTable
from brace_tools.ax12sim.faults import ServoFaults

if TYPE_CHECKING:
    from brace_tools.ax12sim.coupling import Coupling

DEFAULT_FIRMWARE_VERSION = 24  # the header leaves it to the servo; any AX-12A-like value will do


@dataclass
class Servo:
    table: ControlTable
    initial_id: int
    position: float = 512.0
    firmware_version: int = DEFAULT_FIRMWARE_VERSION
    ambient: float = 32.0
    voltage: float = 12.0
    mem: bytearray = field(init=False)
    phys: motion.Physics = field(init=False)
    faults: ServoFaults = field(default_factory=ServoFaults)
    registered: tuple[int, bytes] | None = field(init=False, default=None)
    overload_latched: bool = field(init=False, default=False)
    alarm_led: bool = field(init=False, default=False)
    last_t: float | None = field(init=False, default=None)
    coupling: Coupling | None = field(init=False, default=None)  # a paired joint: it moves both servos

    def __post_init__(self) -> None:
        t = self.table
        self._err = t.errors
        self._condition_bits = t.errors["INPUT_VOLTAGE"] | t.errors["OVERHEATING"] | t.errors["OVERLOAD"]
        self.phys = motion.Physics(
            position=float(self.position),
            temperature=self.ambient,
            ambient=self.ambient,
            voltage=self.voltage,
        )
        self.mem = bytearray(t.end)
        self._load_eeprom_defaults()
        self._set("ID", self.initial_id)
        self.power_on()

    # ---- raw memory -------------------------------------------------------------------------
    def get(self, name: str) -> int:
        f = self.table.field(name)
        return int.from_bytes(self.mem[f.addr : f.end], "little")

    def _set(self, name: str, value: int) -> None:
        f = self.table.field(name)
        self.mem[f.addr : f.end] = int(value).to_bytes(f.size, "little")

    @property
    def id(self) -> int:
        return self.get("ID")

    def _load_eeprom_defaults(self) -> None:
        for f in self.table.fields:
            if f.eeprom and f.default is not None:
                self._set(f.name, f.default)
        self._set("FIRMWARE_VERSION", self.firmware_version)

    def power_on(self) -> None:
        """RAM to its power-on state (EEPROM kept): what a power cycle does."""
        for f in self.table.fields:
            if not f.eeprom:
                self._set(f.name, f.default if f.default is not None else 0)
        self.registered = None
        self.overload_latched = False
        self.alarm_led = False
        self.phys.stall_time = 0.0
        self._update_present()
        self._set("GOAL_POSITION", self.get("PRESENT_POSITION"))
        self._set("TORQUE_LIMIT", self.get("MAX_TORQUE"))

    def factory_reset(self) -> None:
        """RESET instruction: EEPROM back to factory values (ID 1), then a restart."""
        self._load_eeprom_defaults()
        self.power_on()

    # ---- modes and settings -----------------------------------------------------------------
    def wheel_mode(self, mem: bytes | bytearray | None = None) -> bool:
        m = self.mem if mem is None else mem
        cw, ccw = self.table.field("CW_ANGLE_LIMIT"), self.table.field("CCW_ANGLE_LIMIT")
        return (
            int.from_bytes(m[cw.addr : cw.end], "little") == 0
            and int.from_bytes(m[ccw.addr : ccw.end], "little") == 0
        )

    def return_delay_s(self) -> float:
        return self.get("RETURN_DELAY_TIME") * self.table.const("RETURN_DELAY_US_PER_UNIT") * 1e-6

    def baud_bps(self) -> float:
        return 2_000_000.0 / (self.get("BAUD_RATE") + 1)

    def replies_to(self, instruction: int) -> bool:
        """Status Return Level: 0 = PING only, 1 = PING and READ, 2 = every instruction."""
        level = self.get("STATUS_RETURN_LEVEL")
        inst = self.table.instructions
        if instruction == inst["PING"]:
            return True
        if instruction == inst["READ"]:
            return level >= 1
        return level >= 2

    # ---- model ------------------------------------------------------------------------------
    def command(self) -> motion.Command:
        t = self.table
        speed_max = t.iconst("SPEED_MAX")
        rpm = t.const("RPM_PER_SPEED_UNIT")
        tl = self.get("TORQUE_LIMIT")
        wheel = self.wheel_mode()
        speed_reg = self.get("MOVING_SPEED")
        if wheel:
            frac = (speed_reg & 0x3FF) / speed_max
            speed = -frac if speed_reg & t.iconst("LOAD_DIRECTION_BIT") else frac
        else:
            speed = motion.joint_speed_units_per_s(speed_reg, rpm, speed_max)
        goal = self.get("GOAL_POSITION")
        slope_reg = self.get("CCW_COMPLIANCE_SLOPE" if goal >= self.phys.position else "CW_COMPLIANCE_SLOPE")
        margin_reg = self.get(
            "CCW_COMPLIANCE_MARGIN" if goal >= self.phys.position else "CW_COMPLIANCE_MARGIN"
        )
        return motion.Command(
            torque_on=self.get("TORQUE_ENABLE") == 1 and tl > 0,
            torque_limit=tl / t.field("TORQUE_LIMIT").hi,
            wheel_mode=wheel,
            goal=float(goal),
            speed=speed,
            max_speed=motion.joint_speed_units_per_s(0, rpm, speed_max),
            margin=float(margin_reg),
            slope=float(slope_reg),
            punch=min(1.0, self.get("PUNCH") / t.field("PUNCH").hi),
        )

    @property
    def coupled(self) -> bool:
        return self.coupling is not None

    def advance(self, now: float) -> None:
        """Run the physics up to `now` (seconds, monotonic) and refresh the present values (a coupled
        servo's with its partner's: they are one joint)."""
        if self.coupling is not None:
            self.coupling.advance(now)
            return
        if self.last_t is None:
            self.last_t = now
        dt = now - self.last_t
        self.last_t = now
        if dt > 0:
            motion.advance(self.phys, self.command(), dt)
        self.refresh_present()

    def refresh_present(self) -> None:
        """Present values and alarm conditions from the physics (after it was advanced)."""
        self._update_present()
        self._apply_conditions()

    def _encode_signed(self, magnitude: float, negative: bool) -> int:
        m = min(self.table.iconst("SPEED_MAX"), int(round(abs(magnitude))))
        return m | (self.table.iconst("LOAD_DIRECTION_BIT") if negative and m else 0)

    def _update_present(self) -> None:
        p, t = self.phys, self.table
        self._set("PRESENT_POSITION", min(t.iconst("POSITION_MAX"), max(0, int(round(p.position)))))
        if self.wheel_mode():
            speed_mag = (
                abs(p.velocity)
                / max(
                    1e-9,
                    motion.joint_speed_units_per_s(0, t.const("RPM_PER_SPEED_UNIT"), t.iconst("SPEED_MAX")),
                )
                * t.iconst("SPEED_MAX")
            )
        else:
            speed_mag = abs(p.velocity) / (t.const("RPM_PER_SPEED_UNIT") * motion.UNITS_PER_S_PER_RPM)
        # Present Speed/Load: bit 10 set = clockwise (decreasing position)
        self._set("PRESENT_SPEED", self._encode_signed(speed_mag, p.velocity < 0))
        self._set("PRESENT_LOAD", self._encode_signed(abs(p.load) * t.iconst("SPEED_MAX"), p.load < 0))
        self._set("PRESENT_VOLTAGE", max(0, min(255, int(round(p.voltage * 10)))))
        self._set("PRESENT_TEMPERATURE", max(0, min(255, int(round(p.temperature)))))
        self._set("MOVING", 1 if p.moving else 0)

    def conditions(self) -> int:
        """The error bits of present conditions (what every status packet carries)."""
        e = self._err
        bits = 0
        v = self.get("PRESENT_VOLTAGE")
        if not self.get("MIN_VOLTAGE_LIMIT") <= v <= self.get("MAX_VOLTAGE_LIMIT"):
            bits |= e["INPUT_VOLTAGE"]
        if self.get("PRESENT_TEMPERATURE") > self.get("TEMPERATURE_LIMIT"):
            bits |= e["OVERHEATING"]
        if self.overload_latched:
            bits |= e["OVERLOAD"]
        return bits

    def _apply_conditions(self) -> None:
        shutdown = self.get("SHUTDOWN")
        tripped = self.phys.stall_time >= motion.OVERLOAD_TRIP_S
        if tripped:
            self.overload_latched = True
        elif not shutdown & self._err["OVERLOAD"]:
            self.overload_latched = False  # not latched by Alarm Shutdown: follows the condition
        self.note_errors(self.conditions())

    def note_errors(self, bits: int) -> None:
        """Alarm LED and Alarm Shutdown for errors that just occurred."""
        if bits & self.get("ALARM_LED"):
            self.alarm_led = True
        if bits & self.get("SHUTDOWN"):
            self._set("TORQUE_LIMIT", 0)

    # ---- instructions -----------------------------------------------------------------------
    def check_write(self, addr: int, data: bytes) -> int:
        """Error bits a WRITE of `data` at `addr` would raise (0: it would be stored)."""
        t, rng = self.table, self._err["RANGE"]
        n = len(data)
        if n == 0 or addr < 0 or addr + n > t.end:
            return rng
        if self.get("LOCK"):
            lo = t.field("TORQUE_ENABLE").addr
            hi = t.field("TORQUE_LIMIT").end
            if addr < lo or addr + n > hi:
                return rng
        after = bytearray(self.mem)
        after[addr : addr + n] = data
        i, written = addr, []
        while i < addr + n:
            f = t.field_at(i)
            if f is None or not f.writable or f.addr != i or f.end > addr + n:
                return rng
            if not f.lo <= int.from_bytes(after[f.addr : f.end], "little") <= f.hi:
                return rng
            written.append(f.name)
            i = f.end
        wheel = self.wheel_mode(after)

        def value(name: str) -> int:
            f = t.field(name)
            return int.from_bytes(after[f.addr : f.end], "little")

        if "MOVING_SPEED" in written and not wheel and value("MOVING_SPEED") > t.iconst("SPEED_MAX"):
            return rng
        if "GOAL_POSITION" in written and not wheel:
            if not value("CW_ANGLE_LIMIT") <= value("GOAL_POSITION") <= value("CCW_ANGLE_LIMIT"):
                return self._err["ANGLE_LIMIT"]
        return 0

    def write(self, addr: int, data: bytes) -> int:
        """WRITE: store if allowed; returns the instruction's error bits."""
        err = self.check_write(addr, data)
        if err:
            self.note_errors(err)
            return err
        self.mem[addr : addr + len(data)] = data
        tl = self.table.field("TORQUE_LIMIT")
        if addr <= tl.addr < addr + len(data) and self.get("TORQUE_LIMIT") > 0:
            self.overload_latched = False
            self.phys.stall_time = 0.0
        return 0

    def read(self, addr: int, length: int) -> tuple[int, bytes]:
        if length <= 0 or addr < 0 or addr + length > self.table.end:
            err = self._err["RANGE"]
            self.note_errors(err)
            return err, b""
        return 0, bytes(self.mem[addr : addr + length])

    def reg_write(self, addr: int, data: bytes) -> int:
        err = self.check_write(addr, data)
        if err:
            self.note_errors(err)
            return err
        self.registered = (addr, bytes(data))
        self._set("REGISTERED", 1)
        return 0

    def action(self) -> int:
        if self.registered is None:
            err = self._err["INSTRUCTION"]
            self.note_errors(err)
            return err
        addr, data = self.registered
        self.registered = None
        self._set("REGISTERED", 0)
        return self.write(addr, data)

    # ---- tests and the control interface ----------------------------------------------------
    def state(self) -> dict[str, object]:
        p = self.phys
        return {
            "id": self.id,
            "position": round(p.position, 3),
            "goal": self.get("GOAL_POSITION"),
            "moving_speed": self.get("MOVING_SPEED"),
            "present_speed": self.get("PRESENT_SPEED"),
            "present_load": self.get("PRESENT_LOAD"),
            "temperature": round(p.temperature, 2),
            "voltage": p.voltage,
            "torque_enable": self.get("TORQUE_ENABLE"),
            "torque_limit": self.get("TORQUE_LIMIT"),
            "moving": self.get("MOVING"),
            "errors": self.conditions(),
            "registered": self.get("REGISTERED"),
            "locked": self.get("LOCK"),
            "alarm_led": self.alarm_led,
            "coupled": self.coupled,
            "blocked": p.block is not None,
            "hand": p.hand is not None or (self.coupling is not None and self.coupling.hand is not None),
            "block_position": p.block,
            "wheel_mode": self.wheel_mode(),
            "faults": self.faults.describe(),
        }
