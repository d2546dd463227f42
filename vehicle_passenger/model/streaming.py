"""Sample-by-sample integration for the nodes: exact discretisations between samples.

* :class:`StreamingVehicle`: Eqs. (11)-(12) with the road linear between samples (first-order
  hold, exact for such inputs, :class:`.vehicle.FirstOrderHold`).
* :class:`StreamingPassenger`: Eq. (13) with the chassis pitch a cubic Hermite interpolant of
  the samples ``(ψ, ψ̇)`` between samples; the flight is then closed form with a polynomial
  forcing, and impacts are found with the same certified search as offline, so impact times
  keep sub-sample precision and the streamed motion converges to the offline one as the
  sample interval shrinks.

Both keep their last good state when a sample is rejected (:class:`SampleError`).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .parameters import Parameters, ParameterError
from .passenger import Passenger
from .signals import Mode, Signal
from .simulate import (Impact, Model, MotionState, SimulationOptions, advance, start_state)
from .terrain import Terrain
from .vehicle import CubicHold, FirstOrderHold, Vehicle


class SampleError(ValueError):
    """A sample was rejected (non-finite value, stamp not after the previous one); the state is
    unchanged.  ``kind`` is ``"non_finite"``, ``"repeated_stamp"`` or ``"out_of_order"``."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


def all_finite(*sequences: Sequence[float]) -> bool:
    """Every value of ``sequences`` is finite.  Run once per sample of 1 kHz streams, so the
    sum first: a finite sum implies finite values (an inf or a NaN makes it non-finite); only
    a non-finite sum, which finite values also give when they overflow, is checked value by
    value."""
    total = 0.0
    for values in sequences:
        total += sum(values)
    return math.isfinite(total) or all(math.isfinite(v) for values in sequences
                                       for v in values)


def _check_sample(t_prev: float, t: float, values: Sequence[float]) -> None:
    if not all_finite((t,), values):
        raise SampleError("non_finite", f"non-finite value in sample at t = {t!r}")
    if t == t_prev:
        raise SampleError("repeated_stamp", f"repeated stamp t = {t!r} s")
    if t < t_prev:
        raise SampleError("out_of_order", f"stamp t = {t!r} s before the previous {t_prev!r} s")


class StreamingVehicle:
    """The chassis integrated from road samples ``(t, y1, y2, ẏ1, ẏ2)``.

    ``hold``: ``"cubic"`` (default) takes the road between samples as the cubic Hermite
    interpolant of (y, ẏ), ``"linear"`` as a first-order hold of each; both discretisations are
    exact for their interpolant.  At 1 kHz on the paper's road the linear hold's pitch error is
    about 1e-6 rad, which the unstable flights amplify to microseconds in the impact times; the
    cubic hold's is below 1e-12.  ``state0=None`` starts on the steady response at ``t0``.
    """

    def __init__(self, params: Parameters, t0: float, road0: Sequence[float],
                 state0: Sequence[float] | None = None, hold: str = "cubic"):
        if hold not in ("cubic", "linear"):
            raise ParameterError([("hold", f"must be 'cubic' or 'linear', got {hold!r}")])
        self.hold = hold
        self._params = params
        self._vehicle = Vehicle.from_parameters(params)
        self._holds: dict[float, FirstOrderHold | CubicHold] = {}
        self._holds_by_dt: dict[float, FirstOrderHold | CubicHold] = {}  # by the exact dt
        self.time = float(t0)
        self.road = np.asarray(road0, dtype=float)
        if state0 is None:
            response = self._vehicle.steady_response(Terrain.from_parameters(params))
            state0 = response.state(self.time)
        self.state = np.asarray(state0, dtype=float)

    def set_parameters(self, params: Parameters) -> None:
        """Use new chassis parameters from the next sample on (the state carries over)."""
        self._params = params
        self._vehicle = Vehicle.from_parameters(params)
        self._holds.clear()
        self._holds_by_dt.clear()

    def _hold(self, dt: float) -> FirstOrderHold | CubicHold:
        """The discretisation over ``dt`` s, built once per ``dt`` to 12 digits: stamps in float
        seconds jitter in the last bits, and each distinct value is looked up by itself first."""
        if len(self._holds_by_dt) > 256:
            self._holds_by_dt.clear()
        key = float(f"{dt:.12g}")
        hold = self._holds.get(key)
        if hold is None:
            if len(self._holds) > 64:
                self._holds.clear()
            build = (self._vehicle.cubic_hold if self.hold == "cubic"
                     else self._vehicle.first_order_hold)
            hold = self._holds[key] = build(dt)
        return hold

    def step(self, t: float, y1: float, y2: float, dy1: float, dy2: float) -> np.ndarray:
        """Advance to the road sample at ``t``; returns ``(x, ψ, ẋ, ψ̇)`` at ``t``."""
        _check_sample(self.time, t, (y1, y2, dy1, dy2))
        dt = t - self.time
        hold = self._holds_by_dt.get(dt)
        if hold is None:
            hold = self._holds_by_dt[dt] = self._hold(dt)
        u1 = np.array([y1, y2, dy1, dy2])
        self.state = hold.step(self.state, self.road, u1)
        self.road, self.time = u1, float(t)
        return self.state


