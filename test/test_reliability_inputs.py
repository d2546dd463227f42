"""Garbage input at scale: a 10 s stamp gap, a burst of 10^5 messages mixing good samples 1 µs
apart with every kind of bad one (repeated and backwards stamps, NaN/±inf, empty and
wrong-length arrays, wrong joint names), fed to the vehicle_node and the passenger_node.

Each node must survive, count every bad message by kind on the ``input`` check of
/diagnostics, publish nothing for a bad message, and its outputs (the last one after the
garbage included) must equal those of a reference StreamingVehicle / StreamingPassenger fed the
good samples only.  The burst is published in batches (the node's count of messages seen is
the flow control) so that no keep-last(1000) queue overflows: the total stays 10^5.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from ros_helpers import Probe, spin_until
from vehicle_passenger import interfaces
from vehicle_passenger.model.monitoring import REJECTIONS, WARN
from vehicle_passenger.model.parameters import make_parameters
from vehicle_passenger.model.streaming import StreamingPassenger, StreamingVehicle
from vehicle_passenger.model.terrain import Terrain
from vehicle_passenger.nodes.common import SAMPLE_QOS, seconds_to_stamp, stamp_to_seconds

pytestmark = pytest.mark.timeout(180)

BURST = 100_000
BATCH = 400  # well inside the keep-last(1000) queues


def _msg(t, names, position, velocity) -> bytes:
    msg = JointState(name=list(names), position=list(position), velocity=list(velocity))
    msg.header.stamp = seconds_to_stamp(t)
    return serialize_message(msg)


def _wire(t: float) -> float:
    """The stamp as the node reads it (nanosecond stamps)."""
    return stamp_to_seconds(seconds_to_stamp(t))


def _bad_messages(t_good: float, names, good_values) -> list[tuple[str, bytes]]:
    """One bad message of every kind, around the last good sample at ``t_good``."""
    p, v = good_values
    other = tuple(reversed(names))
    return [
        ("repeated_stamp", _msg(t_good, names, [p[0] + 1.0, p[1]], v)),
        ("out_of_order_stamp", _msg(t_good - 0.5e-3, names, p, v)),
        ("out_of_order_stamp", _msg(-1.0, names, p, v)),
        ("non_finite", _msg(t_good + 0.5e-6, names, [math.nan, p[1]], v)),
        ("non_finite", _msg(t_good + 0.5e-6, names, p, [v[0], math.inf])),
        ("non_finite", _msg(t_good + 0.5e-6, names, [-math.inf, p[1]], v)),
        ("wrong_length", _msg(t_good + 0.5e-6, (), [], [])),
        ("wrong_length", _msg(t_good + 0.5e-6, names, p, [])),
        ("wrong_names", _msg(t_good + 0.5e-6, other, p, v)),
    ]


class Feeder(Node):
    """Publishes serialised samples on ``out_topic`` and keeps the node's raw outputs."""

    def __init__(self, out_topic, in_topic, **kwargs):
        super().__init__("feeder", **kwargs)
        self.pub = self.create_publisher(JointState, out_topic, SAMPLE_QOS)
        self.received: list[bytes] = []
        self.create_subscription(JointState, in_topic, self.received.append, SAMPLE_QOS,
                                 raw=True)

    def outputs(self) -> list[JointState]:
        return [deserialize_message(b, JointState) for b in self.received]


class Harness:
    def __init__(self, context, node, out_topic, in_topic):
        self.node = node
        self.feeder = Feeder(out_topic, in_topic, context=context)
        self.probe = Probe(context=context)
        self.ex = EventsExecutor(context=context)
        for n in (node, self.feeder, self.probe):
            self.ex.add_node(n)
        self.sent = 0
        assert spin_until(self.ex, lambda: self.feeder.pub.get_subscription_count() > 0
                          and self.node._state.get_subscription_count() > 0, 10.0)

    def seen(self) -> int:
        gate = self.node.gate
        return gate.accepted + gate.rejected

    def feed(self, messages: list[bytes], timeout: float = 60.0) -> None:
        """Publish in batches; each batch is taken by the node before the next goes out."""
        for start in range(0, len(messages), BATCH):
            for data in messages[start:start + BATCH]:
                self.feeder.pub.publish(data)
            self.sent += len(messages[start:start + BATCH])
            assert spin_until(self.ex, lambda: self.seen() >= self.sent, timeout), (
                f"the node took {self.seen()} of {self.sent} messages")

    def wait_outputs(self, n: int) -> None:
        assert spin_until(self.ex, lambda: len(self.feeder.received) >= n, 20.0), (
            f"{len(self.feeder.received)} of {n} outputs")

    def status(self, name: str, accepted: int) -> tuple[int, str, dict]:
        """The latest /diagnostics status once it reports ``accepted`` samples (1 Hz)."""
        assert spin_until(self.ex, lambda: name in self.probe.statuses and
                          self.probe.statuses[name][2].get("accepted") == str(accepted), 10.0), (
            self.probe.statuses.get(name))
        return self.probe.statuses[name]

    def close(self) -> None:
        self.ex.shutdown()
        for n in (self.node, self.feeder, self.probe):
            n.destroy_node()


