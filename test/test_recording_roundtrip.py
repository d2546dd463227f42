"""Every message published through the RecorderNode reads back identically with two independent
MCAP readers (rosbags and mcap-ros2-support), and the file follows rosbag2's Jazzy layout."""

from __future__ import annotations

import pytest
import yaml

from recording_support import canonical, spin_until, synthetic_messages

from vehicle_passenger import interfaces

pytestmark = pytest.mark.ros


def _record(ros_context, path, *, bag_dir=False, chunk_size=4096, executor_class=None):
    """Publish the synthetic messages of every TOPICS type through a RecorderNode into ``path``.

    Returns [(resolved topic, canonical message, expected log time ns, expected publish ns)].
    """
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from vehicle_passenger.nodes.recorder_node import RecorderNode, recorded_topics
    from vehicle_passenger.recording.qos import to_rclpy
    from vehicle_passenger.recording.schemas import message_class

    # (the source first: its own parameter declarations are announced on /parameter_events
    # before the recorder subscribes there, so the file holds only the messages sent below)
    source = rclpy.create_node("source", context=ros_context)
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("path", value=str(path)), Parameter("record_clock", value=True),
        Parameter("bag_dir", value=bag_dir), Parameter("chunk_size", value=chunk_size),
        Parameter("diagnostics_period", value=3600.0)])
    publishers = {t.name: source.create_publisher(message_class(t.type), t.name,
                                                  to_rclpy(t.qos))
                  for t in recorded_topics(record_clock=True)}
    executor = (executor_class or EventsExecutor)(context=ros_context)
    executor.add_node(recorder)
    executor.add_node(source)
    try:
        assert spin_until(executor, lambda: all(p.get_subscription_count() > 0
                                                for p in publishers.values()), 15.0)
        messages = synthetic_messages(200)
        order = []
        impacts = list(messages[interfaces.IMPACTS_TOPIC])
        orbit_list = list(messages[interfaces.ORBITS_TOPIC])
        rows = {name: list(messages[name])
                for name in (interfaces.EXCITATION_TOPIC, interfaces.MARGIN_TOPIC)}
        diag = list(messages[interfaces.DIAGNOSTICS_TOPIC])
        events = list(messages[interfaces.PARAMETER_EVENTS_TOPIC])
        for i in range(200):
            for name in (*interfaces.SAMPLE_TOPICS, interfaces.CLOCK_TOPIC):
                order.append((name, messages[name][i]))
            while impacts and (impacts[0].header.stamp.sec
                               + impacts[0].header.stamp.nanosec * 1e-9) <= i / 1000.0:
                order.append((interfaces.IMPACTS_TOPIC, impacts.pop(0)))
            if i in (50, 100, 150):
                order.append((interfaces.ORBITS_TOPIC, orbit_list.pop(0)))
            if i in (60, 160):  # the stability node's rows of one update
                for name in (interfaces.EXCITATION_TOPIC, interfaces.MARGIN_TOPIC):
                    order.append((name, rows[name].pop(0)))
            if i % 40 == 0 and diag:
                order.append((interfaces.DIAGNOSTICS_TOPIC, diag.pop(0)))
            if i % 70 == 10 and events:
                order.append((interfaces.PARAMETER_EVENTS_TOPIC, events.pop(0)))
        order += [(interfaces.IMPACTS_TOPIC, m) for m in impacts]
        expected = []
        sim_now = 0
        for name, msg in order:
            resolved = recorder.resolve_topic_name(name)
            before = recorder.received[resolved]
            publishers[name].publish(msg)
            assert spin_until(executor, lambda: recorder.received[resolved] > before, 10.0), name
            stamp = None
            if hasattr(msg, "header"):
                stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            elif hasattr(msg, "clock"):
                stamp = msg.clock.sec * 10**9 + msg.clock.nanosec
            elif hasattr(msg, "changed_parameters"):
                stamp = msg.stamp.sec * 10**9 + msg.stamp.nanosec
            if stamp is not None and name not in interfaces.NODE_CLOCK_TOPICS:
                sim_now = max(sim_now, stamp)
            expected.append((resolved, canonical(msg), sim_now,
                             stamp if stamp is not None else sim_now))
        assert recorder.error is None
        assert recorder.dropped == 0
    finally:
        executor.shutdown()
        recorder.destroy_node()
        source.destroy_node()
    return expected


