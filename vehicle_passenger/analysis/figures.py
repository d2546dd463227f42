"""The paper's Figs. 2-11, recomputed (matplotlib, Agg backend).

Each ``figN(params, out_dir, …)`` computes the numbers, writes ``figN.png`` laid out like the
paper's figure and ``figN.csv`` with the numbers behind it, and returns a :class:`FigureResult`.

* Figs. 2-4: (a) wall-1 impact phase ωt_i mod 2π, (b) velocity after the wall-1 impact,
  (c) Re λ and (d) Im λ of DP, against the swept parameter.  Continuation branches solid where
  stable and dashed where unstable (period-1 orbits black, period-2 orbits born in period
  doublings blue); brute-force simulation as dots; located bifurcations as vertical ticks.
* Fig. 5: stability of the period-1 orbit in the (amplitude, seat_damping) plane, and the
  paper's panels (b)-(d): the classification along the amplitude for C3 = 0, 100, 130.
* Figs. 6-7: phase planes (Θ, Θ̇) of the settled motion; Figs. 8-11: Θ(t) and Θ̇(t).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from vehicle_passenger.model.bruteforce import (PAPER_INITIAL_STATE, BruteForceDiagram,  # noqa: E402
                                                brute_force_diagram)
from vehicle_passenger.model.continuation import (Branch, Sweep, sweep_period1,  # noqa: E402
                                                  switch_period_doubling)
from vehicle_passenger.model.parameters import Parameters  # noqa: E402
from vehicle_passenger.model.sequences import (PeriodicOrbit, orbit_from_simulation,  # noqa: E402
                                               solve_sequence)
from vehicle_passenger.model.simulate import Model, simulate  # noqa: E402
from vehicle_passenger.outputs import create_output, save_figure  # noqa: E402

LABELS = {"amplitude": "A (m)", "seat_damping": "C3 (N m s/rad)", "speed": "v (m/s)"}
STYLE = {"saddle_node": ("tab:red", "SN"), "period_doubling": ("tab:purple", "PD"),
         "neimark_sacker": ("tab:orange", "NS"), "node_focus": ("tab:green", "NF"),
         "grazing": ("tab:gray", "G")}


@dataclass
class FigureResult:
    name: str
    png: Path
    csv: Path
    summary: dict = field(default_factory=dict)


def _label(name: str) -> str:
    return LABELS.get(name, name)


def _write_csv(path: Path, header: Sequence[str], rows) -> None:
    # the command's own file in its --out folder: replaced on every run (outputs.py)
    with create_output(path, force=True, text=True) as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in rows:
            writer.writerow([f"{v:.12g}" if isinstance(v, float) else v for v in row])


# -- Figs. 2-4 --------------------------------------------------------------------------------

@dataclass
class BranchDiagram:
    sweep: Sweep
    doubled: list[Branch]
    brute: BruteForceDiagram | None
    others: list[Branch] = field(default_factory=list)  #: other impact sequences


def compute_branch_diagram(params: Parameters, parameter: str, start: float, stop: float, *,
                           num: int = 500, brute_num: int = 500, periods: int = 200,
                           record_periods: int = 50, workers: int = 2,
                           progress: bool = False, engine=None) -> BranchDiagram:
    """Continuation of every period-1 branch, branch switching at each period doubling, and
    the brute-force diagram started (as in the paper) from the stable analytic orbit where
    there is one (off it by 1e-3 s, 1e-2 rad/s), else from the paper's initial state.

    ``engine`` (a :class:`vehicle_passenger.study.engine.Engine`) runs the brute-force values
    on its Dask cluster instead of ``workers`` local processes."""
    sweep = sweep_period1(params, parameter, start, stop, num)
    doubled = []
    for b in sweep.bifurcations:
        if b.type == "period_doubling" and b.orbit is not None:
            br = switch_period_doubling(params, parameter, b, start, stop,
                                        max_step=(stop - start) / (num - 1))
            if br is not None:
                doubled.append(br)
    others: list[Branch] = []
    if parameter == "amplitude":
        others = _other_sequences(params, parameter, start, stop, num)
    brute = None
    if brute_num:
        values = np.linspace(start, stop, brute_num)
        starts = []
        stable = [(pt.value, pt.orbit) for br in sweep.branches for pt in br.points
                  if pt.orbit.is_stable]
        step = (stop - start) / max(num - 1, 1)
        for v in values:
            near = min(stable, key=lambda s: abs(s[0] - v), default=None)
            if near is not None and abs(near[0] - v) <= 2 * step:
                o = near[1]
                starts.append((o.t_i + 1e-3, params.front_wall_angle, o.velocity_i + 1e-2))
            else:
                t0, _, v0 = PAPER_INITIAL_STATE
                starts.append((t0, params.front_wall_angle, v0))
        if engine is not None:
            brute = brute_force_on_engine(engine, params, parameter, values, starts,
                                          periods=periods, record_periods=record_periods,
                                          progress=progress)
        else:
            brute = brute_force_diagram(params, parameter, values, periods=periods,
                                        record_periods=record_periods, initial_state=starts,
                                        workers=workers, progress=progress)
    return BranchDiagram(sweep, doubled, brute, others)


def _brute_force_chunk(task) -> BruteForceDiagram:
    params, parameter, values, states, periods, record_periods = task
    return brute_force_diagram(params, parameter, values, periods=periods,
                               record_periods=record_periods, initial_state=states, workers=1)


def brute_force_on_engine(engine, params: Parameters, parameter: str, values, states, *,
                          periods: int, record_periods: int,
                          progress: bool = False) -> BruteForceDiagram:
    """:func:`brute_force_diagram` with one initial state per value, its values split into
    chunks run as tasks on ``engine``'s cluster (each value is independent: the result is the
    same for any chunking)."""
    values, states = [float(v) for v in values], [tuple(s) for s in states]
    size = max(1, -(-len(values) // (8 * max(engine.workers, 1))))
    tasks = [(params, parameter, values[k:k + size], states[k:k + size], periods,
              record_periods) for k in range(0, len(values), size)]
    parts = engine.map(_brute_force_chunk, tasks, name=f"brute force {parameter}",
                       weight=lambda t: len(t[2]), progress=progress, unit="value")

    def joined(name, dtype=float):
        arrays = [getattr(d, name) for d in parts]
        return np.concatenate(arrays).astype(dtype) if arrays else np.array([], dtype=dtype)

    return BruteForceDiagram(parameter, joined("values"), joined("phases"),
                             joined("velocities"), joined("walls", int),
                             joined("contact_time"), np.array(values))


def _other_sequences(params, parameter, start, stop, num, n_seeds: int = 9) -> list[Branch]:
    """Branches of the other periodic impact sequences the simulation settles on (from the
    paper's initial state) at a few values, e.g. 1-2-2 and 1-1-2 in Fig. 2."""
    from vehicle_passenger.model.continuation import _on_branch, continue_branch

    found: list[Branch] = []
    t0, _, v0 = PAPER_INITIAL_STATE
    for value in np.linspace(start, stop, n_seeds + 2)[1:-1]:
        p = params.replace(**{parameter: float(value)})
        orbit = orbit_from_simulation(p, t0, p.front_wall_angle, v0)
        if orbit is None or orbit.sequence.walls in ((1, 2), (1, 2, 1, 2)):
            continue
        if any(br.sequence == orbit.sequence and
               _on_branch(br, orbit, float(value), params, Model.from_parameters)
               for br in found):
            continue
        found.append(continue_branch(p, parameter, orbit, start, stop,
                                     max_step=(stop - start) / (num - 1)))
    return found


def _segments(branch: Branch):
    """Runs of consecutive points with the same stability: (stable, points)."""
    runs, current, flag = [], [], None
    for pt in branch.points:
        s = pt.orbit.is_stable
        if flag is None or s == flag:
            current.append(pt)
        else:
            runs.append((flag, current))
            current = [current[-1], pt]
        flag = s
    if current:
        runs.append((flag, current))
    return runs


def plot_branch_diagram(diagram: BranchDiagram, title: str, path: Path, *,
                        force: bool = True) -> None:
    """The four panels of a branch diagram to ``path`` (:func:`~vehicle_passenger.outputs.
    save_figure`; ``force``: replace an existing file, as in a command's own folder)."""
    sweep = diagram.sweep
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), sharex=True)
    (ax_p, ax_v), (ax_re, ax_im) = axes
    brute = diagram.brute
    if brute is not None and brute.values.size:
        ax_p.plot(brute.values, brute.phases, ",", color="tab:gray", alpha=0.8)
        ax_p.plot(brute.values, brute.phases, ".", ms=1.0, color="tab:gray", label="simulation")
        ax_v.plot(brute.values, brute.velocities, ".", ms=1.0, color="tab:gray")
    for branches, color in ((sweep.branches, "k"), (diagram.doubled, "tab:blue"),
                            (diagram.others, "tab:green")):
        for br in branches:
            wall1 = [k for k, w in enumerate(br.sequence.walls) if w == 1]
            for j, (stable, pts) in enumerate(_segments(br)):
                style = "-" if stable else "--"
                lw = 1.6 if stable else 0.9
                vals = np.array([p.value for p in pts])
                for idx in wall1:  # every wall-1 impact of the orbit
                    ph = np.array([p.orbit.phases[idx] for p in pts])
                    ph_jump = np.abs(np.diff(ph)) > math.pi
                    ph = ph.copy()
                    ph[1:][ph_jump] = np.nan
                    ax_p.plot(vals, ph, style, color=color, lw=lw)
                    ax_v.plot(vals, [p.orbit.velocities[idx] for p in pts], style, color=color,
                              lw=lw)
                if color == "tab:green" and j == 0:
                    ax_v.annotate(br.sequence.label, (vals[0], pts[0].orbit.velocities[0]),
                                  fontsize=7, color=color)
                for j in range(2):
                    ax_re.plot(vals, [p.orbit.eigenvalues[j].real for p in pts], style,
                               color=color, lw=lw)
                    ax_im.plot(vals, [p.orbit.eigenvalues[j].imag for p in pts], style,
                               color=color, lw=lw)
    bifs = sweep.bifurcations + [b for br in diagram.doubled for b in br.bifurcations]
    for b in bifs:
        if b.type == "grazing":
            continue
        color, tag = STYLE[b.type]
        ax_re.axvline(b.value, color=color, lw=0.5, alpha=0.5)
        ax_re.annotate(tag, (b.value, 1.0), xycoords=("data", "axes fraction"), fontsize=6,
                       color=color, rotation=90, va="top")
    ax_re.axhline(1.0, color="k", lw=0.4, ls=":")
    ax_re.axhline(-1.0, color="k", lw=0.4, ls=":")
    ax_re.set_ylim(-2.0, 2.0)
    ax_im.set_ylim(-1.2, 1.2)
    ax_p.set_ylim(0, 2 * math.pi)
    ax_p.set_xlim(sweep.start, sweep.stop)
    ax_p.set_ylabel("impact phase ωt_i mod 2π (rad)")
    ax_v.set_ylabel("velocity after wall-1 impact (rad/s)")
    ax_re.set_ylabel("Re λ")
    ax_im.set_ylabel("Im λ")
    for ax, tag in zip(axes.flat, "abcd"):
        ax.set_title(f"({tag})", loc="left", fontsize=10)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel(_label(sweep.parameter))
    fig.suptitle(title + "\nsolid: stable, dashed: unstable; black: period-1 (1-2), blue: "
                 "period-2 (1-2-1-2), green: other sequences; grey dots: simulation",
                 fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, force=force, dpi=110)
    plt.close(fig)


