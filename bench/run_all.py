"""Run every benchmark of the package in one go and write docs/BENCHMARKS.md.

Each ``bench/bench_*.py`` prints its figures beside a baseline measured in the same run; this
collects their output verbatim with the machine (cores, CPU, Python, numpy and its BLAS) and
the date.  ``make bench`` runs it.  Nothing is asserted: the numbers are what was measured.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def machine() -> list[str]:
    import numpy as np

    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    blas = "unknown"
    try:
        from threadpoolctl import threadpool_info

        info = [f"{i.get('internal_api')} {i.get('version')} ({i.get('num_threads')} threads)"
                for i in threadpool_info() if i.get("user_api") == "blas"]
        blas = ", ".join(info) or blas
    except Exception:
        config = np.show_config(mode="dicts") if hasattr(np, "show_config") else {}
        try:
            blas = config["Build Dependencies"]["blas"]["name"]
        except Exception:
            pass
    return [f"- date: {dt.datetime.now(dt.timezone.utc):%Y-%m-%d %H:%M} UTC",
            f"- cores: {os.cpu_count()}; CPU: {cpu}",
            f"- Python {platform.python_version()} ({platform.platform()})",
            f"- numpy {np.__version__}, BLAS: {blas}"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "docs" / "BENCHMARKS.md"))
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per benchmark")
    args = parser.parse_args(argv)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    lines = ["# Benchmarks", "",
             "Written by `make bench` (`bench/run_all.py`); every figure is beside a baseline",
             "measured in the same run. Re-run to refresh; numbers vary with the machine's load.",
             "", "## Machine", "", *machine(), ""]
    started = time.perf_counter()
    for script in sorted((ROOT / "bench").glob("bench_*.py")):
        print(f"running {script.name} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                                  timeout=args.timeout, env=env, cwd=ROOT)
            output, status = proc.stdout.rstrip(), f"exit status {proc.returncode}"
            if proc.returncode:
                output += "\n" + proc.stderr.strip()[-2000:]
        except subprocess.TimeoutExpired:
            output, status = "", f"did not finish within {args.timeout:g} s"
        doc = " ".join(script.read_text().split('"""')[1].strip().split("\n\n")[0].split())
        lines += [f"## {script.stem}", "", doc, "",
                  f"`python bench/{script.name}` — {status}, {time.perf_counter() - t0:.1f} s", "",
                  "```", output, "```", ""]
        print(output)
    lines.append(f"All benchmarks took {time.perf_counter() - started:.0f} s.")
    Path(args.out).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
