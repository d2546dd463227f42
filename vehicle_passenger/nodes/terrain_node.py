"""terrain_node: the road under both axles, sampled in simulation time — the pipeline's clock.

Sample ``k`` is stamped ``t = k / sample_rate`` (computed from the index, so there is no drift)
and carries ``y1, y2, ẏ1, ẏ2`` of Eq. (3) at ``t``.  Pacing: ``realtime_factor`` simulation
seconds per wall second, or 0 for as fast as the graph consumes.  Back-pressure: while
``passenger/state`` has a publisher, the node never runs more than ``max_samples_ahead`` samples
beyond the last ``passenger/state`` stamp it has seen, so no sample is ever dropped by the
keep-last(1000) queues.  A stamp that acknowledges no published sample (unreadable, off the
k / sample_rate grid, negative or ahead of the last sample published, repeated or going
backwards) is ignored and counted on the ``input`` check (:class:`AckGate`).  Samples are
published in batches per timer tick.  Started by itself (``ros2 run``), the node publishes
its first sample only once the graph is there (``start_subscribers``): a sample published before
discovery completes reaches nobody.

``amplitude``, ``wavelength``, ``speed`` (and ``half_wheelbase``) may change while running; the
change applies from the next sample on, in the paper's convention ``y1 = A sin ωt`` with the
new ω (the phase is not made continuous, so that the stability node's predicted orbit — which
assumes that convention — stays valid; the chassis filters the step in the road).
"""

from __future__ import annotations

import math
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from vehicle_passenger import interfaces
from vehicle_passenger.model.monitoring import OK, WARN, AckGate
from vehicle_passenger.model.terrain import Terrain
from vehicle_passenger.nodes.common import (CLOCK_QOS, SAMPLE_QOS, ModelNode, seconds_to_stamp,
                                            serialized_stamp)
from vehicle_passenger.nodes.parameters import ROAD_PARAMETERS, node_parameter_names

#: Wall-clock period of the publishing timer, s.
TICK = 0.005
#: At most this many samples per tick or acknowledgement (keeps the executor responsive).
MAX_BATCH = 500


