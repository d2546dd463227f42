"""Run the ROS 2 node pipeline (terrain → vehicle → passenger → stability) in this process, as
fast as possible unless --realtime-factor is given; a live one-line status on stderr and a
summary at the end (impacts per wall, the largest impact, the orbit's classification and every
warning the nodes reported on /diagnostics).

Node parameters (sample_rate, max_samples_ahead, velocity_limit, ...) can be given in the
--params file or with --set NAME=VALUE like the model's.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, TextIO

from vehicle_passenger.commands import parameters_from_args, positive, print_json
from vehicle_passenger.model.monitoring import LEVEL_NAMES, OK, stable_orbit
from vehicle_passenger.model.parameters import ParameterError, Parameters
from vehicle_passenger.nodes.parameters import NODE_PARAMETER_NAMES, NODE_SPECS_BY_NAME

help = "run the node pipeline in-process and report the impacts"

#: Wall seconds between two status updates (tty) / two status lines (not a tty).
STATUS_PERIOD_TTY = 0.25
STATUS_PERIOD_LOG = 5.0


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
    report = execute(params, settings, domain_id=args.domain_id, status=sys.stderr,
                     record=args.record)
    if args.json:
        print_json({key: report[key] for key in ("impacts", "warnings", "samples", "wall_time",
                                                  "realtime_factor")})
    else:
        print_summary(report, sys.stdout)
    return 130 if report["interrupted"] else 0


def execute(params: Parameters, settings: dict[str, Any], *, context=None,
            domain_id: int | None = None, status: TextIO | None = None,
            record: str | None = None) -> dict[str, Any]:
    """Run the pipeline until ``settings["duration"]`` of simulation time has been processed.

    With ``context=None`` an rclpy Context of its own is created (in ``domain_id``) and shut
    down at the end.  ``record``: also run the recorder node writing that MCAP file.  Returns
    the report (impacts, warnings, samples, wall time, ...).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException

    from vehicle_passenger.nodes.pipeline import Pipeline

    own = context is None
    if own:
        from rclpy.signals import SignalHandlerOptions

        context = Context()
        # Ctrl-C ends the run with its summary: a flag checked by the spin loop (an exception
        # raised inside an executor callback would not reach us intact).
        rclpy.init(args=[], context=context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
    stop = _StopFlag(install=own)
    pipeline = None
    interrupted = False
    try:
        overrides = {**params.as_dict(), **settings}
        extra = []
        if record is not None:
            from vehicle_passenger.nodes.pipeline import parameter_overrides
            from vehicle_passenger.nodes.recorder_node import RecorderNode

            extra.append(RecorderNode(context=context, parameter_overrides=parameter_overrides(
                params.as_dict()) + [_path_parameter(record)]))
        pipeline = Pipeline(context=context, overrides=overrides, impact_log=True,
                            extra_nodes=extra)
        line = _StatusLine(status, pipeline)
        pipeline.start()
        line.started = time.perf_counter()
        try:
            pipeline.spin_until(lambda: pipeline.finished() or stop.set or not context.ok(),
                                None, step=0.05, on_step=line.update)
        except (KeyboardInterrupt, ExternalShutdownException):
            interrupted = True
        interrupted = interrupted or not pipeline.finished()
        wall = time.perf_counter() - line.started
        line.finish()
        for node in extra:  # let the recorder take what is still queued for it
            pipeline.spin_until(lambda: _recorder_caught_up(node, pipeline), 10.0, step=0.01)
        report = _report(pipeline, wall, interrupted)
        for node in extra:
            node.close()
        report["recording"] = record
        return report
    finally:
        stop.restore()
        if pipeline is not None:
            pipeline.destroy()
        if own:
            rclpy.try_shutdown(context=context)


class _StopFlag:
    """SIGINT sets ``set`` instead of raising (installed only in the main thread)."""

    def __init__(self, install: bool):
        import signal
        import threading

        self.set = False
        self._previous = None
        if install and threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)

    def _handler(self, signum, frame) -> None:
        self.set = True

    def restore(self) -> None:
        import signal

        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


def _recorder_caught_up(recorder, pipeline) -> bool:
    """The recorder has received every sample the pipeline processed."""
    samples = pipeline.passenger.gate.accepted
    return all(recorder.received.get(recorder.resolve_topic_name(topic), 0) >= samples
               for topic in ("terrain/road", "vehicle/state", "passenger/state"))


def _path_parameter(path: str):
    from rclpy.parameter import Parameter

    return Parameter("path", value=str(path))