def branch_rows(diagram: BranchDiagram):
    header = ["source", "branch", "sequence", "periods", "value", "phase", "velocity",
              "re_l1", "im_l1", "re_l2", "im_l2", "classification", "bifurcation"]
    rows = []
    for tag, branches in (("continuation", diagram.sweep.branches),
                          ("continuation_doubled", diagram.doubled),
                          ("continuation_other_sequence", diagram.others)):
        for k, br in enumerate(branches):
            seq = "-".join(map(str, br.sequence.walls))
            for pt in br.points:
                o = pt.orbit
                l1, l2 = o.eigenvalues
                rows.append([tag, k, seq, br.sequence.periods, pt.value, o.phase_i,
                             o.velocity_i, l1.real, l1.imag, l2.real, l2.imag, o.classification,
                             ""])
            for b in br.bifurcations:
                o = b.orbit
                l1, l2 = o.eigenvalues
                rows.append([tag, k, seq, br.sequence.periods, b.value, o.phase_i,
                             o.velocity_i, l1.real, l1.imag, l2.real, l2.imag, o.classification,
                             b.type])
    if diagram.brute is not None:
        for v, ph, vel in zip(diagram.brute.values, diagram.brute.phases,
                              diagram.brute.velocities):
            rows.append(["simulation", "", "", "", float(v), float(ph), float(vel), "", "", "",
                         "", "", ""])
    return header, rows


