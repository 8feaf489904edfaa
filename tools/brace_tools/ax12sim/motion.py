"""Motion, load and thermal model of one AX-12 in simulated time (pure: no clock, no I/O).

Units: position in control-table units (0..1023 = 0..300 degrees, increasing = counter-clockwise),
velocity in units/s (positive = CCW), load and torque as fractions of the maximum torque (signed,
positive = CCW), temperature in degrees C, time in seconds.

What is modelled (numbers chosen for a plausible AX-12A, not taken from a datasheet curve):
- Joint mode: the joint moves toward the goal at the commanded speed (0.111 rpm per Moving Speed
  unit, 0 = the maximum, 1023 units = about 114 rpm) and stops exactly on the goal.
- Wheel mode (both angle limits 0): the output fraction drives the joint at that fraction of the
  maximum speed; position wraps at 1024.
- A block (an obstacle at a position) stops the joint there; the motor then pushes with a torque that
  grows with the remaining error (compliance margin, slope and punch), capped by Torque Limit. If the
  torque limit is below the friction of free motion the joint stalls as if blocked.
- Temperature rises with the square of the output torque and relaxes to ambient (first order).
- A stall at the torque limit lasting OVERLOAD_TRIP_S is an overload.
- A hand (Physics.hand) moves a joint whose torque is off toward a position at its own speed, as a
  user guiding the arm does; a servo whose torque comes on holds, and the hand lets go.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

UNITS_PER_DEGREE = 1024.0 / 300.0
UNITS_PER_S_PER_RPM = 360.0 / 60.0 * UNITS_PER_DEGREE  # 20.48
FREE_MOTION_LOAD = 0.08  # fraction of max torque needed to move freely (friction)
HEAT_C_PER_S = 1.0  # heating rate at 100 % output
COOL_TAU_S = 120.0  # thermal time constant toward ambient
OVERLOAD_TRIP_S = 1.0  # stall at the torque limit for this long -> overload
MAX_SUBSTEP_S = 0.005  # integration step
MAX_SUBSTEPS = 4000  # bound per advance (20 s); a longer gap is integrated in big steps


@dataclass
class Physics:
    """The physical state of one servo (what a real one would measure)."""

    position: float = 512.0
    velocity: float = 0.0
    load: float = 0.0
    temperature: float = 32.0
    ambient: float = 32.0
    voltage: float = 12.0
    stall_time: float = 0.0
    block: float | None = None  # obstacle position, or None
    block_side: int = 0  # side of the obstacle the joint is on: -1 below, +1 above, 0 frozen
    moving: bool = False
    hand: tuple[float, float] | None = None  # a hand moving the joint: (target units, units/s)

    def set_block(self, position: float | None) -> None:
        """Put an obstacle at `position` (None: freeze the joint where it is)."""
        if position is None:
            self.block, self.block_side = self.position, 0
        else:
            self.block = float(position)
            self.block_side = 0 if self.position == position else (-1 if self.position < position else 1)

    def clear_block(self) -> None:
        self.block, self.block_side = None, 0


@dataclass(frozen=True)
class Command:
    """What the control table asks of the motor for this step."""

    torque_on: bool  # Torque Enable = 1 and Torque Limit > 0
    torque_limit: float  # 0..1 of max torque
    wheel_mode: bool
    goal: float  # joint mode target (units)
    speed: float  # joint mode: units/s (> 0); wheel mode: signed output fraction -1..1
    max_speed: float  # no-load speed at full output (units/s), for wheel mode
    margin: float  # compliance margin (units)
    slope: float  # compliance slope (units from margin to full torque)
    punch: float  # 0..1 minimum output once outside the margin


def joint_speed_units_per_s(moving_speed: int, rpm_per_unit: float, speed_max: int) -> float:
    """Joint mode Moving Speed register -> units/s; 0 means the maximum (speed_max units)."""
    units = moving_speed if 0 < moving_speed <= speed_max else speed_max
    return units * rpm_per_unit * UNITS_PER_S_PER_RPM


def _blocked_target(p: Physics, new: float) -> tuple[float, bool]:
    """Clip a move p.position -> new at the obstacle; returns (position, was_blocked)."""
    if p.block is None or new == p.position:
        return new, False
    if p.block_side == 0:
        return p.position, True
    if p.block_side < 0 and new > p.block:
        return p.block, True
    if p.block_side > 0 and new < p.block:
        return p.block, True
    return new, False


def push_torque(error: float, cmd: Command) -> float:
    """Demanded output (0..1, may exceed the limit) for a remaining position error (units)."""
    e = abs(error) - cmd.margin
    if e <= 0:
        return 0.0
    return min(1.0, cmd.punch + e / max(cmd.slope, 1.0) * (1.0 - cmd.punch))


def hand_step(
    x: float, hand: tuple[float, float], dt: float
) -> tuple[float, float, tuple[float, float] | None]:
    """(velocity, position, hand left) after a hand moved a free joint at x for dt seconds."""
    target, speed = hand
    move = max(-speed * dt, min(speed * dt, target - x))
    return move / dt, x + move, (None if abs(target - x - move) < 1e-9 else hand)


def _step(p: Physics, cmd: Command, dt: float) -> None:
    out = 0.0
    saturated_stall = False
    if cmd.torque_on:
        p.hand = None  # the servo holds: the hand lets go
    if not cmd.torque_on:
        p.velocity, p.load, p.moving = 0.0, 0.0, False
        if p.hand is not None:
            p.velocity, p.position, p.hand = hand_step(p.position, p.hand, dt)
    elif cmd.wheel_mode:
        drive = max(-1.0, min(1.0, cmd.speed))
        out = min(abs(drive), cmd.torque_limit)
        direction = math.copysign(1.0, drive) if drive else 0.0
        stalled = out < FREE_MOTION_LOAD and out > 0
        new = p.position if stalled else p.position + direction * out * cmd.max_speed * dt
        new, blocked = _blocked_target(p, new)
        p.velocity = (new - p.position) / dt
        p.position = new % 1024.0
        p.moving = out > 0
        p.load = direction * out
        saturated_stall = (blocked or stalled) and abs(drive) >= cmd.torque_limit
    else:
        error = cmd.goal - p.position
        if abs(error) < 1e-9:
            p.velocity, p.load, p.moving = 0.0, 0.0, False
            p.position = cmd.goal
        else:
            direction = math.copysign(1.0, error)
            weak = cmd.torque_limit < FREE_MOTION_LOAD
            step = 0.0 if weak else min(abs(error), cmd.speed * dt)
            new, blocked = _blocked_target(p, p.position + direction * step)
            p.velocity = (new - p.position) / dt
            p.position = new
            p.moving = True
            if blocked or weak:
                demand = push_torque(cmd.goal - new, cmd)
                out = min(demand, cmd.torque_limit)
                saturated_stall = demand >= cmd.torque_limit and demand > 0
            else:
                out = min(FREE_MOTION_LOAD, cmd.torque_limit)
            p.load = direction * out
    p.stall_time = p.stall_time + dt if saturated_stall else 0.0
    p.temperature += (HEAT_C_PER_S * out * out - (p.temperature - p.ambient) / COOL_TAU_S) * dt


def advance(p: Physics, cmd: Command, dt: float) -> None:
    """Advance the physics by dt seconds under a constant command (in bounded sub-steps)."""
    if dt <= 0:
        return
    n = min(MAX_SUBSTEPS, max(1, math.ceil(dt / MAX_SUBSTEP_S)))
    h = dt / n
    for _ in range(n):
        _step(p, cmd, h)
