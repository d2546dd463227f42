"""Plausibility of input values and the resynchronisation rule of the input gates.

A finite value can still be no measurement of this vehicle: a road sample of 1e300 m used to
be accepted and leave the chassis at 1e297 m for good.  The envelopes here say what the input
nodes accept, from physics and the node's own parameters; the gates (:mod:`.gates`) reject a
sample outside them as ``implausible_value``.  Pure Python (no rclpy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import le
from typing import Sequence

from vehicle_passenger.model.parameters import Parameters

#: m: a road height under an axle beyond this is no road (a cliff or a unit error) ...
ROAD_HEIGHT_LIMIT = 100.0
#: m/s: ... and a road velocity ẏ = v × slope beyond this neither (slope 1 at 1000 m/s).
ROAD_VELOCITY_LIMIT = 1000.0
#: rad: a chassis pitched beyond ±π/2 has overturned (the model is meaningless there).
PITCH_LIMIT = math.pi / 2
#: relative tolerance of the impact energy against ½ mL² (Θ̇-² - Θ̇+²) (rounding only).
ENERGY_TOLERANCE = 1e-6
#: s: default of ``max_gap`` — a stamp further than this after the last accepted one is not a
#: gap but a jump of the timeline (rejected as ``stamp_jump``).
DEFAULT_MAX_GAP = 60.0
#: default of ``resync_samples`` — this many consecutive samples rejected for their stamp only
#: and consistent with each other make the gate accept their timeline (a resynchronisation).
DEFAULT_RESYNC_SAMPLES = 10


@dataclass(frozen=True)
class Envelope:
    """The largest plausible ``|position[i]|`` and ``|velocity[i]|`` of a JointState stream."""

    position: tuple[float, ...]
    velocity: tuple[float, ...]

    def contains(self, position: Sequence[float], velocity: Sequence[float]) -> bool:
        # (maps, not generators: once per sample of 1 kHz streams)
        return (all(map(le, map(abs, position), self.position))
                and all(map(le, map(abs, velocity), self.velocity)))


#: ``terrain/road`` (vehicle_node's input): heights y1, y2 (m) and velocities ẏ1, ẏ2 (m/s).
ROAD_ENVELOPE = Envelope((ROAD_HEIGHT_LIMIT,) * 2, (ROAD_VELOCITY_LIMIT,) * 2)


def chassis_envelope(params: Parameters) -> Envelope:
    """``vehicle/state`` (passenger_node's input): heave x within the road's height limit plus
    the static sag g (M + m) / (K1 + K2); pitch ψ within ±π/2; ẋ within the road's velocity
    limit; ψ̇ within that limit over the half wheelbase b (the axles moving apart at it)."""
    sag = 9.81 * (params.chassis_mass + params.passenger_mass) / (
        params.front_stiffness + params.rear_stiffness)
    return Envelope((ROAD_HEIGHT_LIMIT + sag, PITCH_LIMIT),
                    (ROAD_VELOCITY_LIMIT, ROAD_VELOCITY_LIMIT / params.half_wheelbase))


def impact_consistent(inertia: float, velocity_before: float, velocity_after: float,
                      energy: float) -> bool:
    """An impact obeys the impact law: |Θ̇+| ≤ |Θ̇-| (restitution ≤ 1) and the energy is
    ½ mL² (Θ̇-² - Θ̇+²) (``inertia`` = mL², kg m²) within :data:`ENERGY_TOLERANCE` of
    ½ mL² Θ̇-² (a value that overflows is not consistent)."""
    # products, not ** (which raises OverflowError instead of giving inf)
    before2, after2 = velocity_before * velocity_before, velocity_after * velocity_after
    scale = 0.5 * inertia * before2
    if not math.isfinite(scale) or abs(velocity_after) > abs(velocity_before) * (1 + 1e-12):
        return False
    expected = 0.5 * inertia * (before2 - after2)
    return abs(energy - expected) <= ENERGY_TOLERANCE * scale + 1e-300


@dataclass
class Resynchroniser:
    """The resynchronisation rule: inputs rejected only for their stamp (repeated, out of order
    or a jump against the accepted timeline) form a candidate timeline while they are strictly
    increasing with steps of at most ``max_step`` s; ``needed`` consecutive ones make the gate
    accept it (the node resets its model state there).  An accepted input ends the candidate;
    inputs rejected for their values neither extend nor end it."""

    needed: int = DEFAULT_RESYNC_SAMPLES
    run: int = 0
    last: float | None = None  # s, the candidate's last stamp

    def offer(self, t: float, max_step: float) -> bool:
        """Take a stamp rejected against the timeline; True: resynchronise to it now."""
        self.run = self.run + 1 if (self.last is not None
                                    and self.last < t <= self.last + max_step) else 1
        self.last = t
        if self.run >= self.needed:
            self.clear()
            return True
        return False

    def clear(self) -> None:
        self.run, self.last = 0, None