def _branch_figure(name, params, parameter, start, stop, title, out_dir, **kw):
    out_dir = Path(out_dir)
    diagram = compute_branch_diagram(params, parameter, start, stop, **kw)
    png, csv_path = out_dir / f"{name}.png", out_dir / f"{name}.csv"
    plot_branch_diagram(diagram, title, png)
    _write_csv(csv_path, *branch_rows(diagram))
    bifs = diagram.sweep.bifurcations + [b for br in diagram.doubled + diagram.others
                                         for b in br.bifurcations]
    summary = {"bifurcations": [{"type": b.type, "value": b.value,
                                 "sequence": list(b.orbit.sequence.walls),
                                 **({"to": b.detail["to"]} if "to" in b.detail else {})}
                                for b in sorted(bifs, key=lambda b: b.value)]}
    return FigureResult(name, png, csv_path, summary)


def fig2(params: Parameters, out_dir, **kw) -> FigureResult:
    return _branch_figure("fig2", params.replace(seat_damping=0.0), "amplitude", 0.0, 1.0,
                          "Fig. 2: C3 = 0, amplitude swept", out_dir, **kw)


def fig3(params: Parameters, out_dir, **kw) -> FigureResult:
    return _branch_figure("fig3", params.replace(seat_damping=100.0), "amplitude", 0.0, 1.0,
                          "Fig. 3: C3 = 100 N m s/rad, amplitude swept", out_dir, **kw)


