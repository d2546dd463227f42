"""Soak run: the in-process pipeline with the recorder at 1 kHz for a long simulation time.

Runs terrain → vehicle → passenger → stability plus the recorder (as ``vehicle-passenger run
--record``) as fast as the graph consumes (realtime_factor 0) for ``--sim-seconds`` of
simulation time (default 1800 s = 30 min), and prints:

* the process RSS (VmRSS of /proc/self/status) at the start, every ``--rss-every`` (60) s of
  simulation time and at the end, and its growth;
* CPU seconds (time.process_time) per simulated second, and the wall time;
* from the recording (vehicle_passenger.recording.load): messages per topic against the samples
  published, the recorder's sequence numbers (``missing_sequence``), gaps in the stamps, and
  that every stamp is k / sample_rate — i.e. whether any message was lost.

The recording takes about 0.46 MiB per simulated second at 1 kHz (≈ 840 MiB for 30 min) in a
temporary directory unless ``--out`` is given.

Exit status 0 when nothing was lost, 1 otherwise.  Not a test (nothing here is asserted on
time or memory); pytest does not collect it.

    AMENT_PREFIX_PATH=.venv ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
        .venv/bin/python bench/soak_pipeline.py --sim-seconds 120
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from vehicle_passenger.commands.run import _recorder_caught_up  # noqa: E402
from vehicle_passenger.model.parameters import make_parameters  # noqa: E402
from vehicle_passenger.nodes.pipeline import Pipeline, parameter_overrides  # noqa: E402
from vehicle_passenger.nodes.recorder_node import RecorderNode  # noqa: E402
from vehicle_passenger.recording import load  # noqa: E402

SAMPLE_TOPICS = ("terrain/road", "vehicle/state", "passenger/state")


def rss_kib() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-seconds", type=float, default=1800.0,
                        help="simulation time to run (s, default 1800 = 30 min)")
    parser.add_argument("--sample-rate", type=float, default=1000.0, help="Hz (default 1000)")
    parser.add_argument("--rss-every", type=float, default=60.0,
                        help="sample the RSS every this many simulated seconds (default 60)")
    parser.add_argument("--out", default=None,
                        help="recording path (default: a temporary file, deleted afterwards)")
    parser.add_argument("--domain-id", type=int,
                        default=int(os.environ.get("ROS_DOMAIN_ID", "228")),
                        help="ROS domain (default ROS_DOMAIN_ID or 228, outside the tests' "
                             "private range 120..219)")
    args = parser.parse_args()

    tmp = None
    if args.out is None:
        tmp = tempfile.TemporaryDirectory(prefix="soak_")
        path = Path(tmp.name) / "soak.mcap"
    else:
        path = Path(args.out)
    params = make_parameters()
    context = Context()
    rclpy.init(args=[], context=context, domain_id=args.domain_id)
    pipeline = None
    rss: list[tuple[float, int]] = [(0.0, rss_kib())]
    try:
        recorder = RecorderNode(context=context, parameter_overrides=parameter_overrides(
            params.as_dict()) + [Parameter("path", value=str(path))])
        pipeline = Pipeline(context=context, impact_log=True, extra_nodes=[recorder],
                            overrides={**params.as_dict(), "duration": args.sim_seconds,
                                       "realtime_factor": 0.0,
                                       "sample_rate": args.sample_rate})
        terrain = pipeline.terrain
        next_rss = [args.rss_every]

        def sample_rss() -> None:
            now = terrain.sim_time
            while now >= next_rss[0]:
                rss.append((next_rss[0], rss_kib()))
                print(f"  t_sim = {next_rss[0]:7.0f} s  RSS = {rss[-1][1] / 1024:7.1f} MiB  "
                      f"wall = {time.perf_counter() - wall0:7.1f} s", flush=True)
                next_rss[0] += args.rss_every

        pipeline.start()
        cpu0, wall0 = time.process_time(), time.perf_counter()
        finished = pipeline.spin_until(pipeline.finished, args.sim_seconds * 10 + 60,
                                       step=0.05, on_step=sample_rss)
        caught_up = pipeline.spin_until(lambda: _recorder_caught_up(recorder, pipeline), 30.0,
                                        step=0.01)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        rss.append((terrain.sim_time, rss_kib()))
        samples = terrain.next_index
        impacts = pipeline.passenger.impact_count
        recorder_error = recorder.error
        recorder.close()
    finally:
        if pipeline is not None:
            pipeline.destroy()
        rclpy.try_shutdown(context=context)

    rec = load(path, progress=False)
    size = path.stat().st_size
    expected_t = np.arange(samples) / args.sample_rate
    problems = []
    if not finished:
        problems.append("the run did not finish within its deadline")
    if not caught_up:
        problems.append("the recorder did not receive every sample within 30 s")
    if recorder_error:
        problems.append(f"recorder error: {recorder_error}")
    lines = []
    for topic, field in zip(SAMPLE_TOPICS, ("road", "chassis", "passenger")):
        name = next(n for n in rec.topics if n.lstrip("/") == topic)
        summary = rec.topics[name]
        t = getattr(rec, field)["t"]
        exact = len(t) == samples and np.allclose(t, expected_t, rtol=0, atol=1e-9)
        lines.append(f"  {topic:17s} {summary.count:9d} messages, missing_sequence "
                     f"{summary.missing_sequence}, stamps k/rate for k = 0..{samples - 1}: "
                     f"{'yes' if exact else 'NO'}")
        if summary.count != samples or summary.missing_sequence or not exact:
            problems.append(f"{topic}: {summary.count} of {samples} messages, "
                            f"{summary.missing_sequence} missing sequence numbers")
    impacts_summary = next(s for n, s in rec.topics.items() if n.endswith("passenger/impacts"))
    lines.append(f"  passenger/impacts {impacts_summary.count:9d} messages (node published "
                 f"{impacts}), missing_sequence {impacts_summary.missing_sequence}")
    if impacts_summary.count != impacts or impacts_summary.missing_sequence:
        problems.append(f"passenger/impacts: {impacts_summary.count} of {impacts} recorded")
    if rec.gaps:
        problems.append(f"{len(rec.gaps)} gaps in the recorded stamps: {rec.gaps[:3]}")
    if not rec.complete:
        problems.append(f"recording incomplete: {rec.problems}")

    sim = samples / args.sample_rate
    print(f"soak: {sim:.0f} s of simulation time at {args.sample_rate:g} Hz, {samples} samples, "
          f"with the recorder")
    print(f"wall time {wall:.1f} s ({sim / wall:.2f}x real time); CPU {cpu:.1f} s = "
          f"{cpu / sim:.3f} CPU s per simulated s")
    print("RSS (MiB): " + ", ".join(f"{t:.0f}s {kib / 1024:.1f}" for t, kib in rss))
    growth = (rss[-1][1] - rss[1][1]) / 1024 if len(rss) > 2 else float("nan")
    print(f"RSS start (before the nodes) {rss[0][1] / 1024:.1f} MiB, end {rss[-1][1] / 1024:.1f} MiB, "
          f"growth after the first sample at {rss[1][0]:.0f} s: {growth:+.1f} MiB")
    print(f"recording {size / 2**20:.1f} MiB, complete: {rec.complete}")
    print("\n".join(lines))
    print(f"impacts {impacts}")
    if problems:
        print("LOST OR DAMAGED:\n  " + "\n  ".join(problems))
    else:
        print("no message lost")
    if tmp is not None:
        tmp.cleanup()
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
