"""Garbage and adversarial input at scale: a 10 s stamp gap, a burst of 10^5 messages mixing good
samples 1 µs apart with every kind of bad one (repeated and backwards stamps, NaN/±inf, empty
and wrong-length arrays, wrong joint names), fed to the vehicle_node and the passenger_node; the
same for the stability_node's passenger/impacts (and bad parameters) and for the terrain_node's
back-pressure acknowledgements (passenger/state stamps).

Each node must survive, count every bad message by kind on the ``input`` check of /diagnostics,
publish nothing for a bad message, and its outputs (the last one after the garbage included)
must equal those of a reference fed the good input only (StreamingVehicle / StreamingPassenger;
ImpactPeaks and OrbitMonitor; the terrain's pacing window over the good acknowledgements). The
adversary's streams (a stamp 1e6 s, values 1e300, impacts breaking the impact law, a restarted
timeline, a model that fails) go to every input node: implausible input is rejected, a new
timeline is followed after ``resync_samples`` consistent inputs, a failing model restarts or
says it cannot proceed. The burst is published in batches (the node's count of messages seen is
the flow control) so that no keep-last(1000) queue overflows: the total stays 10^5.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import JointState

from ros_helpers import SAMPLE_QOS, Probe, owner_nodes, spin_until
from vehicle_passenger import interfaces
from vehicle_passenger.monitoring import REJECTIONS, WARN
from vehicle_passenger.model.parameters import make_parameters
from vehicle_passenger.model.streaming import StreamingPassenger, StreamingVehicle
from vehicle_passenger.model.terrain import Terrain
from vehicle_passenger.messages import seconds_to_stamp, stamp_to_seconds

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(180)]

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
    """Publishes serialised messages on ``out_topic`` and keeps the node's raw outputs from
    ``in_topic``."""

    def __init__(self, out_topic, in_topic, out_type=JointState, in_type=JointState,
                 out_qos=SAMPLE_QOS, in_qos=SAMPLE_QOS, **kwargs):
        super().__init__("feeder", **kwargs)
        self.in_type = in_type
        self.pub = self.create_publisher(out_type, out_topic, out_qos)
        self.received: list[bytes] = []
        self.create_subscription(in_type, in_topic, self.received.append, in_qos, raw=True)

    def outputs(self) -> list:
        return [deserialize_message(b, self.in_type) for b in self.received]


class Harness:
    """The node under test, a feeder and a /diagnostics probe on one executor.  ``gate`` is
    the node's input gate (its ``accepted + rejected`` is the flow control of :meth:`feed`),
    ``output`` the node's publisher the feeder listens to (default ``node._state``)."""

    def __init__(self, context, node, out_topic, in_topic, gate=None, output=None, **feeder):
        self.node = node
        self.gate = gate if gate is not None else node.gate
        output = output if output is not None else node._state
        self.feeder = Feeder(out_topic, in_topic, context=context, **feeder)
        self.probe = Probe(context=context)
        #: the owners of the parameters the node follows
        self.owners = owner_nodes(context, type(node))
        self.ex = EventsExecutor(context=context)
        for n in (node, self.feeder, self.probe, *self.owners):
            self.ex.add_node(n)
        self.sent = 0
        # (an owner may subscribe to the node's output too: the feeder's subscription counts)
        topic = getattr(output, "publisher", output).topic_name
        readers = 1 + sum(s.topic_name == topic for o in self.owners for s in o.subscriptions)
        assert spin_until(self.ex, lambda: node.parameters_known
                          and self.feeder.pub.get_subscription_count() > 0
                          and output.get_subscription_count() >= readers, 10.0)

    def seen(self) -> int:
        return self.gate.accepted + self.gate.rejected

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
        for n in (self.node, self.feeder, self.probe, *self.owners):
            n.destroy_node()


def _check_counts(values: dict, gate, expected: dict[str, int], gaps: int) -> None:
    for kind in REJECTIONS:
        assert values[kind] == str(expected.get(kind, 0)), kind
        assert gate.counts[kind] == expected.get(kind, 0), kind
    assert values["rejected"] == str(sum(expected.values()))
    assert values["gaps"] == str(gaps)


# -- vehicle_node and passenger_node: one scenario, one driver -------------------------------

