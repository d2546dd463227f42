"""Follow every period-1 branch (Eq. 32) over a parameter range by pseudo-arclength
continuation, with eigenvalues (Eq. 35), classification and the located bifurcations
(saddle-node, period doubling, Neimark-Sacker, node-focus transitions, grazing).  With
``--sequence`` another impact sequence (e.g. 1,2,2 or 1,1,2); with ``--doubling`` also the
branches born at the period doublings.

JSON (``--json``): ``{"param", "start", "stop", "branches": [{"sequence", "periods", "ends",
"points": [{"value", "t_i", "phase_i", "velocity_i", "eigenvalues", "classification"}],
"bifurcations": [...]}], "bifurcations": [{"type", "value", "defect", …}]}`` with eigenvalues as
``[re, im]`` pairs; bifurcations sorted by value.
"""

from __future__ import annotations

import sys

from vehicle_passenger.commands import parameters_from_args, print_json
from vehicle_passenger.model.parameters import ParameterError, SPECS_BY_NAME
from vehicle_passenger.model.continuation import (sweep_period1, sweep_sequence,
                                                  with_period_doublings)
from vehicle_passenger.model.sequences import PERIOD1, ImpactSequence
from vehicle_passenger.outputs import check_output

help = "continue every period-1 branch over a parameter range and locate its bifurcations"


def add_arguments(parser) -> None:
    parser.add_argument("--param", required=True, metavar="NAME",
                        help="the parameter to sweep (e.g. amplitude, seat_damping, speed)")
    parser.add_argument("--start", type=float, required=True, help="first value")
    parser.add_argument("--stop", type=float, required=True, help="last value")
    parser.add_argument("--num", type=int, default=500,
                        help="resolution: points differ by at most (stop-start)/(num-1) in the "
                             "parameter (default 500)")
    parser.add_argument("--seeds", type=int, default=5,
                        help="values where a cold multi-start looks for branches (default 5)")
    parser.add_argument("--sequence", default="1,2/1", metavar="WALLS[/N]",
                        help="impact sequence per N periods, e.g. 1,2,2 or 1,2,1,2/2 (default "
                             "1,2/1: the period-1 orbit, seeded by cold multi-start; others are "
                             "seeded from simulations)")
    parser.add_argument("--doubling", action="store_true",
                        help="also follow the branches born at the period doublings (two levels)")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.add_argument("--plot", metavar="PNG", help="write the branch diagram to PNG")
    parser.add_argument("--force", action="store_true", help="replace the --plot file if it "
                        "exists")


#: Caps of one sweep: the continuation's resolution and the cold-start values.
MAX_NUM = 10_000
MAX_SEEDS = 100


def run(args) -> int:
    if args.param not in SPECS_BY_NAME:
        raise ParameterError([("--param", f"unknown parameter {args.param!r}")])
    if not 2 <= args.num <= MAX_NUM:
        raise ParameterError([("--num", f"must be in [2, {MAX_NUM}], got {args.num}")])
    if not 1 <= args.seeds <= MAX_SEEDS:
        raise ParameterError([("--seeds", f"must be in [1, {MAX_SEEDS}], got {args.seeds}")])
    spec = SPECS_BY_NAME[args.param]
    for option, value in (("--start", args.start), ("--stop", args.stop)):
        reason = spec.check(value)
        if reason:
            raise ParameterError([(option, f"{args.param} {reason}")])
    if not args.start < args.stop and not args.start > args.stop:
        raise ParameterError([("--stop", "must differ from --start")])
    if args.plot:
        check_output(args.plot, force=args.force)
    try:
        sequence = ImpactSequence.parse(args.sequence)
    except ValueError:
        raise ParameterError([("--sequence", f"must look like 1,2,2 or 1,2/2, got "
                                             f"{args.sequence!r}")]) from None
    params, _ = parameters_from_args(args)
    if sequence == PERIOD1:
        sweep = sweep_period1(params, args.param, args.start, args.stop, args.num,
                              seeds=args.seeds)
    else:
        sweep = sweep_sequence(params, args.param, args.start, args.stop, args.num,
                               sequence=sequence, seeds=max(args.seeds, 9))
    if args.doubling:
        sweep = with_period_doublings(sweep, params, args.num)
    if args.plot:
        from vehicle_passenger.analysis.figures import BranchDiagram, plot_branch_diagram
        plot_branch_diagram(BranchDiagram(sweep, [], None),
                            f"period-1 branches, {args.param} swept", args.plot,
                            force=args.force)
    if args.json:
        print_json(sweep.as_dict())
        return 0
    out = sys.stdout
    out.write(f"{args.param} from {sweep.start:g} to {sweep.stop:g}: "
              f"{len(sweep.branches)} branch(es)\n")
    for k, br in enumerate(sweep.branches, 1):
        vals = br.values
        stable = sum(pt.orbit.is_stable for pt in br.points)
        out.write(f"  branch {k} ({br.sequence.label}): {len(br.points)} points, "
                  f"{vals.min():.6g} .. {vals.max():.6g}, "
                  f"{stable} stable; ends: {br.ends[0]} / {br.ends[1]}\n")
    out.write("bifurcations:\n")
    for b in sweep.bifurcations:
        extra = ""
        if b.type == "node_focus":
            extra = f" ({b.detail['from']} -> {b.detail['to']})"
        elif b.type == "grazing":
            extra = f" ({b.detail.get('kind')}, flight {b.detail.get('flight')})"
        elif "defect" in b.detail:
            extra = f" (defect {b.detail['defect']:.1e})"
        eig = ", ".join(f"{lam.real:+.4f}{lam.imag:+.4f}i" for lam in b.orbit.eigenvalues)
        out.write(f"  {b.type:16s} {args.param} = {b.value:.9g}{extra}  λ = {eig}  "
                  f"[{b.orbit.sequence.label}]\n")
    return 0
