"""Tables, heatmap and JSON of the robustness suite (pure: runs in, files out)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from . import report
from .cases import CONTROLLER_LABELS
from .conditions import CONDITIONS, env_kwargs_of
from .oracle_front import gap_closed
from .oracle_rows import ORACLE_KEY
from .robustness import Cell, Run, cells

STROKE_LIMIT_M = 0.15
"""The env's bump-stop travel (truck_env.physics.params.VehicleParams.stroke_limit_m) [m]."""


def _label(name: str) -> str:
    return CONTROLLER_LABELS.get(name, f"agent {name}")


def table(runs: Sequence[Run]) -> report.Table:
    """One row per (condition, controller): J, force, ratios to MADRC with interval, wins."""
    rows = []
    cs = cells(runs, STROKE_LIMIT_M)
    bound = oracle_j(cs)
    for c in cs:
        lo, hi = c.interval()
        jm = float(c.j_madrc.mean())
        gap = (100.0 * gap_closed(float(c.j.mean()), jm, bound[c.condition])
               if c.condition in bound and jm > bound[c.condition] else "")
        rows.append((CONDITIONS[c.condition].label, _label(c.controller), c.j.size,
                     float(c.j.mean()), float(np.sqrt(np.mean(c.force_rms_n ** 2))) / 1e3,
                     c.ratio, lo, hi, f"{c.wins}/{c.j.size}", c.force_ratio, gap, c.crossed))
    n = len({r.seed for r in runs})
    gap_note = (("gap closed [%]: 100 (J_MADRC − J) / (J_MADRC − J_oracle), the oracle priced "
                 "at MADRC's force or above, so the share is at or below the one against the "
                 "optimum at MADRC's force; above 100 % a controller uses more force than that "
                 "and beats that optimum. Blank where the oracle is no bound: an actuator lag "
                 "or sensor errors (lag, noise, bias, delay, everything).",) if bound else ())
    return report.Table(
        "robustness", f"Robustness suite: J and force against MADRC on {n} held-out roads",
        ("condition", "controller", "roads", "J", "force RMS [kN]", "J / J_MADRC",
         "95% low", "95% high", "roads better than MADRC", "force / MADRC", "gap closed [%]",
         "limit crossed"),
        tuple(rows),
        notes=("J = sum over heave, pitch, roll of RMS / passive RMS on the same road in the "
               "same condition (passive = 3).", *gap_note,
               "J / J_MADRC: ratio of the mean J; interval: paired bootstrap over the roads "
               "(2000 resamples). Force: RMS over the roads of each road's force RMS.",
               f"limit crossed: episodes past the bump stop (±{1e3 * STROKE_LIMIT_M:g} mm) or "
               "with a tyre load < 0 (the linear model runs on).",
               *(f"{c.label}: {c.note}" for c in CONDITIONS.values() if c.note)))


def oracle_j(cs: Sequence[Cell]) -> dict[str, float]:
    """Mean oracle J per condition where the suite ran it (``--oracle``)."""
    return {c.condition: float(c.j.mean()) for c in cs if c.controller == ORACLE_KEY}


def matrix(runs: Sequence[Run]) -> report.Table:
    """Compact view for the README: per condition (rows) and controller (columns) the ratio
    J / J_MADRC with the roads won, and the force ratio."""
    cs = cells(runs, STROKE_LIMIT_M)
    ctrls = [c for c in dict.fromkeys(c.controller for c in cs) if c not in ("passive",
                                                                              "madrc")]
    by = {(c.condition, c.controller): c for c in cs}
    rows = []
    for cond in dict.fromkeys(c.condition for c in cs):
        m = by[(cond, "madrc")]
        row: list[report.Cell] = [CONDITIONS[cond].label, float(m.j.mean())]
        for name in ctrls:
            c = by.get((cond, name))
            row.append("" if c is None else f"{c.ratio:.2f} ({c.wins}/{c.j.size}), "
                                            f"F x{c.force_ratio:.2f}")
        rows.append(tuple(row))
    n = len({r.seed for r in runs})
    return report.Table("robustness_matrix",
                        f"Robustness: J / J_MADRC (roads better than MADRC of {n}), force RMS "
                        "/ MADRC's", ("condition", "J MADRC", *(_label(c) for c in ctrls)),
                        tuple(rows),
                        notes=("Below 1: better than MADRC. The full table with intervals: "
                               "robustness.md; python -m experiments.robustness.",))


