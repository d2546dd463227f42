"""The ``study`` plot: the stability map over the first two grid parameters (the class of
each grid point, as the paper's Fig. 5; with more axes or a population, the share of the
point's cases with a stable period-1 orbit) and the share of all cases in each class."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

from vehicle_passenger.outputs import save_figure

from .compute import STABILITY_CLASSES
from .engine import StudyResult
from .output import class_shares
from .spec import Study

COLORS = {"none": "white", "unstable": "#d9d9d9", "stable_node": "#6baed6",
          "stable_focus": "#fd8d3c", "error": "#d62728"}


def grid_map(result: StudyResult, study: Study) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                         np.ndarray] | None:
    """``(x, y, code, stable_share)`` over the first two grid axes (code: index in
    :data:`STABILITY_CLASSES` when each point has one case, else -1), None without two
    axes."""
    if len(study.grid) < 2:
        return None
    (nx, xs), (ny, ys) = study.grid[0], study.grid[1]
    code = np.full((len(ys), len(xs)), -1)
    stable = np.zeros((len(ys), len(xs)))
    count = np.zeros((len(ys), len(xs)))
    ix = {v: k for k, v in enumerate(xs)}
    iy = {v: k for k, v in enumerate(ys)}
    first = len(study.cases)  # the grid cases follow the explicit ones
    for case in result.cases:
        if case.index < first:
            continue
        j, i = ix.get(case.parameters[nx]), iy.get(case.parameters[ny])
        if i is None or j is None:
            continue
        count[i, j] += 1
        stable[i, j] += case.stability in ("stable_node", "stable_focus")
        code[i, j] = STABILITY_CLASSES.index(case.stability)
    single = len(study.grid) == 2 and study.sample is None
    with np.errstate(invalid="ignore"):
        share = np.where(count > 0, stable / np.maximum(count, 1), np.nan)
    return np.array(xs), np.array(ys), (code if single else np.full_like(code, -1)), share


def population_groups(result: StudyResult, study: Study) -> list[tuple[str, dict]]:
    """Class shares of all cases, or, for a grid with a population, of the population at each
    value of the first grid axis."""
    if not (study.grid and study.sample):
        return [("all cases", class_shares(result.cases))]
    name, values = study.grid[0]
    first = len(study.cases)
    return [(f"{name}\n= {v:g}", class_shares([c for c in result.cases if c.index >= first
                                                and c.parameters[name] == v]))
            for v in values]


def plot_study(result: StudyResult, study: Study, path: str | Path, *, force: bool = False,
               inputs: Iterable[str | Path] = ()) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    path = Path(path)
    gm = grid_map(result, study)
    fig, axes = plt.subplots(1, 2 if gm is not None else 1, figsize=(12 if gm else 6, 4.8),
                             squeeze=False)
    if gm is not None:
        ax = axes[0, 0]
        xs, ys, code, share = gm
        (nx, _), (ny, _) = study.grid[0], study.grid[1]
        if (code >= 0).any():
            cmap = ListedColormap([COLORS[c] for c in STABILITY_CLASSES])
            ax.pcolormesh(xs, ys, np.ma.masked_less(code, 0), cmap=cmap, vmin=-0.5,
                          vmax=len(STABILITY_CLASSES) - 0.5, shading="nearest")
            ax.legend(handles=[Patch(facecolor=COLORS[c], edgecolor="k", label=c.replace("_", " "))
                               for c in STABILITY_CLASSES], fontsize=7, loc="upper left")
            ax.set_title("period-1 stability", loc="left", fontsize=9)
        else:
            mesh = ax.pcolormesh(xs, ys, share, cmap="viridis", vmin=0, vmax=1,
                                 shading="nearest")
            fig.colorbar(mesh, ax=ax, label="share with a stable period-1 orbit")
            ax.set_title("share of cases with a stable period-1 orbit", loc="left", fontsize=9)
        ax.set_xlabel(nx)
        ax.set_ylabel(ny)
    ax = axes[0, -1]
    groups = population_groups(result, study)
    bottom = np.zeros(len(groups))
    for name in STABILITY_CLASSES:
        heights = np.array([100 * shares[name] for _, shares in groups])
        ax.bar(range(len(groups)), heights, bottom=bottom, color=COLORS[name], edgecolor="k",
               label=name.replace("_", " "))
        bottom += heights
    ax.set_xticks(range(len(groups)), [label for label, _ in groups], fontsize=8)
    ax.set_ylabel("% of cases")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_title(f"{len(result.cases)} cases by period-1 class", loc="left", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, force=force, inputs=inputs, dpi=100)
    plt.close(fig)
    return Path(path)
