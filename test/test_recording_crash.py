"""Crash safety: a recorder killed with SIGKILL loses at most its last chunk, and ``recover``
(or ``load`` on the broken file) gets everything else back."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from recording_support import RoadSource, joint_state, run_command

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def _env(**extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(HERE), env.get("PYTHONPATH", "")])
    env.update(extra)
    return env


def _check_road_prefix(road, n):
    i = np.arange(n)
    assert len(road) == n
    np.testing.assert_array_equal(road["y1"], i.astype(float))
    np.testing.assert_array_equal(road["y2"], -i.astype(float))
    np.testing.assert_array_equal(road["dy1"], 2.0 * i)
    np.testing.assert_allclose(road["t"], i / 1000.0, rtol=0, atol=1e-9)


def test_sigkill_during_writing_loses_at_most_the_last_chunk(tmp_path):
    from mcap.reader import make_reader

    from vehicle_passenger.recording import load

    broken, fixed = tmp_path / "broken.mcap", tmp_path / "fixed.mcap"
    chunk_size = 8192
    child = subprocess.Popen([sys.executable, str(HERE / "recording_crash_child.py"), str(broken),
                              str(chunk_size)], stdout=subprocess.PIPE, text=True, env=_env())
    last_synced = 0
    try:
        deadline = time.monotonic() + 60
        while last_synced < 5000 and time.monotonic() < deadline:
            line = child.stdout.readline()
            if not line:
                break
            last_synced = int(line.split()[1])
    finally:
        child.send_signal(signal.SIGKILL)
        rest, _ = child.communicate(timeout=30)
    assert child.returncode == -signal.SIGKILL
    for line in rest.splitlines():  # what it reported before the signal landed
        last_synced = max(last_synced, int(line.split()[1]))
    assert last_synced >= 5000

    truncated = load(broken, progress=False)
    assert not truncated.complete
    recovered_count = len(truncated.road)
    from rclpy.serialization import serialize_message

    from vehicle_passenger.interfaces import ROAD_JOINTS
    from vehicle_passenger.recording.writer import MESSAGE_RECORD_OVERHEAD

    record_bytes = MESSAGE_RECORD_OVERHEAD + len(serialize_message(
        joint_state(0.0, ROAD_JOINTS, (0, 0), (0.0, 0.5))))
    per_chunk = -(-chunk_size // record_bytes)  # a chunk closes once it holds chunk_size bytes
    # At most the chunk in progress is lost; one more may be on disk but not yet reported.
    assert last_synced <= recovered_count <= last_synced + per_chunk
    _check_road_prefix(truncated.road, recovered_count)

    assert run_command(["recover", str(broken), str(fixed)]) == 0
    with open(fixed, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary.statistics.message_count == recovered_count
    fixed_recording = load(fixed, progress=False)
    assert fixed_recording.complete and not fixed_recording.problems
    _check_road_prefix(fixed_recording.road, recovered_count)


def test_sigkilled_recorder_node_keeps_everything_older_than_chunk_interval(ros_context,
                                                                            tmp_path):
    """The time bound: a chunk far from full is still on disk chunk_interval after it began."""

    from vehicle_passenger.recording import load
    from vehicle_passenger.recording.recover import recover

    broken, fixed = tmp_path / "node.mcap", tmp_path / "node_fixed.mcap"
    child = subprocess.Popen(
        [sys.executable, "-m", "vehicle_passenger.nodes.recorder_node", "--ros-args",
         "-p", f"path:={broken}", "-p", "chunk_interval:=0.2", "-p", "chunk_size:=1048576"],
        env=_env(ROS_DOMAIN_ID=str(ros_context.get_domain_id())), stderr=subprocess.PIPE)
    source = RoadSource(ros_context, "crash_source")
    try:
        source.publish(300)

        def on_disk() -> int:
            return len(load(broken, progress=False).road) if broken.exists() else 0

        assert source.wait(lambda: on_disk() == 300, 20.0), on_disk()
    finally:
        child.send_signal(signal.SIGKILL)
        child.communicate(timeout=30)
        source.close()
    report = recover(broken, fixed)
    assert not report.was_complete
    assert report.per_topic["/terrain/road"] == 300
    _check_road_prefix(load(fixed, progress=False).road, 300)


def test_sigint_closes_the_recording_properly(ros_context, tmp_path):
    from mcap.reader import make_reader

    from vehicle_passenger.recording import load

    path = tmp_path / "clean.mcap"
    child = subprocess.Popen(
        [sys.executable, "-m", "vehicle_passenger.nodes.recorder_node", "--ros-args",
         "-p", f"path:={path}", "-p", "chunk_interval:=0.2"],
        env=_env(ROS_DOMAIN_ID=str(ros_context.get_domain_id())))
    source = RoadSource(ros_context, "clean_source")
    source.add_owners()  # the recorder follows the model parameters from them
    try:
        source.publish(50, spin=False)
        assert source.wait(lambda: path.exists() and (lambda rec: len(rec.road) == 50
                           and rec.parameters is not None)(load(path, progress=False)), 20.0)
    finally:
        child.send_signal(signal.SIGINT)
        child.wait(timeout=30)
        source.close()
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_summary().statistics.message_count >= 50
        names = [m.name for m in reader.iter_metadata()]
    assert "rosbag2" in names and "vehicle_passenger/parameters" in names
    assert load(path, progress=False).complete


def test_a_damaged_chunk_is_skipped_and_the_loss_shows_in_the_sequence_numbers(tmp_path):
    from mcap.reader import make_reader
    from rclpy.serialization import serialize_message

    from vehicle_passenger.interfaces import ROAD_JOINTS
    from vehicle_passenger.recording import load
    from vehicle_passenger.recording.qos import parse_qos
    from vehicle_passenger.recording.recover import recover
    from vehicle_passenger.recording.writer import RecordingWriter

    path = tmp_path / "damaged.mcap"
    with RecordingWriter(path, chunk_size=4096) as writer:
        writer.add_topic("/terrain/road", "sensor_msgs/msg/JointState", parse_qos("reliable"))
        for i in range(1000):
            writer.write("/terrain/road", serialize_message(
                joint_state(i / 1000.0, ROAD_JOINTS, (i, -i), (2.0 * i, 0.5))),
                i * 1_000_000, sequence=i + 1)
    with open(path, "rb") as stream:
        chunk = make_reader(stream).get_summary().chunk_indexes[3]
    data = bytearray(path.read_bytes())
    data[chunk.chunk_start_offset + chunk.chunk_length - 20] ^= 0xFF  # inside its messages
    path.write_bytes(bytes(data))
    with open(path, "rb") as stream:
        lost = sum(1 for _, _, m in make_reader(stream).iter_messages()
                   if chunk.message_start_time <= m.log_time <= chunk.message_end_time)
    assert lost > 0

    rec = load(path, progress=False)
    assert any("CRC" in p for p in rec.problems)
    assert len(rec.road) == 1000 - lost
    assert rec.topics["/terrain/road"].missing_sequence == lost
    assert [g.missing for g in rec.gaps] == [lost]
    report = recover(path, tmp_path / "fixed.mcap")
    assert report.messages == 1000 - lost and report.was_complete
