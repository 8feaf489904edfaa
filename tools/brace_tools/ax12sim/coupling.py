"""Two AX-12s rigidly coupled on one joint, mounted mirrored (a paired joint's servos).

The joint is one body: the raw positions of the two servos always add up to the coupling's `total`
(1023 when both read 511.5 at the same joint angle; a horn that slips on its spline shifts it).
Each servo pushes toward its own goal with the torque its compliance asks for (margin, slope,
punch: motion.push_torque), capped by its Torque Limit. The joint goes where the two torques
balance, at the slower servo's moving speed; while they push against each other each carries the
load its own error demands. A servo that demands its full torque limit and cannot get there stalls;
after motion.OVERLOAD_TRIP_S its Overload bit is set and, Alarm Shutdown permitting, its Torque
Limit drops to 0 (servo.Servo._apply_conditions), after which the other servo takes the joint to its
own goal.

What follows the ROBOTIS e-Manual (AX-12/AX-12A): the Overload error is "when the current load
cannot be controlled with the set maximum torque"; Alarm Shutdown turns the torque off on the
errors it covers and keeps it off after the condition clears, until Torque Limit is written again.
Where the manual is silent (how long a stall lasts before Overload, how two servos on one joint
share a load, the torque-error curve between margin and slope) the numbers are this model's: a 1 s
stall, torques that add, the compliance curve motion.py already uses. Blocks (motion.Physics.block)
are not modelled on a coupled joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from brace_tools.ax12sim import motion
from brace_tools.ax12sim.servo import Servo


def hand_after(hand: tuple[float, float], x: float, h: float) -> tuple[float, float] | None:
    """The hand still moving the joint after this step from x, or None once it is there."""
    return None if abs(hand[0] - x) <= hand[1] * h + 1e-9 else hand


BISECT_STEPS = 40  # balance point to well under 1e-9 units over the 1023-unit range


class CouplingError(ValueError):
    """A pair that cannot be coupled (same servo twice, a servo in two pairs, unknown ID)."""


def _torque(cmd: motion.Command, error: float) -> tuple[float, float]:
    """(signed output toward the goal, demand before the limit) for a remaining error, in units."""
    if not cmd.torque_on or cmd.wheel_mode:
        return 0.0, 0.0
    demand = motion.push_torque(error, cmd)
    return math.copysign(min(demand, cmd.torque_limit), error), demand


def _net(x: float, ga: float, ca: motion.Command, gb: float, cb: motion.Command) -> float:
    return _torque(ca, ga - x)[0] + _torque(cb, gb - x)[0]


def balance(x: float, ga: float, ca: motion.Command, gb: float, cb: motion.Command) -> float:
    """Where the joint at x comes to rest under both torques (goals ga, gb in A's frame): the nearest
    point where they cancel. Where both are saturated they cancel over a range; the joint stays put."""
    net = _net(x, ga, ca, gb, cb)
    if abs(net) < 1e-12:
        return x
    up = net > 0
    lo, hi = (x, max(ga, gb, x)) if up else (min(ga, gb, x), x)
    for _ in range(BISECT_STEPS):
        mid = (lo + hi) / 2
        if (_net(mid, ga, ca, gb, cb) > 0) == up:
            lo, hi = (mid, hi) if up else (lo, mid)
        else:
            lo, hi = (lo, mid) if up else (mid, hi)
    return (lo + hi) / 2


@dataclass
class Coupling:
    a: Servo
    b: Servo
    total: float  # raw A + raw B at every joint angle
    hand: tuple[float, float] | None = None  # a hand moving the free joint: (A's target units, units/s)

    @classmethod
    def mirrored(cls, a: Servo, b: Servo) -> Coupling:
        """Couple b to a where they are: b moves to the mirror of a (1023 - a) at power-on."""
        if a is b:
            raise CouplingError(f"servo {a.id} cannot be paired with itself")
        coupling = cls(a, b, float(a.table.iconst("POSITION_MAX")))
        b.phys.position = coupling.total - a.phys.position
        b.power_on()
        a.coupling = b.coupling = coupling
        return coupling

    def slip(self, servo: Servo, units: float) -> None:
        """The servo's horn slips on its spline by `units`: it reads that much more for the same angle."""
        if servo is not self.a and servo is not self.b:
            raise CouplingError(f"servo {servo.id} is not in this pair")
        self.total += units
        servo.phys.position += units

    def push(self, servo: Servo, position: float, speed: float) -> None:
        """A hand moves the free joint until `servo` reads `position` (units), at `speed` units/s."""
        target = position if servo is self.a else self.total - position
        self.hand = (target, speed)

    def advance(self, now: float) -> None:
        """Run both servos' physics up to `now` (seconds) as one joint, then their present values
        (Servo.advance of either comes here)."""
        a, b = self.a, self.b
        if a.last_t is None or b.last_t is None:
            a.last_t = b.last_t = now
        dt = now - a.last_t
        a.last_t = b.last_t = now
        if dt > 0:
            ca, cb = a.command(), b.command()
            n = min(motion.MAX_SUBSTEPS, max(1, math.ceil(dt / motion.MAX_SUBSTEP_S)))
            for _ in range(n):
                self._step(ca, cb, dt / n)
        for s in (a, b):
            s.refresh_present()

    def _step(self, ca: motion.Command, cb: motion.Command, h: float) -> None:
        pa, pb = self.a.phys, self.b.phys
        ga, gb = ca.goal, self.total - cb.goal  # both goals in A's frame
        on = [c for c in (ca, cb) if c.torque_on and not c.wheel_mode]
        x = pa.position
        if on:
            self.hand = None  # a servo holds the joint: the hand lets go
        if not on:
            target, speed = self.hand if self.hand is not None else (x, 0.0)
            if self.hand is not None:
                self.hand = hand_after(self.hand, x, h)
        elif len(on) == 1:
            target, speed = (ga, ca.speed) if on[0] is ca else (gb, cb.speed)
        elif abs(ga - gb) <= max(ca.margin, cb.margin):
            target, speed = (ga + gb) / 2, min(ca.speed, cb.speed)  # they agree: free motion, as one servo
        else:
            target, speed = balance(x, ga, ca, gb, cb), min(ca.speed, cb.speed)
        move = max(-speed * h, min(speed * h, target - x))
        x += move
        pa.position, pb.position = x, self.total - x
        pa.velocity, pb.velocity = move / h, -move / h
        ta, da = _torque(ca, ga - x)
        tb, db = _torque(cb, gb - x)
        fighting = ta * tb < 0
        moving = abs(target - x) > 1e-9
        for p, cmd, t, d, sign in ((pa, ca, ta, da, 1.0), (pb, cb, tb, db, -1.0)):
            out = (
                abs(t)
                if fighting
                else (min(motion.FREE_MOTION_LOAD, cmd.torque_limit) if moving and t else 0.0)
            )
            p.load = sign * math.copysign(out, t) if out else 0.0
            p.moving = moving or fighting
            stalled = fighting and d >= cmd.torque_limit and d > 0
            p.stall_time = p.stall_time + h if stalled else 0.0
            p.temperature += (
                motion.HEAT_C_PER_S * out * out - (p.temperature - p.ambient) / motion.COOL_TAU_S
            ) * h
