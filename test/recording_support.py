"""Test support for the recording tests: synthetic messages of every type in TOPICS, spinning
helpers, and a canonical form of a decoded message that works for rclpy, rosbags and mcap_ros2
objects alike (they share field names)."""

from __future__ import annotations

import math
import time

from vehicle_passenger import interfaces
from vehicle_passenger.interfaces import (CHASSIS_JOINTS, PASSENGER_JOINTS, ROAD_JOINTS, TOPICS,
                                          WALL_FRAMES)

SAMPLE_RATE = 1000.0  # Hz of simulation time


def _stamp(msg_stamp, t: float) -> None:
    msg_stamp.sec = int(math.floor(t))
    msg_stamp.nanosec = int(round((t - math.floor(t)) * 1e9))


def joint_state(t: float, names, position, velocity):
    from sensor_msgs.msg import JointState

    msg = JointState()
    _stamp(msg.header.stamp, t)
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    return msg


def impact(t: float, wall: int, before: float, after: float, energy: float):
    from geometry_msgs.msg import Vector3Stamped

    msg = Vector3Stamped()
    _stamp(msg.header.stamp, t)
    msg.header.frame_id = WALL_FRAMES[wall]
    msg.vector.x, msg.vector.y, msg.vector.z = float(before), float(after), float(energy)
    return msg


