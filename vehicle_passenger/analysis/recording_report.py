"""Analysis of a recording: summary, impact table (CSV) and plots (PNG, matplotlib Agg).

* :func:`summarize` -> a JSON-ready dict: duration, samples per stream, gaps (found in the
  stamps afterwards, and those the recorder marked while recording), impacts per wall,
  the largest impact velocity and energy, the warnings/errors seen on ``/diagnostics``;
* :func:`write_impacts_csv`: one row per impact (time s, wall, velocity before/after rad/s,
  energy J, excitation phase rad);
* plots: Θ and Θ̇ over time with the walls Θ_r1 = asin(a1/L), Θ_r2 = −asin(a2/L) and the
  impacts; the phase plane (Θ, Θ̇) as the paper's Figs. 6–7; impact phase ωt mod 2π and impact
  velocity over time (ω = 2πv/B); diagnostics levels over time.
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehicle_passenger.interfaces import WALL_FRAMES
from vehicle_passenger.model.parameters import Parameters
from vehicle_passenger.model.passenger import FRONT_WALL, REAR_WALL
from vehicle_passenger.monitoring import LEVEL_NAMES, level_name
from vehicle_passenger.outputs import create_output, prepare_output_folder, save_figure
from vehicle_passenger.recording.reader import SAMPLE_STREAMS, Recording

WALL_COLOURS = {WALL_FRAMES[FRONT_WALL]: "tab:red", WALL_FRAMES[REAR_WALL]: "tab:blue"}
#: Streams of the summary's ``samples``: Recording attribute -> topic.
SAMPLE_ATTRIBUTES = {attribute: topic for topic, (attribute, _, _) in SAMPLE_STREAMS.items()}
IMPACTS_CSV = "impacts.csv"
MAX_BACKGROUND_POINTS = 100_000
#: Legends go to the right of the axes, where they hide no data.
OUTSIDE = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0}
PLOT_FILES = {"time_histories": "theta_time_histories.png", "phase_plane": "phase_plane.png",
              "impact_phase": "impact_phase_velocity.png", "diagnostics": "diagnostics_levels.png"}


def recording_start(rec: Recording) -> dict:
    """Where the recording's sample streams start: ``first`` (topic -> first stamp, s) and
    ``late`` (the earliest first stamp if it is not the terrain's sample 0, stamped t = 0 — the
    samples before it are not in the file — else ``None``)."""
    first = {topic: float(getattr(rec, attribute)["t"][0])
             for attribute, topic in SAMPLE_ATTRIBUTES.items() if len(getattr(rec, attribute))}
    late = None
    if first:
        earliest = min(first.values())
        # Sample 0 is stamped 0 exactly; half the nominal interval keeps rounding out of it.
        intervals = [np.diff(getattr(rec, a)["t"][:2]) for a in SAMPLE_ATTRIBUTES
                     if len(getattr(rec, a)) > 1]
        half = 0.5 * float(min((i[0] for i in intervals), default=0.0))
        late = earliest if earliest > half else None
    return {"first": first, "late": late}


@dataclass(frozen=True)
class Analysis:
    """What :func:`analyze` produced: the summary and the files written."""

    summary: dict
    files: dict[str, Path]


def impact_phase(times: np.ndarray, params: Parameters) -> np.ndarray:
    """Excitation phase ωt mod 2π (rad) of the times ``t`` (s), ω = 2πv/B."""
    return np.mod(params.omega * np.asarray(times, dtype=float), 2.0 * math.pi)


def parameters_in_force(rec: Recording, params: Parameters) -> list[dict]:
    """The model parameters in force over the recording: ``params`` from the start, then a new
    entry at each recorded change of a model parameter (``{"from": s, "values": {...}}``;
    ``from`` is the change's log time, i.e. simulation time)."""
    values = params.as_dict()
    out = [{"from": 0.0, "values": dict(values)}]
    for change in rec.parameter_changes:
        if change.name not in values or isinstance(change.value, (bool, str, list)):
            continue  # a node parameter, or not a number (the owner refused it anyway)
        values[change.name] = float(change.value)
        if out[-1]["from"] == change.time:
            out[-1]["values"] = dict(values)
        else:
            out.append({"from": change.time, "values": dict(values)})
    return out


def summarize(rec: Recording, params: Parameters, parameters_source: str) -> dict:
    """The summary document (JSON-ready; also what ``analyze --json`` prints)."""
    impacts = rec.impacts
    per_wall = {name: int(np.count_nonzero(impacts["wall"] == name))
                for name in WALL_FRAMES.values()}
    other = int(len(impacts) - sum(per_wall.values()))
    if other:
        per_wall["other"] = other
    warnings = Counter()  # (status name, level) -> statuses seen
    first_seen: dict[tuple, tuple[float, str]] = {}
    last_seen: dict[tuple, tuple[float, str]] = {}
    for row in rec.diagnostics:
        if row["level"] >= 1:
            key = (str(row["name"]), int(row["level"]))
            warnings[key] += 1
            first_seen.setdefault(key, (float(row["t"]), str(row["message"])))
            last_seen[key] = (float(row["t"]), str(row["message"]))
    return {
        "file": str(rec.path),
        "complete": bool(rec.complete),
        "duration": rec.duration,
        "start": recording_start(rec),
        "topics": rec.counts,
        "samples": {name: int(len(getattr(rec, name))) for name in SAMPLE_ATTRIBUTES},
        "gaps": [{"topic": g.topic, "start": g.start, "end": g.end, "missing": g.missing}
                 for g in rec.gaps],
        "missing_samples": int(sum(g.missing for g in rec.gaps)),
        "marked_gaps": [{"topic": g.topic, "start": g.start, "end": g.end, "missing": g.missing}
                        for g in rec.marked_gaps],
        "missing_sequence": {name: t.missing_sequence for name, t in rec.topics.items()
                             if t.missing_sequence},
        "impacts": {
            "total": int(len(impacts)),
            "per_wall": per_wall,
            "max_velocity": (float(np.max(np.abs(impacts["velocity_before"])))
                             if len(impacts) else None),
            "max_energy": float(np.max(impacts["energy"])) if len(impacts) else None,
        },
        "warnings": [{"name": key[0], "level": level_name(key[1]),
                      "count": count, "first_time": first_seen[key][0],
                      "first_message": first_seen[key][1], "last_time": last_seen[key][0],
                      "last_message": last_seen[key][1]}
                     for key, count in sorted(warnings.items(),
                                              key=lambda kv: first_seen[kv[0]][0])],
        "orbit_messages": len(rec.orbits),
        "problems": list(rec.problems),
        "parameter_changes": [{"time": c.time, "node": c.node, "name": c.name,
                               "value": c.value} for c in rec.parameter_changes],
        "parameters_in_force": parameters_in_force(rec, params),
        "parameters": {"source": parameters_source, "bar_length": params.bar_length,
                       "front_wall": params.front_wall, "rear_wall": params.rear_wall,
                       "front_wall_angle": params.front_wall_angle,
                       "rear_wall_angle": params.rear_wall_angle, "omega": params.omega},
    }


def write_impacts_csv(rec: Recording, params: Parameters, path: Path) -> None:
    """The impact table: time_s, wall, velocity_before_rad_s, velocity_after_rad_s, energy_J,
    phase_rad (ωt mod 2π)."""
    phases = impact_phase(rec.impacts["time"], params)
    with create_output(path, force=True, inputs=[rec.path], text=True) as stream:
        out = csv.writer(stream)
        out.writerow(["time_s", "wall", "velocity_before_rad_s", "velocity_after_rad_s",
                      "energy_J", "phase_rad"])
        for row, phase in zip(rec.impacts, phases):
            out.writerow([repr(float(row["time"])), str(row["wall"]),
                          repr(float(row["velocity_before"])), repr(float(row["velocity_after"])),
                          repr(float(row["energy"])), repr(float(phase))])


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _walls(ax, params: Parameters, horizontal: bool) -> None:
    line = ax.axhline if horizontal else ax.axvline
    line(params.front_wall_angle, color=WALL_COLOURS[WALL_FRAMES[FRONT_WALL]], ls="--", lw=1,
         label=f"front wall $\\Theta_{{r1}}$ = {params.front_wall_angle:.3f} rad")
    line(params.rear_wall_angle, color=WALL_COLOURS[WALL_FRAMES[REAR_WALL]], ls="--", lw=1,
         label=f"rear wall $\\Theta_{{r2}}$ = {params.rear_wall_angle:.3f} rad")


def _impact_angle(rec: Recording, params: Parameters) -> np.ndarray:
    return np.where(rec.impacts["wall"] == "front_wall", params.front_wall_angle,
                    params.rear_wall_angle)


def plot_time_histories(rec: Recording, params: Parameters, path: Path) -> None:
    plt = _pyplot()
    p = rec.passenger
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(11, 6), constrained_layout=True)
    top.plot(p["t"], p["Theta"], lw=0.7, color="black", label=r"$\Theta$")
    _walls(top, params, horizontal=True)
    bottom.plot(p["t"], p["dTheta"], lw=0.7, color="black", label="$\\dot\\Theta$")
    for wall, colour in WALL_COLOURS.items():
        hits = rec.impacts[rec.impacts["wall"] == wall]
        if len(hits):
            top.plot(hits["time"], _impact_angle(rec, params)[rec.impacts["wall"] == wall], "o",
                     ms=3, color=colour, label=f"impacts, {wall.replace('_', ' ')}")
            bottom.plot(hits["time"], hits["velocity_before"], "v", ms=3, color=colour,
                        label=f"$\\dot\\Theta$ before, {wall.replace('_', ' ')}")
            bottom.plot(hits["time"], hits["velocity_after"], "^", ms=3, color=colour,
                        mfc="none", label=f"$\\dot\\Theta$ after, {wall.replace('_', ' ')}")
    top.set_ylabel(r"$\Theta$ (rad)")
    bottom.set_ylabel("$\\dot\\Theta$ (rad/s)")
    bottom.set_xlabel("simulation time t (s)")
    top.set_title(f"Passenger relative angle — {rec.path.name}")
    top.legend(**OUTSIDE, fontsize=7)
    bottom.legend(**OUTSIDE, fontsize=7)
    _save(fig, path, rec.path)
    plt.close(fig)


