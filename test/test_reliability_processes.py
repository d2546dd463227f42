"""The whole graph as installed executables, one process each (DDS on localhost): terrain_node,
vehicle_node, passenger_node, stability_node and recorder_node from the suite's colcon build.
The vehicle_node is SIGKILLed mid-run and started again.  Seen only from outside, as a user of
`ros2 run` would see it — the topics, /diagnostics and the recording:

* the other processes keep running (they keep publishing /diagnostics) while it is gone;
* after the restart the chassis and passenger streams resume after the last stamp before the
  kill, in order; the new vehicle_node says on /diagnostics where it joined, the passenger
  reports the gap in its input and the terrain its back-pressure resync;
* the recorder marks the gap on vehicle/state and passenger/state, and after a clean shutdown
  (SIGINT) the file holds every sample the probe saw before the kill.

test_reliability_fault.py runs the same fault with the other nodes in-process, where their
counters can be checked exactly.
"""

from __future__ import annotations

import signal
import time
from typing import Callable

import pytest
from sensor_msgs.msg import JointState

from colcon_support import installed_env
from process_support import Graph
from ros_helpers import SAMPLE_QOS, StampProbe, spin_until
from vehicle_passenger import interfaces
from vehicle_passenger.monitoring import WARN
from vehicle_passenger.recording.cdr import serialized_stamp

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(240)]

#: Wall seconds the stop waits at most for the recorder to take the samples in flight.
DRAIN_TIMEOUT = 20.0
#: The probe's streams stand still this long (wall s): nothing is in flight any more.
QUIET = 0.5


def _recorder_caught_up(probe: StampProbe) -> Callable[[], bool]:
    """A condition (the terrain is stopped): the probe's sample streams have stood still for
    :data:`QUIET` s and a ``recorder: recording`` status published since counts at least the
    samples the probe has on both streams."""
    probe.statuses.pop("recorder: recording", None)
    last = [(len(probe.chassis), len(probe.passenger)), time.monotonic()]

    def caught_up() -> bool:
        counts = (len(probe.chassis), len(probe.passenger))
        if counts != last[0]:
            last[:] = [counts, time.monotonic()]
            return False
        values = probe.statuses.get("recorder: recording", (None, "", {}))[2]
        recorded = (int(values.get("messages /vehicle/state", -1)),
                    int(values.get("messages /passenger/state", -1)))
        return (time.monotonic() - last[1] >= QUIET
                and all(r >= c for r, c in zip(recorded, counts)))

    return caught_up


