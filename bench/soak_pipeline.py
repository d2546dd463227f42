"""Soak run: the in-process pipeline with the recorder at 1 kHz for a long simulation time.

Runs terrain → vehicle → passenger → stability plus the recorder (as ``vehicle-passenger run
--record``) as fast as the graph consumes (realtime_factor 0) for ``--sim-seconds`` of
simulation time (default 1800 s = 30 min), and prints:

* the process RSS (VmRSS of /proc/self/status) before the nodes, every ``--rss-every`` (60) s
  of simulation time and at the end, with a breakdown at each point — RssAnon/RssFile/RssShmem,
  pymalloc's arenas and allocated bytes, glibc malloc's bytes in use, the lengths of the
  containers that grow by design (the run's impact log, the orbit monitor's window, the MCAP
  writer's chunk indexes) — and the least-squares slopes of each in kB per simulated second
  from ``--warmup`` (60) s on, the deep size per item of those containers and the growth of
  the gc-tracked objects by type;
* CPU seconds (time.process_time) per simulated second, and the wall time;
* from the recording (vehicle_passenger.recording.load): messages per topic against the samples
  published, the recorder's sequence numbers (``missing_sequence``), gaps in the stamps, and
  that every stamp is k / sample_rate — i.e. whether any message was lost.

The recording takes about 0.46 MiB per simulated second at 1 kHz (≈ 840 MiB for 30 min) in a
temporary directory unless ``--out`` is given.

``--no-record`` runs without the recorder (the loss check is then the passenger's count of
accepted samples and the impact log's length).  Exit status 0 when nothing was lost, 1
otherwise.  Not a test (nothing here is asserted on
time or memory); pytest does not collect it.

    AMENT_PREFIX_PATH=.venv ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
        .venv/bin/python bench/soak_pipeline.py --sim-seconds 120
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import math
import os
import sys
import tempfile
import time
import types
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from vehicle_passenger.nodes.run import recorder_caught_up  # noqa: E402
from vehicle_passenger.model.parameters import make_parameters  # noqa: E402
from vehicle_passenger.nodes.pipeline import Pipeline  # noqa: E402
from vehicle_passenger.nodes.recorder_node import RecorderNode  # noqa: E402
from vehicle_passenger.recording import load  # noqa: E402

SAMPLE_TOPICS = ("terrain/road", "vehicle/state", "passenger/state")


def status_kib() -> dict[str, int]:
    """VmRSS and its parts RssAnon, RssFile, RssShmem of /proc/self/status, KiB."""
    out = {}
    with open("/proc/self/status") as f:
        for line in f:
            key = line.split(":", 1)[0]
            if key in ("VmRSS", "RssAnon", "RssFile", "RssShmem"):
                out[key] = int(line.split()[1])
    if "VmRSS" not in out:
        raise RuntimeError("no VmRSS in /proc/self/status")
    return out


def rss_kib() -> int:
    return status_kib()["VmRSS"]


def pymalloc_kib() -> dict[str, float]:
    """pymalloc's arenas (mmapped 1 MiB each) and the bytes in its allocated blocks, KiB, from
    sys._debugmallocstats() (which writes to the C stderr)."""
    with tempfile.TemporaryFile(mode="w+") as capture:
        sys.stderr.flush()
        saved = os.dup(2)
        try:
            os.dup2(capture.fileno(), 2)
            sys._debugmallocstats()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        capture.seek(0)
        text = capture.read()
    out = {}
    for line in text.splitlines():
        if line.startswith("# arenas allocated current"):
            out["arenas"] = float(line.split("=")[1].replace(",", "")) * 1024
        elif line.startswith("# bytes in allocated blocks"):
            out["allocated"] = float(line.split("=")[1].replace(",", "")) / 1024
    return out


class _MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in (
        "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
        "fordblks", "keepcost")]


def _mallinfo2():
    try:
        libc = ctypes.CDLL(None)
        function = libc.mallinfo2
    except (OSError, AttributeError):
        return None
    function.restype = _MallInfo2
    return function


_MALLINFO2 = _mallinfo2()


def malloc_in_use_kib() -> float:
    """Bytes in use in glibc malloc (small blocks + mmapped blocks), KiB; NaN if unavailable.
    pymalloc's arenas are mmapped by Python itself and are not in this figure."""
    if _MALLINFO2 is None:
        return math.nan
    info = _MALLINFO2()
    return (info.uordblks + info.hblkhd) / 1024


