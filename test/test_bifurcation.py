"""Continuation, general impact sequences and brute-force diagrams (issue 5).

Physics is checked by independent routes: multiple-shooting Jacobians against finite
differences, the Poincaré-map Jacobian against perturbed simulations, continuation against
brute-force simulation, and critical values found from both ends of a range.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_passenger.model.bruteforce import brute_force_diagram
from vehicle_passenger.model.continuation import (continue_branch, defining_defect,
                                                  sweep_period1, switch_period_doubling)
from vehicle_passenger.model.parameters import load_parameters
from vehicle_passenger.model.periodic import find_period1_orbits
from vehicle_passenger.model.sequences import (PERIOD1, ImpactSequence, make_orbit,
                                               orbit_from_simulation, sequence_map_jacobian,
                                               sequence_residual, solve_sequence)
from vehicle_passenger.model.simulate import Model, simulate

PAPER = load_parameters()


@pytest.fixture(scope="module")
def sweep_c3_0():
    return sweep_period1(PAPER.replace(seat_damping=0.0), "amplitude", 0.0, 1.0, 300)


def _stable_orbit(params):
    model = Model.from_parameters(params)
    orbits = [make_orbit(model, PERIOD1, o.unknowns) for o in find_period1_orbits(model)]
    return next(o for o in orbits if o.is_stable)


def _first(bifurcations, kind):
    return [b for b in bifurcations if b.type == kind]


# -- multiple shooting ------------------------------------------------------------------------

@pytest.mark.parametrize("amplitude, walls", [(0.6, (1, 2, 2)), (0.8, (1, 1, 2)),
                                              (0.47, (1, 2, 1, 2))])
def test_sequence_jacobian_matches_finite_differences(amplitude, walls):
    params = PAPER.replace(amplitude=amplitude)
    orbit = orbit_from_simulation(params, 0.7936, params.front_wall_angle, -5.2655)
    assert orbit is not None and orbit.sequence.walls == walls
    model = Model.from_parameters(params)
    x = orbit.unknowns + 1e-3 * np.sin(np.arange(orbit.unknowns.size) + 1.0)
    _, jac = sequence_residual(model, orbit.sequence, x)
    fd = np.empty_like(jac)
    for k in range(x.size):
        h = np.zeros_like(x)
        h[k] = 1e-6
        fd[:, k] = (sequence_residual(model, orbit.sequence, x + h)[0]
                    - sequence_residual(model, orbit.sequence, x - h)[0]) / 2e-6
    assert np.max(np.abs(jac - fd)) < 1e-6 * max(1.0, np.max(np.abs(jac)))


def _simulated_return(model, seq, t0, v0):
    """(t, Θ̇ after) of the impact that closes one period of ``seq``, by simulation."""
    period = model.parameters.period
    result = simulate(model, t0, model.passenger.front_wall_angle, v0,
                      (seq.periods + 0.5) * period)
    return result.impacts[seq.impacts - 1].time, result.impacts[seq.impacts - 1].velocity_after


@pytest.mark.parametrize("amplitude", [0.4, 0.6, 0.8])
def test_map_jacobian_matches_perturbed_simulations(amplitude):
    """DP (product of flight Jacobians) against the Poincaré map evaluated by simulation."""
    params = PAPER.replace(amplitude=amplitude)
    orbit = orbit_from_simulation(params, 0.7936, params.front_wall_angle, -5.2655)
    model = Model.from_parameters(params)
    dp = sequence_map_jacobian(model, orbit.sequence, orbit.unknowns)
    # The simulation's first impact at t0 is the wall-1 impact itself: start just after it.
    t0, v0 = orbit.times[0], orbit.velocities[0]
    fd = np.empty((2, 2))
    for k, h in enumerate((1e-6, 1e-6)):
        dt, dv = (h, 0.0) if k == 0 else (0.0, h)
        plus = np.array(_simulated_return(model, orbit.sequence, t0 + dt, v0 + dv))
        minus = np.array(_simulated_return(model, orbit.sequence, t0 - dt, v0 - dv))
        fd[:, k] = (plus - minus) / (2 * h)
    assert np.allclose(dp, fd, rtol=1e-5, atol=1e-5)


def test_period1_sequence_reproduces_eq32_solution():
    model = Model.from_parameters(PAPER)
    found = find_period1_orbits(model)
    stable = next(o for o in found if o.is_stable)
    orbit = solve_sequence(model, PERIOD1, stable.unknowns)
    assert orbit is not None
    assert np.allclose(orbit.unknowns, stable.unknowns, atol=1e-10)
    assert np.allclose(np.array(orbit.eigenvalues), np.array(stable.eigenvalues), atol=1e-10)


def test_impact_sequence_parsing_and_doubling():
    assert ImpactSequence.parse("1,2,2").walls == (1, 2, 2)
    assert ImpactSequence.parse("1-2/2") == ImpactSequence((1, 2), 2)
    assert PERIOD1.doubled() == ImpactSequence((1, 2, 1, 2), 2)


# -- continuation -----------------------------------------------------------------------------

def test_located_bifurcations_satisfy_their_defining_conditions(sweep_c3_0):
    bifs = sweep_c3_0.bifurcations
    kinds = {b.type for b in bifs}
    assert {"saddle_node", "period_doubling", "node_focus", "grazing"} <= kinds
    for b in bifs:
        if b.type == "grazing":
            continue
        assert defining_defect(b.type, b.orbit.eigenvalues) < 1e-6, b
    for b in _first(bifs, "saddle_node"):
        assert min(abs(lam - 1.0) for lam in b.orbit.eigenvalues) < 1e-6
    for b in _first(bifs, "period_doubling"):
        assert min(abs(lam + 1.0) for lam in b.orbit.eigenvalues) < 1e-6


def test_paper_sequence_of_critical_values_c3_0(sweep_c3_0):
    """Fig. 2: saddle-node, node→focus, focus→node, node→focus, focus→node, period doubling,
    in this order along the stable branch (paper: 0.064, 0.066, 0.141, 0.201, 0.433, 0.44)."""
    main = next(br for br in sweep_c3_0.branches if br.values.min() < 0.1)
    seq = [(b.type, b.detail.get("to")) for b in sorted(main.bifurcations, key=lambda b: b.value)
           if b.type != "grazing"]
    assert seq == [("saddle_node", None), ("node_focus", "focus"), ("node_focus", "node"),
                   ("node_focus", "focus"), ("node_focus", "node"), ("period_doubling", None)]
    values = sorted(b.value for b in main.bifurcations if b.type != "grazing")
    paper = [0.064, 0.066, 0.141, 0.201, 0.433, 0.44]
    assert all(abs(v - q) / q < 0.06 for v, q in zip(values, paper))


def test_same_critical_values_from_either_end():
    """Continue up from A = 0.1 and down from A = 0.47 (past the period doubling, from the
    cold-started saddle of the second kind): identical bifurcation values."""
    up_orbit = _stable_orbit(PAPER.replace(amplitude=0.1))
    top = PAPER.replace(amplitude=0.47)
    model = Model.from_parameters(top)
    down_orbit = next(make_orbit(model, PERIOD1, o.unknowns) for o in find_period1_orbits(model)
                      if o.classification == "saddle_second_kind")
    up = continue_branch(PAPER.replace(amplitude=0.1), "amplitude", up_orbit, 0.1, 0.47,
                         direction=+1, max_step=0.004)
    down = continue_branch(top, "amplitude", down_orbit, 0.1, 0.47, direction=-1,
                           max_step=0.003)
    pick = lambda br: sorted((b.value, b.type) for b in br.bifurcations  # noqa: E731
                             if b.type in ("node_focus", "period_doubling"))
    a, b = pick(up), pick(down)
    assert [k for _, k in a] == [k for _, k in b]
    assert [k for _, k in a] == ["node_focus"] * 3 + ["period_doubling"]
    for (va, _), (vb, _) in zip(a, b):
        assert abs(va - vb) < 1e-8


def test_fold_is_passed_and_unstable_part_traced(sweep_c3_0):
    main = next(br for br in sweep_c3_0.branches if br.values.min() < 0.1)
    classes = {pt.orbit.classification for pt in main.points}
    assert "saddle_first_kind" in classes and "stable_node" in classes
    fold = _first(main.bifurcations, "saddle_node")[0]
    assert main.values.min() >= fold.value - 1e-9
    # Below the fold no period-1 orbit exists (cold multi-start, an independent route).
    assert find_period1_orbits(PAPER.replace(amplitude=fold.value - 1e-3)) == []
    assert len(find_period1_orbits(PAPER.replace(amplitude=fold.value + 1e-3))) >= 2


def test_grazing_is_a_tangency(sweep_c3_0):
    grazings = _first(sweep_c3_0.bifurcations, "grazing")
    assert grazings
    for g in grazings:
        orbit = g.orbit
        params = PAPER.replace(amplitude=g.value)
        model = Model.from_parameters(params)
        k = g.detail["flight"]
        n = orbit.sequence.impacts
        t_a, v_a = orbit.times[k], orbit.velocities[k]
        t_b = orbit.times[k + 1] if k + 1 < n else orbit.times[0] + orbit.sequence.periods
        theta_a = model.passenger.wall_angle(orbit.sequence.walls[k])
        if g.detail["kind"] == "impact":
            assert abs(g.detail["velocity_before"]) < 1e-4
            continue
        flight = model.flight(t_a, theta_a, v_a)
        ts = np.linspace(t_a + 1e-4, t_b - 1e-4, 20001)
        theta = np.array([flight.state(t)[0] for t in ts])
        gap = min(model.passenger.front_wall_angle - theta.max(),
                  theta.min() - model.passenger.rear_wall_angle)
        assert -1e-9 < gap < 1e-5


def test_continuation_in_seat_damping_finds_saddle_node():
    """Fig. 4 (A = 0.4): the saddle-node C3_cr1 (paper 173 analytic, 169 numerical)."""
    sw = sweep_period1(PAPER, "seat_damping", 0.0, 200.0, 200)
    folds = _first(sw.bifurcations, "saddle_node")
    assert len(folds) == 1 and 160 < folds[0].value < 180
    assert defining_defect("saddle_node", folds[0].orbit.eigenvalues) < 1e-6
    # Beyond the fold, no period-1 orbit (independent: cold multi-start).
    assert find_period1_orbits(PAPER.replace(seat_damping=folds[0].value + 0.5)) == []


# -- period doubling, period-2 orbit, brute force ---------------------------------------------

@pytest.fixture(scope="module")
def period2_branch(sweep_c3_0):
    pd = min(_first(sweep_c3_0.bifurcations, "period_doubling"), key=lambda b: b.value)
    branch = switch_period_doubling(PAPER, "amplitude", pd, 0.0, 1.0)
    assert branch is not None
    return pd, branch


def test_period2_orbit_born_at_period_doubling_is_the_simulated_attractor(period2_branch):
    pd, branch = period2_branch
    assert branch.sequence == ImpactSequence((1, 2, 1, 2), 2)
    pd2 = min(_first(branch.bifurcations, "period_doubling"), key=lambda b: b.value)
    assert pd.value < pd2.value  # A_cr6 < A_cr7 (paper: 0.44 < 0.478)
    assert defining_defect("period_doubling", pd2.orbit.eigenvalues) < 1e-6
    value = 0.5 * (pd.value + pd2.value)
    params = PAPER.replace(amplitude=value)
    k = int(np.argmin(np.abs(branch.values - value)))
    analytic = solve_sequence(params, branch.sequence, branch.points[k].orbit)
    assert analytic is not None and analytic.is_stable
    # Brute force from the paper's initial state converges to this period-2 orbit.
    diagram = brute_force_diagram(params.replace(), "amplitude", [value], periods=300,
                                  record_periods=20, workers=1)
    phases, velocities = diagram.at(value)
    expected = np.array(analytic.impacts(1))
    for ph, v in zip(phases, velocities):
        d = np.min(np.abs(np.angle(np.exp(1j * (ph - expected[:, 0])))) +
                   np.abs(v - expected[:, 1]))
        assert d < 1e-6
    assert len({round(v, 6) for v in velocities}) == 2  # two distinct wall-1 impacts


def test_brute_force_lies_on_stable_analytic_branch(sweep_c3_0):
    """Started near the analytic orbit (as in the paper), the simulation settles on it; the
    start is off the orbit by 1e-3 s and 1e-2 rad/s, so the transient is real."""
    main = next(br for br in sweep_c3_0.branches if br.values.min() < 0.1)
    values = [0.1, 0.25, 0.4]
    orbits = []
    for value in values:
        params = PAPER.replace(amplitude=value)
        stable = [pt for pt in main.points if pt.orbit.is_stable]
        near = min(stable, key=lambda pt: abs(pt.value - value))
        orbits.append(solve_sequence(params, PERIOD1, near.orbit))
    starts = [(o.t_i + 1e-3, PAPER.front_wall_angle, o.velocity_i + 1e-2) for o in orbits]
    diagram = brute_force_diagram(PAPER, "amplitude", values, periods=200, record_periods=20,
                                  workers=2, initial_state=starts)
    for value, orbit in zip(values, orbits):
        phases, velocities = diagram.at(value)
        assert phases.size >= 20
        assert np.max(np.abs(np.angle(np.exp(1j * (phases - orbit.phase_i))))) < 1e-6
        assert np.max(np.abs(velocities - orbit.velocity_i)) < 1e-6


def test_brute_force_parallel_equals_serial():
    values = np.linspace(0.3, 0.5, 6)
    a = brute_force_diagram(PAPER, "amplitude", values, periods=60, record_periods=10, workers=2)
    b = brute_force_diagram(PAPER, "amplitude", values, periods=60, record_periods=10, workers=1)
    assert np.array_equal(a.values, b.values)
    assert np.allclose(a.phases, b.phases, atol=0, rtol=0)
    assert math.isclose(float(a.velocities.sum()), float(b.velocities.sum()), rel_tol=0,
                        abs_tol=0)


@pytest.mark.parametrize("amplitude, seat_damping", [(0.4, 0.0), (0.4, 100.0), (0.6, 0.0),
                                                     (0.8, 0.0), (0.47, 0.0), (0.7, 100.0)])
def test_map_determinant_obeys_liouville(amplitude, seat_damping):
    """Independent check of DP: a flight contracts the flux measure |Θ̇| dt dΘ̇ by
    exp(-C3/(mL²) τ) and an impact scales it by μ², so over one period
    det DP = Π μ_k² · exp(-C3 N T / (mL²)), whatever the impact sequence."""
    params = PAPER.replace(amplitude=amplitude, seat_damping=seat_damping)
    orbit = orbit_from_simulation(params, 0.7936, params.front_wall_angle, -5.2655)
    assert orbit is not None
    model = Model.from_parameters(params)
    dp = sequence_map_jacobian(model, orbit.sequence, orbit.unknowns)
    mu = {1: params.front_restitution, 2: params.rear_restitution}
    expected = math.prod(mu[w] ** 2 for w in orbit.sequence.walls) * math.exp(
        -seat_damping / (params.passenger_mass * params.bar_length ** 2)
        * orbit.sequence.periods * params.period)
    assert abs(np.linalg.det(dp) - expected) < 1e-9 * max(1.0, np.max(np.abs(dp)))


@pytest.mark.parametrize("parameter, fixed, values", [
    ("amplitude", {"seat_damping": 0.0}, [0.08, 0.12, 0.18, 0.3, 0.43]),
    ("amplitude", {"seat_damping": 100.0}, [0.28, 0.35, 0.45, 0.52, 0.7]),
    ("seat_damping", {"amplitude": 0.4}, [20.0, 80.0, 120.0, 165.0]),
])
def test_brute_force_on_stable_branches_of_each_sweep(parameter, fixed, values):
    """Figs. 2-4: wherever continuation says the period-1 orbit is stable, the simulation
    started off it (1e-3 s, 1e-2 rad/s) settles on it to 1e-6 in phase and velocity."""
    params = PAPER.replace(**fixed)
    lo, hi = (0.0, 1.0) if parameter == "amplitude" else (0.0, 200.0)
    sweep = sweep_period1(params, parameter, lo, hi, 200)
    orbits = []
    for value in values:
        stable = [pt for br in sweep.branches for pt in br.points if pt.orbit.is_stable]
        near = min(stable, key=lambda pt: abs(pt.value - value))
        assert abs(near.value - value) < 0.01 * (hi - lo)
        orbit = solve_sequence(params.replace(**{parameter: value}), PERIOD1, near.orbit)
        assert orbit is not None and orbit.is_stable
        orbits.append(orbit)
    starts = [(o.t_i + 1e-3, params.front_wall_angle, o.velocity_i + 1e-2) for o in orbits]
    diagram = brute_force_diagram(params, parameter, values, periods=200, record_periods=10,
                                  workers=2, initial_state=starts)
    for value, orbit in zip(values, orbits):
        phases, velocities = diagram.at(value)
        assert phases.size == 10
        assert np.max(np.abs(np.angle(np.exp(1j * (phases - orbit.phase_i))))) < 1e-6
        assert np.max(np.abs(velocities - orbit.velocity_i)) < 1e-6


def test_continuation_in_speed_matches_cold_multistart():
    """Any parameter: continuation in the vehicle speed (which also changes the period T);
    branch points are the orbits an independent cold multi-start finds at those speeds."""
    sweep = sweep_period1(PAPER, "speed", 8.0, 12.0, 100)
    assert sweep.branches
    for b in sweep.bifurcations:
        if b.type != "grazing":
            assert defining_defect(b.type, b.orbit.eigenvalues) < 1e-6
    branch = max(sweep.branches, key=lambda br: len(br.points))
    for pt in branch.points[:: max(1, len(branch.points) // 4)]:
        cold = find_period1_orbits(PAPER.replace(speed=pt.value))
        period = PAPER.replace(speed=pt.value).period
        assert any(abs(math.remainder(o.t_i - pt.orbit.t_i, period)) < 1e-8 and
                   abs(o.velocity_i - pt.orbit.velocity_i) < 1e-8 for o in cold)


def test_sweep_traces_each_branch_once(sweep_c3_0):
    """At C3 = 0 the cold multi-start at A = 0.51 finds four period-1 orbits; they lie on two
    branches (each with a fold), and the sweep traces each branch once."""
    assert len(find_period1_orbits(PAPER.replace(amplitude=0.51))) == 4
    assert len(sweep_c3_0.branches) == 2
    at = [[pt for pt in br.points if abs(pt.value - 0.51) < 0.004] for br in sweep_c3_0.branches]
    t_is = sorted({round(pt.orbit.t_i, 2) for pts in at for pt in pts})
    assert len(t_is) == 4