def _check_counts(values: dict, gate, expected: dict[str, int], gaps: int) -> None:
    for kind in REJECTIONS:
        assert values[kind] == str(expected.get(kind, 0)), kind
        assert gate.counts[kind] == expected.get(kind, 0), kind
    assert values["rejected"] == str(sum(expected.values()))
    assert values["gaps"] == str(gaps)


# -- vehicle_node -----------------------------------------------------------------------------

def _road_schedule():
    """Good road sample times: 1 kHz to 0.02 s, a 10 s gap, 1 kHz again, then the burst's
    samples 1 µs apart, then 1 kHz again after the burst (the recovery)."""
    before = [k * 1e-3 for k in range(21)]
    after_gap = [10.02 + k * 1e-3 for k in range(10)]
    burst = [after_gap[-1] + (j + 1) * 1e-6 for j in range(BURST // 10)]
    recovery = [burst[-1] + (k + 1) * 1e-3 for k in range(5)]
    return before, after_gap, burst, recovery


def test_vehicle_node_survives_a_gap_and_a_garbage_burst(ros_context):
    from vehicle_passenger.nodes.vehicle_node import VehicleNode

    params = make_parameters()
    terrain = Terrain.from_parameters(params)
    before, after_gap, burst, recovery = _road_schedule()
    names = interfaces.ROAD_JOINTS

    def good(t):
        y1, y2, dy1, dy2 = (float(v) for v in terrain.heights(t))
        return _msg(t, names, [y1, y2], [dy1, dy2]), (_wire(t), (y1, y2, dy1, dy2))

    h = Harness(ros_context, VehicleNode(context=ros_context, use_timers=False),
                "terrain/road", "vehicle/state")
    try:
        fed: list[tuple[float, tuple]] = []  # the good samples, as the node reads them
        expected: dict[str, int] = {}
        # (a) a 10 s stamp gap
        messages = []
        for t in before + after_gap:
            data, sample = good(t)
            messages.append(data)
            fed.append(sample)
        h.feed(messages)
        h.wait_outputs(len(fed))
        level, message, values = h.status("vehicle_node: input", len(fed))
        assert level == WARN and "1 gaps in the terrain/road samples" in message
        assert h.node.gate.counts["gap"] == 1
        # (b), (c) the burst: 1 good sample 1 µs after the previous one, then 9 bad ones
        messages = []
        for t in burst:
            data, sample = good(t)
            messages.append(data)
            fed.append(sample)
            for kind, bad in _bad_messages(t, names, (sample[1][:2], sample[1][2:])):
                messages.append(bad)
                expected[kind] = expected.get(kind, 0) + 1
        assert len(messages) == BURST
        h.feed(messages)
        h.wait_outputs(len(fed))
        # recovery: good samples at 1 kHz again
        messages = []
        for t in recovery:
            data, sample = good(t)
            messages.append(data)
            fed.append(sample)
        h.feed(messages)
        h.wait_outputs(len(fed))

        level, message, values = h.status("vehicle_node: input", len(fed))
        assert level == WARN
        assert f"{BURST * 9 // 10} bad terrain/road samples ignored" in message
        _check_counts(values, h.node.gate, expected, gaps=1)
        # Exactly one output per good sample, with its stamp, equal to the reference's.
        outputs = h.feeder.outputs()
        assert len(outputs) == len(fed)
        assert [stamp_to_seconds(m.header.stamp) for m in outputs] == [t for t, _ in fed]
        reference = StreamingVehicle(params, fed[0][0], fed[0][1])
        states = [reference.state.tolist()]
        for t, y in fed[1:]:
            states.append(reference.step(t, *y).tolist())
        got = np.array([list(m.position) + list(m.velocity) for m in outputs])
        np.testing.assert_allclose(got, np.array(states), rtol=0, atol=1e-15)
        assert np.all(np.isfinite(got))
    finally:
        h.close()


# -- passenger_node ---------------------------------------------------------------------------

def _chassis(t: float) -> tuple[float, float]:
    """A smooth chassis pitch ψ(t), ψ̇(t) (rad, rad/s)."""
    w = 2 * math.pi
    return 0.05 * math.sin(w * t), 0.05 * w * math.cos(w * t)


def test_passenger_node_survives_a_gap_and_a_garbage_burst(ros_context):
    from vehicle_passenger.nodes.passenger_node import PassengerNode

    params = make_parameters()
    before, after_gap, burst, recovery = _road_schedule()
    names = interfaces.CHASSIS_JOINTS

    def good(t):
        psi, dpsi = _chassis(t)
        return _msg(t, names, [0.0, psi], [0.0, dpsi]), (_wire(t), psi, dpsi)

    impacts: list[bytes] = []
    h = Harness(ros_context, PassengerNode(context=ros_context, use_timers=False),
                "vehicle/state", "passenger/state")
    from geometry_msgs.msg import Vector3Stamped
    from vehicle_passenger.nodes.common import IMPACT_QOS
    h.feeder.create_subscription(Vector3Stamped, "passenger/impacts", impacts.append,
                                 IMPACT_QOS, raw=True)
    try:
        fed: list[tuple[float, float, float]] = []
        expected: dict[str, int] = {}
        messages = []
        for t in before + after_gap:  # (a) the 10 s gap
            data, sample = good(t)
            messages.append(data)
            fed.append(sample)
        h.feed(messages)
        h.wait_outputs(len(fed))
        level, message, values = h.status("passenger_node: input", len(fed))
        assert level == WARN and "1 gaps in the vehicle/state samples" in message
        messages = []
        for t in burst:  # (b), (c)
            data, sample = good(t)
            messages.append(data)
            fed.append(sample)
            for kind, bad in _bad_messages(t, names, ([0.0, sample[1]], [0.0, sample[2]])):
                messages.append(bad)
                expected[kind] = expected.get(kind, 0) + 1
        assert len(messages) == BURST
        h.feed(messages)
        h.wait_outputs(len(fed))
        messages = []
        for t in recovery:
            data, sample = good(t)
            messages.append(data)
            fed.append(sample)
        h.feed(messages)
        h.wait_outputs(len(fed))

        level, message, values = h.status("passenger_node: input", len(fed))
        assert level == WARN
        assert f"{BURST * 9 // 10} bad vehicle/state samples ignored" in message
        _check_counts(values, h.node.gate, expected, gaps=1)

        reference = StreamingPassenger(params, fed[0][0], 0.0, 0.0, fed[0][1], fed[0][2])
        states = [(reference.theta, reference.theta_dot)]
        ref_impacts = []
        for t, psi, dpsi in fed[1:]:
            ref_impacts += reference.step(t, psi, dpsi)
            states.append((reference.theta, reference.theta_dot))
        outputs = h.feeder.outputs()
        assert len(outputs) == len(fed)
        assert [stamp_to_seconds(m.header.stamp) for m in outputs] == [t for t, _, _ in fed]
        got = np.array([(m.position[0], m.velocity[0]) for m in outputs])
        np.testing.assert_allclose(got, np.array(states), rtol=0, atol=1e-15)
        # θ = Θ + ψ of the good sample, never of a bad one
        np.testing.assert_allclose([m.position[1] for m in outputs],
                                   got[:, 0] + [psi for _, psi, _ in fed], rtol=0, atol=1e-15)
        # The 10 s gap is integrated across: the passenger hit the walls in it, and the
        # impacts published are the reference's.
        assert len(ref_impacts) > 0
        assert spin_until(h.ex, lambda: len(impacts) >= len(ref_impacts), 10.0)
        got_impacts = [deserialize_message(b, Vector3Stamped) for b in impacts]
        assert len(got_impacts) == len(ref_impacts)
        for msg, ref in zip(got_impacts, ref_impacts):
            assert stamp_to_seconds(msg.header.stamp) == pytest.approx(ref.time, abs=1e-9)
            assert msg.vector.x == ref.velocity_before and msg.vector.y == ref.velocity_after
    finally:
        h.close()


# -- a flood of bad input is not a flood of /diagnostics ---------------------------------------

def test_a_flood_of_bad_samples_does_not_flood_diagnostics(ros_context):
    """Every bad message changes the ``input`` message (its counts); the level change goes out
    at once, the count changes at most every 0.1 s, and the last count with the 1 Hz refresh."""
    import time

    from vehicle_passenger.nodes.vehicle_node import VehicleNode

    h = Harness(ros_context, VehicleNode(context=ros_context, use_timers=False),
                "terrain/road", "vehicle/state")
    names = interfaces.ROAD_JOINTS
    try:
        h.feed([_msg(0.0, names, [0.0, 0.0], [0.0, 0.0])])
        status = "vehicle_node: input"
        h.status(status, 1)
        history = len(h.probe.history)
        published = h.node.diagnostics.published
        start = time.monotonic()
        bad = [_msg(0.0, names, [math.nan, 0.0], [0.0, 0.0])] * 20_000
        h.feed(bad)
        elapsed = time.monotonic() - start
        during = h.node.diagnostics.published - published
        # The WARN went out with the first bad message ...
        assert spin_until(h.ex, lambda: len(h.probe.history) > history, 5.0)
        first = h.probe.history[history]
        assert first[:2] == (status, WARN) and first[2].startswith("1 bad terrain/road")
        # ... then no more than one publication per 0.1 s (plus the 1 Hz refresh), far fewer
        # than the 20000 changes of the message ...
        assert 1 <= during <= 2 + elapsed / 0.1 + elapsed / 1.0
        # ... and the final count arrives.
        assert spin_until(h.ex, lambda: h.probe.statuses[status][2]["non_finite"] == "20000",
                          5.0)
        assert h.probe.statuses[status][1].startswith("20000 bad terrain/road samples ignored")
    finally:
        h.close()
