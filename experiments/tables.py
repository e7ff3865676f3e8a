"""Build the report's tables from task results (pure: numbers in, :class:`Table` out).

Our numbers sit beside the paper's (:mod:`experiments.paper_values`) with the differences.
Random-road values are the mean (± sample std) over road seeds; reductions are computed from
the means, as a reader would from the table. Display units: mm, deg, kN, kW, %.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from . import paper_values as pv
from .cases import AGENT_KEY, CASES, CONTROLLER_LABELS, TaskResult
from .metrics import METRIC_BY_KEY, percent_reduction
from .report import Cell, Table

QUANTITIES = ("heave", "pitch", "roll")
MAIN = "main"
SENS = "sensitivity"


@dataclass(frozen=True)
class Results:
    """All task results keyed by (group, case, controller, variant), and run facts."""

    by_key: Mapping[tuple[str, str, str, str], TaskResult]
    controllers: tuple[str, ...]
    seeds: tuple[int, ...]
    agent_note: str = ""

    def summaries(self, case: str, controller: str, group: str = MAIN,
                  variant: str = "") -> tuple[dict[str, float], ...]:
        return self.by_key[(group, case, controller, variant)].summaries

    def has(self, case: str, controller: str, group: str = MAIN, variant: str = "") -> bool:
        return (group, case, controller, variant) in self.by_key

    def values(self, case: str, controller: str, metric: str, group: str = MAIN,
               variant: str = "") -> np.ndarray:
        """Per-seed values of ``metric`` in display units."""
        f = METRIC_BY_KEY[metric].factor
        return np.array([s[metric] * f for s in self.summaries(case, controller, group,
                                                               variant)])

    def mean(self, case: str, controller: str, metric: str, group: str = MAIN,
             variant: str = "") -> float:
        return float(np.mean(self.values(case, controller, metric, group, variant)))

    def std(self, case: str, controller: str, metric: str, group: str = MAIN,
            variant: str = "") -> float:
        v = self.values(case, controller, metric, group, variant)
        return float(v.std(ddof=1)) if v.size > 1 else 0.0


NEGLIGIBLE = 1e-9
"""A reference below this (in display units: mm, deg) is treated as zero: no % is given
(e.g. the roll of a perfectly symmetric two-sided obstacle)."""


def _pct(value: float, reference: float) -> float | None:
    """The paper's improvement [%], or None when the reference is negligible."""
    return None if abs(reference) < NEGLIGIBLE else percent_reduction(value, reference)


def label(controller: str) -> str:
    return CONTROLLER_LABELS.get(controller, controller)


def _unit(q: str) -> str:
    return pv.QUANTITY_UNITS[q]


REFERENCES = ("preview_lqr", AGENT_KEY, "oracle_lq")
"""Rows every paper table gets after the paper's controllers, where they were run."""


def _with_agent(res: Results, rows: Sequence[str]) -> list[str]:
    """The paper's ``rows`` and then the references that ran (preview-LQR, agent, oracle)."""
    return [*rows, *(r for r in REFERENCES if r in res.controllers and r not in rows)]


def cost_j(res: Results, case: str, controller: str, group: str = MAIN,
           variant: str = "") -> float:
    """J = Σ_c mean RMS_c / mean passive RMS_c (the tables' definition: from the means)."""
    return sum(res.mean(case, controller, f"{q}_rms", group, variant)
               / res.mean(case, "passive", f"{q}_rms", group, variant) for q in QUANTITIES)


def gap_closed_pct(res: Results, case: str, controller: str) -> float | None:
    """(J_MADRC − J_x) / (J_MADRC − J_oracle) [%], None without the oracle's row."""
    if not res.has(case, "oracle_lq") or not res.has(case, "madrc"):
        return None
    jm, jo = cost_j(res, case, "madrc"), cost_j(res, case, "oracle_lq")
    if not jm - jo > 0:
        return None
    return 100.0 * (jm - cost_j(res, case, controller)) / (jm - jo)


def table2(res: Results, stroke_limit_m: float | None = None) -> Table:
    """RMS on the random road: passive, ADRC, MADRC (+ agent), ours vs the paper; with
    ``stroke_limit_m`` [m] a note counts the episodes that crossed a physical limit."""
    case = "paper_random"
    n = len(res.summaries(case, "passive"))
    rows: list[tuple[Cell, ...]] = []
    for q in QUANTITIES:
        m = f"{q}_rms"
        ref = res.mean(case, "passive", m)
        for c in _with_agent(res, ("passive", "adrc", "madrc")):
            ours = res.mean(case, c, m)
            paper = pv.TABLE2_RMS.get((q, c))
            red = None if c == "passive" else _pct(ours, ref)
            p_red = pv.TABLE2_REDUCTION_PCT.get((q, c))
            rows.append((q, _unit(q), label(c), ours, res.std(case, c, m), red, paper, p_red,
                         None if paper is None else ours - paper))
    return Table("table2_rms_random_road",
                 f"Table 2: RMS attitude, random road 10 km/h + sinusoidal spray "
                 f"(mean ± std over {n} road seeds)",
                 ("quantity", "unit", "controller", "ours", "ours std",
                  "ours reduction vs passive [%]", "paper", "paper reduction [%]",
                  "ours - paper"), tuple(rows),
                 notes=("Angles in degrees (errata 22). Reductions from the means.",
                        "Flow 0-120 L/s, not L/min (errata 13).",
                        *_limit_notes(res, case, ("passive", "adrc", "madrc"),
                                      stroke_limit_m)))


