"""Brute-force numerical bifurcation diagrams (the dots of Figs. 2-4).

For each parameter value the passenger is simulated (event-driven, closed-form flights, see
:mod:`.simulate`) from one initial state for ``periods`` ground periods; the impacts on one wall
in the last ``record_periods`` periods are recorded as (value, impact phase ωt mod 2π, velocity
just after the impact).  Values are independent tasks, run in parallel over processes.
"""

from __future__ import annotations

import math
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .parameters import ParameterError, Parameters
from .passenger import FRONT_WALL
from .simulate import Model, simulate

#: The initial state of Figs. 6(b) and 9 (t0 = 0.7936 s on wall 1, Θ̇ = -5.2655 rad/s).
PAPER_INITIAL_STATE = (0.7936, None, -5.2655)


@dataclass(frozen=True)
class BruteForceDiagram:
    """Recorded impacts: one entry per impact (arrays of equal length)."""

    parameter: str
    values: np.ndarray      #: parameter value of each recorded impact
    phases: np.ndarray      #: ωt mod 2π, rad
    velocities: np.ndarray  #: Θ̇ just after the impact, rad/s
    walls: np.ndarray       #: wall of each impact (1 front, 2 rear)
    contact_time: np.ndarray  #: per swept value: time spent resting on a wall while recording, s
    swept: np.ndarray       #: the swept values, in order

    def at(self, value: float, wall: int = FRONT_WALL) -> tuple[np.ndarray, np.ndarray]:
        """(phases, velocities) recorded at one swept value on ``wall``."""
        mask = (self.values == value) & (self.walls == wall)
        return self.phases[mask], self.velocities[mask]


def _run_one(task) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, float]:
    params, parameter, value, periods, record_periods, state, walls = task
    p = params.replace(**{parameter: value})
    model = Model.from_parameters(p)
    t0, theta0, theta_dot0 = state
    theta0 = p.front_wall_angle if theta0 is None else theta0
    period = p.period
    result = simulate(model, t0, theta0, theta_dot0, periods * period)
    t_record = result.t_end - record_periods * period
    imps = [i for i in result.impacts if i.time >= t_record and i.wall in walls]
    times = np.array([i.time for i in imps])
    phases = np.mod(p.omega * times, 2.0 * math.pi)
    velocities = np.array([i.velocity_after for i in imps])
    wall_ids = np.array([i.wall for i in imps], dtype=int)
    contact = sum(max(0.0, c.end - max(c.start, t_record)) for c in result.contacts)
    return value, phases, velocities, wall_ids, contact


def brute_force_diagram(params: Parameters, parameter: str, values: Sequence[float], *,
                        periods: int = 200, record_periods: int = 50,
                        initial_state: tuple = PAPER_INITIAL_STATE,
                        walls: Sequence[int] = (FRONT_WALL,), workers: int = 2,
                        progress: bool = False) -> BruteForceDiagram:
    """Simulate every value of ``parameter`` for ``periods`` ground periods from
    ``initial_state = (t0, Θ0, Θ̇0)`` (Θ0 None: on wall 1), or from one such state per value (a
    list as long as ``values``), and record the impacts on ``walls`` in
    the last ``record_periods`` periods.

    ``workers`` > 1 runs the values in that many processes; ``progress`` shows a tqdm bar on
    stderr.
    """
    values = [float(v) for v in values]
    if not (isinstance(periods, int) and isinstance(record_periods, int)
            and 0 < record_periods <= periods):
        raise ParameterError([("record_periods", "must satisfy 0 < record_periods <= periods "
                                                 "(integers)")])
    if workers < 1:
        raise ParameterError([("workers", f"must be >= 1, got {workers!r}")])
    for v in {min(values, default=0.0), max(values, default=0.0)} if values else ():
        params.replace(**{parameter: v})  # a bad parameter name or value fails here, once
    if len(initial_state) == 3 and not isinstance(initial_state[0], (tuple, list)):
        states = [tuple(initial_state)] * len(values)
    else:
        states = [tuple(s) for s in initial_state]
        if len(states) != len(values):
            raise ParameterError([("initial_state", "give one state or one per value")])
    tasks = [(params, parameter, v, periods, record_periods, state, tuple(walls))
             for v, state in zip(values, states)]
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(tasks), file=sys.stderr, desc=f"brute force {parameter}",
                   unit="value")
    results = []
    if workers == 1 or len(tasks) < 2:
        for task in tasks:
            results.append(_run_one(task))
            if bar is not None:
                bar.update()
    else:
        chunk = max(1, len(tasks) // (8 * workers))
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for out in pool.map(_run_one, tasks, chunksize=chunk):
                results.append(out)
                if bar is not None:
                    bar.update()
    if bar is not None:
        bar.close()
    vals = np.concatenate([np.full(len(r[1]), r[0]) for r in results]) if results else np.array([])
    phases = np.concatenate([r[1] for r in results]) if results else np.array([])
    vels = np.concatenate([r[2] for r in results]) if results else np.array([])
    wall_ids = (np.concatenate([r[3] for r in results]).astype(int) if results
                else np.array([], dtype=int))
    contact = np.array([r[4] for r in results])
    return BruteForceDiagram(parameter, vals, phases, vels, wall_ids, contact, np.array(values))


def followed_attractors(params: Parameters, parameter: str, values: Sequence[float], *,
                        periods: int = 100, initial_state: tuple = PAPER_INITIAL_STATE,
                        max_periods: int = 8) -> list[tuple[float, str | None]]:
    """Sweep ``values`` in order carrying the final state of each simulation into the next (the
    way a slowly changing parameter would), and name the periodic impact sequence the motion
    has settled on at each value (``"1-2/1"``, ``"1-2-1-2/2"``…; None if not periodic within
    ``max_periods`` ground periods).  Sweeping up and down shows hysteresis."""
    from .sequences import sequence_from_impacts

    t0, theta0, v0 = initial_state
    out = []
    state = None
    for value in values:
        p = params.replace(**{parameter: float(value)})
        model = Model.from_parameters(p)
        if state is None:
            state = (t0, p.front_wall_angle if theta0 is None else theta0, v0)
        result = simulate(model, *state, periods * p.period)
        theta, theta_dot = result.final_state()
        theta = min(max(theta, p.rear_wall_angle), p.front_wall_angle)
        state = (result.t_end, theta, theta_dot)
        recent = [i for i in result.impacts if i.time > result.t_end - 20 * p.period]
        found = sequence_from_impacts(recent, p.period, max_periods=max_periods)
        out.append((float(value), None if found is None else found[0].label))
    return out
