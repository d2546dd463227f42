"""An unwritable path or a full disk: a clear error on /diagnostics (ERROR) and stderr; the
recorder keeps running (it stops writing, it does not raise)."""

from __future__ import annotations

import resource
import signal

import pytest

from recording_support import joint_state, spin_until

from vehicle_passenger import interfaces

pytestmark = pytest.mark.ros


def _recorder_with_listener(ros_context, path, **parameters):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from vehicle_passenger.nodes.recorder_node import RecorderNode

    overrides = [Parameter("path", value=str(path)),
                 Parameter("diagnostics_period", value=0.05)]
    overrides += [Parameter(k, value=v) for k, v in parameters.items()]
    # (the listener first: its parameter declarations on /parameter_events then come before the
    # recorder subscribes there and are not counted)
    listener = rclpy.create_node("listener", context=ros_context)
    recorder = RecorderNode(context=ros_context, parameter_overrides=overrides)
    statuses = []
    listener.create_subscription(
        DiagnosticArray, interfaces.DIAGNOSTICS_TOPIC,
        lambda m: statuses.extend(s for s in m.status if s.name == "recorder: recording"), 100)
    road = listener.create_publisher(JointState, interfaces.ROAD_TOPIC, 1000)
    executor = EventsExecutor(context=ros_context)
    executor.add_node(recorder)
    executor.add_node(listener)
    return recorder, listener, road, statuses, executor


def _error_statuses(statuses):
    from diagnostic_msgs.msg import DiagnosticStatus

    return [s for s in statuses if s.level == DiagnosticStatus.ERROR]


@pytest.mark.parametrize("case", ["parent is a file", "missing directory"])
def test_unwritable_path_is_reported_and_the_node_keeps_running(ros_context, tmp_path, capfd,
                                                                case):
    blocker = tmp_path / "not_a_directory"
    blocker.write_text("x")
    path = (blocker / "rec.mcap") if case == "parent is a file" else (
        tmp_path / "missing" / "rec.mcap")
    recorder, listener, road, statuses, executor = _recorder_with_listener(ros_context, path)
    try:
        assert recorder.error is not None and str(path) in recorder.error
        assert spin_until(executor, lambda: road.get_subscription_count() > 0, 15.0)
        for i in range(20):
            road.publish(joint_state(i / 1000.0, ("front_road", "rear_road"), (i, i), (0, 0)))
        assert spin_until(executor, lambda: recorder.received["/terrain/road"] == 20, 15.0)
        assert recorder.dropped == 20  # received, counted, not written: no exception
        assert spin_until(executor, lambda: _error_statuses(statuses), 15.0)
        error = _error_statuses(statuses)[0]
        assert str(path) in error.message
        assert error.hardware_id == recorder.get_fully_qualified_name()
        values = {kv.key: kv.value for kv in error.values}
        assert values["file"] == str(path) and values["errors"]
    finally:
        executor.shutdown()
        recorder.destroy_node()
        listener.destroy_node()
    err = capfd.readouterr().err
    assert f"recorder: error: cannot open {path}" in err
    assert len([line for line in err.splitlines() if line.startswith("recorder: error:")]) == 1


def test_disk_full_mid_recording_stops_writing_and_keeps_what_was_synced(ros_context, tmp_path,
                                                                        capfd):
    """A file size limit (RLIMIT_FSIZE) makes writes fail mid-run like a full disk does."""
    from vehicle_passenger.recording import load

    path = tmp_path / "full.mcap"
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    previous = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    limit = 40_000  # bytes
    recorder, listener, road, statuses, executor = _recorder_with_listener(
        ros_context, path, chunk_size=4096)
    try:
        assert recorder.error is None
        assert spin_until(executor, lambda: road.get_subscription_count() > 0, 15.0)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
        sent = 0
        while recorder.error is None and sent < 5000:
            road.publish(joint_state(sent / 1000.0, ("front_road", "rear_road"),
                                     (sent, -sent), (0, 0)))
            sent += 1
            target = sent
            assert spin_until(executor, lambda: recorder.received["/terrain/road"] == target,
                              10.0)
        assert recorder.error is not None and "File too large" in recorder.error
        for _ in range(10):  # still alive, still counting
            road.publish(joint_state(sent / 1000.0, ("front_road", "rear_road"), (0, 0), (0, 0)))
            sent += 1
        assert spin_until(executor, lambda: recorder.received["/terrain/road"] == sent, 10.0)
        assert spin_until(executor, lambda: _error_statuses(statuses), 15.0)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, previous)
        executor.shutdown()
        recorder.destroy_node()
        listener.destroy_node()
    assert "File too large" in capfd.readouterr().err
    synced = recorder.writer.statistics.bytes_synced
    assert 0 < synced <= limit
    kept = load(path, progress=False)
    assert 0 < len(kept.road) < sent
    assert list(kept.road["y1"]) == [float(i) for i in range(len(kept.road))]


@pytest.mark.parametrize("force", [False, True])
def test_writer_refuses_a_device_even_with_force(force):
    # A device (here the full one) is no file to create or replace: refused before any write
    # (a full disk mid-run is the RLIMIT_FSIZE test above).
    import os
    import stat

    from vehicle_passenger.recording.writer import RecordingError, RecordingWriter

    with pytest.raises(RecordingError, match="/dev/full: exists and is not a regular file"):
        RecordingWriter("/dev/full", force=force)
    assert stat.S_ISCHR(os.lstat("/dev/full").st_mode)