def _road_schedule():
    """Good sample times: 1 kHz to 0.02 s, a 10 s gap, 1 kHz again, then the burst's samples
    1 µs apart, then 1 kHz again after the burst (the recovery)."""
    before = [k * 1e-3 for k in range(21)]
    after_gap = [10.02 + k * 1e-3 for k in range(10)]
    burst = [after_gap[-1] + (j + 1) * 1e-6 for j in range(BURST // 10)]
    recovery = [burst[-1] + (k + 1) * 1e-3 for k in range(5)]
    return before, after_gap, burst, recovery


def _chassis(t: float) -> tuple[float, float]:
    """A smooth chassis pitch ψ(t), ψ̇(t) (rad, rad/s)."""
    w = 2 * math.pi
    return 0.05 * math.sin(w * t), 0.05 * w * math.cos(w * t)


class _VehicleCase:
    """vehicle_node fed road samples of the paper's terrain; reference: StreamingVehicle."""

    node_name = "vehicle_node"
    in_topic, out_topic = interfaces.ROAD_TOPIC, interfaces.CHASSIS_TOPIC
    joints = interfaces.ROAD_JOINTS

    def __init__(self, params):
        self.params = params
        self.terrain = Terrain.from_parameters(params)

    def make_node(self, context):
        from vehicle_passenger.nodes.vehicle_node import VehicleNode

        return VehicleNode(context=context, use_timers=False)

    def good(self, t):
        """(message, the sample as the node reads it, (position, velocity) of the message)."""
        y1, y2, dy1, dy2 = (float(v) for v in self.terrain.heights(t))
        return (_msg(t, self.joints, [y1, y2], [dy1, dy2]), (_wire(t), (y1, y2, dy1, dy2)),
                ([y1, y2], [dy1, dy2]))

    def watch(self, h) -> None:
        pass

    model_attribute = "vehicle"  # the node's model, None until the first sample

    def expected_rows(self, fed) -> list:
        """The outputs of a reference started at ``fed[0]`` and fed the rest."""
        reference = StreamingVehicle(self.params, fed[0][0], fed[0][1])
        return [reference.state.tolist()] + [reference.step(t, *y).tolist() for t, y in fed[1:]]

    @staticmethod
    def rows(outputs) -> list:
        return [list(m.position) + list(m.velocity) for m in outputs]

    def check_outputs(self, h, fed, outputs) -> None:
        reference = StreamingVehicle(self.params, fed[0][0], fed[0][1])
        states = [reference.state.tolist()]
        for t, y in fed[1:]:
            states.append(reference.step(t, *y).tolist())
        got = np.array([list(m.position) + list(m.velocity) for m in outputs])
        np.testing.assert_allclose(got, np.array(states), rtol=0, atol=1e-15)
        assert np.all(np.isfinite(got))


class _PassengerCase:
    """passenger_node fed a smooth chassis pitch; reference: StreamingPassenger (and its
    impacts)."""

    node_name = "passenger_node"
    in_topic, out_topic = interfaces.CHASSIS_TOPIC, interfaces.PASSENGER_TOPIC
    joints = interfaces.CHASSIS_JOINTS

    def __init__(self, params):
        self.params = params
        self.impacts: list[bytes] = []

    def make_node(self, context):
        from vehicle_passenger.nodes.passenger_node import PassengerNode

        return PassengerNode(context=context, use_timers=False)

    def good(self, t):
        psi, dpsi = _chassis(t)
        return (_msg(t, self.joints, [0.0, psi], [0.0, dpsi]), (_wire(t), psi, dpsi),
                ([0.0, psi], [0.0, dpsi]))

    model_attribute = "passenger"

    def expected_rows(self, fed) -> list:
        reference = StreamingPassenger(self.params, fed[0][0], 0.0, 0.0, fed[0][1], fed[0][2])
        rows = [[reference.theta, reference.theta_dot, reference.theta + fed[0][1]]]
        for t, psi, dpsi in fed[1:]:
            reference.step(t, psi, dpsi)
            rows.append([reference.theta, reference.theta_dot, reference.theta + psi])
        return rows

    @staticmethod
    def rows(outputs) -> list:
        return [[m.position[0], m.velocity[0], m.position[1]] for m in outputs]

    def watch(self, h) -> None:
        from ros_helpers import IMPACT_QOS

        h.feeder.create_subscription(Vector3Stamped, interfaces.IMPACTS_TOPIC, self.impacts.append,
                                     IMPACT_QOS, raw=True)

    def check_outputs(self, h, fed, outputs) -> None:
        reference = StreamingPassenger(self.params, fed[0][0], 0.0, 0.0, fed[0][1], fed[0][2])
        states = [(reference.theta, reference.theta_dot)]
        ref_impacts = []
        for t, psi, dpsi in fed[1:]:
            ref_impacts += reference.step(t, psi, dpsi)
            states.append((reference.theta, reference.theta_dot))
        got = np.array([(m.position[0], m.velocity[0]) for m in outputs])
        np.testing.assert_allclose(got, np.array(states), rtol=0, atol=1e-15)
        # θ = Θ + ψ of the good sample, never of a bad one
        np.testing.assert_allclose([m.position[1] for m in outputs],
                                   got[:, 0] + [psi for _, psi, _ in fed], rtol=0, atol=1e-15)
        # The 10 s gap is integrated across: the passenger hit the walls in it, and the
        # impacts published are the reference's.
        assert len(ref_impacts) > 0
        assert spin_until(h.ex, lambda: len(self.impacts) >= len(ref_impacts), 10.0)
        got_impacts = [deserialize_message(b, Vector3Stamped) for b in self.impacts]
        assert len(got_impacts) == len(ref_impacts)
        for msg, ref in zip(got_impacts, ref_impacts):
            assert stamp_to_seconds(msg.header.stamp) == pytest.approx(ref.time, abs=1e-9)
            assert msg.vector.x == ref.velocity_before and msg.vector.y == ref.velocity_after


@pytest.mark.parametrize("case_class", [_VehicleCase, _PassengerCase],
                         ids=["vehicle_node", "passenger_node"])
def test_input_node_survives_a_gap_and_a_garbage_burst(ros_context, case_class):
    """(a) a 10 s stamp gap, (b), (c) the burst: each good sample 1 µs after the previous one,
    followed by one bad message of every kind (9 per good one), then the recovery at 1 kHz."""
    case = case_class(make_parameters())
    before, after_gap, burst, recovery = _road_schedule()
    status = f"{case.node_name}: input"
    h = Harness(ros_context, case.make_node(ros_context), case.in_topic, case.out_topic)
    case.watch(h)
    try:
        fed: list[tuple] = []  # the good samples, as the node reads them
        expected: dict[str, int] = {}

        def feed(times, with_bad: bool = False) -> None:
            messages = []
            for t in times:
                data, sample, values = case.good(t)
                messages.append(data)
                fed.append(sample)
                for kind, bad in (_bad_messages(t, case.joints, values) if with_bad else ()):
                    messages.append(bad)
                    expected[kind] = expected.get(kind, 0) + 1
            if with_bad:
                assert len(messages) == BURST
            h.feed(messages)
            h.wait_outputs(len(fed))

        feed(before + after_gap)
        level, message, values = h.status(status, len(fed))
        assert level == WARN and f"1 gaps in the {case.in_topic} samples" in message
        assert h.node.gate.counts["gap"] == 1
        feed(burst, with_bad=True)
        feed(recovery)

        level, message, values = h.status(status, len(fed))
        assert level == WARN
        assert f"{BURST * 9 // 10} bad {case.in_topic} samples ignored" in message
        _check_counts(values, h.node.gate, expected, gaps=1)
        # Exactly one output per good sample, with its stamp, equal to the reference's.
        outputs = h.feeder.outputs()
        assert len(outputs) == len(fed)
        assert [stamp_to_seconds(m.header.stamp) for m in outputs] == [f[0] for f in fed]
        case.check_outputs(h, fed, outputs)
    finally:
        h.close()


def _failing(*args, **kwargs):
    raise OverflowError(34, "Numerical result out of range")


@pytest.mark.parametrize("case_class", [_VehicleCase, _PassengerCase],
                         ids=["vehicle_node", "passenger_node"])
def test_input_node_rejects_implausible_input_resynchronises_and_survives_its_model(
        ros_context, monkeypatch, case_class):
    """The adversary's streams: one sample stamped t = 1e6 s and one with values 1e300 between
    good ones (both used to poison the node for good), a model failing once (ERROR, restart
    from the initial state at the next sample), the stream restarting at t = 0 (rejected until
    ``resync_samples`` agree, then a new timeline from a fresh model), and a model that
    rejects everything (ERROR: it cannot proceed; every later sample refused).  Each stretch
    of outputs equals a reference fed the good samples of that stretch only."""
    from vehicle_passenger.monitoring import ERROR
    from vehicle_passenger.monitoring.health import MIN_STEPS

    case = case_class(make_parameters())
    h = Harness(ros_context, case.make_node(ros_context), case.in_topic, case.out_topic)
    node, status = h.node, f"{case.node_name}: input"
    resync = node.settings["resync_samples"]
    assert node.settings["max_gap"] == 60.0 and resync == 10  # the documented defaults
    segments: list[list] = [[]]  # the good samples of each model's life, as the node reads them
    expected: dict[str, int] = {}

    def good(times, segment=None):
        messages = []
        for t in times:
            data, sample, _ = case.good(t)
            messages.append(data)
            (segments[-1] if segment is None else segment).append(sample)
        return messages

    def bad(kind, data):
        expected[kind] = expected.get(kind, 0) + 1
        return [data]

    try:
        times = [k * 1e-3 for k in range(40)]
        _, _, values = case.good(times[-1])
        h.feed(good(times[:20])
               + bad("stamp_jump", _msg(1e6, case.joints, *values))
               + good(times[20:30])
               + bad("implausible_value", _msg(times[29] + 0.5e-3, case.joints,
                                               [1e300, values[0][1]], values[1]))
               + good(times[30:]))
        outputs = 40
        h.wait_outputs(outputs)
        # the model fails once (it had advanced): no output, a fresh model at the next sample
        monkeypatch.setattr(getattr(node, case.model_attribute), "step", _failing)
        t_fail = 0.040
        h.feed(bad("model_error", case.good(t_fail)[0]))
        assert getattr(node, case.model_attribute) is None and node.health.restarts == 1
        segments.append([])
        h.feed(good([0.041 + k * 1e-3 for k in range(MIN_STEPS + 10)]))
        outputs += MIN_STEPS + 10
        h.wait_outputs(outputs)
        assert spin_until(h.ex, lambda: h.probe.statuses.get(
            f"{case.node_name}: model", (0,))[0] == ERROR, 5.0)
        assert "failed 1 times, the last at t = 0.04 s" in h.probe.statuses[
            f"{case.node_name}: model"][1]
        # the stream restarts at t = 0: out of order until resync_samples agree
        restart = [k * 1e-3 for k in range(resync + 20)]
        stale = [case.good(t)[0] for t in restart[:resync - 1]]
        expected["out_of_order_stamp"] = len(stale)
        segments.append([])
        h.feed(stale + good(restart[resync - 1:]))
        outputs += len(restart) - resync + 1
        h.wait_outputs(outputs)
        assert node.gate.counts["resync"] == 1
        # a model that rejects everything: one restart, then it cannot proceed
        model_class = type(getattr(node, case.model_attribute))
        monkeypatch.setattr(model_class, "step", _failing)
        t0 = restart[-1]
        segments.append([])
        h.feed(bad("model_error", case.good(t0 + 1e-3)[0]) + good([t0 + 2e-3])
               + [bad("model_error", case.good(t0 + k * 1e-3)[0])[0] for k in range(3, 13)])
        outputs += 1  # the fresh model's initial state, then nothing
        assert node.health.failed and node.health.restarts == 2
        monkeypatch.undo()
        h.wait_outputs(outputs)
        assert spin_until(h.ex, lambda: False, 0.2) is False
        assert len(h.feeder.received) == outputs

        level, message, values = h.status(status, outputs)
        assert level == WARN and values["resyncs"] == "1"
        assert "resynchronised 1 times to a new timeline (the last at t = 0.009000 s" in message
        _check_counts(values, node.gate, expected, gaps=0)
        level, message, _ = h.probe.statuses[f"{case.node_name}: model"]
        assert level == ERROR and message.startswith(
            f"the {node.health.what} model cannot proceed: it failed at t = 0.032 s")
        # every stretch equals its reference, every output finite
        got = case.rows(h.feeder.outputs())
        assert np.all(np.isfinite(got))
        want = [row for segment in segments for row in case.expected_rows(segment)]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
        stamps = [stamp_to_seconds(m.header.stamp) for m in h.feeder.outputs()]
        assert stamps == [sample[0] for segment in segments for sample in segment]
    finally:
        h.close()


# -- a flood of bad input is not a flood of /diagnostics ---------------------------------------

def test_a_flood_of_bad_samples_does_not_flood_diagnostics(ros_context):
    """Every bad message changes the ``input`` message (its counts); the level change goes out
    at once, the count changes at most every 0.1 s, and the last count with the 1 Hz refresh."""
    import time

    from vehicle_passenger.nodes.vehicle_node import VehicleNode

    h = Harness(ros_context, VehicleNode(context=ros_context, use_timers=False),
                interfaces.ROAD_TOPIC, interfaces.CHASSIS_TOPIC)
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
        later = lambda: [e for e in h.probe.history[history:] if e[0] == status]  # noqa: E731
        assert spin_until(h.ex, lambda: later(), 5.0)
        first = later()[0]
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


# -- stability_node: passenger/impacts and its parameters ---------------------------------------

def _impact_msg(t, frame, before, after, energy) -> bytes:
    msg = Vector3Stamped()
    msg.header.stamp = seconds_to_stamp(t)
    msg.header.frame_id = frame
    msg.vector.x, msg.vector.y, msg.vector.z = before, after, energy
    return serialize_message(msg)


def _bad_impacts(good) -> list[tuple[str, bytes]]:
    """Nine bad impact messages after the good impact ``good`` (an Impact, as read back)."""
    t, frame = good.time, interfaces.WALL_FRAMES[good.wall]
    b, a, e = good.velocity_before, good.velocity_after, good.energy
    other = interfaces.WALL_FRAMES[3 - good.wall]
    later = t + 1e-3
    return [
        ("repeated_stamp", _impact_msg(t, other, -b, -a, e)),
        ("out_of_order_stamp", _impact_msg(t - 0.1, frame, b, a, e)),
        ("out_of_order_stamp", _impact_msg(t - 1e-9, frame, 50.0, -40.0, 1e5)),
        ("out_of_order_stamp", _impact_msg(-1.0, frame, b, a, e)),
        ("non_finite", _impact_msg(later, frame, math.nan, a, e)),
        ("non_finite", _impact_msg(later, frame, b, math.inf, e)),
        ("non_finite", _impact_msg(later, frame, b, a, -math.inf)),
        ("unknown_wall", _impact_msg(later, "", b, a, e)),
        ("unknown_wall", _impact_msg(later, "roof", b, a, e)),
    ]


def _stable(orbits):
    """The stable one of the period-1 orbits (the paper's parameters have one)."""
    (orbit,) = [o for o in orbits if o.is_stable]
    return orbit


def _prime_with_chassis(node, params, start: float, end: float) -> None:
    """vehicle/state samples of the paper's steady chassis pitch (the road model's ψ, ψ̇) at
    1 kHz over [start, end] s, given to the node's chassis callback in-process, then the
    monitor updates that became due (the node's timer would run them)."""
    import numpy as np
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from vehicle_passenger.model.simulate import Model

    model = Model.from_parameters(params)
    t = np.round(np.arange(start, end + 5e-4, 1e-3), 9)
    psi, psi_dot = model.pitch(t), model.pitch(t, 1)
    for k in range(t.size):
        msg = JointState(name=list(interfaces.CHASSIS_JOINTS), position=[0.0, float(psi[k])],
                         velocity=[0.0, float(psi_dot[k])])
        msg.header.stamp = seconds_to_stamp(float(t[k]))
        node._on_chassis(serialize_message(msg))  # (the node subscribes to the CDR bytes)
    node.update_if_due()


def _tracked_reference(node, orbit):
    """An OrbitMonitor as the node's, after checking that the node tracks the orbit predicted
    from the identified excitation, which is ``orbit`` of the road model (independent route)."""
    from vehicle_passenger.monitoring import OrbitMonitor
    from vehicle_passenger.monitoring.orbit import wrap_angle

    tr = node.tracking
    assert abs(wrap_angle(tr.predicted_phase - orbit.phase_i)) < 1e-3
    assert tr.predicted_velocity == pytest.approx(orbit.velocity_i, abs=1e-3)
    assert tr.omega == pytest.approx(orbit.omega, rel=1e-6) and tr.periods == orbit.periods
    return lambda t_start: OrbitMonitor(
        omega=tr.omega, periods=tr.periods, predicted_phase=tr.predicted_phase,
        predicted_velocity=tr.predicted_velocity, t_start=t_start, settle_time=tr.settle_time,
        window=tr.window, phase_tolerance=tr.phase_tolerance,
        velocity_tolerance=tr.velocity_tolerance, now=t_start)


#: Chassis time (s) of the first identification (half the default window).
FIRST_UPDATE = 5.0


def test_stability_node_survives_a_gap_garbage_impacts_and_bad_parameters(ros_context):
    """passenger/impacts: a 10 s gap, then 10^4 good impacts each followed by nine bad ones
    (repeated and earlier stamps — one of them a huge impact —, NaN/±inf, unknown walls), then
    good ones: the bad ones are counted by kind on ``input`` and the impact statistics and the
    orbit tracking equal those of a reference fed the good impacts only; the predicted orbits
    are not touched.  Bad parameters are refused with a reason and change nothing; a good one
    recomputes the orbits."""
    from std_msgs.msg import Float64MultiArray

    from vehicle_passenger.monitoring import IMPACT_REJECTIONS, OK, ImpactPeaks
    from vehicle_passenger.model.periodic import find_period1_orbits
    from vehicle_passenger.model.simulate import Impact, simulate
    from ros_helpers import IMPACT_QOS, LATCHED_QOS
    from vehicle_passenger.nodes.parameters import NODE_SPECS_BY_NAME
    from vehicle_passenger.nodes.stability_node import StabilityNode

    params = make_parameters()
    simulated = simulate(params, 0.0, 0.0, 0.0, 5100.0).impacts
    # As the node reads them back (nanosecond stamps).
    simulated = [Impact(_wire(i.time), i.wall, i.velocity_before, i.velocity_after, i.energy)
                 for i in simulated]
    before_gap = [i for i in simulated if i.time <= 20.0]
    after_gap = [i for i in simulated if i.time > 30.0]  # nothing in (20, 30]: a 10 s gap
    first_front = next(k for k, i in enumerate(after_gap) if i.wall == 1)
    resume, rest = after_gap[:first_front + 1], after_gap[first_front + 1:]
    burst, recovery = rest[:BURST // 10], rest[BURST // 10:BURST // 10 + 10]
    assert len(recovery) == 10

    node = StabilityNode(context=ros_context, use_timers=False)
    h = Harness(ros_context, node, interfaces.IMPACTS_TOPIC, interfaces.ORBITS_TOPIC,
                gate=node.impact_gate, output=node._orbits, out_type=Vector3Stamped,
                in_type=Float64MultiArray, out_qos=IMPACT_QOS, in_qos=LATCHED_QOS)
    try:
        _prime_with_chassis(node, params, 0.0, FIRST_UPDATE)
        h.wait_outputs(1)  # the orbits of the first identification (cold)
        assert node.latest.orbits.cold and len(h.feeder.received) == 1
        orbits = h.feeder.outputs()[0]
        s = {n: NODE_SPECS_BY_NAME[n].default for n in ("velocity_limit", "energy_limit")}
        orbit = _stable(find_period1_orbits(params))
        reference = _tracked_reference(node, orbit)(FIRST_UPDATE)
        peaks = ImpactPeaks()

        def good(impact):
            peaks.add(impact)
            reference.add(impact.time, impact.wall, impact.velocity_after)
            return _impact_msg(impact.time, interfaces.WALL_FRAMES[impact.wall],
                               impact.velocity_before, impact.velocity_after, impact.energy)

        def tracking():
            return h.probe.statuses["stability_node: orbit tracking"][:2]

        h.feed([good(i) for i in before_gap])
        h.status("stability_node: input", len(before_gap))
        assert tracking() == reference.verdict()[:2]
        assert reference.verdict()[0] == OK
        # (a) the first front-wall impact after the 10 s gap: one where the orbit has four
        h.feed([good(i) for i in resume])
        fed = len(before_gap) + len(resume)
        h.status("stability_node: input", fed)
        assert tracking() == reference.verdict()[:2]
        level, message = tracking()
        assert level == WARN and "1 front-wall impacts where the orbit has 4" in message
        # (b), (c) the burst
        messages, expected = [], {}
        for impact in burst:
            messages.append(good(impact))
            for kind, bad in _bad_impacts(impact):
                messages.append(bad)
                expected[kind] = expected.get(kind, 0) + 1
        assert len(messages) == BURST
        h.feed(messages)
        # recovery
        h.feed([good(i) for i in recovery])
        fed += len(burst) + len(recovery)

        level, message, values = h.status("stability_node: input", fed)
        assert level == WARN
        assert message.startswith(f"{BURST * 9 // 10} bad passenger/impacts messages ignored")
        for kind in IMPACT_REJECTIONS:
            assert values[kind] == str(expected.get(kind, 0)) and node.impact_gate.counts[
                kind] == expected.get(kind, 0), kind
        # the statistics and the tracking are the reference's, nothing else was touched
        assert node.monitor_verdict() == reference.verdict()
        assert tracking() == reference.verdict()[:2] and reference.verdict()[0] == OK
        got = node.monitor.peaks
        assert (got.count, got.fastest, got.most_energetic) == (
            peaks.count, peaks.fastest, peaks.most_energetic) and peaks.count == fed
        limits = peaks.verdict(s["velocity_limit"], s["energy_limit"])
        assert h.probe.statuses["stability_node: impact limits"][:2] == limits[:2]
        assert limits[0] == OK  # the huge impact (50 rad/s, 1e5 J) had an earlier stamp
        assert len(node.monitor.updates) == 5 and len(h.feeder.received) == 1

        # bad parameters: refused with the model's reason, nothing changes
        # (the passenger's at its owner, which the stability node follows)
        for owner, name, value in (
                ("passenger_node", "seat_stiffness", math.nan),
                ("passenger_node", "seat_stiffness", math.inf),
                ("passenger_node", "seat_damping", -0.1),
                ("stability_node", "settle_time", math.nan),
                ("stability_node", "velocity_limit", -math.inf),
                ("stability_node", "orbit_window", 0), ("stability_node", "window", 0.0),
                ("stability_node", "periodic_fit", 1.5)):
            result = h.probe.set_remote(h.ex, owner, name, value)
            assert not result.successful and name in result.reason, (name, result.reason)
        assert not h.probe.set_remote(h.ex, "stability_node", "amplitude", 0.41).successful
        spin_until(h.ex, lambda: False, 0.2)
        assert node.params == params and len(node.monitor.updates) == 5
        assert len(h.feeder.received) == 1
        assert node.monitor_verdict() == reference.verdict()
        # a good one is followed; the next update searches the orbits afresh and publishes them
        assert h.probe.set_remote(h.ex, "passenger_node", "seat_damping", 50.0).successful
        assert spin_until(h.ex, lambda: node.params.seat_damping == 50.0, 10.0)
        _prime_with_chassis(node, params, FIRST_UPDATE + 1e-3, FIRST_UPDATE + 1.0)
        h.wait_outputs(2)
        assert node.latest.orbits.cold and len(node.monitor.updates) == 6
        assert list(h.feeder.outputs()[1].data) != list(orbits.data)
    finally:
        h.close()


def test_stability_node_rejects_implausible_impacts_and_resynchronises(ros_context):
    """passenger/impacts from the adversary: one stamped t = 1e6 s, one with values 1e300,
    one whose energy breaks the impact law, between good impacts: rejected and counted, the
    statistics and the orbit tracking equal a reference fed the good impacts only.  Then the
    impacts restart at t = 0 (a new passenger): rejected until ``resync_samples`` agree, then
    the tracking restarts at the new timeline."""
    from std_msgs.msg import Float64MultiArray

    from ros_helpers import IMPACT_QOS, LATCHED_QOS
    from vehicle_passenger.model.periodic import find_period1_orbits
    from vehicle_passenger.model.simulate import Impact, simulate
    from vehicle_passenger.monitoring import ImpactPeaks
    from vehicle_passenger.nodes.stability_node import StabilityNode

    params = make_parameters()
    impacts = [Impact(_wire(i.time), i.wall, i.velocity_before, i.velocity_after, i.energy)
               for i in simulate(params, 0.0, 0.0, 0.0, 40.0).impacts]
    node = StabilityNode(context=ros_context, use_timers=False)
    h = Harness(ros_context, node, interfaces.IMPACTS_TOPIC, interfaces.ORBITS_TOPIC,
                gate=node.impact_gate, output=node._orbits, out_type=Vector3Stamped,
                in_type=Float64MultiArray, out_qos=IMPACT_QOS, in_qos=LATCHED_QOS)
    orbit = _stable(find_period1_orbits(params))
    peaks = ImpactPeaks()
    _prime_with_chassis(node, params, 0.0, FIRST_UPDATE)
    reference_monitor = _tracked_reference(node, orbit)
    reference = reference_monitor(FIRST_UPDATE)

    def good(impact, monitor=None):
        peaks.add(impact)
        (monitor or reference).add(impact.time, impact.wall, impact.velocity_after)
        return _impact_msg(impact.time, interfaces.WALL_FRAMES[impact.wall],
                           impact.velocity_before, impact.velocity_after, impact.energy)

    try:
        h.wait_outputs(1)  # the orbits of the first identification
        half = len(impacts) // 2
        last = impacts[half - 1]
        frame = interfaces.WALL_FRAMES[last.wall]
        between = last.time + 1e-4
        h.feed([good(i) for i in impacts[:half]]
               + [_impact_msg(1e6, frame, last.velocity_before, last.velocity_after,
                              last.energy),
                  _impact_msg(between, frame, 1e300, -0.8e300, 1e300),
                  _impact_msg(between, frame, 2.0, -1.6, 1e5)]
               + [good(i) for i in impacts[half:]])
        fed = len(impacts)
        level, message, values = h.status("stability_node: input", fed)
        assert level == WARN and message.startswith(
            "3 bad passenger/impacts messages ignored (2 implausible_value, 1 stamp_jump)")
        assert node.monitor_verdict() == reference.verdict() and reference.verdict()[0] == 0
        got = node.monitor.peaks
        assert (got.count, got.fastest, got.most_energetic) == (
            peaks.count, peaks.fastest, peaks.most_energetic)
        # the impacts restart at t = 0: the tracking follows after resync_samples
        n = node.settings["resync_samples"]
        restart = impacts[:n + 30]
        stale = [_impact_msg(i.time, interfaces.WALL_FRAMES[i.wall], i.velocity_before,
                             i.velocity_after, i.energy) for i in restart[:n - 1]]
        reference = reference_monitor(restart[n - 1].time)
        h.feed(stale + [good(i, reference) for i in restart[n - 1:]])
        fed += len(restart) - n + 1
        level, message, values = h.status("stability_node: input", fed)
        assert level == WARN and values["resyncs"] == "1"
        assert values["out_of_order_stamp"] == str(n - 1)
        assert node.tracking.t_start == restart[n - 1].time
        assert node.monitor_verdict() == reference.verdict()
        assert node.monitor.peaks.count == peaks.count
    finally:
        h.close()


# -- terrain_node: the back-pressure acknowledgements (passenger/state stamps) -------------------

def _ack(t: float, names=interfaces.PASSENGER_JOINTS, values=(0.0, 0.0)) -> bytes:
    return _msg(t, names, values, values)


def _bad_acks(k: int, rate: float) -> list[tuple[str, bytes]]:
    """Nine bad acknowledgements after the good one of sample ``k``."""
    import struct

    from builtin_interfaces.msg import Time

    bad_nanosec = bytearray(_ack(k / rate))
    struct.pack_into("<I", bad_nanosec, 8, 1_500_000_000)  # header.stamp.nanosec >= 10^9
    far = JointState(name=list(interfaces.PASSENGER_JOINTS), position=[0.0, 0.0],
                     velocity=[0.0, 0.0])
    far.header.stamp = Time(sec=2**31 - 1, nanosec=0)
    return [
        ("malformed", b"\x00\x01\x00\x00"),  # a CDR encapsulation header and nothing else
        ("malformed", bytes(bad_nanosec)),
        ("off_grid", _ack((k + 0.5) / rate)),
        ("unpublished_sample", _ack((k + 10**6) / rate)),
        ("unpublished_sample", _ack(-1.0 / rate)),
        ("unpublished_sample", serialize_message(far)),
        ("repeated_stamp", _ack(k / rate)),
        ("out_of_order_stamp", _ack((k - 1) / rate)),
        ("out_of_order_stamp", _ack((k - 2) / rate)),
    ]


def test_terrain_node_paces_correctly_through_garbage_acknowledgements(ros_context):
    """The terrain never runs more than max_samples_ahead beyond the last *good*
    acknowledgement: it holds while none come, follows a 10 s jump of the acknowledged stamps,
    ignores 9 × 10^4 bad ones (unreadable, off the grid, of samples never published — one at
    2^31 s used to open the window for ever —, repeated, backwards) counting them on ``input``,
    and every road sample arrives once, in order, stamped k / sample_rate."""
    from vehicle_passenger.monitoring import ACK_REJECTIONS
    from vehicle_passenger.nodes.pipeline import parameter_overrides
    from vehicle_passenger.nodes.terrain_node import TerrainNode

    rate, window = 50.0, 500  # 500 samples at 50 Hz: a 10 s jump fits in the window
    node = TerrainNode(context=ros_context, use_timers=False, autostart=False,
                       parameter_overrides=parameter_overrides(
                           {"sample_rate": rate, "max_samples_ahead": window,
                            "realtime_factor": 0.0, "duration": 400.0}))
    # The feeder is an acknowledger that falls silent at will: here the window must hold for
    # good (the watchdog that restarts a stalled window is tested in test_pacing.py).
    node.pacer.stall_timeout = math.inf
    h = Harness(ros_context, node, interfaces.PASSENGER_TOPIC, interfaces.ROAD_TOPIC,
                gate=node.ack_gate, output=node._road)
    try:
        assert spin_until(h.ex, lambda: node._ack.get_publisher_count() > 0, 10.0)
        node.start()
        good = -1  # the last good acknowledgement sent

        def paced() -> None:
            """Quiescent: exactly max_samples_ahead beyond the last good acknowledgement,
            every sample received once, in order."""
            n = good + window + 1
            h.wait_outputs(n)
            spin_until(h.ex, lambda: False, 0.3)  # nothing more comes
            assert node.pacer.acked_index == good
            assert node.pacer.next_index == n, (node.pacer.next_index, n)
            stamps = [stamp_to_seconds(m.header.stamp) for m in h.feeder.outputs()]
            assert stamps == [_wire(k / rate) for k in range(n)]

        paced()  # no acknowledgement yet: it holds at the window
        h.feed([_ack(k / rate) for k in range(10)])
        good = 9
        paced()
        # a 10 s jump of the acknowledged stamps (the passenger silent for 10 s of sim time)
        h.feed([_ack((good + window) / rate)])
        good += window
        paced()
        level, message, _ = h.status("terrain_node: input", 11)
        assert (level, message) == (0, "passenger/state acknowledgements regular")
        # the burst: 10^4 good acknowledgements, each followed by nine bad ones
        messages, expected = [], {}
        for k in range(good + 1, good + 1 + BURST // 10):
            messages.append(_ack(k / rate))
            for kind, bad in _bad_acks(k, rate):
                messages.append(bad)
                expected[kind] = expected.get(kind, 0) + 1
        assert len(messages) == BURST
        h.feed(messages)
        good += BURST // 10
        paced()
        # recovery; only the stamp acknowledges: an ack's values are not the terrain's business
        h.feed([_ack((good + 1) / rate), _ack((good + 2) / rate, ("b", "a"), (math.nan, 1.0))])
        good += 2
        paced()
        level, message, values = h.status("terrain_node: input", 11 + BURST // 10 + 2)
        assert level == WARN
        assert message.startswith(f"{BURST * 9 // 10} bad passenger/state acknowledgements "
                                  "ignored")
        for kind in ACK_REJECTIONS:
            assert values[kind] == str(expected[kind]) == str(node.ack_gate.counts[kind]), kind
        # At rest, the window full: the terrain runs, or (once it has waited 0.5 s) says what
        # it waits for.
        waiting = node.pacer.unacknowledged
        assert h.probe.statuses["terrain_node: pacing"][:2] in (
            (0, "running as fast as the graph consumes the samples"),
            (0, f"waiting for passenger/state to acknowledge samples {waiting[0]}..{waiting[-1]}"))
    finally:
        h.close()
