"""``recorder_node``: records every topic of :data:`vehicle_passenger.interfaces.TOPICS` to MCAP.

Subscribes (raw CDR, no deserialisation) to each topic of TOPICS with the QoS given there —
``/clock`` only with ``record_clock`` — and writes them with
:class:`~vehicle_passenger.recording.writer.RecordingWriter` (rosbag2's Jazzy MCAP layout).

Times, exactly: the recorder keeps a simulation clock ``now`` = the latest simulation time seen,
i.e. the maximum of the header stamps of every received message except those on
``/diagnostics`` (whose stamps come from each node's own clock) and of ``/clock``; ``now``
starts at 0.  A message's MCAP log time is ``now`` after taking its own stamp into account (the
simulation time of receipt; log times never decrease).  Its publish time is its own stamp
(``header.stamp``, or ``clock`` for ``rosgraph_msgs/Clock``), or the log time for messages
without one (``stability/orbits``) or with a negative one (MCAP times are unsigned).  The
MCAP sequence is the per-topic count of received messages (1, 2, ...).

Parameters (:data:`~vehicle_passenger.nodes.parameters.RECORDER_PARAMETER_SPECS`, their table
in docs/PIPELINE.md): ``path`` (the .mcap file, or the bag directory with ``bag_dir``),
``chunk_size`` (bytes) and ``chunk_interval`` (s of wall time) bound what a crash can lose,
``bag_dir``, ``compression``, ``record_clock``, ``diagnostics_period`` (s of wall time),
``gap_factor``.  The model parameters are not the recorder's: it follows them from their owners
(terrain_node, vehicle_node, passenger_node, as every follower does) and writes them into the
recording's ``vehicle_passenger/parameters`` metadata record once every owner has answered;
their later changes are in the recorded ``/parameter_events``.  A failure to write (unwritable path, disk full) is reported once on
stderr and as ERROR on ``/diagnostics``; the node keeps running and stops writing.

Gaps: on every sample topic (:data:`~vehicle_passenger.interfaces.SAMPLE_TOPICS`) a stamp step
longer than ``gap_factor`` times the topic's first interval
(:class:`~vehicle_passenger.monitoring.GapDetector`) — e.g. a publisher killed and
restarted — is marked: a ``diagnostic_msgs/DiagnosticStatus`` written into the recording on
``recorder/gaps`` (log time = the simulation time the gap ended, so it is as durable as the
samples around it) and published there, and the ``<recorder>: gaps`` status on
``/diagnostics`` turns WARN naming each topic's last gap (start, end, samples missing).

Usable in any executor: ``executor.add_node(RecorderNode(context=ctx))``; call
:meth:`RecorderNode.close` (or ``destroy_node``) to finish the file.
"""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import InvalidParameterValueException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import serialize_message

from vehicle_passenger.interfaces import (CLOCK_TOPIC, GAPS_TOPIC, NODE_CLOCK_TOPICS,
                                          SAMPLE_TOPICS, TOPICS, TOPICS_BY_NAME)
from vehicle_passenger.model.parameters import PARAMETER_NAMES, ParameterError
from vehicle_passenger.monitoring import ERROR, OK, WARN, Gap, StreamGaps
from vehicle_passenger.nodes.common import (FOLLOW_PERIOD, WALL_CLOCK, Diagnostics,
                                            FollowedParameters, node_descriptor, run_node,
                                            topic_publisher)
from vehicle_passenger.nodes.parameters import (NODE_SPECS_BY_NAME, RECORDER_PARAMETER_SPECS,
                                                RECORDER_SPECS_BY_NAME, owners_of)
from vehicle_passenger.recording.cdr import serialized_stamp_ns
from vehicle_passenger.recording.marks import gap_mark_values
from vehicle_passenger.recording.qos import to_rclpy
from vehicle_passenger.recording.schemas import message_class, stamp_field
from vehicle_passenger.recording.writer import RecordingError, RecordingWriter

#: Topics the recorder writes itself (not subscribed to: a recording holds its own marks only).
OWN_TOPICS = (GAPS_TOPIC,)


def recorded_topics(record_clock: bool):
    """The TOPICS the recorder subscribes to."""
    return [t for t in TOPICS if (record_clock or t.name != CLOCK_TOPIC)
            and t.name not in OWN_TOPICS]


