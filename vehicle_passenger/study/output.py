"""Study results as flat rows and Parquet (``pyarrow``, the optional ``study`` extra, imported
only when a file is written or read)."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any, Iterable

from vehicle_passenger.outputs import create_output

from .compute import STABILITY_CLASSES, CaseResult
from .engine import StudyResult

#: Parquet metadata keys: the study file as given, and how the study ran (JSON).
META_STUDY = b"vehicle_passenger.study"
META_RUN = b"vehicle_passenger.run"


def _flatten(prefix: str, value: Any, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}_{k}", v, out)
    elif isinstance(value, (list, tuple)):
        for k, v in enumerate(value):
            _flatten(f"{prefix}_{k}", v, out)
    else:
        out[prefix] = value


def flat_row(case: CaseResult) -> dict[str, Any]:
    """One case as flat columns: ``case``, every parameter, ``error``, ``stability``,
    ``period1_count``, ``orbitK_…`` per period-1 orbit (K from 1; eigenvalues as
    ``orbitK_eigenvalues_n_0`` real and ``_n_1`` imaginary parts) and ``sim_…``."""
    row: dict[str, Any] = {"case": case.index, **case.parameters, "error": case.error,
                           "stability": case.stability, "period1_count": len(case.period1)}
    for k, orbit in enumerate(case.period1, 1):
        _flatten(f"orbit{k}", orbit, row)
    if case.simulation is not None:
        _flatten("sim", case.simulation, row)
    return row


def write_parquet(result: StudyResult, study_text: str, path: str | Path, *,
                  force: bool = False, inputs: Iterable[str | Path] = ()) -> Path:
    """One row per case (missing orbits are nulls), the study file in the metadata; written by
    :func:`vehicle_passenger.outputs.create_output` (no existing file replaced without
    ``force``, no symlink followed, not onto one of ``inputs``, complete or not at all)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = [flat_row(c) for c in result.cases]
    columns: dict[str, list] = {}
    for row in rows:
        for name in row:
            columns.setdefault(name, [])
    table = pa.table({name: [row.get(name) for row in rows] for name in columns}
                     if rows else {"case": pa.array([], pa.int64())})
    run = {"workers": result.workers, "scheduler": result.scheduler,
           "wall_time": result.wall_time, "cases": len(result.cases), "total": result.total,
           "interrupted": result.interrupted}
    table = table.replace_schema_metadata({META_STUDY: study_text.encode(),
                                           META_RUN: json.dumps(run).encode()})
    path = Path(path)
    with create_output(path, force=force, inputs=inputs) as stream:
        pq.write_table(table, stream)
    return path


def class_shares(cases) -> dict[str, float]:
    """Share of the cases in each of :data:`STABILITY_CLASSES`."""
    counts = Counter(c.stability for c in cases)
    n = max(len(cases), 1)
    return {name: counts.get(name, 0) / n for name in STABILITY_CLASSES}


def _short(label: str, most: int = 8) -> str:
    """``2-2-2-…-2/1`` (a chatter of 50 impacts) as ``2-2-2-…(50 impacts)/1``."""
    walls, _, periods = label.partition("/")
    parts = walls.split("-")
    if not periods or len(parts) <= most:
        return label
    return f"{'-'.join(parts[:3])}-…({len(parts)} impacts)/{periods}"


def summary_text(result: StudyResult, out: str | None) -> str:
    n = len(result.cases)
    interrupted = " - interrupted" if result.interrupted else ""
    lines = [f"{n} of {result.total} cases in {result.wall_time:.2f} s on {result.workers} "
             f"worker{'s' if result.workers != 1 else ''} ({result.scheduler}){interrupted}"]
    shares = class_shares(result.cases)
    lines.append("  period-1 stability: " + ", ".join(
        f"{name.replace('_', ' ')} {100 * s:.1f} %" for name, s in shares.items() if s))
    sequences = Counter(_short(c.simulation["sequence"]) for c in result.cases
                        if c.simulation)
    if sequences:
        lines.append("  simulated motion: " + ", ".join(
            f"{seq} {100 * k / n:.1f} %" for seq, k in sequences.most_common(8)))
    errors = [c for c in result.cases if c.error]
    if errors:
        lines.append(f"  {len(errors)} cases in error, first: case {errors[0].index}: "
                     f"{errors[0].error}")
    if out:
        lines.append(f"  written to {out}")
    return "\n".join(lines) + "\n"
