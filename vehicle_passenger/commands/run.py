"""Run the ROS 2 node pipeline (terrain → vehicle → passenger → stability) in this process, as
fast as possible unless --realtime-factor is given; a live one-line status on stderr and a
summary at the end (impacts per wall, the largest impact, the orbit's classification and every
warning the nodes reported on /diagnostics).  The run itself is
:func:`vehicle_passenger.nodes.run.execute`; this is its argument glue and its summary.

Node parameters (sample_rate, max_samples_ahead, velocity_limit, ...) can be given in the
--params file or with --set NAME=VALUE like the model's.
"""

from __future__ import annotations

import sys
from typing import Any, TextIO

from vehicle_passenger.commands import (describe_os_error, parameters_from_args, positive,
                                        print_json, replace_existing_output)
from vehicle_passenger.interfaces import wall_text
from vehicle_passenger.model.parameters import ParameterError
from vehicle_passenger.model.passenger import FRONT_WALL, REAR_WALL
from vehicle_passenger.nodes.parameters import NODE_PARAMETER_NAMES, NODE_SPECS_BY_NAME

help = "run the node pipeline in-process and report the impacts"

def add_arguments(parser) -> None:
    parser.add_argument("--duration", type=float, default=60.0, metavar="S",
                        help="simulation time to run, s (default 60; 0: until interrupted)")
    parser.add_argument("--realtime-factor", type=float, default=None, metavar="R",
                        help="simulation seconds per wall second (default: as fast as possible)")
    parser.add_argument("--theta0", type=float, default=None, metavar="X",
                        help="initial relative angle Θ, rad (default 0: upright)")
    parser.add_argument("--theta-dot0", type=float, default=None, metavar="V",
                        help="initial relative angular velocity Θ̇, rad/s (default 0)")
    parser.add_argument("--domain-id", type=int, default=None, metavar="ID",
                        help="ROS domain of the in-process graph (default: ROS_DOMAIN_ID)")
    parser.add_argument("--record", metavar="PATH", default=None,
                        help="also record every topic to this MCAP file (recorder_node)")
    parser.add_argument("--force", action="store_true",
                        help="replace the --record file if it exists")
    parser.add_argument("--json", action="store_true", help="print one JSON document")


def node_settings(args, extras: dict[str, Any]) -> dict[str, Any]:
    """The node parameters: file and --set values, then the command's options."""
    settings = {"realtime_factor": 0.0, **extras, "duration": args.duration}
    for name, value in (("realtime_factor", args.realtime_factor), ("theta0", args.theta0),
                        ("theta_dot0", args.theta_dot0)):
        if value is not None:
            settings[name] = value
    problems = [(name, NODE_SPECS_BY_NAME[name].check(value)) for name, value in settings.items()]
    problems = [(name, reason) for name, reason in problems if reason]
    if problems:
        raise ParameterError(problems)
    return {name: NODE_SPECS_BY_NAME[name].coerce(v) for name, v in settings.items()}


def run(args) -> int:
    positive("--duration", args.duration, allow_zero=True)
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise ParameterError([("--domain-id", f"must be in [0, 232], got {args.domain_id}")])
    params, extras = parameters_from_args(args, extra_names=NODE_PARAMETER_NAMES)
    settings = node_settings(args, extras)
    theta0 = settings.get("theta0", 0.0)
    if not params.rear_wall_angle <= theta0 <= params.front_wall_angle:
        raise ParameterError([("--theta0", f"must lie between the walls "
                               f"[{params.rear_wall_angle:.6g}, {params.front_wall_angle:.6g}] "
                               f"rad, got {theta0!r}")])
    if args.record is not None:
        replace_existing_output(args.record, force=args.force)
    from vehicle_passenger.nodes.run import execute

    report = execute(params, settings, domain_id=args.domain_id, status=sys.stderr,
                     record=args.record)
    if args.json:
        document = report.as_dict()
        print_json({key: document[key] for key in JSON_KEYS})
    else:
        print_summary(report, sys.stdout)
    if report.failure:
        print(f"vehicle-passenger run: error: {report.failure}", file=sys.stderr)
        return 1
    if args.record is not None:
        problem = recording_problem(args.record)
        if problem is not None:  # the run went on, but it was asked to record too
            print(f"vehicle-passenger run: error: the recording failed: {problem}",
                  file=sys.stderr)
            return 2
    return 0  # also after SIGINT/SIGTERM: the report says so ("interrupted")


def recording_problem(path: str) -> str | None:
    """Why the recording at ``path`` is not a complete MCAP file, or None if it is."""
    from vehicle_passenger.recording.scan import scan

    try:
        found = scan(path)
    except OSError as exc:
        return describe_os_error(exc)
    if found.complete:
        return None
    return "; ".join(found.problems) or f"{path}: incomplete"


#: The fields of the RunReport in ``run --json`` (docs/COMMANDS.md).
JSON_KEYS = ("impacts", "warnings", "samples", "wall_time", "realtime_factor", "failure",
             "interrupted")


def print_summary(report, out: TextIO) -> None:
    """The summary of a :class:`~vehicle_passenger.nodes.run.RunReport`."""
    impacts = report.impacts
    front = [i for i in impacts if i["wall"] == FRONT_WALL]
    rear = [i for i in impacts if i["wall"] == REAR_WALL]
    out.write(f"{report.sim_time:g} s of simulation time, {report.samples} samples in "
              f"{report.wall_time:.2f} s ({report.realtime_factor:.1f}× real time)"
              f"{' — interrupted' if report.interrupted else ''}\n")
    out.write(f"impacts: {len(impacts)} (front wall {len(front)}, rear wall {len(rear)})\n")
    if impacts:
        fastest = max(impacts, key=lambda i: abs(i["velocity_before"]))
        strongest = max(impacts, key=lambda i: i["energy"])
        out.write(f"max impact velocity: {abs(fastest['velocity_before']):.4g} rad/s "
                  f"({wall_text(fastest['wall'])}, t = {fastest['time']:.4f} s)\n")
        out.write(f"max impact energy:   {strongest['energy']:.4g} J "
                  f"({wall_text(strongest['wall'])}, t = {strongest['time']:.4f} s)\n")
    orbit = report.orbit
    if orbit is not None:
        eig = ", ".join(f"{re:.4g}{im:+.4g}i" for re, im in orbit["eigenvalues"])
        out.write(f"period-1 orbit: {orbit['classification']} (eigenvalues {eig}), front-wall "
                  f"impact at phase {orbit['phase_i']:.4f} rad leaving at "
                  f"{orbit['velocity_i']:.4g} rad/s\n")
    else:
        out.write(f"period-1 orbit: {report.orbit_text} ({report.orbits} unstable "
                  f"period-1 orbits)\n")
    if report.recording:
        out.write(f"recorded to {report.recording}\n")
    if report.warnings:
        out.write("warnings:\n")
        for w in report.warnings:
            out.write(f"  {w}\n")
    else:
        out.write("warnings: none\n")