def test_every_node_in_its_own_process_survives_a_killed_vehicle_node(colcon_install,
                                                                      ros_context, tmp_path):
    from rclpy.experimental import EventsExecutor

    from vehicle_passenger.recording import load

    env = installed_env(colcon_install, ros_context.get_domain_id())
    recording = tmp_path / "graph.mcap"
    graph = Graph(colcon_install, env, tmp_path)
    probe = StampProbe(context=ros_context)
    executor = EventsExecutor(context=ros_context)
    executor.add_node(probe)

    def spin(condition, timeout):
        return spin_until(executor, condition, timeout)

    try:
        graph.start("recorder_node", f"path:={recording}")
        graph.start("stability_node")
        graph.start("passenger_node")
        graph.start("vehicle_node")
        # As fast as the graph takes the samples (back-pressure); the terrain waits for its two
        # subscribers (vehicle, recorder) and the passenger's acknowledgements before sample 0.
        # (The probe must be matched too, or it misses the start: its discovery can lag.)
        assert spin(probe.matched, 60.0), "the probe did not discover the graph"
        graph.start("terrain_node", "realtime_factor:=0.0", "start_subscribers:=2")
        assert spin(lambda: len(probe.passenger) >= 2000 or not graph.alive(), 90.0), (
            f"passenger/state: {len(probe.passenger)} samples before the kill")
        assert graph.alive(), graph.dead()
        steps = [b - a for a, b in zip(probe.passenger, probe.passenger[1:])]
        assert max(steps) < 0.0015, max(steps)  # no gap (the file is checked from t = 0 below)
        assert graph.alive()

        # -- SIGKILL the vehicle process mid-run ------------------------------------------
        vehicle = graph.processes["vehicle_node"]
        vehicle.send_signal(signal.SIGKILL)
        assert vehicle.wait(timeout=10) == -signal.SIGKILL
        history = len(probe.history)
        # The others keep running: their /diagnostics keep coming (1 Hz each).
        names = ("terrain_node: pacing", "passenger_node: input", "stability_node: stability",
                 "recorder: recording")
        assert spin(lambda: all(any(n == name for n, _, _ in probe.history[history:])
                                for name in names), 15.0), sorted({n for n, _, _ in probe.history})
        assert all(p.poll() is None for n, p in graph.processes.items() if n != "vehicle_node")
        # No input moves: once what was in flight has arrived (the passenger works off its
        # queue; on 2 loaded cores that can take a while), the streams stand still for 2 s.
        counts = []

        def settled():
            counts.append((len(probe.chassis), len(probe.passenger)))
            return len(counts) > 100 and counts[-1] == counts[-101]

        assert spin(settled, 30.0), counts[-1]
        probe.statuses.pop("vehicle_node: input", None)  # the killed node's last word
        chassis_before, passenger_before = list(probe.chassis), list(probe.passenger)

        # -- restart ------------------------------------------------------------------------
        graph.start("vehicle_node")
        # (and the probe has discovered the new vehicle_node too: it can lag behind the graph)
        assert spin(lambda: (len(probe.passenger) >= len(passenger_before) + 2000
                             and len(probe.chassis) > len(chassis_before))
                    or not graph.alive(), 90.0), (
            f"after the restart: {len(probe.passenger) - len(passenger_before)} samples")
        assert graph.alive(), graph.dead()
        new_chassis = probe.chassis[len(chassis_before):]
        new_passenger = probe.passenger[len(passenger_before):]
        assert min(new_chassis) > chassis_before[-1] and new_chassis == sorted(set(new_chassis))
        assert min(new_passenger) > passenger_before[-1]
        assert new_passenger == sorted(set(new_passenger))

        def status(name):
            return probe.statuses.get(name, (None, "", {}))

        # The new vehicle_node says where it joined; the passenger reports the gap; the
        # terrain its resync; the recorder its marks.
        assert spin(lambda: status("vehicle_node: input")[2].get("first_stamp")
                    not in (None, "", "none"), 15.0), status("vehicle_node: input")
        joined = float(status("vehicle_node: input")[2]["first_stamp"])
        assert chassis_before[-1] < joined <= new_chassis[0] + 1e-9
        assert spin(lambda: status("passenger_node: input")[0] == WARN
                    and "1 gaps" in status("passenger_node: input")[1], 15.0), \
            status("passenger_node: input")
        assert spin(lambda: status("terrain_node: pacing")[2].get("resyncs", "0") != "0", 15.0)
        # (the recorder marks each stream's gap as its first new sample arrives, in whatever
        # order the streams arrive: wait for the status that names the chassis stream)
        assert spin(lambda: status("recorder: gaps")[0] == WARN
                    and "/vehicle/state" in status("recorder: gaps")[1], 15.0), \
            status("recorder: gaps")
    finally:
        codes = graph.stop(lambda: spin(_recorder_caught_up(probe), DRAIN_TIMEOUT))
        executor.shutdown()
        probe.destroy_node()
    # A clean shutdown on SIGINT (the recorder closes the file with its summary).
    assert codes["recorder_node"] == 0, (tmp_path / "01_recorder_node.log").read_text()[-2000:]

    rec = load(recording, progress=False)
    assert rec.complete and not rec.problems
    # Nothing was published into the void while discovery went on (start_subscribers): every
    # stream starts at the beginning of the road, and the only gaps are the marked ones.
    assert rec.road["t"][0] == rec.chassis["t"][0] == rec.passenger["t"][0] == 0.0
    assert {g.topic for g in rec.gaps} <= {interfaces.CHASSIS_TOPIC,
                                           interfaces.PASSENGER_TOPIC}, rec.gaps
    # The recorder marked what it recorded: its marks are the gaps in the file's stamps.
    def spans(gaps):
        return sorted((g.topic, round(g.start, 9), round(g.end, 9)) for g in gaps)

    assert spans(rec.marked_gaps) == spans(rec.gaps), (rec.marked_gaps, rec.gaps)
    # Each sample stream has a marked gap around the kill: it starts inside the stream before
    # the kill and ends inside the stream after the restart.  (Where exactly depends on which
    # samples were in flight when the process died, which differs between subscribers.)
    for topic, before, after in ((interfaces.CHASSIS_TOPIC, chassis_before, new_chassis),
                                 (interfaces.PASSENGER_TOPIC, passenger_before, new_passenger)):
        marks = [g for g in rec.marked_gaps if g.topic == topic]
        assert any(before[0] <= g.start < after[0] and before[-1] < g.end <= after[-1]
                   for g in marks), (topic, marks, before[-1], after[0])
    assert len([g for g in rec.marked_gaps if g.topic == interfaces.CHASSIS_TOPIC]) == 1
    # Nothing recorded is lost: every passenger sample the probe saw while the recorder ran is
    # in the file (that process was never killed), and every chassis sample up to the mark.
    recorded = set(round(t, 9) for t in rec.passenger["t"])
    missing = [t for t in passenger_before + new_passenger if round(t, 9) not in recorded]
    assert not missing, (len(missing), missing[:3], missing[-3:], rec.passenger["t"][-1])
    mark = next(g for g in rec.marked_gaps if g.topic == interfaces.CHASSIS_TOPIC)
    recorded = set(round(t, 9) for t in rec.chassis["t"])
    missing = [t for t in chassis_before if t <= mark.start and round(t, 9) not in recorded]
    assert not missing, (len(missing), missing[:3], missing[-3:], mark)

