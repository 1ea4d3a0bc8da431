"""Actuator faults as scenario options: a thruster that dies, a unit that sticks.

A :class:`Fault` names one actuator of the plant vehicle, what happens to it and when:

``THRUSTER:dead@T``
    From ``T`` (s) the thruster delivers no thrust whatever is commanded: its command is set
    to 0 N, so with the thrust lag on the delivered force decays with the thruster's time
    constant (a propeller that loses power spins down), without it the force is gone at once.
    ``UNIT:dead@T`` kills every thruster of the unit (its drive keeps obeying commands).
``UNIT:stuck@T``
    From ``T`` the unit's drive holds the angle the unit had at ``T``: its commanded rate is
    0 and its angle reference frozen at that angle, whatever is commanded (the drive's servo
    brings a spinning unit to rest and back onto the frozen angle). Its thrusters still obey.

Faults act at the command/plant interface (:class:`FaultSchedule`, applied by
:class:`~odyssey_sim.closed_loop.runner.ClosedLoop` to every command before
:meth:`~odyssey_sim.plant.simulator.Simulator.apply_command`, and to the command in force at
the physics step nearest ``T``), so the NumPy reference step and the compiled kernel see the
same commands; the compiled linear-feedback fast path is not used when a fault is scheduled.
A run without faults is bitwise the run it was before faults existed.

Telling the controller
----------------------
With ``fault_aware`` the controller learns of each fault at its time through its
``on_fault(fault, t, angle)`` method (``angle``: the frozen angle of a stuck unit, rad, else
``None``): ``dp-allocation`` drops a dead thruster from its QP / fixes a stuck unit's angle
there; ``split-zoh`` switches to a design for the vehicle without the failed actuator
(:func:`vehicle_after`). A controller without ``on_fault`` cannot be told (an
:class:`~odyssey_sim.errors.InputError` naming ``fault_aware``). Not told, the controller keeps
commanding as before.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace

from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import PlantCommand, UnitCommand
from odyssey_sim.vehicles.spec import VehicleSpec, rotate_about

__all__ = [
    "FAULT_KINDS",
    "Fault",
    "FaultSchedule",
    "check_faults",
    "faults_option",
    "parse_fault",
    "vehicle_after",
]

#: What can happen to an actuator.
FAULT_KINDS = ("dead", "stuck")
_SYNTAX = re.compile(r"^\s*([A-Za-z0-9_-]+)\s*:\s*([a-z]+)\s*@\s*(\S+)\s*$")


@dataclass(frozen=True)
class Fault:
    """One actuator fault: ``actuator`` (a thruster or unit name) goes ``kind`` (``dead`` or
    ``stuck``) at ``time`` (s from the run's start, >= 0). Validated on construction."""

    actuator: str
    kind: str
    time: float

    def __post_init__(self) -> None:
        if not isinstance(self.actuator, str) or not self.actuator:
            raise InputError(f"fault: actuator must be a name, got {self.actuator!r}", "fault")
        if self.kind not in FAULT_KINDS:
            raise InputError(
                f"fault: kind must be one of {', '.join(FAULT_KINDS)}, got {self.kind!r}", "fault"
            )
        t = self.time
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
            raise InputError(f"fault: time must be a finite number >= 0 s, got {t!r}", "fault")
        object.__setattr__(self, "time", float(t))

    @property
    def label(self) -> str:
        """``NAME:KIND@T`` (the command-line syntax)."""
        return f"{self.actuator}:{self.kind}@{self.time:g}"

    def describe(self) -> dict[str, object]:
        """JSON-ready fields."""
        return {"actuator": self.actuator, "kind": self.kind, "time_s": self.time}


def parse_fault(text: str, flag: str = "--fault") -> Fault:
    """``NAME:KIND@T`` (e.g. ``thruster3:dead@40``, ``azimuth2:stuck@40``) as a :class:`Fault`;
    a bad one raises :class:`InputError` naming ``flag``."""
    m = _SYNTAX.match(text) if isinstance(text, str) else None
    if m is None:
        raise InputError(
            f"{flag} must be NAME:KIND@T with KIND one of {', '.join(FAULT_KINDS)} "
            f"(e.g. thruster1:dead@40), got {text!r}",
            flag,
        )
    name, kind, when = m.groups()
    try:
        t = float(when)
    except ValueError:
        raise InputError(
            f"{flag}: the fault time must be a number of seconds, got {when!r}", flag
        ) from None
    try:
        return Fault(name, kind, t)
    except InputError as exc:
        raise InputError(str(exc).replace("fault:", f"{flag}:", 1), flag) from None


def faults_option(value: object, name: str = "faults") -> tuple[Fault, ...]:
    """A sequence of :class:`Fault` (or ``NAME:KIND@T`` strings) as a tuple of faults."""
    if value is None:
        return ()
    if isinstance(value, (Fault, str)) or not isinstance(value, Iterable):
        raise InputError(f"{name} must be a sequence of Fault, got {value!r}", name)
    out = []
    for item in value:
        if isinstance(item, str):
            item = parse_fault(item, name)
        if not isinstance(item, Fault):
            raise InputError(f"{name} must hold Fault objects, got {item!r}", name)
        out.append(item)
    return tuple(out)


def check_faults(faults: Sequence[Fault], vehicle: VehicleSpec, name: str = "faults") -> None:
    """:class:`InputError` (naming ``name``) for a fault that names no actuator of ``vehicle``
    of its kind (``stuck`` needs a unit; ``dead`` a thruster or a unit), or two faults of one
    actuator."""
    units = {u.name for u in vehicle.azimuth_units}
    thrusters = {t.name for t in vehicle.all_thrusters}
    seen: set[str] = set()
    for f in faults:
        if f.kind == "stuck" and f.actuator not in units:
            known = ", ".join(sorted(units)) or "none"
            raise InputError(
                f"{name}: {f.label}: vehicle {vehicle.name!r} has no azimuth unit "
                f"{f.actuator!r} (units: {known})",
                name,
            )
        if f.kind == "dead" and f.actuator not in units | thrusters:
            known = ", ".join(sorted(thrusters | units))
            raise InputError(
                f"{name}: {f.label}: vehicle {vehicle.name!r} has no thruster or unit "
                f"{f.actuator!r} (actuators: {known})",
                name,
            )
        if f.actuator in seen:
            raise InputError(f"{name}: {f.actuator!r} has more than one fault", name)
        seen.add(f.actuator)


class FaultSchedule:
    """The faults of one run, on its physics-step grid, and the command filter they make.

    Fault ``f`` acts from physics step ``round(f.time / dt)`` (counted from the loop's start).
    :meth:`activate` switches on the faults due at a step (recording a stuck unit's angle);
    :meth:`apply` turns a controller's command into what the plant gets.
    """

    def __init__(self, faults: Sequence[Fault], vehicle: VehicleSpec, dt: float) -> None:
        check_faults(faults, vehicle)
        self.vehicle = vehicle
        self.faults = tuple(sorted(faults, key=lambda f: f.time))
        self.steps = tuple(int(round(f.time / dt)) for f in self.faults)
        self._done = 0
        #: Dead thruster names, and each stuck unit's frozen angle (rad), of the active faults.
        self.dead: set[str] = set()
        self.stuck: dict[str, float] = {}
        self._thrusters = {
            u.name: tuple(t.name for t in u.thrusters) for u in vehicle.azimuth_units
        }

    @property
    def next_step(self) -> int | None:
        """Physics step of the next fault still to come (``None``: none left)."""
        return self.steps[self._done] if self._done < len(self.faults) else None

    def activate(self, step: int, angles: Mapping[str, float]) -> list[tuple[Fault, float | None]]:
        """Switch on every fault due at or before ``step``; ``angles`` are the units' angles
        now (rad). Returns ``(fault, frozen angle or None)`` of each one switched on."""
        out: list[tuple[Fault, float | None]] = []
        while self._done < len(self.faults) and self.steps[self._done] <= step:
            f = self.faults[self._done]
            self._done += 1
            angle = None
            if f.kind == "stuck":
                angle = float(angles[f.actuator])
                self.stuck[f.actuator] = angle
            else:
                self.dead.update(self._thrusters.get(f.actuator, (f.actuator,)))
            out.append((f, angle))
        return out

    @property
    def active(self) -> bool:
        """Whether any fault acts yet."""
        return bool(self.dead or self.stuck)

    def apply(self, cmd: PlantCommand) -> PlantCommand:
        """``cmd`` as the failed actuators deliver it (``cmd`` itself while none has failed)."""
        if not self.active:
            return cmd
        units = dict(cmd.units)
        for unit in self.vehicle.azimuth_units:
            uc = units.get(unit.name)
            names = self._thrusters[unit.name]
            thrust = (0.0,) * len(names) if uc is None else tuple(uc.thrust)
            dead = [n in self.dead for n in names]
            if any(dead):
                live = iter(thrust)
                if len(thrust) == dead.count(False) < len(names):
                    # a controller told of the fault commands only the unit's live thrusters
                    thrust = tuple(0.0 if d else next(live) for d in dead)
                else:
                    thrust = tuple(0.0 if d else f for d, f in zip(dead, thrust, strict=True))
            if unit.name in self.stuck:
                units[unit.name] = UnitCommand(thrust=thrust, rate=0.0, angle=self.stuck[unit.name])
            elif any(dead) and uc is not None:
                units[unit.name] = replace(uc, thrust=thrust)
        fixed = {n: (0.0 if n in self.dead else f) for n, f in cmd.fixed.items()}
        return replace(cmd, units=units, fixed=fixed)


def vehicle_after(
    vehicle: VehicleSpec, dead: Iterable[str] = (), stuck: Mapping[str, float] | None = None
) -> VehicleSpec:
    """``vehicle`` as its remaining actuators make it: the ``dead`` thrusters (or units)
    removed (a unit left without a thruster goes too), each ``stuck`` unit (name -> frozen angle,
    rad) replaced by its thrusters fixed on the hull at that angle. The hull is unchanged (a
    unit's mass is part of it), so a design model of the result is the faulted vehicle's."""
    dead = set(dead)
    stuck = dict(stuck or {})
    units, fixed = [], []
    for u in vehicle.azimuth_units:
        if u.name in dead:
            continue
        live = tuple(t for t in u.thrusters if t.name not in dead)
        if not live:
            continue
        if u.name in stuck:
            a = stuck[u.name]
            for t in live:
                pos = tuple(
                    float(p) + float(q)
                    for p, q in zip(u.axis_point, rotate_about(u.axis, a, t.position), strict=True)
                )
                direction = tuple(float(c) for c in rotate_about(u.axis, a, t.direction))
                # the same thruster (limits, lag, gain) fixed on the hull at the stuck angle
                fixed.append(replace(t, position=pos, direction=direction))
            continue
        units.append(u if len(live) == len(u.thrusters) else replace(u, thrusters=live))
    fixed += [t for t in vehicle.fixed_thrusters if t.name not in dead]
    return replace(
        vehicle,
        name=f"{vehicle.name}-faulted",
        azimuth_units=tuple(units),
        fixed_thrusters=tuple(fixed),
    )
