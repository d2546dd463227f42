"""terrain_node: the road under both axles, sampled in simulation time — the pipeline's clock.

Sample ``k`` is stamped ``t = k / sample_rate`` (computed from the index, so there is no drift)
and carries ``y1, y2, ẏ1, ẏ2`` of Eq. (3) at ``t``.  Pacing: ``realtime_factor`` simulation
seconds per wall second, or 0 for as fast as the graph consumes.  Back-pressure: while
``passenger/state`` has a publisher, the node never runs more than ``max_samples_ahead`` samples
beyond the last ``passenger/state`` stamp it has seen, so no sample is ever dropped by the
keep-last(1000) queues (the schedule: :class:`~vehicle_passenger.monitoring.pacing.Pacer`).  A stamp
that acknowledges no published sample (unreadable, off the k / sample_rate grid, negative or
ahead of the last sample published, repeated or going backwards) is ignored and counted on the
``input`` check (:class:`AckGate`).  Samples are published in batches per timer tick.  Started
by itself (``ros2 run``), the node publishes its first sample only once the graph is there
(``start_subscribers``): a sample published before discovery completes reaches nobody.

The road is the sinusoid of Eq. (3) (``road: sinusoid``) or an ISO 8608 random road (``road:
iso8608``, ``road_class`` A-H, ``road_seed``: :func:`vehicle_passenger.model.roads.road_terrain`).
The node owns ``amplitude``, ``wavelength`` and ``speed`` and follows ``half_wheelbase`` from
vehicle_node (it starts publishing once it has it).  They may change while running; the change
applies from the next sample on, in the paper's convention ``y1 = A sin ωt`` with the
new ω (the phase is not made continuous, so that the stability node's predicted orbit — which
assumes that convention — stays valid; the chassis filters the step in the road).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock as ClockMsg

from vehicle_passenger.interfaces import (CLOCK_TOPIC, GAPS_TOPIC, PASSENGER_TOPIC, ROAD_JOINTS,
                                          ROAD_TOPIC)
from vehicle_passenger.messages import seconds_to_sec_nanosec
from vehicle_passenger.model.roads import road_terrain
from vehicle_passenger.monitoring import AckGate
from vehicle_passenger.monitoring.pacing import (START_SETTLE, GraphView, Pacer, StartGate,
                                                 running_lacks, start_lacks)
from vehicle_passenger.nodes.common import (ModelNode, StatePublisher, run_node, topic_publisher,
                                            topic_subscription)
from vehicle_passenger.nodes.parameters import ROAD_PARAMETERS, node_parameter_names
from vehicle_passenger.recording.cdr import serialized_stamp

#: Wall-clock period of the publishing timer, s.
TICK = 0.005
#: Wall seconds an executable spins on after its last sample (the subscribers take it).
LINGER = 1.0


class TerrainNode(ModelNode):
    MODEL_PARAMETERS = ROAD_PARAMETERS
    FOLLOWED_PARAMETERS = ("half_wheelbase",)
    NODE_PARAMETERS = node_parameter_names("terrain_node")

    def __init__(self, *, autostart: bool = True, **kwargs):
        super().__init__("terrain_node", **kwargs)
        s = self.settings
        self.terrain = self._terrain()
        self.pacer = Pacer(s["sample_rate"], duration=s["duration"],
                           realtime_factor=s["realtime_factor"],
                           max_samples_ahead=s["max_samples_ahead"])
        #: checks the passenger/state stamps (bad ones are counted and do not move the window)
        self.ack_gate = AckGate(self.pacer.rate)
        #: started by itself (not by a Pipeline): waits for the graph, see _start_when_ready
        self._armed = autostart
        self.start_gate = StartGate(START_SETTLE if s["start_subscribers"] else 0.0)
        self._road_out = StatePublisher(self, ROAD_TOPIC, ROAD_JOINTS)
        self._road = self._road_out.publisher
        self._clock_out = topic_publisher(self, CLOCK_TOPIC) if s["publish_clock"] else None
        # Only the stamp of passenger/state matters here: take it serialized (no deserialisation).
        self._ack = topic_subscription(self, PASSENGER_TOPIC, self._on_ack, raw=True)
        if self.use_timers:
            self.create_timer(TICK, self._on_timer)
        self.diagnostics.add("pacing", self._pacing_verdict)
        self.diagnostics.add("input", lambda: self.ack_gate.verdict(PASSENGER_TOPIC))
        if autostart:
            self.get_logger().info(f"waiting for the graph: {self._lacking()}")
            self._start_when_ready()

    # -- pacing -------------------------------------------------------------------------------
    def start(self) -> None:
        self.pacer.start()
        self.diagnostics.refresh("pacing")

    def stop(self) -> None:
        """Publish no more samples (Ctrl-C: the clock stops at once)."""
        self.pacer.stop()
        self.diagnostics.refresh("pacing")

    def graph_view(self, names: bool = False) -> GraphView:
        """The graph as the terrain sees it; ``names``: with the graph queries the start gate
        needs (which nodes subscribe to terrain/road, which are recorders)."""
        view = GraphView(self._road.get_subscription_count(), self._ack.get_publisher_count())
        if not names:
            return view
        road = self.get_subscriptions_info_by_topic(self._road.topic_name)
        recorders = self.get_publishers_info_by_topic(self.resolve_topic_name(GAPS_TOPIC))
        return replace(view, graph_subscribers=len(road),
                       subscriber_nodes=frozenset(map(_full_name, road)),
                       recorders=frozenset(map(_full_name, recorders)))

    def _lacking(self) -> str:
        """What the graph lacks, in words: before the start what it waits for (an armed
        terrain), then what its samples miss."""
        if self._armed and not self.pacer.running:
            lacks = self.start_gate.lacks(self._start_lacks())
        else:
            lacks = running_lacks(self.graph_view()) if self.pacer.running else []
        return "; ".join(lacks)

    def _start_lacks(self) -> list[str]:
        s = self.settings
        # the road's geometry needs the followed half_wheelbase: no sample before it is known
        known = [] if self.parameters_known else [self.follower.following.verdict()[1]]
        return known + start_lacks(self.graph_view(names=True),
                                   start_subscribers=s["start_subscribers"],
                                   realtime_factor=s["realtime_factor"],
                                   max_samples_ahead=s["max_samples_ahead"])

    def _start_when_ready(self) -> None:
        if self._armed and self.start_gate.ready(self._start_lacks()):
            self._armed = False
            self.get_logger().info("the graph is connected: publishing")
            self.start()

    def _pacing_verdict(self):
        return self.pacer.verdict(self._lacking())

    def pump(self) -> None:
        """Publish every sample that is due (timer tick or acknowledgement)."""
        indices = self.pacer.due()
        if not len(indices):
            return
        times = np.asarray(indices) / self.pacer.rate
        y1, y2, dy1, dy2 = self.terrain.heights(times)
        for t, *y in zip(times.tolist(), y1.tolist(), y2.tolist(), dy1.tolist(), dy2.tolist()):
            sec, nanosec = seconds_to_sec_nanosec(t)
            self._road_out.publish(sec, nanosec, y[:2], y[2:])
            if self._clock_out is not None:
                self._clock_out.publish(ClockMsg(clock=Time(sec=sec, nanosec=nanosec)))
        self.pacer.published(indices)
        if self.pacer.finished:
            self.diagnostics.refresh("pacing")

    def tick(self) -> None:
        super().tick()
        self._on_timer()

    def _on_timer(self) -> None:
        self._start_when_ready()
        self._watch_graph()
        self.pump()

    def _watch_graph(self) -> None:
        """A terrain/road subscriber or a passenger/state publisher came or went (e.g. a node
        started late, or killed and restarted), or no acknowledgement came for the pacer's
        ``stall_timeout``: the back-pressure window restarts (:meth:`Pacer.graph`,
        :meth:`Pacer.watchdog`) instead of waiting for ever; a downstream node then sees (and
        reports) a gap."""
        view = self.graph_view()
        lost = self.pacer.graph(view.subscribers, view.acknowledgers)
        if lost is not None:
            self.get_logger().warning(
                f"{ROAD_TOPIC} now has {view.subscribers} subscribers, {PASSENGER_TOPIC} "
                f"{view.acknowledgers} publishers: samples {lost.first}..{lost.last} "
                f"unacknowledged; back-pressure window restarted at sample {lost.last + 1}")
        stall = self.pacer.watchdog()
        if stall is not None:
            lacking = self._lacking()
            self.get_logger().warning(
                f"no {PASSENGER_TOPIC} acknowledgement for {stall.waited:.1f} s: samples "
                f"{stall.first}..{stall.last} unacknowledged; back-pressure window restarted "
                f"at sample {stall.last + 1}" + (f" ({lacking})" if lacking else ""),
                throttle_duration_sec=10.0)
            self.diagnostics.refresh("pacing")

    def _on_ack(self, data: bytes) -> None:
        admission = self.ack_gate.check(serialized_stamp(data), self.pacer.next_index - 1)
        if admission.changed:
            self.diagnostics.refresh("input")
        stalled = self.pacer.stall is not None
        if admission.accepted and self.pacer.acknowledge(admission.index):
            self.pump()
        if stalled and self.pacer.stall is None:  # the acknowledgements flow again
            self.diagnostics.refresh("pacing")

    # -- parameters ---------------------------------------------------------------------------
    def _terrain(self):
        """The road of ``road``: the sinusoid, or an ISO 8608 road (``road_class``,
        ``road_seed``)."""
        s = self.settings
        return road_terrain(self.params, s["road"], s["road_class"], s["road_seed"])

    def on_parameters_changed(self, model_changed, settings_changed) -> None:
        if model_changed or {"road", "road_class", "road_seed"} & set(settings_changed):
            self.terrain = self._terrain()
        self.pacer.duration = self.settings["duration"]
        self.pacer.max_samples_ahead = self.settings["max_samples_ahead"]
        if "realtime_factor" in settings_changed:
            self.pacer.set_realtime_factor(self.settings["realtime_factor"])
        self.diagnostics.refresh("pacing")


def _full_name(info) -> str:
    """A graph endpoint's node, ``/namespace/name``."""
    return f"{info.node_namespace.rstrip('/')}/{info.node_name}"


def main(args=None) -> int:
    return run_node(TerrainNode, args, done=lambda node: node.pacer.finished, linger=LINGER)