def _limit_notes(res: Results, case: str, controllers: Sequence[str],
                 stroke_limit_m: float | None) -> tuple[str, ...]:
    if stroke_limit_m is None:
        return ()
    out = []
    for c in controllers:
        runs = res.summaries(case, c)
        k = sum(limits_crossed(x, stroke_limit_m) for x in runs)
        if k:
            out.append(f"{label(c)}: {k} of {len(runs)} episodes crossed the bump stop "
                       f"(±{1e3 * stroke_limit_m:g} mm) or lifted a wheel; the linear model "
                       "runs on through it.")
    return tuple(out)


def table2_text(res: Results) -> Table:
    """The text after Table 2: MADRC's further reduction over ADRC, in points of passive."""
    case = "paper_random"
    rows = []
    for q in QUANTITIES:
        m = f"{q}_rms"
        ref = res.mean(case, "passive", m)
        ours = 100.0 * (res.mean(case, "adrc", m) - res.mean(case, "madrc", m)) / ref
        paper = pv.TABLE2_MADRC_OVER_ADRC_PP[q]
        rows.append((q, ours, paper, ours - paper))
    return Table("table2_madrc_over_adrc", "Table 2 text: MADRC reduction minus ADRC reduction "
                 "(percentage points of passive, errata 21)",
                 ("quantity", "ours [pp]", "paper [pp]", "ours - paper [pp]"), tuple(rows))


def _p2p_comparison(res: Results, key: str, title: str, case_of: Mapping[str, str],
                    quantities: Sequence[str], reference: str, others: Sequence[str],
                    paper_p2p: Mapping[tuple[str, ...], float],
                    paper_diff: Mapping[tuple[str, ...], float],
                    paper_pct: Mapping[tuple[str, ...], float], notes: tuple[str, ...]) -> Table:
    rows: list[tuple[Cell, ...]] = []
    for q in quantities:
        for col, case in case_of.items():
            ref = res.mean(case, reference, f"{q}_p2p")
            pk = (q,) if col == "" else (q, col)
            for c in (reference, *_with_agent(res, others)):
                ours = res.mean(case, c, f"{q}_p2p")
                paper = paper_p2p.get((*pk, c))
                is_ref = c == reference
                diff = None if is_ref else ref - ours
                pct = None if is_ref else _pct(ours, ref)
                p_diff = None if is_ref or c == AGENT_KEY else paper_diff.get(pk)
                p_pct = None if is_ref or c == AGENT_KEY else paper_pct.get(pk)
                rows.append((q, _unit(q), *((col,) if col else ()), label(c), ours, paper,
                             None if paper is None else ours - paper, diff, p_diff, pct, p_pct))
    case_col = ("case",) if "" not in case_of else ()
    return Table(key, title, ("quantity", "unit", *case_col, "controller", "ours p2p",
                              "paper p2p", "ours - paper", f"ours difference vs {reference}",
                              "paper difference", "ours improvement [%]",
                              "paper improvement [%]"), tuple(rows), notes=notes)


def table3(res: Results) -> Table:
    """Peak-to-peak on the sinusoidal road: conventional-model ADRC vs integrated MADRC."""
    return _p2p_comparison(
        res, "table3_p2p_sine_road", "Table 3: peak-to-peak attitude, sinusoidal road "
        "(conventional model vs integrated MADRC)", {"": "paper_sine"}, QUANTITIES,
        "conventional", ("madrc",), pv.TABLE3_P2P,
        {(q,): v for q, v in pv.TABLE3_DIFFERENCE.items()},
        {(q,): v for q, v in pv.TABLE3_IMPROVEMENT_PCT.items()},
        ("Paper's 'integrated model' row = MADRC; 'conventional model' = ADRC designed "
         "without boom and spray (baselines.registry).",))


def table5(res: Results) -> Table:
    """Peak-to-peak pitch and roll over the triangular obstacle: passive vs MADRC."""
    return _p2p_comparison(
        res, "table5_p2p_obstacle", "Table 5: peak-to-peak pitch and roll, triangular "
        "obstacle at 3.2 km/h (passive vs integrated MADRC)", pv.TABLE5_CASES,
        ("pitch", "roll"), "passive", ("madrc",), pv.TABLE5_P2P, pv.TABLE5_DIFFERENCE,
        pv.TABLE5_IMPROVEMENT_PCT,
        ("The paper's Table 5 is a test on the real JP32G; here it is its simulated twin.",
         *_settle_notes(),
         "Paper roll two-sides difference printed 0.08; its rows give 0.09 (errata 21)."))


