"""Run one benchmark in two checkouts of the package, alternating, and print the median of
every figure it prints for each: did a change make a figure worse?

A single run on a shared machine varies by ±20 %; runs of the two checkouts alternate in a
random order per round, so that both see the same load, and each figure is the median over the
rounds (with its range).  Each checkout runs with its own ``.venv`` (``make venv`` in it, e.g.
after ``git worktree add ../before <commit>``).  Lines are matched by their text with the numbers
taken out; every number of a line is one figure.  Prints measured numbers only.

    .venv/bin/python bench/compare_checkouts.py ../before . bench_pipeline.py --rounds 10
    .venv/bin/python bench/compare_checkouts.py ../before . bench_core.py -- --span 100
"""

from __future__ import annotations

import argparse
import os
import random
import re
import statistics
import subprocess
import sys
from pathlib import Path

NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def figures(output: str) -> dict[str, list[float]]:
    """``{line with the numbers replaced by #: [its numbers]}`` of a benchmark's output."""
    found = {}
    for line in output.splitlines():
        numbers = [float(x) for x in NUMBER.findall(line)]
        if numbers:
            found[NUMBER.sub("#", line.strip())] = numbers
    return found


def run(checkout: Path, bench: str, args: list[str], timeout: float) -> str:
    env = dict(os.environ, PYTHONPATH=str(checkout), AMENT_PREFIX_PATH=str(checkout / ".venv"),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    done = subprocess.run([str(checkout / ".venv" / "bin" / "python"), f"bench/{bench}", *args],
                          cwd=checkout, env=env, capture_output=True, text=True, timeout=timeout)
    if done.returncode != 0:
        raise SystemExit(f"{checkout}: bench/{bench} exited {done.returncode}:\n{done.stderr}")
    return done.stdout


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, help="the checkout to compare with")
    parser.add_argument("after", type=Path, help="the checkout with the change")
    parser.add_argument("bench", help="a file of bench/, e.g. bench_pipeline.py")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per run")
    argv = sys.argv[1:] if argv is None else list(argv)
    extra = argv[argv.index("--") + 1:] if "--" in argv else []  # the benchmark's arguments
    args = parser.parse_args(argv[:argv.index("--")] if "--" in argv else argv)
    checkouts = {"before": args.before.resolve(), "after": args.after.resolve()}
    for name, path in checkouts.items():
        if not (path / "bench" / args.bench).is_file() or not (path / ".venv").is_dir():
            parser.error(f"{name}: {path} has no bench/{args.bench} or no .venv")
    results: dict[str, dict[str, list[list[float]]]] = {name: {} for name in checkouts}
    for k in range(args.rounds):
        order = list(checkouts)
        random.shuffle(order)
        for name in order:
            for line, numbers in figures(run(checkouts[name], args.bench, extra,
                                             args.timeout)).items():
                results[name].setdefault(line, []).append(numbers)
        print(f"round {k + 1} of {args.rounds} done", file=sys.stderr, flush=True)
    print(f"bench/{args.bench}, {args.rounds} rounds, medians (range) per figure:")
    print(f"  before: {checkouts['before']}\n  after:  {checkouts['after']}")
    for line, before in results["before"].items():
        after = results["after"].get(line)
        if after is None or len({len(n) for n in before + after}) != 1:
            continue  # printed by one checkout only, or with a varying count of numbers
        print(line)
        for i in range(len(before[0])):
            b = [n[i] for n in before]
            a = [n[i] for n in after]
            if len(set(b + a)) == 1:
                continue  # a constant (a count, a setting)
            print(f"    #{i + 1}: before {statistics.median(b):.6g} ({min(b):.6g}–{max(b):.6g})"
                  f"   after {statistics.median(a):.6g} ({min(a):.6g}–{max(a):.6g})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