def test_bad_parameter_values_are_rejected_at_run_time(ros_context, tmp_path):
    from rclpy.parameter import Parameter

    from vehicle_passenger.nodes.recorder_node import RecorderNode

    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("path", value=str(tmp_path / "p.mcap"))])
    try:
        for name, value in (("chunk_size", 0), ("chunk_size", -5), ("chunk_interval", 0.0),
                            ("chunk_interval", -1.0), ("diagnostics_period", 0.0)):
            result = recorder.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and result.reason, (name, value)
        assert not recorder.set_parameters([Parameter("path", value="x.mcap")])[0].successful
        assert recorder.set_parameters([Parameter("chunk_interval", value=0.5)])[0].successful
        assert recorder.writer.chunk_interval == 0.5
        assert recorder._tick_timer.timer_period_ns == 125_000_000
        assert recorder.set_parameters([Parameter("chunk_size", value=2048)])[0].successful
        assert recorder.writer.chunk_size == 2048
    finally:
        recorder.destroy_node()
    assert recorder.writer.closed and recorder.error is None


def test_a_negative_stamp_is_recorded_with_the_log_time(ros_context, tmp_path):
    from recording_support import joint_state
    from vehicle_passenger.recording import load

    path = tmp_path / "neg.mcap"
    recorder, listener, road, statuses, executor = _recorder_with_listener(ros_context, path)
    try:
        assert spin_until(executor, lambda: road.get_subscription_count() > 0, 15.0)
        road.publish(joint_state(0.5, ("front_road", "rear_road"), (1, 1), (0, 0)))
        road.publish(joint_state(-2.0, ("front_road", "rear_road"), (2, 2), (0, 0)))
        assert spin_until(executor, lambda: recorder.received["/terrain/road"] == 2, 15.0)
        assert recorder.error is None and recorder.sim_now_ns == 500_000_000
    finally:
        executor.shutdown()
        recorder.destroy_node()
        listener.destroy_node()
    from mcap.reader import make_reader

    with open(path, "rb") as stream:
        times = [(m.log_time, m.publish_time) for _, c, m in make_reader(stream).iter_messages()
                 if c.topic == "/terrain/road"]
    assert times == [(500_000_000, 500_000_000), (500_000_000, 500_000_000)]
    road_samples = load(path, progress=False).road  # sorted by their own stamps
    assert list(road_samples["t"]) == [-2.0, 0.5] and list(road_samples["y1"]) == [2.0, 1.0]


def test_a_recording_file_removed_while_recording_is_an_error_not_a_silent_loss(tmp_path):
    """POSIX lets writes to an unlinked file succeed; the writer notices at its next sync."""
    from vehicle_passenger.recording.writer import RecordingError, RecordingWriter
    from vehicle_passenger.interfaces import TOPICS

    road = next(t for t in TOPICS if t.name == interfaces.ROAD_TOPIC)
    path = tmp_path / "vanishing.mcap"
    writer = RecordingWriter(path, chunk_size=1 << 20, chunk_interval=60.0)
    writer.add_topic("/terrain/road", road.type, road.qos)
    writer.write("/terrain/road", b"\x00\x01\x00\x00" + bytes(60), 1)
    writer.sync()
    path.unlink()
    writer.write("/terrain/road", b"\x00\x01\x00\x00" + bytes(60), 2)
    with pytest.raises(RecordingError, match="removed while recording"):
        writer.sync()
    assert writer.failed
    writer.close()  # releases the file without raising again


def test_parameters_added_later_are_on_disk_at_once_and_only_once(tmp_path):
    """The recorder writes the owners' parameters when they have answered, after messages:
    the record is synced at once (a crash after it keeps it), a second one is refused, and the
    messages around it are all there."""
    from rclpy.serialization import serialize_message

    from vehicle_passenger.interfaces import ROAD_JOINTS, ROAD_TOPIC, SAMPLE_QOS
    from vehicle_passenger.recording import load
    from vehicle_passenger.recording.writer import RecordingError, RecordingWriter

    path = tmp_path / "later.mcap"
    values = {"amplitude": 0.3, "bar_length": 0.6}
    writer = RecordingWriter(path, chunk_interval=3600.0)

    def write(i):
        writer.write("/" + ROAD_TOPIC, serialize_message(joint_state(
            i / 1000.0, ROAD_JOINTS, (i, -i), (0.0, 0.0))), i * 1_000_000, sequence=i + 1)

    try:
        writer.add_topic("/" + ROAD_TOPIC, "sensor_msgs/msg/JointState", SAMPLE_QOS)
        for i in range(10):
            write(i)
        assert not writer.parameters_written
        writer.add_parameters(values)
        on_disk = load(path, progress=False)  # as a crash now would leave it
        assert not on_disk.complete and on_disk.parameters == values
        assert len(on_disk.road) == 10
        with pytest.raises(RecordingError, match="already in the recording"):
            writer.add_parameters({"amplitude": 0.5})
        for i in range(10, 20):
            write(i)
    finally:
        writer.close()
    rec = load(path, progress=False)
    assert rec.complete and rec.parameters == values and len(rec.road) == 20
