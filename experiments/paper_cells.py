"""Every printed cell of Tables 2, 3 and 5 beside ours, marked fitted or predicted (issue 12).

A cell is *fitted* when ``python -m experiments.calibrate`` chose one of the paper's open
values to match it (:data:`FITTED`), *predicted* otherwise. Our values are the harness' means
over the held-out road seeds, so a fitted random-road cell need not match exactly: the fit
used the calibration seeds (``experiments.calibrate.CALIBRATION_ROAD_SEEDS``), and the
10 s run's heave RMS varies by ±40 % from road to road. The goals of issue 12 are
:data:`FITTED_TOLERANCE_PCT`, :data:`PREDICTED_TOLERANCE_PCT` and :data:`ADVANTAGE_TOLERANCE_PP`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from . import paper_values as pv
from .report import Cell, Table
from .tables import QUANTITIES, Results, label

FITTED_TOLERANCE_PCT = 5.0
PREDICTED_TOLERANCE_PCT = 20.0
ADVANTAGE_TOLERANCE_PP = 10.0
"""MADRC's further reduction over ADRC, percentage points of passive, per channel."""

FITTED: frozenset[tuple[str, str, str, str]] = frozenset(
    {("Table 2", q, "", c) for q in QUANTITIES for c in ("passive", "adrc")}
    | {("Table 5", q, side, "passive") for q in ("pitch", "roll")
       for side in ("one_side", "two_sides")}
    | {("Table 3", "heave", "", "conventional")})
"""(table, quantity, column, controller) of the cells the calibration fitted (fits 1–4)."""


@dataclass(frozen=True)
class PaperCell:
    """One printed number and ours: RMS (Table 2) or peak-to-peak (Tables 3, 5)."""

    table: str
    quantity: str
    column: str
    controller: str
    paper: float
    ours: float

    @property
    def unit(self) -> str:
        return pv.QUANTITY_UNITS[self.quantity]

    @property
    def role(self) -> str:
        key = (self.table, self.quantity, self.column, self.controller)
        return "fitted" if key in FITTED else "predicted"

    @property
    def difference_pct(self) -> float:
        return 100.0 * (self.ours / self.paper - 1.0)

    @property
    def within_goal(self) -> bool:
        tol = FITTED_TOLERANCE_PCT if self.role == "fitted" else PREDICTED_TOLERANCE_PCT
        return abs(self.difference_pct) <= tol


def paper_cells(res: Results) -> list[PaperCell]:
    """Every printed attitude cell of Tables 2, 3, 5 with our mean (display units)."""
    out = [PaperCell("Table 2", q, "", c, v, res.mean("paper_random", c, f"{q}_rms"))
           for (q, c), v in pv.TABLE2_RMS.items()]
    out += [PaperCell("Table 3", q, "", c, v, res.mean("paper_sine", c, f"{q}_p2p"))
            for (q, c), v in pv.TABLE3_P2P.items()]
    out += [PaperCell("Table 5", q, side, c, v, res.mean(pv.TABLE5_CASES[side], c,
                                                           f"{q}_p2p"))
            for (q, side, c), v in pv.TABLE5_P2P.items()]
    return out


def madrc_advantage_pp(res: Results) -> dict[str, tuple[float, float]]:
    """Per channel (ours, paper): MADRC's reduction minus ADRC's [points of passive]."""
    out = {}
    for q in QUANTITIES:
        ref = res.mean("paper_random", "passive", f"{q}_rms")
        ours = 100.0 * (res.mean("paper_random", "adrc", f"{q}_rms")
                        - res.mean("paper_random", "madrc", f"{q}_rms")) / ref
        out[q] = (ours, pv.TABLE2_MADRC_OVER_ADRC_PP[q])
    return out