def fig4(params: Parameters, out_dir, **kw) -> FigureResult:
    return _branch_figure("fig4", params.replace(amplitude=0.4), "seat_damping", 0.0, 200.0,
                          "Fig. 4: A = 0.4 m, seat damping swept", out_dir, **kw)


# -- Fig. 5 -----------------------------------------------------------------------------------

_CLASS_CODE = {"none": 0, "unstable": 1, "stable_node": 2, "stable_focus": 3}
_CMAP_COLORS = ["white", "#d9d9d9", "#6baed6", "#fd8d3c"]
_CODE_LABELS = ["no period-1 orbit", "unstable only", "stable node", "stable focus"]


def stability_line(params: Parameters, parameter: str, values: np.ndarray, num: int = 200):
    """Code per value of ``parameter``: 0 no period-1 orbit, 1 only unstable ones, 2 a stable
    node, 3 a stable focus (from continuation), and the sweep used."""
    lo, hi = float(values.min()), float(values.max())
    step = (hi - lo) / (num - 1)
    sweep = sweep_period1(params, parameter, lo, hi, num)
    codes = np.zeros(len(values), dtype=int)
    pts = [(pt.value, pt.orbit) for br in sweep.branches for pt in br.points]
    if pts:
        vals = np.array([v for v, _ in pts])
        orbits = [o for _, o in pts]
        for j, a in enumerate(values):
            near = [orbits[k] for k in np.flatnonzero(np.abs(vals - a) <= 1.01 * step)]
            stable = [o for o in near if o.is_stable]
            if stable:
                codes[j] = _CLASS_CODE[stable[0].classification]
            elif near:
                codes[j] = 1
    return codes, sweep