def text(runs: Sequence[Run]) -> str:
    return report.to_text(table(runs))


def heatmap(runs: Sequence[Run], path: Path) -> Path:
    """J / J_MADRC per controller (rows) and condition (columns), log colour scale around 1
    (blue: better than MADRC), each cell annotated with the ratio and the roads won."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    cs = cells(runs, STROKE_LIMIT_M)
    conds = list(dict.fromkeys(c.condition for c in cs))
    ctrls = [c for c in dict.fromkeys(c.controller for c in cs) if c != "passive"]
    grid = np.full((len(ctrls), len(conds)), np.nan)
    notes = {}
    for c in cs:
        if c.controller in ctrls:
            i, j = ctrls.index(c.controller), conds.index(c.condition)
            grid[i, j] = c.ratio
            notes[i, j] = f"{c.ratio:.2f}\n{c.wins}/{c.j.size}"
    span = max(2.0, float(np.nanmax(np.abs(np.log(grid)))) if np.isfinite(grid).any() else 2.0)
    # at least 5 x 3 in: room for the labels and the colour bar on a grid of a few cells
    fig, ax = plt.subplots(figsize=(max(5.0, 1.0 + 0.62 * len(conds)),
                                    max(3.0, 1.4 + 0.5 * len(ctrls))),
                           layout="constrained")
    im = ax.imshow(grid, cmap="RdBu_r", norm=LogNorm(math.exp(-span), math.exp(span)),
                   aspect="auto")
    for (i, j), s in notes.items():
        ax.text(j, i, s, ha="center", va="center", fontsize=6.5)
    ax.set_xticks(range(len(conds)), [CONDITIONS[c].label for c in conds], rotation=50,
                  ha="right", fontsize=8)
    ax.set_yticks(range(len(ctrls)), [_label(c) for c in ctrls], fontsize=8)
    ax.set_title("J / J_MADRC (below 1: better than MADRC; roads won below)", fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.8, label="J / J_MADRC")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def document(runs: Sequence[Run], facts: dict[str, Any]) -> dict[str, Any]:
    """Everything as JSON: conditions with their env kwargs, per-road J and force, facts."""
    conds = {r.condition for r in runs}
    return {
        "run": facts,
        "conditions": [{**asdict(c), "env_kwargs_resolved": env_kwargs_of(c)}
                       for c in CONDITIONS.values() if c.name in conds],
        "table": report.table_as_records(table(runs)),
        "cells": [{"condition": c.condition, "controller": c.controller,
                   "J_per_road": c.j.tolist(), "force_rms_n_per_road": c.force_rms_n.tolist(),
                   "J_madrc_per_road": c.j_madrc.tolist(), "ratio": c.ratio,
                   "interval_95": list(c.interval()), "wins": c.wins, "crossed": c.crossed}
                  for c in cells(runs, STROKE_LIMIT_M)],
        "runs": [asdict(r) for r in runs],
    }


def write(runs: Sequence[Run], facts: dict[str, Any], out: Path,
          figure: bool = True) -> list[Path]:
    """``robustness.{md,csv,json}`` and (with matplotlib) ``robustness.png`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    paths = report.write_table(table(runs), out) + report.write_table(matrix(runs), out)
    paths.append(report.write_json(document(runs, facts), out / "robustness.json"))
    if figure:
        paths.append(heatmap(runs, out / "robustness.png"))
    return paths


__all__ = ["Cell", "document", "heatmap", "matrix", "table", "text", "write"]