class TerrainNode(ModelNode):
    MODEL_PARAMETERS = ROAD_PARAMETERS
    NODE_PARAMETERS = node_parameter_names("terrain_node")

    def __init__(self, *, autostart: bool = True, **kwargs):
        super().__init__("terrain_node", **kwargs)
        self.terrain = Terrain.from_parameters(self.params)
        self.rate = float(self.settings["sample_rate"])
        self.next_index = 0
        self.acked_index = -1  # the back-pressure base: the last sample acknowledged
        #: checks the passenger/state stamps (bad ones are counted and do not move the window)
        self.ack_gate = AckGate(self.rate)
        self.running = False
        #: started by itself (not by a Pipeline): waits for the graph, see _start_when_ready
        self._armed = autostart
        self._anchor = (0.0, 0)  # (wall time, sample index) of the pacing origin
        self._road = self.create_publisher(JointState, "terrain/road", SAMPLE_QOS)
        self._msg = JointState(name=list(interfaces.ROAD_JOINTS))
        self._clock_out = (self.create_publisher(ClockMsg, "/clock", CLOCK_QOS)
                           if self.settings["publish_clock"] else None)
        # Only the stamp of passenger/state matters here: take it serialized (no deserialisation).
        self._ack = self.create_subscription(JointState, "passenger/state", self._on_ack,
                                             SAMPLE_QOS, raw=True)
        self._subscribers = self._road.get_subscription_count()
        self.resyncs = 0  # back-pressure windows restarted after a subscriber came or went
        if self.use_timers:
            self.create_timer(TICK, self._on_timer)
        self._lag = 0.0
        self.diagnostics.add("pacing", self._pacing_verdict)
        self.diagnostics.add("input", lambda: self.ack_gate.verdict("passenger/state"))
        if autostart:
            self.get_logger().info(f"waiting for the graph: {self._waiting_for()}")
            self._start_when_ready()

    # -- pacing -------------------------------------------------------------------------------
    def start(self) -> None:
        self.running = True
        self._anchor = (time.monotonic(), self.next_index)
        self.diagnostics.refresh("pacing")

    def _waiting_for(self) -> str:
        """What the start waits for ('' when nothing)."""
        wanted = self.settings["start_subscribers"]
        have = self._road.get_subscription_count()
        missing = []
        if have < wanted:
            missing.append(f"terrain/road has {have} of {wanted} subscribers")
        if (self.settings["realtime_factor"] == 0 and self.settings["max_samples_ahead"] > 0
                and self._ack.get_publisher_count() == 0):
            missing.append("passenger/state has no publisher yet (back-pressure)")
        return "; ".join(missing)

    def _start_when_ready(self) -> None:
        if self._armed and not self._waiting_for():
            self._armed = False
            self.get_logger().info("the graph is connected: publishing")
            self.start()

    def _pacing_verdict(self):
        values = {"samples": self.next_index, "sim_time": max(self.sim_time, 0.0),
                  "acknowledged": self.acked_index + 1, "backpressure": self._backpressure(),
                  "realtime_factor": self.settings["realtime_factor"],
                  "lag_s": self._lag, "resyncs": self.resyncs}
        rtf = self.settings["realtime_factor"]
        if not self.running:
            waiting = self._waiting_for() if self._armed else ""
            return OK, f"waiting to start: {waiting}" if waiting else "waiting to start", values
        if self.finished:
            return OK, (f"finished: {self.next_index} samples published up to t = "
                        f"{self.sim_time:.6g} s"), values
        if rtf > 0 and self._lag > 0.5:
            return WARN, (f"the graph cannot keep up with realtime_factor {rtf:g}: "
                          "simulation time falls behind"), values
        if rtf > 0:
            return OK, f"running at realtime_factor {rtf:g}", values
        return OK, "running as fast as the graph consumes the samples", values

    @property
    def last_index(self) -> float:
        """Index of the last sample to publish (inf: forever)."""
        duration = self.settings["duration"]
        return math.floor(duration * self.rate + 1e-9) if duration > 0 else math.inf

    @property
    def finished(self) -> bool:
        return self.next_index > self.last_index

    @property
    def sim_time(self) -> float:
        return (self.next_index - 1) / self.rate

    def _backpressure(self) -> bool:
        return self.settings["max_samples_ahead"] > 0 and self._ack.get_publisher_count() > 0

    def _target(self) -> float:
        """The last index that may be published now."""
        target = self.last_index
        rtf = self.settings["realtime_factor"]
        if rtf > 0:
            wall0, k0 = self._anchor
            due = k0 + math.floor((time.monotonic() - wall0) * rtf * self.rate)
            self._lag = max(0.0, (due - self.next_index) / self.rate)
            target = min(target, due)
        if self._backpressure():
            target = min(target, self.acked_index + self.settings["max_samples_ahead"])
        return min(target, self.next_index + MAX_BATCH - 1)

    def pump(self) -> None:
        """Publish every sample that is due (timer tick or acknowledgement)."""
        if not self.running or self.finished:
            return
        target = self._target()
        if target < self.next_index:
            return
        indices = np.arange(self.next_index, int(target) + 1)
        times = indices / self.rate
        y1, y2, dy1, dy2 = self.terrain.heights(times)
        msg = self._msg
        for k, t in enumerate(times.tolist()):
            msg.position = [float(y1[k]), float(y2[k])]
            msg.velocity = [float(dy1[k]), float(dy2[k])]
            msg.header.stamp = seconds_to_stamp(t)
            self._road.publish(msg)  # serialised at once: the message object can be reused
            if self._clock_out is not None:
                self._clock_out.publish(ClockMsg(clock=msg.header.stamp))
        self.next_index = int(target) + 1
        if self.finished:
            self.diagnostics.refresh("pacing")

    def tick(self) -> None:
        super().tick()
        self._on_timer()

    def _on_timer(self) -> None:
        self._start_when_ready()
        self._watch_subscribers()
        self.pump()

    def _watch_subscribers(self) -> None:
        """A terrain/road subscriber came or went (e.g. a vehicle_node was killed and
        restarted): the unacknowledged samples may have gone with it and will never be
        acknowledged, so the back-pressure window restarts from the last published sample
        instead of waiting for ever.  The passenger then sees (and reports) a gap."""
        count = self._road.get_subscription_count()
        if count == self._subscribers:
            return
        self._subscribers = count
        if self.running and self.next_index - 1 > self.acked_index:
            self.resyncs += 1
            self.get_logger().warning(
                f"terrain/road now has {count} subscribers: samples "
                f"{self.acked_index + 1}..{self.next_index - 1} unacknowledged; back-pressure "
                f"window restarted at sample {self.next_index}")
            self.acked_index = self.next_index - 1

    def _on_ack(self, data: bytes) -> None:
        k = self.ack_gate.check(serialized_stamp(data), self.next_index - 1)
        if self.ack_gate.last_problem is not None:
            self.ack_gate.last_problem = None
            self.diagnostics.refresh("input")
        if k is None:
            return
        self.acked_index = max(self.acked_index, k)
        window = self.settings["max_samples_ahead"]
        # Refill when half the window is consumed (batches instead of one sample per ack).
        if self.next_index - self.acked_index <= window // 2 or self.settings["realtime_factor"]:
            self.pump()

    # -- parameters ---------------------------------------------------------------------------
    def on_parameters_changed(self, model_changed, settings_changed) -> None:
        if model_changed:
            self.terrain = Terrain.from_parameters(self.params)
        if "realtime_factor" in settings_changed:
            self._anchor = (time.monotonic(), self.next_index)
        self.diagnostics.refresh("pacing")


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        node = TerrainNode()
        while rclpy.ok() and not node.finished:
            rclpy.spin_once(node, timeout_sec=0.1)
        # Give subscribers a moment to take the last samples before the node goes away.
        deadline = time.monotonic() + 1.0
        while rclpy.ok() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


