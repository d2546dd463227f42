"""The record, replay and recover commands end to end (subprocesses in the test's private ROS
domain), and the loading progress bar."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from recording_support import (RoadSource, canonical, run_command, spin_until,
                               write_synthetic_recording)
from vehicle_passenger import interfaces

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def _command(ros_context, *argv):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_context.get_domain_id()))
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(HERE), env.get("PYTHONPATH", "")])
    code = ("import sys; from recording_support import run_command; "
            f"sys.exit(run_command({list(argv)!r}))")
    return subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_record_command_writes_a_rosbag2_directory(ros_context, tmp_path):
    from rosbags.rosbag2 import Reader

    from vehicle_passenger.recording import load

    bag = tmp_path / "drive"
    child = _command(ros_context, "record", str(bag), "--bag-dir", "--chunk-interval", "0.2")
    source = RoadSource(ros_context, "record_source")
    source.add_owners(amplitude=0.25)  # the recorder stores the owners' values
    try:
        source.publish(100, velocity=lambda i: (0.0, 0.0))
        mcap_file = bag / "drive_0.mcap"
        assert source.wait(lambda: mcap_file.exists() and (lambda rec: len(rec.road) == 100
                           and rec.parameters is not None)(load(mcap_file, progress=False)),
                           30.0)
    finally:
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=60)
        source.close()
    assert child.returncode == 0, err
    assert "recorded" in err
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["/terrain/road"] == 100
    rec = load(bag, progress=False)
    assert len(rec.road) == 100 and rec.parameters["amplitude"] == 0.25


def test_replay_command_publishes_the_whole_recording(ros_context, tmp_path):
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    path = tmp_path / "rec.mcap"
    recorded = write_synthetic_recording(path, 300)
    expected = [m for topic, m, _ in recorded if topic == "/passenger/state"]
    node = rclpy.create_node("replay_listener", context=ros_context)
    got = []
    from vehicle_passenger.interfaces import TOPICS_BY_NAME
    from vehicle_passenger.recording.qos import to_rclpy

    node.create_subscription(
        JointState, "/passenger/state",
        lambda data: got.append(canonical(deserialize_message(data, JointState))),
        to_rclpy(TOPICS_BY_NAME[interfaces.PASSENGER_TOPIC].qos), raw=True)
    executor = EventsExecutor(context=ros_context)
    executor.add_node(node)
    # --wait: time for the child to discover this subscriber (the replay cannot know who will
    # listen), generous for a loaded machine.
    child = _command(ros_context, "replay", str(path), "--rate", "0", "--wait", "8")
    try:
        assert spin_until(executor, lambda: len(got) >= len(expected), 60.0)
        out, err = child.communicate(timeout=60)
    finally:
        executor.shutdown()
        node.destroy_node()
    assert child.returncode == 0, err
    assert got == expected
    # all but the recorded /clock and the parameter events (never replayed)
    replayed = [r for r in recorded if r[0] not in interfaces.NOT_REPLAYED]
    assert f"published {len(replayed) - 300} messages" in out


def test_recover_command_reports_json_and_rejects_non_mcap(tmp_path, capsys):
    path = tmp_path / "rec.mcap"
    recorded = write_synthetic_recording(path, 50)
    assert run_command(["recover", str(path), str(tmp_path / "copy.mcap"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["was_complete"] and report["messages"] == len(recorded)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    assert run_command(["recover", str(junk), str(tmp_path / "out.mcap")]) == 2
    assert "not an MCAP file" in capsys.readouterr().err


def test_loading_a_large_file_on_a_terminal_shows_a_progress_bar(tmp_path, monkeypatch, capsys):
    from vehicle_passenger.recording import reader, scan

    path = tmp_path / "rec.mcap"
    write_synthetic_recording(path, 100, chunk_size=2048)
    monkeypatch.setattr(reader, "PROGRESS_MIN_BYTES", 0)
    monkeypatch.setattr(scan, "is_interactive", lambda: True)
    reader.load(path, progress=True)
    assert f"loading {path.name}" in capsys.readouterr().err
    reader.load(path, progress=False)
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(scan, "is_interactive", lambda: False)
    reader.load(path, progress=True)
    assert capsys.readouterr().err == ""
