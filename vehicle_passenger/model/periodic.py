"""Period-1 impact orbits: Eq. (32), the Poincaré map's Jacobian (Eqs. 33-34, A.11-A.14), its
eigenvalues (Eq. 35) and the paper's classification.

A period-1 orbit leaves wall 1 at ``t_i`` with velocity ``Θ̇_i`` (just after the impact), hits
wall 2 at ``t_j`` and leaves it with ``Θ̇_j``, and is back on wall 1 at ``t_i + N T`` with
``Θ̇_i`` again.  With the flight map ``Θ(t; t0, Θ0, Θ̇0)`` of :mod:`.passenger` the four
equations of Eq. (32) are

    R1 = Θ(t_j; t_i, Θ_r1, Θ̇_i) - Θ_r2                    = 0
    R2 = -μ2 Θ̇(t_j; t_i, Θ_r1, Θ̇_i) - Θ̇_j                = 0
    R3 = Θ(t_i + NT; t_j, Θ_r2, Θ̇_j) - Θ_r1               = 0
    R4 = -μ1 Θ̇(t_i + NT; t_j, Θ_r2, Θ̇_j) - Θ̇_i           = 0

(the paper's Eqs. 23, 28, 32 and A.13-A.14 print ``A1 ω sin ωt - A2 ω cos ωt`` for the
derivative of ``A1 sin ωt + A2 cos ωt``; the derivative is ``A1 ω cos ωt - A2 ω sin ωt``, which
is what is used here).  Derivatives come from the flow: ``∂Θ/∂t0 = -(φ0 Θ̇0 + φ1 Θ̈0)``,
``∂Θ/∂Θ̇0 = φ1`` and likewise for Θ̇ with φ0', φ1', where Θ̈0 is the acceleration just after
the impact; the implicit function theorem on ``R1``/``R3`` gives the map derivatives of
Eqs. (A.11)-(A.12).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from .parameters import Parameters
from .passenger import FRONT_WALL, REAR_WALL
from .simulate import Model

CLASSIFICATIONS = ("stable_node", "stable_focus", "unstable_focus", "saddle_first_kind",
                   "saddle_second_kind")


@dataclass(frozen=True)
class Period1Orbit:
    """One period-1 orbit (two impacts, one on each wall, per ``periods`` ground periods)."""

    t_i: float          #: wall-1 impact time in [0, T), s
    velocity_i: float   #: Θ̇ just after the wall-1 impact, rad/s
    t_j: float          #: the following wall-2 impact time, s
    velocity_j: float   #: Θ̇ just after the wall-2 impact, rad/s
    periods: int        #: N of Eq. (31)
    omega: float        #: ground frequency ω, rad/s
    eigenvalues: tuple[complex, complex]
    jacobian: tuple[tuple[float, float], tuple[float, float]]  #: DP of Eq. (33)
    impact_energy: tuple[float, float]  #: energy dissipated at wall 1 and wall 2, J
    velocity_before: tuple[float, float]  #: Θ̇ just before the wall-1 and wall-2 impacts, rad/s
    residual: float     #: max |R| of Eq. (32) at the solution

    @property
    def phase_i(self) -> float:
        """Impact phase φ_i = ω t_i (mod 2π), rad."""
        return math.fmod(self.omega * self.t_i, 2.0 * math.pi)

    @property
    def classification(self) -> str:
        return classify(self.eigenvalues)

    @property
    def is_stable(self) -> bool:
        return max(abs(lam) for lam in self.eigenvalues) < 1.0

    @property
    def unknowns(self) -> tuple[float, float, float, float]:
        return (self.t_i, self.velocity_i, self.t_j, self.velocity_j)

    def as_dict(self) -> dict:
        """The JSON layout of ``vehicle-passenger period1 --json``."""
        return {"t_i": self.t_i, "phase_i": self.phase_i, "velocity_i": self.velocity_i,
                "t_j": self.t_j, "velocity_j": self.velocity_j,
                "eigenvalues": [[lam.real, lam.imag] for lam in self.eigenvalues],
                "classification": self.classification,
                "impact_energy": list(self.impact_energy)}


def classify(eigenvalues: Sequence[complex]) -> str:
    """The paper's classification of a fixed point from the eigenvalues of DP (Sec. 3).

    Complex pair: ``stable_focus`` if |λ| < 1, else ``unstable_focus``.  Real: ``stable_node``
    if max |λ_k| < 1; otherwise ``saddle_first_kind`` when max λ_k > 1 (checked first) and
    ``saddle_second_kind`` when min λ_k < -1.  A point exactly on |λ| = 1 counts as unstable.
    """
    l1, l2 = eigenvalues
    if abs(l1.imag) > 0.0 or abs(l2.imag) > 0.0:
        return "stable_focus" if max(abs(l1), abs(l2)) < 1.0 else "unstable_focus"
    reals = (l1.real, l2.real)
    if max(abs(x) for x in reals) < 1.0:
        return "stable_node"
    return "saddle_first_kind" if max(reals) >= 1.0 else "saddle_second_kind"


def bifurcation_proximity(eigenvalues: Sequence[complex]) -> dict[str, float]:
    """Distances of the eigenvalues from the three codimension-one bifurcations.

    ``period_doubling``: min |λ + 1| over real eigenvalues; ``saddle_node``: min |λ - 1| over
    real eigenvalues; ``neimark_sacker``: ||λ| - 1| for a complex pair.  ``inf`` when the kind
    of eigenvalue does not occur.
    """
    real = [lam.real for lam in eigenvalues if lam.imag == 0.0]
    complex_ = [lam for lam in eigenvalues if lam.imag != 0.0]
    return {
        "period_doubling": min((abs(x + 1.0) for x in real), default=math.inf),
        "saddle_node": min((abs(x - 1.0) for x in real), default=math.inf),
        "neimark_sacker": min((abs(abs(lam) - 1.0) for lam in complex_), default=math.inf),
    }


def eigenvalues_2x2(jac) -> tuple[complex, complex]:
    """Eigenvalues of a real 2×2 matrix (Eq. 35), the real ones as complex with zero imaginary
    part; sorted by decreasing modulus."""
    (a, b), (c, d) = jac
    tr, det = a + d, a * d - b * c
    disc = 0.25 * tr * tr - det
    if disc >= 0:
        r = math.sqrt(disc)
        big = 0.5 * tr + math.copysign(r, tr) if tr != 0 else r
        small = det / big if big != 0 else 0.5 * tr - r
        lams = (complex(big, 0.0), complex(small, 0.0))
    else:
        r = math.sqrt(-disc)
        lams = (complex(0.5 * tr, r), complex(0.5 * tr, -r))
    return tuple(sorted(lams, key=lambda z: -abs(z)))  # type: ignore[return-value]


# -- flights with sensitivities ---------------------------------------------------------------

def _flight_end(model: Model, t_a: float, theta_a: float, v_a: float, t_b: float):
    """``(Θ, Θ̇, Θ̈)`` at ``t_b`` of the flight from ``(t_a, Θ_a, v_a)`` and the sensitivities
    ``(∂Θ/∂t_a, ∂Θ̇/∂t_a, ∂Θ/∂v_a, ∂Θ̇/∂v_a)``."""
    p = model.passenger
    flight = model.flight(t_a, theta_a, v_a)
    theta, theta_dot = flight.state(t_b)
    acc_b = model.free_acceleration(t_b, theta, theta_dot)
    acc_a = model.free_acceleration(t_a, theta_a, v_a)
    f0, df0, f1, df1 = p.homogeneous.fundamental(t_b - t_a)
    return (theta, theta_dot, acc_b,
            -(f0 * v_a + f1 * acc_a), -(df0 * v_a + df1 * acc_a), f1, df1)


def residual_and_jacobian(model: Model, x: Sequence[float], periods: int = 1):
    """Eq. (32) residual ``R(x)`` and its analytic Jacobian for ``x = (t_i, Θ̇_i, t_j, Θ̇_j)``."""
    p = model.passenger
    t_i, v_i, t_j, v_j = x
    r1w, r2w = p.front_wall_angle, p.rear_wall_angle
    mu1, mu2 = p.front_restitution, p.rear_restitution
    t_back = t_i + periods * model.parameters.period
    th_f, dth_f, acc_f, dth_dta_f, ddth_dta_f, dth_dv_f, ddth_dv_f = _flight_end(
        model, t_i, r1w, v_i, t_j)
    th_r, dth_r, acc_r, dth_dta_r, ddth_dta_r, dth_dv_r, ddth_dv_r = _flight_end(
        model, t_j, r2w, v_j, t_back)
    res = np.array([th_f - r2w, -mu2 * dth_f - v_j, th_r - r1w, -mu1 * dth_r - v_i])
    jac = np.array([
        [dth_dta_f, dth_dv_f, dth_f, 0.0],
        [-mu2 * ddth_dta_f, -mu2 * ddth_dv_f, -mu2 * acc_f, -1.0],
        [dth_r, 0.0, dth_dta_r, dth_dv_r],
        [-mu1 * acc_r, -1.0, -mu1 * ddth_dta_r, -mu1 * ddth_dv_r],
    ])
    return res, jac


def map_jacobian(model: Model, x: Sequence[float], periods: int = 1) -> np.ndarray:
    """DP = DP_r · DP_f of Eqs. (33)-(34) at ``x = (t_i, Θ̇_i, t_j, Θ̇_j)`` (analytic)."""
    p = model.passenger
    t_i, v_i, t_j, v_j = x
    t_back = t_i + periods * model.parameters.period

    def leg(t_a, theta_a, v_a, t_b, mu):
        th, dth, acc, dth_dta, ddth_dta, dth_dv, ddth_dv = _flight_end(model, t_a, theta_a, v_a,
                                                                       t_b)
        # Implicit function theorem on Θ(t_b) = Θ_r (Eqs. A.11-A.12).
        dtb_dta = -dth_dta / dth
        dtb_dv = -dth_dv / dth
        return np.array([[dtb_dta, dtb_dv],
                         [-mu * (acc * dtb_dta + ddth_dta), -mu * (acc * dtb_dv + ddth_dv)]])

    forward = leg(t_i, p.front_wall_angle, v_i, t_j, p.rear_restitution)
    back = leg(t_j, p.rear_wall_angle, v_j, t_back, p.front_restitution)
    return back @ forward


def _newton(model: Model, x, periods: int, tol: float = 1e-12, max_iter: int = 40):
    x = np.array(x, dtype=float)
    period = model.parameters.period
    for _ in range(max_iter):
        res, jac = residual_and_jacobian(model, x, periods)
        if not np.all(np.isfinite(res)):
            return None
        if np.max(np.abs(res)) < tol:
            return x, float(np.max(np.abs(res)))
        try:
            dx = np.linalg.solve(jac, -res)
        except np.linalg.LinAlgError:
            return None
        # Keep steps in time within a quarter period (the map is far from linear beyond).
        scale = max(1.0, max(abs(dx[0]), abs(dx[2])) / (0.25 * period))
        x = x + dx / scale
        if not (0.0 < x[2] - x[0] < periods * period):
            return None
    res, _ = residual_and_jacobian(model, x, periods)
    err = float(np.max(np.abs(res)))
    return (x, err) if err < 1e-9 else None


def _is_valid(model: Model, x, periods: int, tol: float = 1e-8) -> bool:
    """Both flights stay between the walls and first reach the other wall at the solved time."""
    p = model.passenger
    t_i, v_i, t_j, v_j = x
    t_back = t_i + periods * model.parameters.period
    if not (v_i < 0.0 < v_j):
        return False
    for t_a, theta_a, v_a, t_b, wall in ((t_i, p.front_wall_angle, v_i, t_j, REAR_WALL),
                                         (t_j, p.rear_wall_angle, v_j, t_back, FRONT_WALL)):
        hit = model.next_impact(model.flight(t_a, theta_a, v_a), t_b + 1e-6)
        if hit is None or hit[1] != wall or abs(hit[0] - t_b) > tol:
            return False
    return True


def _orbit(model: Model, x, periods: int, residual: float) -> Period1Orbit:
    p = model.passenger
    period = model.parameters.period
    t_i, v_i, t_j, v_j = (float(v) for v in x)
    shift = math.floor(t_i / period) * period
    t_i, t_j = t_i - shift, t_j - shift
    jac = map_jacobian(model, (t_i, v_i, t_j, v_j), periods)
    _, before_2 = model.flight(t_i, p.front_wall_angle, v_i).state(t_j)
    _, before_1 = model.flight(t_j, p.rear_wall_angle, v_j).state(t_i + periods * period)
    e1 = p.impact(FRONT_WALL, before_1)[1]
    e2 = p.impact(REAR_WALL, before_2)[1]
    jac_t = ((float(jac[0, 0]), float(jac[0, 1])), (float(jac[1, 0]), float(jac[1, 1])))
    return Period1Orbit(t_i, v_i, t_j, v_j, periods, model.parameters.omega,
                        eigenvalues_2x2(jac_t), jac_t, (e1, e2), (before_1, before_2), residual)


def _as_model(params_or_model) -> Model:
    return params_or_model if isinstance(params_or_model, Model) else Model.from_parameters(
        params_or_model)


def solve_period1(params_or_model: Parameters | Model, guess, periods: int | None = None
                  ) -> Period1Orbit | None:
    """Warm start: Newton on Eq. (32) from ``guess`` (a :class:`Period1Orbit` or
    ``(t_i, Θ̇_i, t_j, Θ̇_j)``); ``None`` if it does not converge to a valid orbit."""
    model = _as_model(params_or_model)
    if isinstance(guess, Period1Orbit):
        periods = periods or guess.periods
        guess = guess.unknowns
    periods = periods or 1
    found = _newton(model, guess, periods)
    if found is None or not _is_valid(model, found[0], periods):
        return None
    return _orbit(model, found[0], periods, found[1])


def _grid_starts(model: Model, periods: int, n_phase: int, n_flight: int) -> np.ndarray:
    """Initial guesses over the impact phase and the wall-1 → wall-2 flight time, with the
    velocities that make each flight join its walls (the boundary value problem for the
    velocity is linear)."""
    p = model.passenger
    period = model.parameters.period
    hom = p.homogeneous
    part = model.particular
    t_i = np.repeat(np.arange(n_phase) * period / n_phase, n_flight)
    frac = np.tile((np.arange(n_flight) + 0.5) / n_flight, n_phase)
    t_j = t_i + frac * periods * period
    t_back = t_i + periods * period

    def departure_velocity(t_a, theta_a, t_b, theta_b):
        f0, _, f1, _ = hom.fundamental_array(t_b - t_a)
        with np.errstate(divide="ignore", invalid="ignore"):
            return part(t_a, 1) + (theta_b - part(t_b) - f0 * (theta_a - part(t_a))) / f1

    v_i = departure_velocity(t_i, p.front_wall_angle, t_j, p.rear_wall_angle)
    v_j = departure_velocity(t_j, p.rear_wall_angle, t_back, p.front_wall_angle)
    starts = np.column_stack([t_i, v_i, t_j, v_j])
    keep = np.all(np.isfinite(starts), axis=1) & (starts[:, 1] < 0) & (starts[:, 3] > 0)
    return starts[keep]


def find_period1_orbits(params_or_model: Parameters | Model, periods: int = 1, *,
                        n_phase: int = 24, n_flight: int = 12) -> list[Period1Orbit]:
    """All period-1 orbits found by a multi-start over the impact phase (cold start).

    Solutions whose flights leave the walls or reach a wall early are discarded.  Sorted by
    impact phase.
    """
    if not isinstance(periods, int) or periods < 1:
        from .parameters import ParameterError
        raise ParameterError([("periods", f"must be an integer >= 1, got {periods!r}")])
    model = _as_model(params_or_model)
    period = model.parameters.period
    orbits: list[Period1Orbit] = []
    for start in _grid_starts(model, periods, n_phase, n_flight):
        found = _newton(model, start, periods)
        if found is None:
            continue
        x, res = found
        shift = math.floor(x[0] / period) * period
        x = x - np.array([shift, 0.0, shift, 0.0])
        if any(_same(x, o) for o in orbits):
            continue
        if not _is_valid(model, x, periods):
            continue
        orbits.append(_orbit(model, x, periods, res))
    return sorted(orbits, key=lambda o: o.t_i)


def merge_orbits(first: Sequence[Period1Orbit], more: Sequence[Period1Orbit]
                 ) -> list[Period1Orbit]:
    """``first`` plus the orbits of ``more`` that are not already among them, by impact phase."""
    out = list(first)
    for orbit in more:
        if not any(_same(orbit.unknowns, o) for o in out):
            out.append(orbit)
    return sorted(out, key=lambda o: o.t_i)


def _same(x, orbit: Period1Orbit, tol: float = 1e-7) -> bool:
    period = 2.0 * math.pi / orbit.omega
    dt = abs(math.remainder(x[0] - orbit.t_i, period))
    return (dt < tol and abs(x[1] - orbit.velocity_i) < tol * 10
            and abs((x[2] - x[0]) - (orbit.t_j - orbit.t_i)) < tol)
