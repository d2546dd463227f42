"""Throughput of the node pipeline beside the bare messaging floor, measured in the same run.

* floors: a trivial JointState publisher/subscriber pair on one EventsExecutor, published in
  batches of 100 and waited for (the same batching as the terrain node): as message objects
  (rclpy serialises and deserialises them) and as CDR bytes by the nodes' codec
  (:class:`~vehicle_passenger.recording.cdr.JointStateCodec`, raw subscription), which is how
  the pipeline's 1 kHz streams travel;
* pipeline: terrain → vehicle → passenger → stability at 1 kHz of simulation time, as fast as
  the graph consumes (realtime_factor 0), samples/s and the resulting real-time factor;
* the stability node's monitor updates during that run (identification over the window, the
  period-1 orbits forced by the identified pitch and the margin): cold (a multi-start) and warm
  (the tracked orbit re-solved), as each update timed itself.

    AMENT_PREFIX_PATH=.venv ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python bench/bench_pipeline.py
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.experimental import EventsExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from vehicle_passenger import interfaces  # noqa: E402
from vehicle_passenger.interfaces import ROAD_JOINTS  # noqa: E402
from vehicle_passenger.messages import seconds_to_sec_nanosec, seconds_to_stamp  # noqa: E402
from vehicle_passenger.recording.cdr import JointStateCodec  # noqa: E402
from vehicle_passenger.recording.qos import to_rclpy  # noqa: E402

SAMPLE_QOS = to_rclpy(interfaces.SAMPLE_QOS)


def floor(context, n: int, raw: bool = False) -> float:
    """Messages per second through one JointState publisher/subscriber pair (``raw``: CDR bytes
    by the nodes' codec)."""
    a, b = Node("floor_pub", context=context), Node("floor_sub", context=context)
    ex = EventsExecutor(context=context)
    ex.add_node(a)
    ex.add_node(b)
    got = []
    topic = "floor_raw" if raw else "floor"
    codec = JointStateCodec(ROAD_JOINTS)
    pub = a.create_publisher(JointState, topic, SAMPLE_QOS)
    if raw:
        b.create_subscription(JointState, topic, lambda d: got.append(codec.decode(d).nanosec),
                              SAMPLE_QOS, raw=True)
    else:
        b.create_subscription(JointState, topic, lambda m: got.append(m.header.stamp.nanosec),
                              SAMPLE_QOS)
    while pub.get_subscription_count() == 0:
        ex.spin_once(timeout_sec=0.01)
    msg = JointState(name=list(ROAD_JOINTS))
    start = time.perf_counter()
    for k in range(n):
        if raw:
            pub.publish(codec.encode(*seconds_to_sec_nanosec(k / 1000.0), (0.1 * k, 0.2),
                                     (0.3, 0.4)))
        else:
            msg.position = [0.1 * k, 0.2]
            msg.velocity = [0.3, 0.4]
            msg.header.stamp = seconds_to_stamp(k / 1000.0)
            pub.publish(msg)
        if k % 100 == 99 or k == n - 1:
            while len(got) < k + 1:
                ex.spin_once(timeout_sec=1.0)
    elapsed = time.perf_counter() - start
    ex.shutdown()
    a.destroy_node()
    b.destroy_node()
    return n / elapsed


def pipeline(context, duration: float) -> tuple[float, float, list]:
    from vehicle_passenger.nodes.pipeline import Pipeline

    p = Pipeline(context=context, overrides={"duration": duration, "realtime_factor": 0.0})
    try:
        p.start()
        start = time.perf_counter()
        assert p.spin_until(p.finished, 600.0)
        elapsed = time.perf_counter() - start
        samples = p.terrain.pacer.next_index
        p.stability.update_if_due()
        updates = [u for u in p.stability.monitor.updates if u.orbits is not None]
        return samples / elapsed, elapsed, updates
    finally:
        p.destroy()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    parser.add_argument("--floor-messages", type=int, default=20000)
    args = parser.parse_args()
    context = Context()
    # Outside the tests' private range 120..219; ROS_DOMAIN_ID overrides.
    rclpy.init(context=context, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "229")))
    try:
        floor_rate = floor(context, args.floor_messages)
        raw_floor_rate = floor(context, args.floor_messages, raw=True)
        rate, elapsed, updates = pipeline(context, args.duration)
    finally:
        rclpy.try_shutdown(context=context)
    cold = [u.seconds for u in updates if u.orbits.cold]
    warm = [u.seconds for u in updates if not u.orbits.cold]
    print(f"floor    (JointState pub/sub pair, one EventsExecutor): {floor_rate:9.0f} msgs/s")
    print(f"raw floor (the same pair as CDR bytes, the nodes' codec): {raw_floor_rate:9.0f} "
          f"msgs/s")
    print(f"pipeline (terrain→vehicle→passenger→stability, 1 kHz): {rate:9.0f} samples/s "
          f"= {rate / 1000.0:.2f}× real time ({args.duration:g} s simulated in {elapsed:.2f} s)")
    print(f"pipeline / floor: {rate / floor_rate:.3f} samples per floor message, "
          f"{rate / raw_floor_rate:.3f} per raw floor message (each sample crosses 3 topics to "
          f"4 subscriptions: vehicle, passenger, stability node, the back-pressure stamp)")
    print(f"stability node update (identification + orbits + margin): cold median "
          f"{statistics.median(cold) * 1e3:.1f} ms (n = {len(cold)}), warm median "
          f"{statistics.median(warm) * 1e3:.2f} ms, max {max(warm) * 1e3:.2f} ms "
          f"(n = {len(warm)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
