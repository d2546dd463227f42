"""A vehicle_node in its own process is killed (SIGKILL) mid-run and restarted.

terrain, passenger and stability nodes run in-process; the vehicle_node runs as a separate
process talking DDS on localhost in the test's private domain.  After the kill the in-process
nodes keep running (they keep publishing /diagnostics); after the restart the pipeline
resynchronises: the new vehicle_node's outputs resume, the passenger's too, and the passenger
node counts the gap in its input and says so on /diagnostics.

Before the terrain watched its terrain/road subscribers, this deadlocked: the samples in flight
to the killed process were never acknowledged, so back-pressure held the terrain for ever.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sensor_msgs.msg import JointState

from ros_helpers import Probe
from vehicle_passenger.model.monitoring import WARN
from vehicle_passenger.nodes.common import SAMPLE_QOS, serialized_stamp
from vehicle_passenger.nodes.passenger_node import PassengerNode
from vehicle_passenger.nodes.pipeline import Pipeline
from vehicle_passenger.nodes.stability_node import StabilityNode
from vehicle_passenger.nodes.terrain_node import TerrainNode

pytestmark = pytest.mark.timeout(150)

ROOT = Path(__file__).resolve().parents[1]


class StampProbe(Probe):
    """/diagnostics (Probe) plus the stamps seen on vehicle/state and passenger/state."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.chassis: list[float] = []
        self.passenger: list[float] = []
        self.diagnostics_seen = 0
        self.create_subscription(JointState, "vehicle/state",
                                 lambda d: self.chassis.append(serialized_stamp(d)),
                                 SAMPLE_QOS, raw=True)
        self.create_subscription(JointState, "passenger/state",
                                 lambda d: self.passenger.append(serialized_stamp(d)),
                                 SAMPLE_QOS, raw=True)

    def _on_diagnostics(self, msg) -> None:
        super()._on_diagnostics(msg)
        self.diagnostics_seen += 1


def _start_vehicle(domain: int) -> subprocess.Popen:
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "PYTHONPATH": str(ROOT),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "AMENT_PREFIX_PATH": os.environ.get("AMENT_PREFIX_PATH", sys.prefix)}
    return subprocess.Popen(
        [sys.executable, "-c", "from vehicle_passenger.nodes.vehicle_node import main; main()"],
        env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.kill()
    process.wait(timeout=10)


def test_a_killed_and_restarted_vehicle_node_resynchronises(ros_context):
    domain = ros_context.get_domain_id()
    probe = StampProbe(context=ros_context)
    pipeline = Pipeline(context=ros_context, node_classes=(TerrainNode, PassengerNode,
                                                           StabilityNode),
                        overrides={"realtime_factor": 0.0}, extra_nodes=[probe])
    terrain, passenger = pipeline.terrain, pipeline.passenger
    processes = [_start_vehicle(domain)]
    try:
        def connected():
            return (processes[-1].poll() is None
                    and terrain.count_subscribers("terrain/road") >= 1
                    and passenger.count_publishers("vehicle/state") >= 1)

        assert pipeline.spin_until(connected, 30.0), "the vehicle_node process did not connect"
        pipeline.start()
        assert pipeline.spin_until(lambda: passenger.gate.accepted >= 2000, 60.0), (
            f"passenger took {passenger.gate.accepted} samples before the kill")

        # -- SIGKILL the vehicle process mid-run ------------------------------------------
        processes[-1].send_signal(signal.SIGKILL)
        processes[-1].wait(timeout=10)
        assert processes[-1].returncode == -signal.SIGKILL
        pipeline.spin_until(lambda: False, 0.5)  # what was in flight
        accepted, last = passenger.gate.accepted, passenger.gate.last_time
        seen = probe.diagnostics_seen
        # The in-process nodes keep running: they publish /diagnostics (1 Hz) and take no input.
        assert pipeline.spin_until(lambda: probe.diagnostics_seen >= seen + 3, 10.0)
        assert passenger.gate.accepted == accepted
        assert passenger.gate.counts["gap"] == 0

        # -- restart ------------------------------------------------------------------------
        chassis_before = len(probe.chassis)
        processes.append(_start_vehicle(domain))
        resumed = pipeline.spin_until(lambda: passenger.gate.accepted >= accepted + 2000, 60.0)
        assert resumed, (f"after the restart the passenger took "
                         f"{passenger.gate.accepted - accepted} samples; terrain published "
                         f"{terrain.next_index}, acknowledged {terrain.acked_index + 1}")
        assert processes[-1].poll() is None
        # The restarted vehicle_node's outputs resumed after the last stamp before the kill.
        new_chassis = probe.chassis[chassis_before:]
        assert len(new_chassis) >= 2000 and min(new_chassis) > last
        assert new_chassis == sorted(set(new_chassis))
        # The passenger's outputs resumed too, in order, without repeating a stamp.
        assert probe.passenger == sorted(set(probe.passenger))
        assert probe.passenger[-1] > last
        # The passenger counted the gap and says so on /diagnostics.
        assert passenger.gate.counts["gap"] == 1
        assert passenger.gate.rejected == 0
        status = "passenger_node: input"
        assert pipeline.spin_until(lambda: probe.level(status) == WARN
                                   and "1 gaps" in probe.statuses[status][1], 10.0), (
            probe.statuses.get(status))
        # The terrain restarted its back-pressure window (the samples in flight to the killed
        # process are never acknowledged) and says so in its pacing values.
        pacing = "terrain_node: pacing"
        assert pipeline.spin_until(lambda: pacing in probe.statuses
                                   and probe.statuses[pacing][2]["resyncs"] != "0", 10.0)
    finally:
        for process in processes:
            _stop(process)
        pipeline.destroy()