def malloc_heap_kib() -> float:
    """Bytes glibc malloc holds from the system (main heap and mmapped blocks; in use or
    free), KiB; NaN if unavailable.  Growing while :func:`malloc_in_use_kib` is flat means
    fragmentation of the heap."""
    if _MALLINFO2 is None:
        return math.nan
    info = _MALLINFO2()
    return (info.arena + info.hblkhd) / 1024


def deep_size(root) -> tuple[int, int]:
    """Bytes (sys.getsizeof) and number of the objects reachable from ``root``, itself
    included (types, modules and functions excluded)."""
    skip = (type, types.ModuleType, types.FunctionType, types.BuiltinFunctionType)
    seen: set[int] = set()
    stack = [root]
    total = 0
    while stack:
        obj = stack.pop()
        if id(obj) in seen or isinstance(obj, skip):
            continue
        seen.add(id(obj))
        total += sys.getsizeof(obj)
        stack.extend(gc.get_referents(obj))
    return total, len(seen)


def type_counts() -> Counter:
    """Live objects tracked by the garbage collector, by type name."""
    return Counter(type(o).__qualname__ for o in gc.get_objects())


@dataclass
class MemorySample:
    """One point of the memory trace."""

    sim_time: float  # s
    rss: int  # KiB
    parts: dict  # RssAnon, RssFile, RssShmem (KiB)
    pymalloc: dict  # arenas, allocated (KiB)
    malloc: float  # KiB in use in glibc malloc
    heap: float  # KiB glibc malloc holds from the system
    blocks: int  # Python objects/blocks allocated (sys.getallocatedblocks)
    containers: dict  # name -> length of the containers that grow by design


def slope(points: list[tuple[float, float]]) -> float:
    """Least-squares slope of ``(x, y)`` points (NaN with fewer than two)."""
    if len(points) < 2:
        return math.nan
    x, y = np.array(points, dtype=float).T
    return float(np.polyfit(x, y, 1)[0])


def containers(pipeline, recorder) -> dict[str, int]:
    """Lengths of the containers that grow with the run by design."""
    out = {"impact log": len(pipeline.impact_log.impacts),
           "orbit monitor window": len(pipeline.stability.monitor.recent)}
    if recorder is not None and recorder.writer is not None:
        # the mcap Writer keeps one ChunkIndex per chunk for the summary (private attribute)
        out["mcap chunk indexes"] = len(recorder.writer._mcap._Writer__chunk_indices)
    return out


