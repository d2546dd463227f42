"""The passenger forced by a measured chassis pitch: its period-1 orbits and stability margin.

Eq. (13) involves the chassis only through ψ(t) (and ψ̇ when C3 > 0).  With the pitch identified
as ``ψ(t) = offset + Ψ sin(2π f τ + φ)`` (:mod:`.excitation`, τ = t - reference time) the model
of :mod:`.simulate` is built from the passenger's own parameters (m, L, K3, C3, walls,
restitutions) and that pitch; the forcing period is 1/f.  Everything of :mod:`.periodic`,
:mod:`.sequences` and :mod:`.continuation` then applies unchanged: those modules take the
forcing period from ``Parameters.period = wavelength / speed``, so the parameters carry
``wavelength = speed / f`` (chassis and road values are not used by this model).

**Margin.**  The factor ``s`` by which the pitch oscillation may grow (``ψ = offset + s Ψ sin(…)``)
before the stable period-1 orbit is lost, minus one: ``margin = s_cr - 1``, with ``s_cr`` the
first bifurcation met when continuing the orbit from ``s = 1`` upwards (period doubling,
saddle-node, Neimark-Sacker, or a grazing that ends the branch).  The continuation is
:func:`.continuation.continue_branch` with the ``amplitude`` slot of the parameters carrying
``s`` and a model factory that scales the oscillation by it.  Since the chassis is linear, a
road amplitude scaled by ``s`` scales the pitch oscillation by ``s`` (the offset is the static
sag, independent of the road): for the paper's vehicle ``margin = A_cr / A - 1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from .continuation import continue_branch
from .excitation import Excitation
from .parameters import ParameterError, Parameters
from .passenger import Passenger
from .periodic import Period1Orbit, find_period1_orbits, solve_period1
from .sequences import PERIOD1, make_orbit
from .signals import Signal, constant, harmonic
from .simulate import Model

#: The kinds of stability loss the margin names.
MARGIN_KINDS = ("period_doubling", "saddle_node", "grazing", "neimark_sacker")


def forced_parameters(params: Parameters, frequency: float) -> Parameters:
    """``params`` with the forcing period 1/``frequency`` (Hz) and the ``amplitude`` slot 1 (the
    oscillation scale of :func:`forced_model`)."""
    if not (math.isfinite(frequency) and frequency > 0):
        raise ParameterError([("frequency", f"must be a finite number > 0 Hz, got {frequency!r}")])
    return params.replace(wavelength=params.speed / frequency, amplitude=1.0)


def pitch_signal(excitation: Excitation, scale: float = 1.0) -> Signal:
    """``offset + scale Ψ sin(ω τ + φ)`` as a :class:`.signals.Signal` in model time
    τ = t - ``excitation.reference_time``, rad."""
    return Signal((constant(excitation.offset),
                   harmonic(scale * excitation.amplitude, excitation.omega, excitation.phase)))


def forced_model(params: Parameters, excitation: Excitation, scale: float = 1.0,
                 passenger: Passenger | None = None) -> Model:
    """The model of Eq. (13) forced by the identified pitch (oscillation scaled by ``scale``).

    Model time is τ = t - ``excitation.reference_time`` (s): add the reference time to orbit
    times to get times in the caller's base.
    """
    p = forced_parameters(params, excitation.frequency)
    if scale != 1.0:
        p = p.replace(amplitude=scale)
    return Model(p, passenger or Passenger.from_parameters(params), pitch_signal(excitation, scale))


def _scaled_factory(excitation: Excitation, passenger: Passenger):
    """The model factory of the margin's continuation: ``params.amplitude`` is the scale."""
    def factory(p: Parameters) -> Model:
        return Model(p, passenger, pitch_signal(excitation, p.amplitude))
    return factory


@dataclass(frozen=True)
class ForcedOrbits:
    """Every period-1 orbit found for an excitation, and the one the monitor follows.

    ``orbits``: sorted by impact phase, times in model time (τ); ``stable``: the stable orbit
    (fewest forcing periods, then least impact energy) or None; ``nearest``: ``stable`` if
    there is one, else the orbit whose largest |eigenvalue| is nearest to 1 (None: no orbit);
    ``cold``: whether a cold multi-start was run.
    """

    orbits: tuple[Period1Orbit, ...]
    stable: Period1Orbit | None
    nearest: Period1Orbit | None
    cold: bool