class RecorderNode(Node):
    """Records TOPICS to one MCAP file (see the module docstring)."""

    def __init__(self, *, node_name: str = "recorder", **kwargs):
        super().__init__(node_name, **kwargs)
        for spec in RECORDER_PARAMETER_SPECS:
            self.declare_parameter(spec.name, spec.default, node_descriptor(spec.name, spec))
        self.declare_parameter("gap_factor", NODE_SPECS_BY_NAME["gap_factor"].default,
                               node_descriptor("gap_factor"))
        # The one check of the start values (the descriptors state the ranges in words only)
        problems = [(spec.name, reason) for spec in (*RECORDER_PARAMETER_SPECS,
                                                     NODE_SPECS_BY_NAME["gap_factor"])
                    if (reason := spec.check(self.get_parameter(spec.name).value))]
        if problems:
            raise ParameterError(problems)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.sim_now_ns = 0
        self.received: dict[str, int] = {}
        #: the gaps marked so far (resolved topic names), in the order they ended
        self.marked_gaps: list[Gap] = []
        self.dropped = 0
        self.error: str | None = None
        self.writer: RecordingWriter | None = None
        path = self.get_parameter("path").value
        try:
            self.writer = RecordingWriter(
                path, chunk_size=self.get_parameter("chunk_size").value,
                chunk_interval=self.get_parameter("chunk_interval").value,
                compression=self.get_parameter("compression").value,
                bag_dir=self.get_parameter("bag_dir").value)
        except (RecordingError, ValueError) as exc:
            self._fail(str(exc))

        self._gaps_topic = self.resolve_topic_name(GAPS_TOPIC)
        self._gap_publisher = topic_publisher(self, GAPS_TOPIC)
        self.gaps = StreamGaps([self.resolve_topic_name(name) for name in SAMPLE_TOPICS],
                               self.get_parameter("gap_factor").value)
        # Before the subscriptions: the first statuses are not recorded by this very recorder.
        self.diagnostics = Diagnostics(self, period=self.get_parameter("diagnostics_period").value)
        self.diagnostics.add("recording", self._recording_verdict)
        self.diagnostics.add("gaps", self.gaps.verdict)
        #: the model parameters, from their owners (written into the recording once known)
        self.follower = FollowedParameters(self, owners_of(PARAMETER_NAMES), self._on_followed)
        self.diagnostics.add("parameters", self.follower.following.verdict)
        self._subscriptions_by_topic = {}
        for topic in recorded_topics(self.get_parameter("record_clock").value):
            resolved = self.resolve_topic_name(topic.name)
            self._add_channel(resolved, topic)
            self.received[resolved] = 0
            self._subscriptions_by_topic[resolved] = self.create_subscription(
                message_class(topic.type), topic.name, self._make_callback(resolved, topic),
                to_rclpy(topic.qos), raw=True)
        # last: the other channels keep their ids
        self._add_channel(self._gaps_topic, TOPICS_BY_NAME[GAPS_TOPIC])
        interval = self.get_parameter("chunk_interval").value
        self._tick_timer = self.create_timer(min(FOLLOW_PERIOD, interval / 4), self.tick,
                                             clock=WALL_CLOCK)
        self.follower.poll()

    # -- recording -------------------------------------------------------------------------

    def _add_channel(self, resolved: str, topic) -> None:
        if self.writer is not None and not self.writer.failed:
            try:
                self.writer.add_topic(resolved, topic.type, topic.qos)
            except RecordingError as exc:
                self._fail(str(exc))

    def _make_callback(self, resolved: str, topic):
        stamped = stamp_field(topic.type) is not None
        advances_clock = stamped and topic.name not in NODE_CLOCK_TOPICS
        sample_stream = topic.name in SAMPLE_TOPICS

        def callback(data: bytes) -> None:
            stamp = serialized_stamp_ns(data) if stamped else None
            if stamp is not None and stamp < 0:  # not representable in MCAP: use the log time
                stamp = None
            if stamp is not None and advances_clock and stamp > self.sim_now_ns:
                self.sim_now_ns = stamp
            count = self.received[resolved] = self.received[resolved] + 1
            self._record(resolved, data, self.sim_now_ns, stamp, count)
            if sample_stream and stamp is not None:
                gap = self.gaps.step(resolved, stamp / 1e9)
                if gap is not None:
                    self._mark(gap)

        return callback

    def _mark(self, gap: Gap) -> None:
        """Write the gap's mark into the recording, publish it, refresh the ``gaps`` status."""
        self.marked_gaps.append(gap)
        mark = DiagnosticStatus(
            level=bytes([WARN]), name=f"{self.get_name()}: gap", message=gap.describe(),
            hardware_id=self.get_fully_qualified_name(),
            values=[KeyValue(key=k, value=v) for k, v in gap_mark_values(gap)])
        data = serialize_message(mark)
        self._record(self._gaps_topic, data, self.sim_now_ns, None, len(self.marked_gaps))
        self._gap_publisher.publish(data)
        self.get_logger().warning(f"gap: {gap.describe()}", throttle_duration_sec=1.0)
        self.diagnostics.refresh("gaps")

    def _record(self, topic: str, data: bytes, log_time: int, publish_time, sequence) -> None:
        if self.writer is None or self.writer.failed or self.writer.closed:
            self.dropped += 1
            return
        try:
            self.writer.write(topic, data, log_time, publish_time, sequence)
        except RecordingError as exc:
            self.dropped += 1
            self._fail(str(exc))

    def _on_followed(self, changed, became_ready: bool) -> None:
        """The owners' values: written into the recording once all have answered (a change
        after that is a recorded parameter event)."""
        self.diagnostics.refresh("parameters")
        writer = self.writer
        if not became_ready or writer is None or writer.failed or writer.closed:
            return
        try:
            writer.add_parameters({name: float(value) for name, value
                                   in self.follower.following.values.items()})
        except RecordingError as exc:
            self._fail(str(exc))

    def tick(self) -> None:
        """Periodic duties (the node's timer; a loop that drives the executor itself, e.g.
        :class:`~vehicle_passenger.nodes.pipeline.Pipeline`, calls this too): the chunk
        interval, the owners of the model parameters."""
        self.follower.poll()
        if self.writer is not None and not self.writer.failed and not self.writer.closed:
            try:
                self.writer.tick()
            except RecordingError as exc:
                self._fail(str(exc))

    def _fail(self, reason: str) -> None:
        first = self.error is None
        self.error = reason
        if first:
            print(f"{self.get_name()}: error: {reason}; recording stopped", file=sys.stderr,
                  flush=True)
            self.get_logger().error(f"{reason}; recording stopped")
            if hasattr(self, "diagnostics"):
                self.diagnostics.refresh("recording")

    def close(self) -> None:
        """Finish the recording (last chunk, metadata, summary).  Idempotent."""
        if self.writer is not None and not self.writer.closed:
            try:
                self.writer.close()
            except RecordingError as exc:
                self._fail(str(exc))

    def destroy_node(self):
        self.close()
        return super().destroy_node()

    # -- parameters and diagnostics ----------------------------------------------------------

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        for p in parameters:
            spec = RECORDER_SPECS_BY_NAME.get(p.name) or NODE_SPECS_BY_NAME.get(p.name)
            reason = spec.check(p.value) if spec is not None else None
            if reason:
                return SetParametersResult(successful=False, reason=f"{p.name} {reason}")
        writer = getattr(self, "writer", None)
        for p in parameters:
            if writer is not None and p.name == "chunk_size":
                writer.chunk_size = p.value
            if writer is not None and p.name == "chunk_interval":
                writer.chunk_interval = p.value
                self._tick_timer.timer_period_ns = int(min(0.25, p.value / 4) * 1e9)
            if p.name == "diagnostics_period" and hasattr(self, "diagnostics"):
                self.diagnostics.period = p.value
            if p.name == "gap_factor" and hasattr(self, "gaps"):
                self.gaps.gap_factor = p.value
        return SetParametersResult(successful=True)

    def _recording_verdict(self):
        """The recorder's ``<node>: recording`` check: ``(level, message, values)``."""
        writer = self.writer
        if self.error is not None:
            level, message = ERROR, f"not recording: {self.error}"
        elif writer is not None and writer.closed:
            level, message = OK, f"recording closed: {writer.path}"
        else:
            level, message = OK, f"recording to {writer.path}"
        stats = writer.statistics if writer is not None else None
        values = [
            ("file", str(writer.path) if writer is not None else
             str(self.get_parameter("path").value)),
            ("bytes written", str(stats.bytes_synced if stats else 0)),
            ("messages", str(stats.messages if stats else 0)),
            ("chunks", str(stats.chunks_synced if stats else 0)),
            ("dropped", str(self.dropped)),
            ("errors", self.error or ""),
            ("simulation time (s)", f"{self.sim_now_ns / 1e9:.9f}"),
            ("gaps marked", str(len(self.marked_gaps))),
        ]
        values += [(f"messages {topic}", str(count)) for topic, count in self.received.items()]
        return level, message, dict(values)

    def publish_diagnostics(self) -> None:
        """Publish every status now (else: 1 per ``diagnostics_period``, and at once on a level
        change, at most 10 Hz on message changes)."""
        self.diagnostics.publish()


def main(args=None) -> int:
    """Record until Ctrl-C (the file is then closed properly: ``destroy_node``); a bad parameter
    is one line on stderr and exit status 2 (an unwritable path is reported and the node keeps
    running)."""
    return run_node(RecorderNode, args, executor_class=EventsExecutor, name="recorder_node",
                    errors=(InvalidParameterValueException, OSError, ValueError))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