def container_objects(pipeline, recorder) -> dict[str, object]:
    out = {"impact log": pipeline.impact_log.impacts,
           "orbit monitor window": pipeline.stability.monitor.recent}
    if recorder is not None and recorder.writer is not None:
        out["mcap chunk indexes"] = recorder.writer._mcap._Writer__chunk_indices
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-seconds", type=float, default=1800.0,
                        help="simulation time to run (s, default 1800 = 30 min)")
    parser.add_argument("--sample-rate", type=float, default=1000.0, help="Hz (default 1000)")
    parser.add_argument("--rss-every", type=float, default=60.0,
                        help="sample the RSS every this many simulated seconds (default 60)")
    parser.add_argument("--warmup", type=float, default=60.0,
                        help="fit the memory slopes to the samples from this simulation time "
                             "on (s, default 60)")
    parser.add_argument("--no-record", action="store_true",
                        help="run without the recorder (to attribute the memory)")
    parser.add_argument("--out", default=None,
                        help="recording path (default: a temporary file, deleted afterwards)")
    parser.add_argument("--domain-id", type=int,
                        default=int(os.environ.get("ROS_DOMAIN_ID", "228")),
                        help="ROS domain (default ROS_DOMAIN_ID or 228, outside the tests' "
                             "private range 120..219)")
    args = parser.parse_args()
    record = not args.no_record

    tmp = None
    if args.out is None:
        tmp = tempfile.TemporaryDirectory(prefix="soak_")
        path = Path(tmp.name) / "soak.mcap"
    else:
        path = Path(args.out)
    params = make_parameters()
    context = Context()
    rclpy.init(args=[], context=context, domain_id=args.domain_id)
    pipeline = recorder = None
    rss0 = rss_kib()
    trace: list[MemorySample] = []
    types_first = types_last = Counter()
    sizes: dict[str, tuple[int, int]] = {}
    try:
        extra = []
        if record:
            recorder = RecorderNode(context=context, parameter_overrides=[
                Parameter("path", value=str(path))])
            extra.append(recorder)
        pipeline = Pipeline(context=context, impact_log=True, extra_nodes=extra,
                            overrides={**params.as_dict(), "duration": args.sim_seconds,
                                       "realtime_factor": 0.0,
                                       "sample_rate": args.sample_rate})
        terrain = pipeline.terrain
        next_rss = [args.rss_every]

        def take(t: float) -> MemorySample:
            status = status_kib()
            sample = MemorySample(t, status.pop("VmRSS"), status, pymalloc_kib(),
                                  malloc_in_use_kib(), malloc_heap_kib(),
                                  sys.getallocatedblocks(),
                                  containers(pipeline, recorder))
            trace.append(sample)
            return sample

        def sample_rss() -> None:
            nonlocal types_first
            now = terrain.pacer.sim_time
            while now >= next_rss[0]:
                m = take(next_rss[0])
                if len(trace) == 1:
                    types_first = type_counts()
                print(f"  t_sim = {m.sim_time:7.0f} s  RSS = {m.rss / 1024:7.1f} MiB ("
                      + ", ".join(f"{k[3:]} {v / 1024:.1f}" for k, v in m.parts.items())
                      + f")  pymalloc arenas {m.pymalloc.get('arenas', math.nan) / 1024:.0f} "
                      f"MiB, blocks {m.pymalloc.get('allocated', math.nan) / 1024:.2f} MiB  "
                      f"malloc {m.malloc / 1024:6.2f} MiB in use of {m.heap / 1024:6.2f}  "
                      + "  ".join(f"{k} {v}" for k, v in m.containers.items())
                      + f"  wall = {time.perf_counter() - wall0:7.1f} s", flush=True)
                next_rss[0] += args.rss_every

        pipeline.start()
        cpu0, wall0 = time.process_time(), time.perf_counter()
        finished = pipeline.spin_until(pipeline.finished, args.sim_seconds * 10 + 60,
                                       step=0.05, on_step=sample_rss)
        caught_up = (pipeline.spin_until(lambda: recorder_caught_up(recorder, pipeline), 30.0,
                                         step=0.01) if record else True)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        take(terrain.pacer.sim_time)
        types_last = type_counts()
        sizes = {name: (len(obj), *deep_size(obj))
                 for name, obj in container_objects(pipeline, recorder).items()}
        samples = terrain.pacer.next_index
        impacts = pipeline.passenger.impact_count
        gate = pipeline.passenger.gate
        passenger_accepted, passenger_counts = gate.accepted, dict(gate.counts)
        logged_impacts = len(pipeline.impact_log.impacts)
        recorder_error = recorder.error if record else None
        if record:
            recorder.close()
    finally:
        if pipeline is not None:
            pipeline.destroy()
        rclpy.try_shutdown(context=context)

    problems = []
    if not finished:
        problems.append("the run did not finish within its deadline")
    lines = []
    size = 0
    if record:
        problems += _check_recording(path, samples, impacts, args.sample_rate, caught_up,
                                     recorder_error, lines)
        size = path.stat().st_size
    else:
        lines.append(f"  passenger_node accepted {passenger_accepted} of {samples} samples, "
                     f"input problems {passenger_counts or 'none'}; impact log "
                     f"{logged_impacts} of {impacts}")
        if passenger_accepted != samples or passenger_counts or logged_impacts != impacts:
            problems.append("the passenger did not receive every sample or impact")

    sim = samples / args.sample_rate
    print(f"soak: {sim:.0f} s of simulation time at {args.sample_rate:g} Hz, {samples} samples, "
          f"{'with' if record else 'WITHOUT'} the recorder")
    print(f"wall time {wall:.1f} s ({sim / wall:.2f}x real time); CPU {cpu:.1f} s = "
          f"{cpu / sim:.3f} CPU s per simulated s")
    print("RSS (MiB): before the nodes " + f"{rss0 / 1024:.1f}, "
          + ", ".join(f"{m.sim_time:.0f}s {m.rss / 1024:.1f}" for m in trace))
    fit = [m for m in trace if m.sim_time >= args.warmup - 1e-9]
    per_s = {"RSS": slope([(m.sim_time, m.rss * 1024) for m in fit]) / 1e3}
    for part in fit[0].parts:
        per_s[part] = slope([(m.sim_time, m.parts[part] * 1024) for m in fit]) / 1e3
    per_s["pymalloc arenas"] = slope([(m.sim_time, m.pymalloc.get("arenas", math.nan) * 1024)
                                      for m in fit]) / 1e3
    per_s["pymalloc blocks"] = slope([(m.sim_time, m.pymalloc.get("allocated", math.nan) * 1024)
                                      for m in fit]) / 1e3
    per_s["glibc malloc in use"] = slope([(m.sim_time, m.malloc * 1024) for m in fit]) / 1e3
    per_s["glibc malloc held"] = slope([(m.sim_time, m.heap * 1024) for m in fit]) / 1e3
    print(f"RSS start (before the nodes) {rss0 / 1024:.1f} MiB, at {trace[0].sim_time:.0f} s "
          f"{trace[0].rss / 1024:.1f} MiB, end ({trace[-1].sim_time:.0f} s) "
          f"{trace[-1].rss / 1024:.1f} MiB")
    print(f"slopes fitted from t = {args.warmup:g} s on ({len(fit)} samples), kB per simulated s: "
          + ", ".join(f"{k} {v:+.2f}" for k, v in per_s.items())
          + f", Python blocks {slope([(m.sim_time, m.blocks) for m in fit]):+.1f} blocks/s")
    print("  (RSS = RssAnon + RssFile + RssShmem; pymalloc arenas and glibc malloc are parts of "
          "RssAnon once touched)")
    print("containers that grow by design (length at the end, deep size, growth per simulated s):")
    blocks_rate = bytes_rate = 0.0
    for name, (length, nbytes, count) in sizes.items():
        rate = slope([(m.sim_time, m.containers[name]) for m in fit])
        per_item, objects = nbytes / max(length, 1), count / max(length, 1)
        bytes_rate += rate * per_item
        blocks_rate += rate * objects
        print(f"  {name:22s} {length:8d} items  {nbytes / 1e3:9.1f} kB  {per_item:6.0f} B/item "
              f"({objects:4.1f} objects)  {rate * per_item / 1e3:+.3f} kB/s  "
              f"{rate * objects:+.1f} objects/s")
    measured = slope([(m.sim_time, m.blocks) for m in fit])
    print(f"  together {bytes_rate / 1e3:+.3f} kB/s, {blocks_rate:+.1f} objects/s; Python blocks "
          f"measured {measured:+.1f}/s ({measured - blocks_rate:+.1f}/s not in these "
          "containers)")
    growth = types_last - types_first
    print(f"objects tracked by gc, growth from t = {trace[0].sim_time:.0f} s to the end "
          f"(top 8 of {sum(growth.values())}): "
          + ", ".join(f"{name} +{n}" for name, n in growth.most_common(8)))
    if record:
        print(f"recording {size / 2**20:.1f} MiB")
    print("\n".join(lines))
    print(f"impacts {impacts}")
    if problems:
        print("LOST OR DAMAGED:\n  " + "\n  ".join(problems))
    else:
        print("no message lost")
    if tmp is not None:
        tmp.cleanup()
    return 1 if problems else 0


def _check_recording(path, samples, impacts, rate, caught_up, recorder_error, lines) -> list:
    """Problems of the recording at ``path`` (every sample and impact recorded, in sequence)."""
    problems = []
    if not caught_up:
        problems.append("the recorder did not receive every sample within 30 s")
    if recorder_error:
        problems.append(f"recorder error: {recorder_error}")
    rec = load(path, progress=False)
    expected_t = np.arange(samples) / rate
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
    lines.append(f"  recording complete: {rec.complete}")
    return problems


if __name__ == "__main__":
    sys.exit(main())
