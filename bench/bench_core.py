"""Benchmark of the numerical core (issue 2), measured in one run, printed, never asserted.

* the closed-form simulator (its compiled flight loop, and the pure-Python reference path with
  the same mathematics) against scipy's solve_ivp (DOP853, rtol 1e-10, atol 1e-12, wall
  events) on 1000 s of the A = 0.4 m period-1 orbit, with the impact-time difference;
* the median time of one period-1 solve with eigenvalues: warm start and cold multi-start.

Run: ``make bench`` or ``.venv/bin/python bench/bench_core.py [--span 1000]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vehicle_passenger.model import (Model, SimulationOptions, load_parameters,  # noqa: E402
                                     simulate)
from vehicle_passenger.model import kernel  # noqa: E402
from vehicle_passenger.model.periodic import find_period1_orbits, solve_period1  # noqa: E402
from vehicle_passenger.model.reference import simulate_ivp  # noqa: E402


def _best_of(fn, repeat):
    times, value = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - start)
    return min(times), value


def run(span: float = 1000.0, repeat: int = 3) -> dict:
    params = load_parameters()
    model = Model.from_parameters(params)
    orbit = next(o for o in find_period1_orbits(model) if o.is_stable)
    start = (orbit.t_i, params.front_wall_angle, orbit.velocity_i)
    ours_s, ours = _best_of(lambda: simulate(model, *start, span), repeat)
    python_s, python = _best_of(
        lambda: simulate(model, *start, span, SimulationOptions(compiled=False)), repeat)
    ivp_s, ivp = _best_of(lambda: simulate_ivp(params, *start, span, rtol=1e-10, atol=1e-12), 1)
    # Accuracy: both against a tight solve_ivp on the first 100 s.
    tight = simulate_ivp(params, *start, min(span, 100.0), rtol=1e-13, atol=1e-15)
    n = len(tight)
    ours_err = max(abs(a.time - b[0]) for a, b in zip(ours.impacts[:n], tight))
    ivp_err = max(abs(a[0] - b[0]) for a, b in zip(ivp[:n], tight))
    diff = max(abs(a.time - b[0]) for a, b in zip(ours.impacts, ivp))
    paths = max(abs(a.time - b.time) for a, b in zip(ours.impacts, python.impacts))
    warm = []
    for _ in range(200):
        t0 = time.perf_counter()
        solve_period1(model, orbit)
        warm.append(time.perf_counter() - t0)
    cold = []
    for _ in range(5):
        t0 = time.perf_counter()
        find_period1_orbits(Model.from_parameters(params))
        cold.append(time.perf_counter() - t0)
    return {
        "span_s": span, "impacts": len(ours.impacts), "impacts_ivp": len(ivp),
        "compiled": kernel.AVAILABLE,
        "closed_form_s": ours_s, "solve_ivp_s": ivp_s, "speedup": ivp_s / ours_s,
        "closed_form_python_s": python_s, "speedup_python": ivp_s / python_s,
        "max_impact_time_difference_s": diff, "max_path_difference_s": paths,
        "closed_form_error_first_100s": ours_err, "solve_ivp_error_first_100s": ivp_err,
        "period1_warm_median_ms": statistics.median(warm) * 1e3,
        "period1_cold_median_ms": statistics.median(cold) * 1e3,
    }


def report(r: dict) -> str:
    return "\n".join([
        f"closed-form simulator vs solve_ivp (DOP853, rtol 1e-10, atol 1e-12, events), "
        f"{r['span_s']:g} s of the A = 0.4 m orbit ({r['impacts']} impacts; solve_ivp "
        f"{r['impacts_ivp']}):",
        f"  closed form {r['closed_form_s'] * 1e3:9.1f} ms   solve_ivp {r['solve_ivp_s'] * 1e3:9.1f} ms"
        f"   speed-up {r['speedup']:.0f}x"
        + ("" if r["compiled"] else "   (the compiled loop is NOT built: pure-Python path)"),
        f"  pure-Python reference path {r['closed_form_python_s'] * 1e3:9.1f} ms"
        f"   speed-up {r['speedup_python']:.0f}x; max impact-time difference to the compiled "
        f"loop {r['max_path_difference_s']:.1e} s",
        f"  max impact-time difference between the two: {r['max_impact_time_difference_s']:.2e} s",
        f"  error against solve_ivp at rtol 1e-13 (first 100 s): closed form "
        f"{r['closed_form_error_first_100s']:.1e} s, solve_ivp rtol 1e-10 "
        f"{r['solve_ivp_error_first_100s']:.1e} s",
        f"period-1 solve with eigenvalues: warm start {r['period1_warm_median_ms']:.3f} ms "
        f"(median of 200), cold multi-start {r['period1_cold_median_ms']:.1f} ms (median of 5)",
    ])


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--span", type=float, default=1000.0)
    args = parser.parse_args()
    print(report(run(args.span)))