def table(columns, rows):
    """A Float64MultiArray of ``rows`` under ``columns`` (the stability node's row topics)."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    msg = Float64MultiArray()
    n = len(columns)
    msg.layout.dim = [MultiArrayDimension(label="update", size=len(rows), stride=len(rows) * n),
                      MultiArrayDimension(label=",".join(columns), size=n, stride=n)]
    msg.data = [float(v) for row in rows for v in row]
    return msg


def orbits(rows):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    labels = ("t_i,phase_i,velocity_i,t_j,velocity_j,eig1_re,eig1_im,eig2_re,eig2_im,stable,"
              "energy_1,energy_2")
    n_cols = len(labels.split(","))
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label="orbit", size=len(rows), stride=len(rows) * n_cols),
                      MultiArrayDimension(label=labels, size=n_cols, stride=n_cols)]
    msg.data = [float(v) for row in rows for v in row]
    return msg


def diagnostics(t: float, level: int, name: str, message: str):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    msg = DiagnosticArray()
    _stamp(msg.header.stamp, 1.7e9 + t)  # node clocks stamp diagnostics (wall time here)
    status = DiagnosticStatus(level=bytes([level]), name=name, message=message,
                              hardware_id="/test_node")
    status.values = [KeyValue(key="t", value=f"{t:.3f}")]
    msg.status = [status]
    return msg


def clock(t: float):
    from rosgraph_msgs.msg import Clock

    msg = Clock()
    _stamp(msg.clock, t)
    return msg


def diagnostics_time(k: int, n_samples: int) -> float:
    """Simulation time (s) at which the k-th synthetic diagnostics message is received."""
    return k * (n_samples - 1) / SAMPLE_RATE / 5


def synthetic_messages(n_samples: int = 200):
    """{relative topic name: [message, ...]} with known values for every topic of TOPICS."""
    out = {t.name: [] for t in TOPICS}
    for i in range(n_samples):
        t = i / SAMPLE_RATE
        out[interfaces.ROAD_TOPIC].append(joint_state(t, ROAD_JOINTS, (0.1 * i, -0.1 * i),
                                               (1.0 + i, 2.0 + i)))
        out[interfaces.CHASSIS_TOPIC].append(joint_state(t, CHASSIS_JOINTS, (0.01 * i, 0.001 * i),
                                                (0.5 * i, -0.25 * i)))
        out[interfaces.PASSENGER_TOPIC].append(joint_state(t, PASSENGER_JOINTS,
                                                  (0.7 * math.sin(t * 6), 0.2 * i),
                                                  (4.2 * math.cos(t * 6), -0.3 * i)))
        out[interfaces.CLOCK_TOPIC].append(clock(t))
    for k in range(10):
        t = (k + 0.5) * n_samples / SAMPLE_RATE / 10
        out[interfaces.IMPACTS_TOPIC].append(impact(t, 1 + k % 2, 1.5 + k, -0.8 * (1.5 + k),
                                               0.25 * k + 0.125))
    for k in range(3):
        out[interfaces.ORBITS_TOPIC].append(orbits([[k, 0.5, 1.0, 2.0, -1.0, 0.1, 0.2, 0.3, 0.4, 1,
                                                5.0, 6.0]] * (k + 1)))
    for k in range(2):
        out[interfaces.EXCITATION_TOPIC].append(table(interfaces.EXCITATION_COLUMNS, [
            [k + 1, 0, 1.0, 0.014 + k, 0.01, 0.5, 0.99, 1]]))
        out[interfaces.MARGIN_TOPIC].append(table(interfaces.MARGIN_COLUMNS, [
            [k + 1, 0, 0.14 - k, 0, 1.0, 1, -0.2, 0.6, -0.2, -0.6, 2]]))
    for k, level in enumerate((0, 1, 2, 0, 1)):
        out[interfaces.DIAGNOSTICS_TOPIC].append(diagnostics(diagnostics_time(k, n_samples), level,
                                               f"test_node: check {k}", f"message {k}"))
    for k, value in enumerate((0.45, 0.47)):
        out[interfaces.PARAMETER_EVENTS_TOPIC].append(parameter_event(
            diagnostics_time(k + 1, n_samples), "/terrain_node", "amplitude", value))
    return out


def parameter_event(t: float, node: str, name: str, value: float):
    """A ``/parameter_events`` message: ``node`` set ``name`` to the double ``value`` (stamped
    ``t`` s)."""
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue

    msg = ParameterEvent(node=node, changed_parameters=[Parameter(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
    msg.stamp.sec, msg.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
    return msg


def canonical(msg):
    """A plain, comparable form of a message of any of the TOPICS types (any decoder)."""
    def stamp(s):
        return (int(s.sec), int(s.nanosec))

    def floats(values):
        return [float(v) for v in values]

    def level(v):
        return v[0] if isinstance(v, (bytes, bytearray)) else int(v)

    if hasattr(msg, "clock"):
        return ("clock", stamp(msg.clock))
    if hasattr(msg, "changed_parameters"):
        return ("parameters", stamp(msg.stamp), msg.node,
                [(p.name, int(p.value.type), float(p.value.double_value))
                 for p in msg.changed_parameters])
    if hasattr(msg, "status"):
        return ("diag", stamp(msg.header.stamp), msg.header.frame_id,
                [(level(s.level), s.name, s.message, s.hardware_id,
                  [(kv.key, kv.value) for kv in s.values]) for s in msg.status])
    if hasattr(msg, "vector"):
        return ("impact", stamp(msg.header.stamp), msg.header.frame_id,
                (float(msg.vector.x), float(msg.vector.y), float(msg.vector.z)))
    if hasattr(msg, "layout"):
        return ("array", [(d.label, int(d.size), int(d.stride)) for d in msg.layout.dim],
                int(msg.layout.data_offset), floats(msg.data))
    return ("joints", stamp(msg.header.stamp), msg.header.frame_id, list(msg.name),
            floats(msg.position), floats(msg.velocity), floats(msg.effort))


def spin_until(executor, condition, timeout: float) -> bool:
    """Spin until ``condition()`` or ``timeout`` seconds (wall) have passed; its last value."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return bool(condition())
        executor.spin_once(timeout_sec=0.02)
    return True


class RoadSource:
    """A node of its own publishing ``terrain/road`` samples to a recorder under test, on an
    EventsExecutor of the test's context: sample ``i`` is stamped i / 1000 s with position
    (i, -i) and the given velocity."""

    def __init__(self, context, name: str):
        import rclpy
        from rclpy.experimental import EventsExecutor

        from vehicle_passenger.recording.qos import to_rclpy
        from vehicle_passenger.recording.schemas import message_class

        topic = interfaces.TOPICS_BY_NAME[interfaces.ROAD_TOPIC]
        self.node = rclpy.create_node(name, context=context)
        self.executor = EventsExecutor(context=context)
        self.executor.add_node(self.node)
        self.publisher = self.node.create_publisher(message_class(topic.type), topic.name,
                                                    to_rclpy(topic.qos))

    def publish(self, count: int, velocity=lambda i: (2.0 * i, 0.5), spin: bool = True) -> None:
        """Samples 0 .. count-1 once a subscriber is matched (``spin``: a short spin after
        each, the pace of a live source)."""
        assert self.wait(lambda: self.publisher.get_subscription_count() > 0, 30.0)
        for i in range(count):
            self.publisher.publish(joint_state(i / 1000.0, ROAD_JOINTS, (i, -i), velocity(i)))
            if spin:
                self.executor.spin_once(timeout_sec=0.001)

    def wait(self, condition, timeout: float) -> bool:
        return spin_until(self.executor, condition, timeout)

    def close(self) -> None:
        self.executor.shutdown()
        for node in self.owners:
            node.destroy_node()
        self.node.destroy_node()

    owners: tuple = ()

    def add_owners(self, **values: float) -> None:
        """Nodes named as the model parameters' owners (terrain_node, vehicle_node,
        passenger_node) declaring what each owns (defaults, but ``values``), on this source's
        executor: what a recorder follows its parameters from."""
        import rclpy

        from vehicle_passenger.model.parameters import SPECS_BY_NAME
        from vehicle_passenger.nodes.parameters import MODEL_PARAMETER_OWNERS

        self.owners = tuple(rclpy.create_node(owner, context=self.node.context)
                            for owner in MODEL_PARAMETER_OWNERS)
        for node, names in zip(self.owners, MODEL_PARAMETER_OWNERS.values()):
            for name in names:
                node.declare_parameter(name, float(values.get(name, SPECS_BY_NAME[name].default)))
            self.executor.add_node(node)