def _stability_row(task) -> np.ndarray:
    params, c3, amplitudes, num = task
    return stability_line(params.replace(seat_damping=c3), "amplitude", amplitudes, num)[0]


def stability_map(params: Parameters, amplitudes: np.ndarray, dampings: np.ndarray,
                  num: int = 200, engine=None, progress: bool = False) -> np.ndarray:
    """:func:`stability_line` along the amplitude for every seat damping (rows); with
    ``engine`` (a :class:`vehicle_passenger.study.engine.Engine`) one task per row on its
    Dask cluster."""
    tasks = [(params, float(c3), np.asarray(amplitudes), num) for c3 in dampings]
    if engine is None:
        return np.array([_stability_row(t) for t in tasks])
    return np.array(engine.map(_stability_row, tasks, name="fig5 map", progress=progress,
                               unit="row"))


def _strip(ax, values, codes, sweep, cmap, xlabel, title):
    ax.pcolormesh(values, [0, 1], np.vstack([codes, codes]), cmap=cmap, vmin=-0.5, vmax=3.5,
                  shading="nearest")
    for b in sweep.bifurcations:
        if b.type in ("saddle_node", "period_doubling", "node_focus"):
            color, t = STYLE[b.type]
            ax.axvline(b.value, color=color, lw=1.0)
            ax.annotate(f"{t} {b.value:.4g}", (b.value, 0.95), fontsize=6, rotation=90,
                        va="top", color=color)
    ax.set_yticks([])
    ax.set_xlabel(xlabel)
    ax.set_title(title, loc="left", fontsize=9)