def _retime(orbit: Period1Orbit, old: Excitation, new: Excitation) -> tuple[float, ...]:
    """The unknowns of ``orbit`` (found for ``old``) moved to the same forcing phase of ``new``:
    impacts keep ω t + φ, so t_new = (ω_old t + φ_old - φ_new) / ω_new."""
    t_i, v_i, t_j, v_j = orbit.unknowns
    w0, w1 = old.omega, new.omega
    shift = old.phase - new.phase
    return ((w0 * t_i + shift) / w1, v_i, (w0 * t_j + shift) / w1, v_j)


def _pick(orbits: Sequence[Period1Orbit]) -> tuple[Period1Orbit | None, Period1Orbit | None]:
    stable = [o for o in orbits if o.is_stable]
    best = min(stable, key=lambda o: (o.periods, sum(o.impact_energy)), default=None)
    if best is not None:
        return best, best
    nearest = min(orbits, key=lambda o: abs(max(abs(lam) for lam in o.eigenvalues) - 1.0),
                  default=None)
    return None, nearest


def forced_orbits(params: Parameters, excitation: Excitation,
                  previous: ForcedOrbits | None = None,
                  previous_excitation: Excitation | None = None, *, search: bool = True,
                  n_phase: int = 24, n_flight: int = 12) -> ForcedOrbits:
    """The period-1 orbits (Eq. 32) of the passenger forced by ``excitation``.

    Warm: each orbit of ``previous`` (found for ``previous_excitation``) is re-solved by Newton
    from its retimed unknowns.  If that leaves no stable orbit (the tracked orbit is lost) and
    ``search`` is true (or a tracked orbit was not found again), a cold multi-start (:func:`.periodic.find_period1_orbits`) looks for
    every orbit, e.g. a coexisting stable branch.  Cold when there is no previous result.
    """
    model = forced_model(params, excitation)
    found: list[Period1Orbit] = []
    if previous is not None and previous_excitation is not None:
        for orbit in previous.orbits:
            solved = solve_period1(model, _retime(orbit, previous_excitation, excitation),
                                   orbit.periods)
            if solved is not None and not any(abs(solved.t_i - o.t_i) < 1e-7 and
                                              abs(solved.velocity_i - o.velocity_i) < 1e-6
                                              for o in found):
                found.append(solved)
        stable, nearest = _pick(found)
        if stable is not None or (not search and len(found) == len(previous.orbits)):
            return ForcedOrbits(tuple(sorted(found, key=lambda o: o.t_i)), stable, nearest, False)
    orbits = find_period1_orbits(model, n_phase=n_phase, n_flight=n_flight)
    stable, nearest = _pick(orbits)
    return ForcedOrbits(tuple(orbits), stable, nearest, True)


def same_excitation(a: Excitation, b: Excitation, tolerance: float) -> bool:
    """Whether ``a`` and ``b`` force the same orbits within ``tolerance``: frequency and
    amplitude within that relative difference, offsets within that fraction of the amplitude
    (the phase only shifts the orbits in time)."""
    return (abs(a.frequency - b.frequency) <= tolerance * b.frequency
            and abs(a.amplitude - b.amplitude) <= tolerance * b.amplitude
            and abs(a.offset - b.offset) <= tolerance * b.amplitude)


@dataclass(frozen=True)
class Margin:
    """How much rougher the excitation may get before the stable period-1 orbit is lost.

    ``margin``: s_cr - 1 as a fraction (0.14: the pitch oscillation may grow by 14 %), None when
    there is no stable orbit or no loss was found up to ``searched`` (then ``margin_to`` is None
    too); ``margin_to``: one of :data:`MARGIN_KINDS` or None; ``searched``: the largest growth
    examined, a fraction; ``orbit``: the orbit at the loss (in the scaled model), or None.
    """

    margin: float | None
    margin_to: str | None
    searched: float
    orbit: object | None = None

    def as_dict(self) -> dict:
        return {"margin": self.margin, "margin_to": self.margin_to}