def plot_phase_plane(rec: Recording, params: Parameters, path: Path) -> None:
    plt = _pyplot()
    p = rec.passenger
    fig, ax = plt.subplots(figsize=(9, 6), constrained_layout=True)
    n = len(p)
    tail = n - max(1, n // 10) if n else 0
    # The grey background trajectory is drawn from at most ~MAX_BACKGROUND_POINTS samples.
    stride = max(1, (tail + 1) // MAX_BACKGROUND_POINTS)
    ax.plot(p["Theta"][:tail + 1:stride], p["dTheta"][:tail + 1:stride], lw=0.4, color="0.7",
            label="trajectory" + (f" (every {stride}th sample)" if stride > 1 else ""))
    ax.plot(p["Theta"][tail:], p["dTheta"][tail:], lw=0.9, color="black",
            label="last 10 % of the recording")
    _walls(ax, params, horizontal=False)
    for wall, colour in WALL_COLOURS.items():
        mask = rec.impacts["wall"] == wall
        if np.any(mask):
            angle = _impact_angle(rec, params)[mask]
            ax.plot(angle, rec.impacts["velocity_before"][mask], "v", ms=4, color=colour,
                    label=f"before impact, {wall.replace('_', ' ')}")
            ax.plot(angle, rec.impacts["velocity_after"][mask], "^", ms=4, color=colour,
                    mfc="none", label=f"after impact, {wall.replace('_', ' ')}")
    ax.set_xlabel(r"$\Theta$ (rad)")
    ax.set_ylabel("$\\dot\\Theta$ (rad/s)")
    ax.set_title(r"Phase plane ($\Theta$, $\dot\Theta$) (cf. the paper's Figs. 6–7)")
    ax.legend(**OUTSIDE, fontsize=7)
    _save(fig, path, rec.path)
    plt.close(fig)


def plot_impact_phase(rec: Recording, params: Parameters, path: Path) -> None:
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(11, 6), constrained_layout=True)
    phases = impact_phase(rec.impacts["time"], params)
    for wall, colour in WALL_COLOURS.items():
        mask = rec.impacts["wall"] == wall
        label = wall.replace("_", " ")
        top.plot(rec.impacts["time"][mask], phases[mask], ".", ms=4, color=colour, label=label)
        bottom.plot(rec.impacts["time"][mask], rec.impacts["velocity_before"][mask], ".", ms=4,
                    color=colour, label=f"{label}: $\\dot\\Theta$ before")
    top.set_ylim(0, 2 * math.pi)
    top.set_yticks([0, math.pi / 2, math.pi, 3 * math.pi / 2, 2 * math.pi],
                   ["0", "π/2", "π", "3π/2", "2π"])
    top.set_ylabel("impact phase ωt mod 2π (rad)")
    bottom.set_ylabel("impact velocity $\\dot\\Theta^-$ (rad/s)")
    bottom.set_xlabel("simulation time t (s)")
    top.set_title(f"Impacts: phase (ω = {params.omega:.4g} rad/s) and velocity")
    if len(rec.impacts):
        top.legend(**OUTSIDE, fontsize=7)
        bottom.legend(**OUTSIDE, fontsize=7)
    else:
        top.text(0.5, 0.5, "no impacts recorded", transform=top.transAxes, ha="center")
    _save(fig, path, rec.path)
    plt.close(fig)


def plot_diagnostics(rec: Recording, path: Path) -> None:
    plt = _pyplot()
    d = rec.diagnostics
    names = sorted(set(str(n) for n in d["name"]))
    fig, ax = plt.subplots(figsize=(10, 1.5 + 0.5 * max(1, len(names))), constrained_layout=True)
    colours = {0: "tab:green", 1: "tab:orange", 2: "tab:red", 3: "tab:gray"}
    for k, name in enumerate(names):
        rows = d[d["name"] == name]
        for level, colour in colours.items():
            sel = rows[rows["level"] == level]
            if len(sel):
                ax.plot(sel["t"], np.full(len(sel), k) + 0.12 * (level - 1), "s", ms=4,
                        color=colour, label=LEVEL_NAMES[level])
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    if unique:
        ax.legend(unique.values(), unique.keys(), **OUTSIDE, fontsize=7)
    else:
        ax.text(0.5, 0.5, "no diagnostics recorded", transform=ax.transAxes, ha="center")
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.set_ylim(-0.6, max(1, len(names)) - 0.4)
    ax.set_xlabel("simulation time of receipt (s)")
    ax.set_title("Diagnostics levels (OK / WARN / ERROR / STALE) per status")
    _save(fig, path, rec.path)
    plt.close(fig)


def unreadable(rec: Recording) -> str | None:
    """Why ``rec`` is no recording at all (not MCAP, empty: nothing to analyse), or None.  A
    truncated recording with readable topics is analysed, with a note."""
    if rec.topics or rec.complete:
        return None
    return "; ".join(rec.problems) or f"{rec.path}: no MCAP records found"


def _save(fig, path: Path, source: Path) -> None:
    """One plot of the command's own into its output folder: replaced atomically, never
    through a symlink, never onto the recording itself (:mod:`vehicle_passenger.outputs`)."""
    save_figure(fig, path, force=True, inputs=[source], dpi=110)


def analyze(rec: Recording, params: Parameters, out_dir: str | Path,
            parameters_source: str = "given") -> Analysis:
    """Write the CSV and the plots into ``out_dir`` (created) and return the summary; files of
    those names already there are replaced."""
    out = prepare_output_folder(out_dir)
    files = {"impacts_csv": out / IMPACTS_CSV}
    write_impacts_csv(rec, params, files["impacts_csv"])
    for key, name in PLOT_FILES.items():
        files[key] = out / name
    plot_time_histories(rec, params, files["time_histories"])
    plot_phase_plane(rec, params, files["phase_plane"])
    plot_impact_phase(rec, params, files["impact_phase"])
    plot_diagnostics(rec, files["diagnostics"])
    summary = summarize(rec, params, parameters_source)
    summary["outputs"] = {key: str(path) for key, path in files.items()}
    return Analysis(summary, files)


def _gap_lines(label: str, gaps: list[dict], most: int = 10) -> list[str]:
    """The text of a list of gaps: a count line, then up to ``most`` of them."""
    if not gaps:
        return [f"{label}: none"]
    lines = [f"{label}: {len(gaps)} ({sum(g['missing'] for g in gaps)} samples missing)"]
    lines += [f"  {g['topic']}: {g['start']:.6f} s -> {g['end']:.6f} s ({g['missing']} missing)"
              for g in gaps[:most]]
    if len(gaps) > most:
        lines.append(f"  ... and {len(gaps) - most} more")
    return lines


def summary_text(summary: dict) -> str:
    """The summary in words (what ``analyze`` prints without ``--json``)."""
    lines = [f"recording: {summary['file']} "
             f"({'complete' if summary['complete'] else 'truncated: recovered what was readable'})",
             f"duration: {summary['duration']:.3f} s of simulation time"]
    late = summary["start"]["late"]
    if late is not None:
        lines.append(f"starts at t = {late:.3f} s: samples before it are not in the file (the "
                     "recorder started after the terrain's first sample)")
    lines.append("samples: " + ", ".join(f"{topic} {count}"
                                         for topic, count in summary["topics"].items()))
    lines += _gap_lines("gaps", summary["gaps"])
    lines += _gap_lines("gaps marked by the recorder", summary["marked_gaps"])
    for topic, missing in summary["missing_sequence"].items():
        lines.append(f"lost: {topic}: {missing} messages missing from the sequence numbers")
    imp = summary["impacts"]
    walls = ", ".join(f"{k} {v}" for k, v in imp["per_wall"].items())
    if imp["total"]:
        lines.append(f"impacts: {imp['total']} ({walls}); max velocity "
                     f"{imp['max_velocity']:.6g} rad/s; max energy {imp['max_energy']:.6g} J")
    else:
        lines.append("impacts: none")
    if summary["warnings"]:
        lines.append("warnings seen:")
        for w in summary["warnings"]:
            lines.append(f"  {w['level']} {w['name']}: x{w['count']} from {w['first_time']:.3f} s "
                         f"({w['first_message']}) to {w['last_time']:.3f} s "
                         f"({w['last_message']})")
    else:
        lines.append("warnings seen: none")
    for problem in summary["problems"]:
        lines.append(f"note: {problem}")
    lines.append(f"parameters: from {summary['parameters']['source']}")
    for c in summary["parameter_changes"]:
        lines.append(f"  t = {c['time']:.3f} s: {c['node']} set {c['name']} = {c['value']!r}")
    if "outputs" in summary:
        lines.append("wrote: " + ", ".join(summary["outputs"].values()))
    return "\n".join(lines)