def fig5(params: Parameters, out_dir, *, n_amplitude: int = 201, n_damping: int = 41,
         engine=None, progress: bool = False, **_) -> FigureResult:
    """The paper's panels (a) along C3 at A = 0.4 m, (b)-(d) along A at C3 = 0, 100, 130, and
    the stability map over the (A, C3) plane they are cuts of (``n_amplitude`` × ``n_damping``
    points; its rows run on ``engine``'s Dask cluster when one is given)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    out_dir = Path(out_dir)
    amplitudes = np.linspace(0.0, 1.0, n_amplitude)
    dampings = np.linspace(0.0, 200.0, n_damping)
    codes = stability_map(params, amplitudes, dampings, engine=engine,
                          progress=progress and engine is not None)
    cmap = ListedColormap(_CMAP_COLORS)
    fig = plt.figure(figsize=(11, 11))
    grid = fig.add_gridspec(3, 2, height_ratios=[1.6, 1, 1])
    ax = fig.add_subplot(grid[0, :])
    ax.pcolormesh(amplitudes, dampings, codes, cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest")
    ax.axvline(0.4, color="k", lw=0.6, ls=":")
    for c3 in (100.0, 130.0):
        ax.axhline(c3, color="k", lw=0.6, ls=":")
    ax.set_xlabel("A (m)")
    ax.set_ylabel("C3 (N m s/rad)")
    ax.set_title("stability of the period-1 orbit over (A, C3); dotted: the cuts (a)-(d)",
                 loc="left", fontsize=9)
    ax.legend(handles=[Patch(color=c, label=label) for c, label in zip(_CMAP_COLORS, _CODE_LABELS)],
              fontsize=7, loc="upper left")
    rows = [["map", float(c3), float(a), int(codes[i, j])] for i, c3 in enumerate(dampings)
            for j, a in enumerate(amplitudes)]
    line_c3 = np.linspace(0.0, 200.0, 401)
    codes_a, sweep_a = stability_line(params.replace(amplitude=0.4), "seat_damping", line_c3)
    _strip(fig.add_subplot(grid[1, 0]), line_c3, codes_a, sweep_a, cmap, "C3 (N m s/rad)",
           "(a) A = 0.4 m")
    rows += [["A=0.4", float(c3), 0.4, int(c)] for c3, c in zip(line_c3, codes_a)]
    for cell, c3, tag in ((grid[1, 1], 0.0, "b"), (grid[2, 0], 100.0, "c"),
                          (grid[2, 1], 130.0, "d")):
        line, sweep = stability_line(params.replace(seat_damping=c3), "amplitude", amplitudes,
                                     300)
        _strip(fig.add_subplot(cell), amplitudes, line, sweep, cmap, "A (m)",
               f"({tag}) C3 = {c3:g} N m s/rad")
        rows += [[f"C3={c3:g}", c3, float(a), int(c)] for a, c in zip(amplitudes, line)]
    fig.suptitle("Fig. 5: stability conditions of the period-1 impact motion", fontsize=10)
    fig.tight_layout()
    png, csv_path = out_dir / "fig5.png", out_dir / "fig5.csv"
    save_figure(fig, png, force=True, dpi=100)
    plt.close(fig)
    _write_csv(csv_path, ["panel", "seat_damping", "amplitude",
                          "code(0 none,1 unstable,2 stable node,3 stable focus)"], rows)
    return FigureResult("fig5", png, csv_path, {})


# -- Figs. 6-11 -------------------------------------------------------------------------------

def settled_orbit(params: Parameters) -> tuple[PeriodicOrbit | None, tuple[float, float, float]]:
    """The periodic motion the simulation settles on from the stable period-1 orbit (or from
    the paper's initial state), and the initial state used."""
    model = Model.from_parameters(params)
    sweep = sweep_period1(params, "amplitude", params.amplitude - 1e-3, params.amplitude + 1e-3,
                          3, seeds=2)
    stable = [pt.orbit for br in sweep.branches for pt in br.points if pt.orbit.is_stable]
    if stable:
        o = solve_sequence(model, stable[0].sequence, stable[0]) or stable[0]
        return o, (o.t_i, params.front_wall_angle, o.velocity_i)
    t0, _, v0 = PAPER_INITIAL_STATE
    found = orbit_from_simulation(model, t0, params.front_wall_angle, v0)
    if found is not None:
        return found, (found.t_i, params.front_wall_angle, found.velocity_i)
    return None, (t0, params.front_wall_angle, v0)


def _motion(params: Parameters, periods: int, samples_per_period: int = 400):
    orbit, (t0, th0, v0) = settled_orbit(params)
    model = Model.from_parameters(params)
    result = simulate(model, t0, th0, v0, periods * params.period)
    times = np.linspace(result.t_start, result.t_end, periods * samples_per_period + 1)
    # Sample just after each impact too, so the velocity jumps are drawn as jumps.
    theta, theta_dot = result.sample(times)
    return orbit, (t0, th0, v0), times, theta, theta_dot, result


def _phase_planes(name, params, amplitudes, title, out_dir):
    out_dir = Path(out_dir)
    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    rows, summary = [], {}
    for ax, a, tag in zip(axes.flat, amplitudes, "abcd"):
        p = params.replace(amplitude=a)
        orbit, start, times, theta, theta_dot, _ = _motion(p, 8)
        jump = np.abs(np.diff(theta_dot)) > 1.0
        td = theta_dot.copy()
        td[1:][jump] = np.nan
        ax.plot(theta, td, "k-", lw=0.9)
        ax.axvline(p.front_wall_angle, color="tab:red", lw=0.6)
        ax.axvline(p.rear_wall_angle, color="tab:red", lw=0.6)
        seq = "-".join(map(str, orbit.sequence.walls)) + f"/{orbit.sequence.periods}" \
            if orbit else "?"
        ax.set_title(f"({tag}) A = {a:g} m, t0 = {start[0]:.4f} s, "
                     f"dΘ/dt(t0) = {start[2]:.4f} rad/s, sequence {seq}", loc="left", fontsize=8)
        ax.set_xlabel("Θ (rad)")
        ax.set_ylabel("dΘ/dt (rad/s)")
        ax.grid(alpha=0.3)
        summary[str(a)] = {"t0": start[0], "velocity0": start[2], "sequence": seq,
                           "classification": orbit.classification if orbit else None}
        rows.extend([a, float(t), float(x), float(y)] for t, x, y in zip(times, theta, theta_dot))
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    png, csv_path = out_dir / f"{name}.png", out_dir / f"{name}.csv"
    save_figure(fig, png, force=True, dpi=100)
    plt.close(fig)
    _write_csv(csv_path, ["amplitude", "time", "theta", "theta_dot"], rows)
    return FigureResult(name, png, csv_path, summary)


def fig6(params: Parameters, out_dir, **_) -> FigureResult:
    return _phase_planes("fig6", params.replace(seat_damping=0.0), (0.1, 0.4, 0.47, 0.8),
                         "Fig. 6: phase planes, C3 = 0 (Θ_r1 = 0.9851 rad)", out_dir)


def fig7(params: Parameters, out_dir, **_) -> FigureResult:
    return _phase_planes("fig7", params.replace(seat_damping=100.0), (0.4, 0.6, 0.7, 0.75),
                         "Fig. 7: phase planes, C3 = 100 N m s/rad", out_dir)


def _time_history(name, params, amplitude, out_dir, number):
    out_dir = Path(out_dir)
    p = params.replace(seat_damping=0.0, amplitude=amplitude)
    orbit, start, times, theta, theta_dot, _ = _motion(p, 5)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    ax1.plot(times, theta, "k-", lw=1.0)
    ax1.axhline(p.front_wall_angle, color="tab:red", lw=0.6)
    ax1.axhline(p.rear_wall_angle, color="tab:red", lw=0.6)
    td = theta_dot.copy()
    td[1:][np.abs(np.diff(theta_dot)) > 1.0] = np.nan
    ax2.plot(times, td, "k-", lw=1.0)
    ax1.set_ylabel("Θ = θ - ψ (rad)")
    ax2.set_ylabel("dΘ/dt (rad/s)")
    ax2.set_xlabel("t (s)")
    ax1.set_title("(a)", loc="left")
    ax2.set_title("(b)", loc="left")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    seq = "-".join(map(str, orbit.sequence.walls)) + f"/{orbit.sequence.periods}" if orbit else "?"
    fig.suptitle(f"Fig. {number}: C3 = 0, A = {amplitude:g} m, t0 = {start[0]:.4f} s, "
                 f"Θ0 = {start[1]:.4f} rad, dΘ/dt(t0) = {start[2]:.4f} rad/s (sequence {seq})",
                 fontsize=10)
    fig.tight_layout()
    png, csv_path = out_dir / f"{name}.png", out_dir / f"{name}.csv"
    save_figure(fig, png, force=True, dpi=100)
    plt.close(fig)
    _write_csv(csv_path, ["time", "theta", "theta_dot"],
               ([float(t), float(x), float(y)] for t, x, y in zip(times, theta, theta_dot)))
    return FigureResult(name, png, csv_path, {"t0": start[0], "velocity0": start[2],
                                              "sequence": seq})


def fig8(params, out_dir, **_):
    return _time_history("fig8", params, 0.1, out_dir, 8)


def fig9(params, out_dir, **_):
    return _time_history("fig9", params, 0.4, out_dir, 9)


def fig10(params, out_dir, **_):
    return _time_history("fig10", params, 0.47, out_dir, 10)


def fig11(params, out_dir, **_):
    return _time_history("fig11", params, 0.8, out_dir, 11)


FIGURES = {f"fig{k}": globals()[f"fig{k}"] for k in range(2, 12)}