def _read_mcap_ros2(path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [(channel.topic, canonical(msg), message.log_time, message.publish_time)
                for _, channel, message, msg in reader.iter_decoded_messages()]


def _read_rosbags(path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out = []
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        for connection, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            out.append((connection.topic, canonical(msg), timestamp))
    return out


@pytest.mark.parametrize("executor_name", ["EventsExecutor", "SingleThreadedExecutor"])
def test_every_published_message_reads_back_with_two_independent_readers(ros_context, tmp_path,
                                                                         executor_name):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor

    from vehicle_passenger.nodes.recorder_node import recorded_topics

    path = tmp_path / "drive.mcap"
    executor_class = {"EventsExecutor": EventsExecutor,
                      "SingleThreadedExecutor": SingleThreadedExecutor}[executor_name]
    expected = _record(ros_context, path, executor_class=executor_class)
    assert {topic for topic, *_ in expected} == {"/" + t.name.lstrip("/")
                                                 for t in recorded_topics(record_clock=True)}

    via_mcap_ros2 = _read_mcap_ros2(path)
    assert len(via_mcap_ros2) == len(expected)
    assert via_mcap_ros2 == expected  # values, log time (simulation time), publish time (stamp)

    via_rosbags = _read_rosbags(path)
    assert len(via_rosbags) == len(expected)
    assert sorted(via_rosbags, key=repr) == sorted(
        [(topic, msg, log) for topic, msg, log, _ in expected], key=repr)


def test_file_layout_follows_rosbag2_jazzy(ros_context, tmp_path):
    from mcap.reader import make_reader

    from vehicle_passenger.interfaces import TOPICS
    from vehicle_passenger.recording.schemas import DELIMITER

    path = tmp_path / "layout.mcap"
    expected = _record(ros_context, path)
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == "ros2"
    assert summary is not None and summary.chunk_indexes, "chunked, with a summary"
    assert all(ci.message_index_length > 0 for ci in summary.chunk_indexes)
    assert summary.statistics.message_count == len(expected)
    types = {t.type for t in TOPICS}
    assert {s.name for s in summary.schemas.values()} == types  # one schema per type
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        package, _, name = schema.name.split("/")
        installed = (_share(package) / "msg" / f"{name}.msg").read_text()
        assert schema.data.decode().startswith(installed)
    header_schema = next(s for s in summary.schemas.values()
                         if s.name == "sensor_msgs/msg/JointState").data.decode()
    assert f"\n{DELIMITER}\nMSG: std_msgs/Header\n" in header_schema
    assert f"\n{DELIMITER}\nMSG: builtin_interfaces/Time\n" in header_schema
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        topic = next(t for t in TOPICS if "/" + t.name.lstrip("/") == channel.topic)
        assert qos[0]["reliability"] == topic.qos.reliability
        assert qos[0]["durability"] == topic.qos.durability
        assert str(topic.qos).startswith(f"{qos[0]['reliability']}, {qos[0]['durability']}, ")
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
    bag = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])["rosbag2_bagfile_information"]
    assert bag["version"] == 9 and bag["storage_identifier"] == "mcap"
    assert bag["message_count"] == len(expected)
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in bag["topics_with_message_count"]}
    for topic in counts:
        assert counts[topic] == sum(1 for e in expected if e[0] == topic)
    # no owner of the model parameters in this graph: the recorder, which follows them, has
    # nothing to store (test_nodes_parameters_graph.py records the owners' values)
    assert "vehicle_passenger/parameters" not in metadata


def test_bag_directory_opens_with_the_rosbag2_reader(ros_context, tmp_path):
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "drive_bag"
    expected = _record(ros_context, bag, bag_dir=True)
    assert (bag / "metadata.yaml").is_file() and (bag / "drive_bag_0.mcap").is_file()
    with Reader(bag) as reader:
        assert reader.message_count == len(expected)
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert sum(1 for _ in reader.messages()) == len(expected)
    for topic, count in counts.items():
        assert count == sum(1 for e in expected if e[0] == topic)


def _share(package):
    from ament_index_python.packages import get_package_share_directory
    from pathlib import Path

    return Path(get_package_share_directory(package))