def reproduction_table(res: Results) -> Table:
    """One row per printed cell: paper, ours, difference, fitted or predicted, goal met."""
    rows: list[tuple[Cell, ...]] = []
    for c in paper_cells(res):
        rows.append((c.table, f"{c.quantity} {c.column.replace('_', ' ')}".strip(),
                     label(c.controller), c.unit, c.paper, c.ours, c.difference_pct, c.role,
                     "yes" if c.within_goal else "no"))
    for q, (ours, paper) in madrc_advantage_pp(res).items():
        rows.append(("Table 2 text", f"{q} MADRC - ADRC", "MADRC vs ADRC", "pp", paper, ours,
                     None, "predicted",
                     "yes" if abs(ours - paper) <= ADVANTAGE_TOLERANCE_PP else "no"))
    n = len(res.summaries("paper_random", "passive"))
    tally = goal_tally(res)
    return Table("reproduction_cells",
                 f"Every printed cell of Tables 2, 3 and 5: paper, ours (random road: mean over "
                 f"{n} held-out seeds), fitted or predicted",
                 ("table", "quantity", "controller", "unit", "paper", "ours",
                  "ours - paper [%]", "role", "within goal"), tuple(rows),
                 notes=(f"Goals (issue 12): fitted cells within {FITTED_TOLERANCE_PCT:g} %, "
                        f"predicted within {PREDICTED_TOLERANCE_PCT:g} %, MADRC's advantage "
                        f"over ADRC within {ADVANTAGE_TOLERANCE_PP:g} pp per channel.",
                        "Met: " + ", ".join(f"{k} {a}/{b}" for k, (a, b) in tally.items()) + ".",
                        "Fitted cells were fitted on the calibration road seeds "
                        "(experiments/calibrate.py); the values here are on the held-out "
                        "seeds, so random-road cells scatter by the road-to-road spread.",
                        "Angles in degrees (errata 22); heave in mm."))


def goal_tally(res: Results) -> dict[str, tuple[int, int]]:
    """(met, total) for fitted cells, predicted cells and the three advantages."""
    cells = paper_cells(res)
    fitted = [c for c in cells if c.role == "fitted"]
    predicted = [c for c in cells if c.role == "predicted"]
    adv = madrc_advantage_pp(res)
    return {"fitted": (sum(c.within_goal for c in fitted), len(fitted)),
            "predicted": (sum(c.within_goal for c in predicted), len(predicted)),
            "advantage": (sum(abs(o - p) <= ADVANTAGE_TOLERANCE_PP for o, p in adv.values()),
                          len(adv))}


def plot_ours_vs_paper(res: Results, path: Path) -> Path:
    """Log-log scatter of ours against the paper, fitted and predicted cells marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = paper_cells(res)
    fig, ax = plt.subplots(figsize=(6.4, 5.6), layout="constrained")
    markers = {"Table 2": "o", "Table 3": "s", "Table 5": "^"}
    colours = {"fitted": "tab:blue", "predicted": "tab:red"}
    for c in cells:
        ax.scatter(c.paper, c.ours, marker=markers[c.table], color=colours[c.role], s=36,
                   alpha=0.85, edgecolors="none")
    lo = 0.5 * min(min(c.paper, c.ours) for c in cells)
    hi = 2.0 * max(max(c.paper, c.ours) for c in cells)
    ax.plot([lo, hi], [lo, hi], color="0.3", lw=1.0)
    for f, ls in ((1 + PREDICTED_TOLERANCE_PCT / 100, ":"),
                  (1 + FITTED_TOLERANCE_PCT / 100, "--")):
        ax.plot([lo, hi], [lo * f, hi * f], color="0.6", lw=0.8, ls=ls)
        ax.plot([lo, hi], [lo / f, hi / f], color="0.6", lw=0.8, ls=ls)
    ax.set(xscale="log", yscale="log", xlim=(lo, hi), ylim=(lo, hi),
           xlabel="paper (mm or deg)", ylabel="ours (mm or deg)",
           title="Tables 2, 3, 5: ours against the paper")
    handles = [ax.scatter([], [], marker=m, color="0.4", label=t) for t, m in markers.items()]
    handles += [ax.scatter([], [], marker="o", color=col, label=r) for r, col in colours.items()]
    ax.legend(handles=handles, loc="upper left", frameon=False, fontsize=8,
              title="dashed ±5 %, dotted ±20 %", title_fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