ALL_METRICS: tuple[str, ...] = ("heave_rms", "pitch_rms", "roll_rms", "heave_p2p", "pitch_p2p",
                                "roll_p2p", "stroke_max_abs", "tyre_force_min", "force_rms",
                                "force_peak", "power_mean", "power_peak")


def limits_crossed(summary: dict[str, float], stroke_limit_m: float) -> bool:
    """True if the suspension passed its bump stop or a tyre lost contact (load < 0)."""
    return summary["stroke_max_abs"] > stroke_limit_m or summary["tyre_force_min"] < 0.0


def all_controllers(res: Results, stroke_limit_m: float) -> Table:
    """Every controller on every case: attitude, stroke, actuator force and power, and how
    many episodes crossed a physical limit (``stroke_limit_m`` [m] or a negative tyre load)."""
    rows: list[tuple[Cell, ...]] = []
    with_oracle = "oracle_lq" in res.controllers
    for case in CASES:
        if not res.has(case, "passive"):
            continue
        passive = {q: res.mean(case, "passive", f"{q}_rms") for q in QUANTITIES}
        for c in res.controllers:
            if not res.has(case, c):
                continue
            vals = [res.mean(case, c, m) for m in ALL_METRICS]
            cost = sum(res.mean(case, c, f"{q}_rms") / passive[q] for q in QUANTITIES)
            crossed = sum(limits_crossed(x, stroke_limit_m) for x in res.summaries(case, c))
            gap = (gap_closed_pct(res, case, c),) if with_oracle else ()
            rows.append((case, label(c), len(res.summaries(case, c)), *vals, cost, *gap,
                         crossed))
    cols = tuple(f"{METRIC_BY_KEY[m].label} [{METRIC_BY_KEY[m].display_unit}]"
                 for m in ALL_METRICS)
    return Table("all_controllers", "All controllers on all cases (means over seeds)",
                 ("case", "controller", "seeds", *cols, "cost J [-]",
                  *(("gap closed [%]",) if with_oracle else ()), "limit crossed"),
                 tuple(rows), notes=(
                     f"limit crossed: episodes whose stroke passed the bump stop "
                     f"(±{1e3 * stroke_limit_m:g} mm) or with a tyre load < 0; the linear "
                     "model runs on, as in the paper's 10 s simulations (no termination).",
                     "J = sum over heave, pitch, roll of RMS / passive RMS (passive = 3).",
                     "gap closed = (J_MADRC - J) / (J_MADRC - J_oracle): the share of the way "
                     "from MADRC to the clairvoyant optimum at MADRC's force RMS "
                     "(experiments/oracle_rows.py; the oracle knows the future road and jet).",
                     "Power = mean / peak over time of sum_i |U_i * stroke rate_i| at the "
                     "control rate; stroke max = largest |stroke| of the 6 struts."))


def sensitivity(res: Results,
                sweeps: Sequence[tuple[str, str, Sequence[tuple[str, float]]]]) -> Table:
    """MADRC-over-ADRC RMS reduction per swept parameter value.

    ``sweeps``: (sweep key, parameter label, [(variant name, value in the label's unit)]).
    Columns: for each quantity the
    reduction of MADRC against ADRC [%] and in points of passive [pp], and J of both."""
    rows: list[tuple[Cell, ...]] = []
    case = "paper_random"
    for key, param, variants in sweeps:
        for var, x in variants:
            cells: list[Cell] = [param, float(x)]
            rms = {c: {q: res.mean(case, c, f"{q}_rms", SENS, var) for q in QUANTITIES}
                   for c in ("passive", "adrc", "madrc")}
            for q in QUANTITIES:
                cells.append(_pct(rms["madrc"][q], rms["adrc"][q]))
            for q in QUANTITIES:
                cells.append(100.0 * (rms["adrc"][q] - rms["madrc"][q]) / rms["passive"][q])
            for c in ("adrc", "madrc"):
                cells.append(sum(rms[c][q] / rms["passive"][q] for q in QUANTITIES))
            for c in ("adrc", "madrc"):
                cells.append(max(res.values(case, c, "force_peak", SENS, var)))
            rows.append((key, *cells))
    n = len(res.by_key[next(k for k in res.by_key if k[0] == SENS)].summaries) if rows else 0
    return Table("sensitivity", f"Sensitivity of the MADRC-over-ADRC advantage (random road, "
                 f"{n} seeds)", ("sweep", "parameter", "value",
                                 *(f"{q} MADRC vs ADRC [%]" for q in QUANTITIES),
                                 *(f"{q} gain [pp of passive]" for q in QUANTITIES),
                                 "J ADRC", "J MADRC", "ADRC force peak [kN]",
                                 "MADRC force peak [kN]"), tuple(rows),
                 notes=("Positive = MADRC lower than ADRC. Force peak = largest over the seeds; "
                        "at the actuator limit the advantage is lost to saturation.",))


def _settle_notes() -> tuple[str, ...]:
    """Say from when the obstacle cases' metrics are taken, if not from the start."""
    return tuple(f"{c}: metrics from t = {CASES[c].settle_s:g} s (start-up left out)."
                 for c in pv.TABLE5_CASES.values() if CASES[c].settle_s > 0.0)
