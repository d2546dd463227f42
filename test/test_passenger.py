"""The passenger's closed-form flight (Eqs. 15-21) against numerical integration of Eq. (13),
in every root case of Eq. (A.10), and the certified event search."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from vehicle_passenger.model import GRAVITY, Model, load_parameters
from vehicle_passenger.model.events import first_crossing
from vehicle_passenger.model.reference import paper_steady_pitch

MGL = 150 * GRAVITY * 0.6  # m g L of the paper's passenger
ML2 = 150 * 0.36


def _cases():
    repeated = math.sqrt(4 * ML2 * (2000.0 - MGL))
    resonant_k3 = MGL + ML2 * (2 * math.pi) ** 2  # undamped, natural frequency = ω
    return {
        "paper: distinct real, K3 < mgL": dict(),
        "distinct real, damped, K3 < mgL": dict(seat_damping=100.0),
        "complex roots, K3 > mgL": dict(seat_stiffness=2000.0, seat_damping=10.0),
        "repeated root (critical damping)": dict(seat_stiffness=2000.0, seat_damping=repeated),
        "overdamped, K3 > mgL": dict(seat_stiffness=2000.0, seat_damping=1000.0),
        "K3 = mgL, damped (no restoring term)": dict(seat_stiffness=MGL, seat_damping=50.0),
        "K3 = mgL, undamped (double zero root)": dict(seat_stiffness=MGL),
        "undamped resonance with the road": dict(seat_stiffness=resonant_k3),
    }


@pytest.mark.parametrize("case", list(_cases()))
def test_flight_matches_integration_of_eq_13(case):
    params = load_parameters(overrides=_cases()[case])
    model = Model.from_parameters(params)
    psi = paper_steady_pitch(params)  # ψ by the paper's real formulas: an independent route
    p = model.passenger

    def rhs(t, z):
        force = p.gravity_stiffness * psi(t) - p.inertia * psi(t, 2)
        return [z[1], (force - p.seat_damping * z[1] - p.net_stiffness * z[0]) / p.inertia]

    t0, theta0, theta_dot0 = 0.37, 0.1, -0.4
    t = np.linspace(t0, t0 + 1.5, 61)
    sol = solve_ivp(rhs, (t0, t[-1]), [theta0, theta_dot0], t_eval=t, rtol=1e-12, atol=1e-14,
                    method="DOP853")
    flight = model.flight(t0, theta0, theta_dot0)
    closed = np.array([flight.state(x) for x in t]).T
    scale = max(1.0, np.max(np.abs(sol.y)))
    assert np.max(np.abs(closed - sol.y)) < 1e-9 * scale, case


def test_root_cases_are_classified():
    cases = _cases()
    kinds = {name: Model.from_parameters(load_parameters(overrides=o)).passenger.homogeneous.case
             for name, o in cases.items()}
    assert kinds["paper: distinct real, K3 < mgL"] == "distinct_real"
    assert kinds["complex roots, K3 > mgL"] == "complex"
    assert kinds["repeated root (critical damping)"] == "repeated"
    assert kinds["K3 = mgL, undamped (double zero root)"] == "repeated"


def test_static_offset_is_undefined_without_restoring_term():
    from vehicle_passenger.model import ParameterError

    model = Model.from_parameters(load_parameters(overrides={"seat_stiffness": MGL}))
    with pytest.raises(ParameterError, match="A3\\* of Eq. \\(A.8\\) is undefined"):
        model.passenger.static_offset(0.02)


def test_fundamental_solutions_are_continuous_across_the_repeated_root():
    base = load_parameters(overrides={"seat_stiffness": 2000.0})
    critical = math.sqrt(4 * ML2 * (2000.0 - MGL))
    values = []
    for c3 in (critical * (1 - 1e-9), critical, critical * (1 + 1e-9)):
        hom = Model.from_parameters(base.replace(seat_damping=c3)).passenger.homogeneous
        values.append(np.array(hom.fundamental(0.7)))
    assert np.max(np.abs(values[0] - values[1])) < 1e-7
    assert np.max(np.abs(values[2] - values[1])) < 1e-7


def test_impact_law_eq_18():
    p = Model.from_parameters(load_parameters()).passenger
    after, energy = p.impact(1, 5.0)
    assert after == pytest.approx(-0.8 * 5.0)
    assert energy == pytest.approx(0.5 * p.inertia * (25.0 - 16.0))


def _apex(model, t0, theta0, v0):
    """Time and height of the flight's first maximum (independent of the event search)."""
    flight = model.flight(t0, theta0, v0)
    half_period = math.pi / abs(model.passenger.roots()[0].imag)  # Θ̇ > 0 turns within it
    t_top = brentq(lambda t: flight.state(t)[1], t0 + 1e-6, t0 + half_period, xtol=1e-15)
    return t_top, flight.state(t_top)[0]


def test_a_graze_by_one_nanoradian_is_found_and_a_near_miss_is_not():
    params = load_parameters(overrides={"seat_stiffness": 1500.0, "amplitude": 0.0})
    model = Model.from_parameters(params)
    p = model.passenger
    t0, theta0 = 0.0, p.rear_wall_angle
    # Bisection on the launch speed for an apex exactly at the front wall.
    lo, hi = 0.1, 20.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _apex(model, t0, theta0, mid)[1] > p.front_wall_angle:
            hi = mid
        else:
            lo = mid
    v_graze = 0.5 * (lo + hi)
    for dv, hits_front in ((+2e-9, True), (-2e-9, False)):
        t_top, top = _apex(model, t0, theta0, v_graze + dv)
        assert abs(top - p.front_wall_angle) < 1e-8
        assert (top > p.front_wall_angle) == hits_front
        hit = model.next_impact(model.flight(t0, theta0, v_graze + dv), t0 + 5.0)
        assert hit is not None
        if hits_front:
            assert hit[1] == 1 and hit[0] == pytest.approx(t_top, abs=1e-3)
        else:
            assert hit[1] == 2 and hit[0] > t_top


def test_first_crossing_finds_a_touch_inside_one_step():
    # f(t) = 1 - (t - 0.5)^2 * 4 + ... dips to exactly eps above / below the bound 0.
    for eps, expect in ((1e-14, True), (-1e-14, False)):
        def evaluate(t, eps=eps):
            return (4 * (t - 0.5) ** 2 - eps, 8 * (t - 0.5), 8.0, 0.0)

        hit = first_crossing(evaluate, lambda t, h, v: (8.0, 0.0, 0.0), ((1.0, 0.0),),
                             0.0, 1.0, max_step=1.0)
        assert (hit is not None) == expect
        if expect:
            assert evaluate(hit[0])[0] <= 0.0
            assert abs(hit[0] - 0.5) < 1e-6


@pytest.mark.parametrize("case", list(_cases()))
def test_scalar_and_vectorised_fundamental_solutions_agree(case):
    """The event search uses the scalar form, sampling the numpy form: one formula, two codes."""
    hom = Model.from_parameters(load_parameters(overrides=_cases()[case])).passenger.homogeneous
    tau = np.linspace(0.0, 2.0, 41)
    vectorised = np.array(hom.fundamental_array(tau))
    scalar = np.array([hom.fundamental(x) for x in tau]).T
    assert np.allclose(vectorised, scalar, rtol=1e-13, atol=1e-13)
