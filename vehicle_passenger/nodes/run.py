"""A run of the node pipeline in this process: :func:`execute` (the ``vehicle-passenger run``
command and the tests call it) — start the pipeline, spin it until the duration is processed
or Ctrl-C, optionally record it, and report the impacts, the orbit and every warning.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any, TextIO

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from vehicle_passenger.interfaces import SAMPLE_TOPICS
from vehicle_passenger.model.parameters import Parameters
from vehicle_passenger.monitoring import OK, level_name
from vehicle_passenger.nodes.signals import StopFlag
from vehicle_passenger.nodes.pipeline import Pipeline
from vehicle_passenger.nodes.recorder_node import RecorderNode

#: Wall seconds between two status updates (tty) / two status lines (not a tty).
STATUS_PERIOD_TTY = 0.25
STATUS_PERIOD_LOG = 5.0
#: Wall seconds at most that the end of a run waits for the samples in flight (they take well
#: under a second: the back-pressure window is at most 900 samples).
DRAIN_TIMEOUT = 2.0


@dataclass(frozen=True)
class RunReport:
    """What a run of the pipeline did (:func:`execute`).

    ``impacts``: each as ``Impact.as_dict()`` (time s, wall, velocities rad/s, energy J);
    ``warnings``: every WARN/ERROR line seen (``LEVEL: node: check: message``); ``samples``:
    road samples published; ``wall_time`` s; ``realtime_factor``: simulation s per wall s;
    ``sim_time`` s; ``orbit``: the stable period-1 orbit the stability node follows (a dict) or
    None, ``orbit_text`` its classification in words, ``orbits`` how many period-1 orbits it
    knows; ``interrupted``: ended by SIGINT/SIGTERM; ``failure``: why a node's model could not
    proceed ('' when none did); ``recording``: the MCAP file written, or None.
    """

    impacts: list[dict[str, Any]]
    warnings: list[str]
    samples: int
    wall_time: float
    realtime_factor: float
    sim_time: float
    orbit: dict[str, Any] | None
    orbit_text: str
    orbits: int
    interrupted: bool
    failure: str = ""
    recording: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def execute(params: Parameters, settings: dict[str, Any], *, context=None,
            domain_id: int | None = None, status: TextIO | None = None,
            record: str | None = None) -> RunReport:
    """Run the pipeline until ``settings["duration"]`` of simulation time has been processed.

    With ``context=None`` an rclpy Context of its own is created (in ``domain_id``) and shut
    down at the end.  ``record``: also run the recorder node writing that MCAP file.  Returns
    the :class:`RunReport`; a node's model that cannot proceed ends the run (its ``failure``).
    Ctrl-C (or ``duration`` reached) stops the terrain at once; the end waits at most
    :data:`DRAIN_TIMEOUT` for the samples in flight.
    """
    own = context is None
    if own:
        context = Context()
        # SIGINT/SIGTERM end the run with its summary: a flag checked by the spin loop (an
        # exception raised inside an executor callback would not reach us intact).
        rclpy.init(args=[], context=context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag(install=own)
    pipeline = None
    interrupted = False
    try:
        overrides = {**params.as_dict(), **settings}
        extra = []
        if record is not None:
            # (it follows the model parameters from the pipeline's nodes that own them)
            extra.append(RecorderNode(context=context, parameter_overrides=[
                Parameter("path", value=str(record))]))
        pipeline = Pipeline(context=context, overrides=overrides, impact_log=True,
                            extra_nodes=extra)
        line = StatusLine(status, pipeline)
        pipeline.start()
        line.started = time.perf_counter()
        try:
            pipeline.spin_until(lambda: (pipeline.finished() or stop.set or not context.ok()
                                         or bool(pipeline.failure())),
                                None, step=0.05, on_step=line.update)
        except (KeyboardInterrupt, ExternalShutdownException):
            interrupted = True
        failure = pipeline.failure()
        interrupted = interrupted or not (pipeline.finished() or failure)
        if not pipeline.finished():
            pipeline.terrain.stop()  # the clock stops at once: only what is in flight remains
        wall = time.perf_counter() - line.started
        line.finish()
        # What is in flight (at most the back-pressure window) reaches the passenger and the
        # recorder; nothing new is simulated.
        pipeline.spin_until(lambda: ((pipeline.drained() or bool(failure)) and all(
            recorder_caught_up(node, pipeline) for node in extra)), DRAIN_TIMEOUT, step=0.01)
        report = _report(pipeline, wall, interrupted, failure, record)
        for node in extra:
            node.close()
        return report
    finally:
        stop.restore()
        if pipeline is not None:
            pipeline.destroy()
        if own:
            rclpy.try_shutdown(context=context)


def recorder_caught_up(recorder, pipeline) -> bool:
    """The recorder has received every sample the pipeline processed."""
    samples = pipeline.passenger.gate.accepted
    return all(recorder.received.get(recorder.resolve_topic_name(topic), 0) >= samples
               for topic in SAMPLE_TOPICS)


def orbit_text(stability) -> str:
    """The stable orbit's classification in words (``computing`` before the first update)."""
    return stability.orbit_text()


class StatusLine:
    """The live one-line status of a run on ``stream`` (rewritten in place on a terminal, a line
    every :data:`STATUS_PERIOD_LOG` s otherwise)."""

    def __init__(self, stream: TextIO | None, pipeline):
        self.stream = stream
        self.pipeline = pipeline
        self.tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        self.started = time.perf_counter()
        self.last = -math.inf
        self.width = 0

    def text(self) -> str:
        p = self.pipeline
        sim = max(p.terrain.pacer.sim_time, 0.0)
        wall = time.perf_counter() - self.started
        rate = f"{sim / wall:5.1f}× real time" if wall > 0 else ""
        return (f"t = {sim:8.2f} s  samples {p.terrain.pacer.next_index}  impacts "
                f"{len(p.impact_log.impacts)}  orbit: {orbit_text(p.stability)}  {rate}")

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


def _report(pipeline, wall: float, interrupted: bool, failure: str,
            record: str | None) -> RunReport:
    log = pipeline.impact_log
    warnings = log.warning_lines()
    for node in pipeline.nodes:  # statuses not yet seen on /diagnostics (the last moments)
        diagnostics = getattr(node, "diagnostics", None)
        if diagnostics is None:
            continue
        diagnostics.publish()
        for check, (level, message) in diagnostics.current().items():
            text = f"{level_name(level)}: {node.get_name()}: {check}: {message}"
            if level != OK and text not in warnings:
                warnings.append(text)
    sim = max(pipeline.terrain.pacer.sim_time, 0.0)
    stability = pipeline.stability
    orbit = stability.stable_orbit()
    return RunReport(impacts=[i.as_dict() for i in log.impacts], warnings=warnings,
                     samples=pipeline.terrain.pacer.next_index, wall_time=wall,
                     realtime_factor=sim / wall if wall > 0 else math.inf, sim_time=sim,
                     orbit=orbit, orbit_text=orbit_text(stability),
                     orbits=len(stability.orbits), interrupted=interrupted, failure=failure,
                     recording=record)