def test_a_terrain_started_by_itself_waits_for_the_graph(ros_context):
    """In-process, the rule the test above relies on: no sample before ``start_subscribers``
    terrain/road subscribers and (as fast as possible, with back-pressure) a passenger/state
    publisher exist; the pacing status says what it waits for; then sample 0 goes out."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from vehicle_passenger.nodes.terrain_node import TerrainNode

    from vehicle_passenger.nodes.vehicle_node import VehicleNode

    terrain = TerrainNode(context=ros_context, use_timers=False, parameter_overrides=[
        Parameter("realtime_factor", value=0.0), Parameter("start_subscribers", value=1)])
    other = rclpy.create_node("graph", context=ros_context)
    executor = EventsExecutor(context=ros_context)
    executor.add_node(terrain)
    executor.add_node(other)
    # the owner of half_wheelbase; with no passenger_node it does not subscribe to the road
    vehicle = None
    try:
        spin_until(executor, lambda: False, 0.5)
        assert "waiting for the parameters of /vehicle_node (half_wheelbase)" in \
            terrain._pacing_verdict()[1]
        vehicle = VehicleNode(context=ros_context, use_timers=False, parameter_overrides=[
            Parameter("half_wheelbase", value=1.25)])
        executor.add_node(vehicle)
        assert spin_until(executor, lambda: terrain.parameters_known, 10.0)
        assert terrain.terrain.half_wheelbase == 1.25
        level, message, _ = terrain._pacing_verdict()
        assert "parameters" not in message
        assert terrain.pacer.next_index == 0 and not terrain.pacer.running
        assert "terrain/road has 0 of 1 subscribers" in message
        assert "passenger/state has no publisher yet" in message
        stamps = []
        other.create_subscription(JointState, interfaces.ROAD_TOPIC,
                                  lambda d: stamps.append(serialized_stamp(d)), SAMPLE_QOS,
                                  raw=True)
        spin_until(executor, lambda: False, 0.5)
        assert terrain.pacer.next_index == 0  # the back-pressure's publisher is still missing
        assert "passenger/state has no publisher yet" in terrain._pacing_verdict()[1]
        other.create_publisher(JointState, interfaces.PASSENGER_TOPIC, SAMPLE_QOS)
        assert spin_until(executor, lambda: len(stamps) >= 10, 10.0)
        assert stamps[0] == 0.0 and terrain.pacer.running
        # No acknowledgement comes: it stops at the back-pressure window.
        spin_until(executor, lambda: False, 0.5)
        assert terrain.pacer.next_index == terrain.settings["max_samples_ahead"]
    finally:
        executor.shutdown()
        terrain.destroy_node()
        other.destroy_node()
        if vehicle is not None:
            vehicle.destroy_node()