def _orbit_text(stability) -> str:
    if not stability.computed:
        return "computing"
    orbit = stable_orbit(stability.orbits)
    return orbit.classification if orbit is not None else "no stable period-1 orbit"


class _StatusLine:
    def __init__(self, stream: TextIO | None, pipeline):
        self.stream = stream
        self.pipeline = pipeline
        self.tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        self.started = time.perf_counter()
        self.last = -math.inf
        self.width = 0

    def text(self) -> str:
        p = self.pipeline
        sim = max(p.terrain.sim_time, 0.0)
        wall = time.perf_counter() - self.started
        rate = f"{sim / wall:5.1f}× real time" if wall > 0 else ""
        return (f"t = {sim:8.2f} s  samples {p.terrain.next_index}  impacts "
                f"{len(p.impact_log.impacts)}  orbit: {_orbit_text(p.stability)}  {rate}")

    def update(self) -> None:
        if self.stream is None:
            return
        now = time.perf_counter()
        if now - self.last < (STATUS_PERIOD_TTY if self.tty else STATUS_PERIOD_LOG):
            return
        self.last = now
        self._write(self.text())

    def _write(self, text: str) -> None:
        if self.tty:
            self.stream.write("\r" + text.ljust(self.width))
            self.width = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def finish(self) -> None:
        if self.stream is None:
            return
        self._write(self.text())
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _report(pipeline, wall: float, interrupted: bool) -> dict[str, Any]:
    log = pipeline.impact_log
    warnings = log.warning_lines()
    for node in pipeline.nodes:  # statuses not yet seen on /diagnostics (the last moments)
        diagnostics = getattr(node, "diagnostics", None)
        if diagnostics is None:
            continue
        diagnostics.publish()
        for check, (level, message) in diagnostics.current().items():
            text = f"{LEVEL_NAMES.get(level, level)}: {node.get_name()}: {check}: {message}"
            if level != OK and text not in warnings:
                warnings.append(text)
    sim = max(pipeline.terrain.sim_time, 0.0)
    stability = pipeline.stability
    orbit = stable_orbit(stability.orbits)
    return {
        "impacts": [i.as_dict() for i in log.impacts],
        "warnings": warnings,
        "samples": pipeline.terrain.next_index,
        "wall_time": wall,
        "realtime_factor": sim / wall if wall > 0 else math.inf,
        "sim_time": sim,
        "orbit": None if orbit is None else orbit.as_dict(),
        "orbit_text": _orbit_text(stability),
        "orbits": len(stability.orbits),
        "interrupted": interrupted,
    }


def print_summary(report: dict[str, Any], out: TextIO) -> None:
    impacts = report["impacts"]
    front = [i for i in impacts if i["wall"] == 1]
    rear = [i for i in impacts if i["wall"] == 2]
    out.write(f"{report['sim_time']:g} s of simulation time, {report['samples']} samples in "
              f"{report['wall_time']:.2f} s ({report['realtime_factor']:.1f}× real time)"
              f"{' — interrupted' if report['interrupted'] else ''}\n")
    out.write(f"impacts: {len(impacts)} (front wall {len(front)}, rear wall {len(rear)})\n")
    if impacts:
        fastest = max(impacts, key=lambda i: abs(i["velocity_before"]))
        strongest = max(impacts, key=lambda i: i["energy"])
        walls = {1: "front wall", 2: "rear wall"}
        out.write(f"max impact velocity: {abs(fastest['velocity_before']):.4g} rad/s "
                  f"({walls.get(fastest['wall'])}, t = {fastest['time']:.4f} s)\n")
        out.write(f"max impact energy:   {strongest['energy']:.4g} J "
                  f"({walls.get(strongest['wall'])}, t = {strongest['time']:.4f} s)\n")
    orbit = report["orbit"]
    if orbit is not None:
        eig = ", ".join(f"{re:.4g}{im:+.4g}i" for re, im in orbit["eigenvalues"])
        out.write(f"period-1 orbit: {orbit['classification']} (eigenvalues {eig}), front-wall "
                  f"impact at phase {orbit['phase_i']:.4f} rad leaving at "
                  f"{orbit['velocity_i']:.4g} rad/s\n")
    else:
        out.write(f"period-1 orbit: {report['orbit_text']} ({report['orbits']} unstable "
                  f"period-1 orbits)\n")
    if report.get("recording"):
        out.write(f"recorded to {report['recording']}\n")
    if report["warnings"]:
        out.write("warnings:\n")
        for w in report["warnings"]:
            out.write(f"  {w}\n")
    else:
        out.write("warnings: none\n")
