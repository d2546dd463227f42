"""Speed of continuation and brute-force diagrams, each beside a baseline measured in the same
run (nothing here asserts a time; run: ``python bench/bench_bifurcation.py [--quick]``).

1. A 500-point amplitude sweep (C3 = 0, A in [0, 1], eigenvalues and bifurcations included)
   versus a cold multi-start (``find_period1_orbits``) at each of 500 amplitudes (measured on
   ``--cold`` of them and scaled to 500).
2. The brute-force diagram of Fig. 2 (500 amplitudes, 200 periods each) on 2 processes versus
   one process (measured on ``--serial`` of the values and scaled).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vehicle_passenger.model.bruteforce import brute_force_diagram  # noqa: E402
from vehicle_passenger.model.continuation import sweep_period1  # noqa: E402
from vehicle_passenger.model.parameters import load_parameters  # noqa: E402
from vehicle_passenger.model.periodic import find_period1_orbits  # noqa: E402


def _busy(n: int) -> int:
    total = 0
    for k in range(n):
        total += k * k % 7
    return total


def machine_parallelism(n: int = 3_000_000) -> float:
    """How many cores this run really gets: time of one busy loop in each of 2 processes over
    the time of one loop alone (2.0 on an idle 2-core machine)."""
    from concurrent.futures import ProcessPoolExecutor

    t0 = time.perf_counter()
    _busy(n)
    single = time.perf_counter() - t0
    with ProcessPoolExecutor(max_workers=2) as pool:
        list(pool.map(_busy, [10], chunksize=1))  # start the workers
        t0 = time.perf_counter()
        list(pool.map(_busy, [n, n]))
        pair = time.perf_counter() - t0
    return 2.0 * single / pair


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller baselines")
    parser.add_argument("--cold", type=int, default=100,
                        help="amplitudes for the cold-start baseline (default 100)")
    parser.add_argument("--serial", type=int, default=500,
                        help="values for the one-process brute-force baseline (default 500)")
    args = parser.parse_args(argv)
    if args.quick:
        args.cold, args.serial = 25, 50
    params = load_parameters().replace(seat_damping=0.0)
    print(f"cpus: {os.cpu_count()}, load average before: {os.getloadavg()[0]:.2f} "
          "(other processes on the machine slow both the measurement and the baseline)")
    sweep_period1(params, "amplitude", 0.0, 1.0, 20)  # warm-up: imports, first-call costs
    print(f"cores effectively available to two processes now: {machine_parallelism():.2f}")

    t0 = time.perf_counter()
    sweep = sweep_period1(params, "amplitude", 0.0, 1.0, 500)
    t_sweep = time.perf_counter() - t0
    points = sum(len(b.points) for b in sweep.branches)
    print(f"continuation sweep, 500-point resolution, A in [0, 1]: {t_sweep:.3f} s "
          f"({len(sweep.branches)} branches, {points} points, "
          f"{len(sweep.bifurcations)} bifurcations located)")
    amplitudes = np.linspace(0.0, 1.0, 500)
    pick = amplitudes[:: max(1, 500 // args.cold)][: args.cold]
    t0 = time.perf_counter()
    for a in pick:
        find_period1_orbits(params.replace(amplitude=float(a)))
    t_cold = (time.perf_counter() - t0) / len(pick) * 500
    print(f"baseline: cold multi-start at 500 amplitudes: {t_cold:.2f} s "
          f"(measured on {len(pick)}, scaled) -> continuation is {t_cold / t_sweep:.0f}x faster")

    t0 = time.perf_counter()
    d = brute_force_diagram(params, "amplitude", amplitudes, periods=200, record_periods=50,
                            workers=2)
    t_par = time.perf_counter() - t0
    print(f"brute force Fig. 2, 500 amplitudes x 200 periods, 2 processes: {t_par:.2f} s "
          f"({d.values.size} wall-1 impacts recorded)")
    sub = amplitudes[:: max(1, 500 // args.serial)][: args.serial]
    t0 = time.perf_counter()
    brute_force_diagram(params, "amplitude", sub, periods=200, record_periods=50, workers=1)
    t_ser = (time.perf_counter() - t0) / len(sub) * 500
    print(f"baseline: one process: {t_ser:.2f} s (measured on {len(sub)} values, scaled) -> "
          f"speed-up {t_ser / t_par:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