def hermite_pitch(t0: float, psi0: float, dpsi0: float, t1: float, psi1: float, dpsi1: float
                  ) -> Signal:
    """The cubic Hermite interpolant of ψ on ``[t0, t1]`` as a polynomial signal (origin t0)."""
    h = t1 - t0
    slope = (psi1 - psi0) / h
    a2 = (3.0 * slope - 2.0 * dpsi0 - dpsi1) / h
    a3 = (dpsi0 + dpsi1 - 2.0 * slope) / (h * h)
    return Signal((Mode(0j, (complex(psi0), complex(dpsi0), complex(a2), complex(a3)), t0),))


class StreamingPassenger:
    """The passenger integrated from chassis samples ``(t, ψ, ψ̇)``.

    ``time``, ``theta``, ``theta_dot`` hold the state at the last accepted sample; ``contact``
    the wall it rests on (0 in flight).
    """

    def __init__(self, params: Parameters, t0: float, theta0: float, theta_dot0: float,
                 psi0: float, psi_dot0: float, options: SimulationOptions | None = None):
        self._set(params)
        self.options = options or SimulationOptions()
        if not (math.isfinite(psi0) and math.isfinite(psi_dot0)):
            raise ParameterError([("psi0", "the initial chassis pitch must be finite")])
        self._psi = (float(psi0), float(psi_dot0))
        # The pending impact of a start on a wall is decided with the first interval's forcing.
        probe = Model(params, self._passenger, Signal((Mode(0j, (complex(psi0),)),)))
        self._state, self._pending = start_state(probe, t0, theta0, theta_dot0)

    def _set(self, params: Parameters) -> None:
        self._params = params
        self._passenger = Passenger.from_parameters(params)

    def set_parameters(self, params: Parameters) -> None:
        """Use new passenger parameters from the next sample on.

        If the walls moved past the passenger, it is put on the nearer wall at rest.
        """
        self._set(params)
        p, s = self._passenger, self._state
        if s.theta > p.front_wall_angle or s.contact == 1:
            s.theta, s.theta_dot = p.front_wall_angle, min(s.theta_dot, 0.0)
        if s.theta < p.rear_wall_angle or s.contact == 2:
            s.theta, s.theta_dot = p.rear_wall_angle, max(s.theta_dot, 0.0)

    @property
    def time(self) -> float:
        return self._state.t

    @property
    def theta(self) -> float:
        return self._state.theta

    @property
    def theta_dot(self) -> float:
        return self._state.theta_dot

    @property
    def contact(self) -> int:
        return self._state.contact

    def _clear_flight(self, t: float, psi: float, psi_dot: float) -> bool:
        """The common case, without building a :class:`Model`: in flight, and the quadratic
        bound of :mod:`.events` certifies that no wall is reached before ``t``.  Then the state
        at ``t`` is set and True returned; otherwise nothing changes."""
        s, p = self._state, self._passenger
        k = p.net_stiffness
        if s.contact or s.tangential or self._pending is not None or k == 0.0:
            return False
        h = t - s.t
        a0, a1 = self._psi
        slope = (psi - a0) / h
        a2 = (3.0 * slope - 2.0 * a1 - psi_dot) / h
        a3 = (a1 + psi_dot - 2.0 * slope) / (h * h)
        # F = mgL ψ - mL² ψ̈ as a cubic in τ = t' - s.t; Θ_p solves mL² q'' + C3 q' + k q = F
        # (the s = 0 case of Passenger._particular_mode).
        mgl, ml2, c3 = p.gravity_stiffness, p.inertia, p.seat_damping
        f0, f1 = mgl * a0 - 2.0 * ml2 * a2, mgl * a1 - 6.0 * ml2 * a3
        f2, f3 = mgl * a2, mgl * a3
        q3 = f3 / k
        q2 = (f2 - 3.0 * c3 * q3) / k
        q1 = (f1 - 2.0 * c3 * q2 - 6.0 * ml2 * q3) / k
        q0 = (f0 - c3 * q1 - 2.0 * ml2 * q2) / k
        h0, h1 = s.theta - q0, s.theta_dot - q1
        b2 = p.homogeneous.bounds(h0, h1, h)[0] + 2.0 * abs(q2) + 6.0 * abs(q3) * h
        for sigma, wall in ((-1.0, p.front_wall_angle), (1.0, p.rear_wall_angle)):
            if sigma * (s.theta - wall) + sigma * s.theta_dot * h - 0.5 * b2 * h * h <= 0.0:
                return False
        phi0, dphi0, phi1, dphi1 = p.homogeneous.fundamental(h)
        s.theta = ((q3 * h + q2) * h + q1) * h + q0 + h0 * phi0 + h1 * phi1
        s.theta_dot = (3.0 * q3 * h + 2.0 * q2) * h + q1 + h0 * dphi0 + h1 * dphi1
        s.t = float(t)
        self._psi = (float(psi), float(psi_dot))
        return True

    def step(self, t: float, psi: float, psi_dot: float) -> list[Impact]:
        """Advance to the chassis sample at ``t``; returns the impacts in ``(previous t, t]``."""
        _check_sample(self._state.t, t, (psi, psi_dot))
        if self._clear_flight(t, psi, psi_dot):
            return []
        pitch = hermite_pitch(self._state.t, *self._psi, t, psi, psi_dot)
        model = Model(self._params, self._passenger, pitch)
        state = MotionState(self._state.t, self._state.theta, self._state.theta_dot,
                            self._state.contact, self._state.tangential,
                            dict(self._state.last_impact))
        impacts: list[Impact] = []
        advance(model, state, float(t), self.options, impacts, None, self._pending)
        self._pending = None
        self._state, self._psi = state, (float(psi), float(psi_dot))
        return impacts
