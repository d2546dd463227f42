"""Simulate the passenger from a given state: closed-form flights, the impact law (Eq. 18),
chatter and contact.  Prints the impacts; optionally samples Θ, Θ̇ to a CSV file."""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from vehicle_passenger.commands import parameters_from_args, positive, print_json
from vehicle_passenger.model.parameters import ParameterError
from vehicle_passenger.model.simulate import Model, simulate

help = "simulate the passenger and list its impacts"


def add_arguments(parser) -> None:
    parser.add_argument("--t0", type=float, default=0.0, metavar="T", help="start time, s")
    parser.add_argument("--theta0", type=float, default=0.0, metavar="X",
                        help="relative angle Θ at t0, rad (default 0: upright)")
    parser.add_argument("--theta-dot0", type=float, default=0.0, metavar="V",
                        help="relative angular velocity Θ̇ at t0, rad/s (default 0)")
    parser.add_argument("--duration", type=float, default=10.0, metavar="D",
                        help="simulated time, s (default 10)")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.add_argument("--csv", metavar="PATH", help="write Θ, Θ̇ sampled on a time grid")
    parser.add_argument("--sample-rate", type=float, default=1000.0, metavar="HZ",
                        help="samples per second of the CSV (default 1000)")


def run(args) -> int:
    for name, value in (("--t0", args.t0), ("--theta0", args.theta0),
                        ("--theta-dot0", args.theta_dot0)):
        if not math.isfinite(value):
            raise ParameterError([(name, f"must be finite, got {value!r}")])
    positive("--duration", args.duration, allow_zero=True)
    positive("--sample-rate", args.sample_rate)
    params, _ = parameters_from_args(args)
    model = Model.from_parameters(params)
    started = time.perf_counter()
    result = simulate(model, args.t0, args.theta0, args.theta_dot0, args.duration)
    elapsed = time.perf_counter() - started
    if args.csv:
        times = args.t0 + np.arange(int(math.floor(args.duration * args.sample_rate)) + 1) \
            / args.sample_rate
        theta, theta_dot = result.sample(times)
        np.savetxt(args.csv, np.column_stack([times, theta, theta_dot]), delimiter=",",
                   header="time_s,theta_rad,theta_dot_rad_s", comments="", fmt="%.12g")
    contacts = [{"wall": s.wall, "start": s.start, "end": s.end} for s in result.contacts]
    if args.json:
        theta_end, theta_dot_end = result.final_state()
        print_json({"parameters": params.as_dict(), "t0": args.t0, "duration": args.duration,
                    "impacts": [i.as_dict() for i in result.impacts], "contacts": contacts,
                    "final_state": {"time": result.t_end, "theta": theta_end,
                                    "theta_dot": theta_dot_end},
                    "wall_time": elapsed})
        return 0
    out = sys.stdout
    out.write(f"{len(result.impacts)} impacts in {args.duration:g} s "
              f"(computed in {elapsed * 1e3:.1f} ms)\n")
    out.write("    time [s]  wall   Θ̇ before   Θ̇ after [rad/s]   energy [J]\n")
    shown = result.impacts if len(result.impacts) <= 40 else (
        result.impacts[:20] + [None] + result.impacts[-20:])
    for i in shown:
        if i is None:
            out.write(f"   ... {len(result.impacts) - 40} more ...\n")
            continue
        wall = "front" if i.wall == 1 else "rear "
        out.write(f"  {i.time:11.6f}  {wall} {i.velocity_before:+10.5f} {i.velocity_after:+10.5f}"
                  f"   {i.energy:10.4f}\n")
    for c in contacts:
        out.write(f"  resting on the {'front' if c['wall'] == 1 else 'rear'} wall from "
                  f"{c['start']:.6f} s to {c['end']:.6f} s\n")
    if args.csv:
        out.write(f"Θ, Θ̇ samples written to {args.csv}\n")
    return 0
