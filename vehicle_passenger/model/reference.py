"""Reference routes, independent of the closed form: for tests and benchmarks only.

* :func:`paper_steady_pitch`: ψ(t) = β1 sin ωt + β2 cos ωt + γ2 from the real 4×4 system of
  Eqs. (A.2)-(A.4) (one road harmonic), not from :mod:`.vehicle`'s complex transfer function.
* :func:`integrate_vehicle`: Eqs. (11)-(12) integrated by ``solve_ivp``.
* :func:`simulate_ivp`: Eq. (13) *in the absolute angle θ* integrated by ``solve_ivp`` with wall
  events on Θ = θ - ψ and the impact law (18) applied to the relative velocity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .parameters import GRAVITY, Parameters


@dataclass(frozen=True)
class SteadyPitch:
    beta1: float
    beta2: float
    gamma2: float
    omega: float

    def __call__(self, t, derivative: int = 0):
        w = self.omega
        if derivative == 0:
            return self.beta1 * np.sin(w * t) + self.beta2 * np.cos(w * t) + self.gamma2
        if derivative == 1:
            return w * (self.beta1 * np.cos(w * t) - self.beta2 * np.sin(w * t))
        if derivative == 2:
            return -w * w * (self.beta1 * np.sin(w * t) + self.beta2 * np.cos(w * t))
        raise ValueError(derivative)


def paper_steady_pitch(p: Parameters) -> SteadyPitch:
    """β1, β2 by Eqs. (A.2)-(A.4); γ2 by Eq. (A.1) with (M + m) g as in Eq. (11)."""
    w, b, a = p.omega, p.half_wheelbase, p.amplitude
    k1, k2, c1, c2 = p.front_stiffness, p.rear_stiffness, p.front_damping, p.rear_damping
    phi = 2.0 * w * b / p.speed
    n1 = -w * w * p.chassis_mass + (k1 + k2)
    n2 = -w * (c1 + c2)
    n3 = (k2 - k1) * b
    n4 = -w * (c2 - c1) * b
    n5 = -w * w * p.chassis_inertia + (k1 + k2) * b * b
    n6 = -w * (c1 + c2) * b * b
    mat = np.array([[n1, n2, n3, n4], [-n2, n1, -n4, n3], [n3, n4, n5, n6], [-n4, n3, -n6, n5]])
    m1 = k1 * a + k2 * a * math.cos(phi) + c2 * a * w * math.sin(phi)
    m2 = c1 * a * w - k2 * a * math.sin(phi) + c2 * a * w * math.cos(phi)
    m3 = -k1 * b * a + k2 * b * a * math.cos(phi) + c2 * b * a * w * math.sin(phi)
    m4 = -c1 * b * a * w - k2 * b * a * math.sin(phi) + c2 * b * a * w * math.cos(phi)
    alpha1, alpha2, beta1, beta2 = np.linalg.solve(mat, [m1, m2, m3, m4])
    mass = p.chassis_mass + p.passenger_mass
    gamma2 = mass * GRAVITY * (k2 - k1) / (4.0 * k1 * k2 * b)
    return SteadyPitch(float(beta1), float(beta2), float(gamma2), w)


def integrate_vehicle(p: Parameters, t_span, state0, t_eval, rtol=1e-11, atol=1e-13):
    """Eqs. (11)-(12) by ``solve_ivp`` (DOP853) for the road of Eq. (3); returns the solution."""
    w, b, a = p.omega, p.half_wheelbase, p.amplitude
    phi = 2.0 * w * b / p.speed
    k1, k2, c1, c2 = p.front_stiffness, p.rear_stiffness, p.front_damping, p.rear_damping
    mass, inertia = p.chassis_mass, p.chassis_inertia
    weight = (p.chassis_mass + p.passenger_mass) * GRAVITY

    def rhs(t, z):
        x, psi, dx, dpsi = z
        y1, y2 = a * math.sin(w * t), a * math.sin(w * t - phi)
        dy1, dy2 = a * w * math.cos(w * t), a * w * math.cos(w * t - phi)
        f1 = (c1 * dy1 + c2 * dy2 + k1 * y1 + k2 * y2 - weight
              - (c1 + c2) * dx + (c1 - c2) * b * dpsi - (k1 + k2) * x + (k1 - k2) * b * psi)
        f2 = ((c2 * dy2 - c1 * dy1) * b - (k1 * y1 - k2 * y2) * b
              + (c1 - c2) * b * dx - (c1 + c2) * b * b * dpsi + (k1 - k2) * b * x
              - (k1 + k2) * b * b * psi)
        return [dx, dpsi, f1 / mass, f2 / inertia]

    return solve_ivp(rhs, t_span, state0, method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol)


def simulate_ivp(p: Parameters, t0: float, theta0: float, theta_dot0: float, duration: float,
                 rtol: float = 1e-10, atol: float = 1e-12, method: str = "DOP853",
                 min_speed: float = 1e-3):
    """Impacts ``[(time, wall, Θ̇-, Θ̇+)]`` of Eq. (13) by ``solve_ivp`` with wall events.

    Integrates the absolute angle θ (Θ = θ - ψ) under the steady pitch of the paper.  It cannot
    follow chatter (a geometric series of impacts), so it stops once a post-impact speed falls
    below ``min_speed`` rad/s.
    """
    psi = paper_steady_pitch(p)
    m, L = p.passenger_mass, p.bar_length
    inertia = m * L * L
    k = p.seat_stiffness - m * GRAVITY * L
    c3, k3 = p.seat_damping, p.seat_stiffness
    walls = {1: math.asin(p.front_wall / L), 2: -math.asin(p.rear_wall / L)}
    mu = {1: p.front_restitution, 2: p.rear_restitution}

    def rhs(t, z):
        theta, dtheta = z
        return [dtheta, (c3 * psi(t, 1) + k3 * psi(t) - c3 * dtheta - k * theta) / inertia]

    def hit_front(t, z):
        return walls[1] - (z[0] - psi(t))
    hit_front.terminal, hit_front.direction = True, -1

    def hit_rear(t, z):
        return (z[0] - psi(t)) - walls[2]
    hit_rear.terminal, hit_rear.direction = True, -1

    t, t_end = t0, t0 + duration
    z = [theta0 + psi(t0), theta_dot0 + psi(t0, 1)]
    impacts = []
    while t < t_end:
        sol = solve_ivp(rhs, (t, t_end), z, method=method, rtol=rtol, atol=atol,
                        events=(hit_front, hit_rear))
        if sol.status != 1:
            break
        wall = 1 if sol.t_events[0].size else 2
        t_hit = float(sol.t_events[wall - 1][0])
        theta_hit, dtheta_hit = sol.y_events[wall - 1][0]
        before = dtheta_hit - psi(t_hit, 1)
        after = -mu[wall] * before
        impacts.append((t_hit, wall, before, after))
        if abs(after) < min_speed:
            break
        t = t_hit
        z = [walls[wall] + psi(t_hit), after + psi(t_hit, 1)]
    return impacts
