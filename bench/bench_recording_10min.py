"""Benchmark: a 10-minute, 1 kHz recording (600 s x 1000 samples/s of the road, chassis and
passenger streams, plus impacts and diagnostics) synthesised from the offline model through the
recording writer; then loaded and analysed.  Checks nothing was dropped (counts, no gaps in the
stamps) and prints sizes and times (measured; the issue's target for load + analysis is 10 s).

    AMENT_PREFIX_PATH=.venv .venv/bin/python bench/bench_recording_10min.py [--duration S]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vehicle_passenger.analysis.recording_report import analyze  # noqa: E402
from vehicle_passenger.analysis.synthetic import write_model_recording  # noqa: E402
from vehicle_passenger.model import load_parameters  # noqa: E402
from vehicle_passenger.recording import load  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=600.0, help="s of simulation time")
    parser.add_argument("--rate", type=float, default=1000.0, help="samples/s")
    parser.add_argument("--keep", metavar="DIR", help="keep the recording and plots in DIR")
    args = parser.parse_args(argv)
    params = load_parameters()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.keep or tmp)
        out.mkdir(parents=True, exist_ok=True)
        path = out / "drive_10min.mcap"
        start = time.perf_counter()
        drive = write_model_recording(path, params, args.duration, sample_rate=args.rate)
        t_write = time.perf_counter() - start
        messages = sum(drive.counts.values())
        start = time.perf_counter()
        rec = load(path, progress=False)
        t_load = time.perf_counter() - start
        start = time.perf_counter()
        result = analyze(rec, params, out / "analysis", "config/paper.yaml")
        t_analyze = time.perf_counter() - start
        expected = drive.samples
        dropped = {name: expected - len(getattr(rec, name))
                   for name in ("road", "chassis", "passenger")}
        print(f"recording: {args.duration:g} s x {args.rate:g} Hz -> {messages} messages "
              f"({drive.samples} samples per stream, {drive.impacts} impacts), "
              f"{drive.file_size} bytes ({drive.file_size / 2**20:.1f} MiB, "
              f"{drive.file_size / messages:.0f} bytes/message)")
        print(f"write (model sampling + CDR + MCAP): {t_write:7.2f} s  "
              f"({messages / t_write:.0f} messages/s)")
        print(f"load  (numpy arrays):               {t_load:7.2f} s  "
              f"({messages / t_load:.0f} messages/s)")
        print(f"analyze (summary, CSV, 4 PNGs):     {t_analyze:7.2f} s")
        print(f"load + analyze:                     {t_load + t_analyze:7.2f} s "
              f"(issue target: under 10 s)")
        lost = {name: t.missing_sequence for name, t in rec.topics.items()}
        print(f"messages missing from the sequence numbers: {lost}")
        print(f"dropped samples per stream: {dropped}; gaps found: {len(rec.gaps)}; "
              f"impacts loaded: {len(rec.impacts)} of {drive.impacts}; "
              f"complete: {rec.complete}")
        print(f"impacts per wall: {result.summary['impacts']['per_wall']}")
        ok = (not any(dropped.values()) and not rec.gaps and len(rec.impacts) == drive.impacts
              and rec.complete and not any(lost.values()))
        print("nothing dropped" if ok else "MESSAGES MISSING")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