def run_command(argv) -> int:
    """Run one ``vehicle-passenger`` subcommand through the dispatcher's own parser pieces.

    (Only the named command's module is imported, so these tests do not depend on the other
    commands of the COMMANDS table being present in this branch.)
    """
    import importlib
    import sys

    from vehicle_passenger import cli
    from vehicle_passenger.model.parameters import ParameterError

    name, rest = argv[0], list(argv[1:])
    module = importlib.import_module(f"vehicle_passenger.commands.{cli.COMMANDS[name]}")
    parser = cli._Parser(prog=f"vehicle-passenger {name}")
    cli.add_common_arguments(parser)
    module.add_arguments(parser)
    args = parser.parse_args(rest)
    args.command = name
    try:
        return int(module.run(args) or 0)
    except ParameterError as exc:
        print(f"vehicle-passenger {name}: error: {exc}", file=sys.stderr)
        return cli.EXIT_USAGE


def write_synthetic_recording(path, n_samples: int = 200, **writer_options):
    """Write :func:`synthetic_messages` with RecordingWriter, log time = the sample time.

    Returns [(topic, canonical message, log time ns)] in writing order.
    """
    from rclpy.serialization import serialize_message

    from vehicle_passenger.model.parameters import Parameters
    from vehicle_passenger.recording.writer import RecordingWriter

    messages = synthetic_messages(n_samples)
    items = []
    for t in TOPICS:
        for k, msg in enumerate(messages[t.name]):
            if t.name == interfaces.DIAGNOSTICS_TOPIC:
                log = int(round(diagnostics_time(k, n_samples) * 1e9))
            elif hasattr(msg, "header"):
                log = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            elif hasattr(msg, "clock"):
                log = msg.clock.sec * 10**9 + msg.clock.nanosec
            else:
                log = int((k + 1) * (n_samples - 1) / SAMPLE_RATE / 4 * 1e9)
            items.append((log, "/" + t.name.lstrip("/"), t, msg))
    items.sort(key=lambda item: item[0])
    out = []
    with RecordingWriter(path, parameters=Parameters().as_dict(), **writer_options) as writer:
        for t in TOPICS:
            writer.add_topic("/" + t.name.lstrip("/"), t.type, t.qos)
        for log, name, _, msg in items:
            writer.write(name, serialize_message(msg), log)
            out.append((name, canonical(msg), log))
    return out


def rosbags_stamps_and_marks(path):
    """Read a recording with rosbags alone (its schemas, no package code): ``(stamps, marks)``
    with ``stamps = {topic: [header stamp ns, ...]}`` of the JointState topics in log-time
    order and ``marks = [(log time ns, {key: value}), ...]`` of ``/recorder/gaps``."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    stamps: dict[str, list[int]] = {}
    marks = []
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        for connection, timestamp, raw in reader.messages():
            if connection.msgtype == "sensor_msgs/msg/JointState":
                msg = reader.deserialize(raw, connection.msgtype)
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                stamps.setdefault(connection.topic, []).append(stamp)
            elif connection.topic.endswith("/recorder/gaps"):
                msg = reader.deserialize(raw, connection.msgtype)
                marks.append((timestamp, {kv.key: kv.value for kv in msg.values}))
    return stamps, marks