def stability_margin(params: Parameters, excitation: Excitation, orbit: Period1Orbit | None, *,
                     max_growth: float = 1.0, step: float = 0.01) -> Margin:
    """The :class:`Margin` of the stable ``orbit`` of the passenger forced by ``excitation``.

    Continuation in the oscillation scale s from 1 to ``1 + max_growth`` with steps of at most
    ``step`` in s (the bifurcation itself is located to ~1e-12 by the engine).
    """
    if orbit is None or not orbit.is_stable:
        return Margin(None, None, max_growth)
    passenger = Passenger.from_parameters(params)
    factory = _scaled_factory(excitation, passenger)
    base = forced_parameters(params, excitation.frequency)
    start = make_orbit(factory(base), PERIOD1, orbit.unknowns)
    branch = continue_branch(base, "amplitude", start, 1.0, 1.0 + max_growth, direction=1,
                             max_step=step, model_factory=factory)
    for bif in branch.bifurcations:
        if bif.type in MARGIN_KINDS and bif.value > 1.0:
            return Margin(bif.value - 1.0, bif.type, max_growth, bif.orbit)
    return Margin(None, None, max_growth)


#: The test function of :mod:`.continuation` (index into ``test_functions``) whose zero defines
#: each kind of loss that a warm update can re-locate (a grazing is re-located by continuation).
_TEST_INDEX = {"saddle_node": 0, "period_doubling": 1, "neimark_sacker": 2}


def update_margin(params: Parameters, excitation: Excitation, orbit: Period1Orbit | None,
                  previous: Margin | None, previous_excitation: Excitation | None, *,
                  max_growth: float = 1.0, step: float = 0.01, checks: int = 4) -> Margin:
    """The :class:`Margin` for a new excitation, warm from the previous one when possible.

    The loss happens at an absolute pitch oscillation ``s_cr Ψ`` that depends on the frequency
    and the offset only, so the previous one gives the guess ``s = s_cr,prev Ψ_prev / Ψ``; the
    defining test function of the same kind (:func:`.continuation.test_functions`) is then
    solved for s by a secant-bracketed Brent search with the orbit re-solved by Newton at each
    s, and the orbit is checked stable at ``checks`` scales between 1 and the root.  Anything
    else (no previous margin, a grazing, a failed Newton, a bracket not found, an unstable check)
    falls back to the full continuation of :func:`stability_margin`.
    """
    from scipy.optimize import brentq

    from .continuation import test_functions
    from .sequences import newton_sequence

    cold = lambda: stability_margin(params, excitation, orbit, max_growth=max_growth,  # noqa: E731
                                    step=step)
    if (orbit is None or not orbit.is_stable or previous is None or previous.margin is None
            or previous_excitation is None or previous.margin_to not in _TEST_INDEX
            or excitation.amplitude <= 0):
        return cold()
    index = _TEST_INDEX[previous.margin_to]
    passenger = Passenger.from_parameters(params)
    factory = _scaled_factory(excitation, passenger)
    base = forced_parameters(params, excitation.frequency)
    guess = (1.0 + previous.margin) * previous_excitation.amplitude / excitation.amplitude
    if not 1.0 < guess < 1.0 + max_growth:
        return cold()
    state = {"x": orbit.unknowns, "s": 1.0}

    def solve(s: float):
        """The orbit at scale s, Newton from the nearest solved one (None: lost)."""
        model = factory(base.replace(amplitude=s))
        found = newton_sequence(model, PERIOD1, state["x"])
        if found is None:
            raise _WarmFailed
        state["x"], state["s"] = found[0], s
        return make_orbit(model, PERIOD1, found[0], found[1])

    try:
        for k in range(checks):
            if not solve(1.0 + (guess - 1.0) * (k + 1) / (checks + 1)).is_stable:
                raise _WarmFailed
        width = 0.02 * (guess - 1.0)
        lo = max(1.0 + 0.5 * (guess - 1.0), guess - width)
        g_lo = test_functions(solve(lo).jacobian)[index]
        hi = guess + width
        g_hi = test_functions(solve(hi).jacobian)[index]
        if not g_lo * g_hi < 0:
            raise _WarmFailed
        root = brentq(lambda s: test_functions(solve(s).jacobian)[index], lo, hi, xtol=1e-13)
        at = solve(root)
    except (_WarmFailed, ValueError, ParameterError):
        return cold()
    if at.residual > 1e-9:
        return cold()
    return Margin(root - 1.0, previous.margin_to, max_growth, at)


class _WarmFailed(Exception):
    pass
