"""Run a study file: every case (explicit cases, a grid, a sampled population) gets all its
period-1 orbits (as ``period1``) and, with ``simulate:``, a summary of its simulated motion.
Cases run on Dask: a LocalCluster of ``--workers`` processes, or an existing cluster with
``--scheduler tcp://HOST:8786``.  ``--params`` replaces the study's ``parameters:`` file and
``--set`` changes the base of every case.  Ctrl-C cancels the cluster's tasks and writes the
cases done."""

from __future__ import annotations

import sys
from pathlib import Path

from vehicle_passenger.commands import print_json
from vehicle_passenger.model.parameters import ParameterError, parse_assignment
from vehicle_passenger.outputs import OutputError, check_output

help = "run a study (cases, grid, population) on a Dask cluster"

def add_arguments(parser) -> None:
    parser.add_argument("study", metavar="STUDY.yaml", help="the study file")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="LocalCluster worker processes (default: the cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="an existing Dask scheduler, e.g. tcp://host:8786")
    parser.add_argument("--out", metavar="FILE", help="write the cases to a Parquet file")
    parser.add_argument("--plot", metavar="PNG",
                        help="plot the stability map over the first two grid parameters and "
                             "the share of the cases in each class")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.add_argument("--force", action="store_true",
                        help="replace an existing --out or --plot file")


def run(args) -> int:
    from vehicle_passenger.study.spec import read_study

    if args.workers is not None and args.workers < 1:
        raise ParameterError([("--workers", f"must be >= 1, got {args.workers}")])
    overrides = dict(parse_assignment(text) for text in args.assignments)
    study = read_study(args.study, params_file=args.params, overrides=overrides)
    # The outputs before the work (outputs.py): a study can take hours.
    outputs = [path for path in (args.out, args.plot) if path]
    if len(outputs) == 2 and Path(args.out).absolute() == Path(args.plot).absolute():
        raise OutputError(args.plot, "is also the --out file")
    for path in outputs:
        check_output(path, force=args.force, inputs=[args.study])
    from vehicle_passenger.study.engine import EngineError, open_engine, run_study
    from vehicle_passenger.study.output import summary_text, write_parquet

    try:
        engine = open_engine(args.workers, args.scheduler)
    except EngineError as exc:
        raise ParameterError([("--scheduler" if args.scheduler else "study", str(exc))]) from None
    with engine:
        result = run_study(study, engine, progress=True)
    if args.out:
        write_parquet(result, study.text, args.out, force=args.force, inputs=[args.study])
    if args.plot:
        from vehicle_passenger.study.plot import plot_study
        plot_study(result, study, args.plot, force=args.force, inputs=[args.study])
    if args.json:
        print_json(result.as_dict())
    else:
        sys.stdout.write(summary_text(result, args.out))
    if result.interrupted:
        print(f"vehicle-passenger study: interrupted: {len(result.cases)} of {result.total} "
              f"cases done" + (f", written to {args.out}" if args.out else ""), file=sys.stderr)
    return 0  # also after Ctrl-C, as every executable: what was done is written, and said
