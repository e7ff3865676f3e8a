"""Fit the values the paper leaves open to the paper's own cells (issue 12).

``python -m experiments.calibrate [--seeds N] [--out FILE] [--write]``

Four least-squares fits, each on as few printed cells as possible, in log-ratio residuals
``log(ours / paper)`` (so every cell counts by its relative error):

1. **plant inputs of the random road** — road rms elevation, spray maximum, spray period — on
   Table 2's *passive* column (heave, pitch, roll RMS): 3 values, 3 cells;
2. **the obstacle test** — obstacle height and length, spray maximum during the test — on
   Table 5's *passive* rows (pitch and roll peak-to-peak, one and two sides): 3 values, 4 cells
   (the spray period is fit 1's);
3. **the controllers' bandwidths** — ω_c per channel, shared by ADRC and MADRC as in the paper,
   observer ω_o = 6 ω_c — on Table 2's *ADRC* column: 3 values, 3 cells.

4. **the sine road's amplitude** on Table 3's conventional-model heave peak-to-peak: 1 value,
   1 cell. Table 3 has no passive column, and a sine road's response is proportional to its
   amplitude, so an amplitude fitted to nothing would make every Table 3 heave cell arbitrary;
   the wavelength stays assumed (5 m, 0.56 Hz at 10 km/h).

Every other cell (MADRC in Tables 2, 3 and 5, the rest of Table 3) is then a prediction,
reported by ``python -m experiments.reproduce_paper`` on the held-out road seeds. The random
road uses its own calibration seeds (:data:`CALIBRATION_ROAD_SEEDS`), disjoint from the
held-out seeds the tables report and from the agents' validation and training seeds.

``--write`` stores the values in ``truck_env/physics/data/paper_calibration.json`` (the defaults of
the scenarios and of the ADRC-family gains); ``--out`` writes the fits' report as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from truck_env.physics.calibration import DATA_FILE, PaperCalibration

from . import paper_values
from .batch import Slot
from .cases import run_slots

CALIBRATION_ROAD_SEEDS: tuple[int, ...] = tuple(range(600_000, 600_128))
"""Random-road seeds of the fits (128: a 10 s run's RMS varies so much from road to road
that means over 16–32 seeds differ by up to ±10 %): below the training range
(agents.seeds.RESERVED_SEED_HIGH), disjoint from the held-out seeds 0–15 and the validation
seeds 500000–500015."""
OBSERVER_RATIO = 6.0
"""ω_o / ω_c, held at the project's design rule (baselines.gains), not fitted."""
SINE_WAVELENGTH_M = 5.0
"""Table 3 road wavelength [m], assumed (0.56 Hz at 10 km/h, between the body modes)."""
QUANTITY_SI_TO_TABLE = {"heave": 1e3, "pitch": 180.0 / math.pi, "roll": 180.0 / math.pi}
"""SI (m, rad) to the paper's units (mm, deg)."""


@dataclass(frozen=True)
class Parameter:
    """One fitted value: name, unit, starting point and bounds (searched in log space)."""

    name: str
    unit: str
    start: float
    low: float
    high: float


@dataclass(frozen=True)
class FitResult:
    """What one fit found: values, the cells it used with paper and ours, its cost."""

    name: str
    values: dict[str, float]
    cells: list[dict[str, Any]]
    n_evaluations: int
    wall_time_s: float

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "values": self.values, "cells": self.cells,
                "n_evaluations": self.n_evaluations, "wall_time_s": self.wall_time_s}


def mean_metrics(case: str, controller: str, seeds: Sequence[int],
                 scenario_kwargs: dict[str, Any],
                 controller_kwargs: dict[str, Any] | None = None) -> dict[str, float]:
    """Mean over ``seeds`` of every metric of one (case, controller) [SI]."""
    slots = [Slot(("calibration", case, controller, ""), int(s), case,
                  tuple(sorted(scenario_kwargs.items())),
                  tuple(sorted((controller_kwargs or {}).items()))) for s in seeds]
    res = run_slots(slots)
    keys = res.slots[0].summary.keys()
    return {k: float(np.mean([r.summary[k] for r in res.slots])) for k in keys}


def _fit(name: str, params: Sequence[Parameter],
         cells: Sequence[tuple[str, str, str, float]],
         model: Callable[[dict[str, float]], list[float]]) -> FitResult:
    """Least squares of log(ours/paper) over ``cells`` (label, table, metric, paper value)."""
    t0 = time.perf_counter()
    paper = np.array([c[3] for c in cells])
    count = [0]

    def values(z: np.ndarray) -> dict[str, float]:
        return {p.name: float(math.exp(v)) for p, v in zip(params, z, strict=True)}

    def residual(z: np.ndarray) -> np.ndarray:
        count[0] += 1
        return np.log(np.asarray(model(values(z))) / paper)

    z0 = np.log([p.start for p in params])
    lo, hi = np.log([p.low for p in params]), np.log([p.high for p in params])
    sol = least_squares(residual, z0, bounds=(lo, hi), diff_step=1e-3, xtol=1e-6,
                        ftol=1e-10, gtol=1e-10)
    best = values(sol.x)
    ours = model(best)
    rows = [{"cell": label, "table": table, "metric": metric, "paper": p, "ours": o,
             "difference_pct": 100.0 * (o / p - 1.0), "role": "fitted"}
            for (label, table, metric, p), o in zip(cells, ours, strict=True)]
    return FitResult(name, best, rows, count[0], time.perf_counter() - t0)


def _table2_cells(controller: str) -> list[tuple[str, str, str, float]]:
    return [(f"{q} RMS {controller}", "Table 2", f"{q}_rms",
             paper_values.TABLE2_RMS[(q, controller)]) for q in ("heave", "pitch", "roll")]


def _in_table_units(m: dict[str, float], metric: str) -> float:
    return m[metric] * QUANTITY_SI_TO_TABLE[metric.split("_")[0]]


def fit_plant_inputs(seeds: Sequence[int]) -> FitResult:
    """Fit 1: road rms, spray maximum and period on Table 2's passive column."""
    params = (Parameter("road_rms_m", "m", 4.78e-3, 5e-4, 5e-2),
              Parameter("max_flow_lps", "L/s", 60.0, 5.0, 300.0),
              Parameter("flow_period_s", "s", 4.0, 0.5, 40.0))
    cells = _table2_cells("passive")

    def model(v: dict[str, float]) -> list[float]:
        m = mean_metrics("paper_random", "passive", seeds, v)
        return [_in_table_units(m, c[2]) for c in cells]

    return _fit("plant inputs on Table 2, passive", params, cells, model)


def fit_obstacle(flow_period_s: float) -> FitResult:
    """Fit 2: obstacle height, length and the test's spray maximum on Table 5's passive rows."""
    params = (Parameter("height_m", "m", 0.08, 0.005, 0.4),
              Parameter("length_m", "m", 0.5, 0.1, 10.0),
              Parameter("max_flow_lps", "L/s", 45.0, 1.0, 300.0))
    cells = [(f"{q} p2p {side} passive", "Table 5", f"{q}_p2p",
              paper_values.TABLE5_P2P[(q, side, "passive")])
             for side in ("one_side", "two_sides") for q in ("pitch", "roll")]

    def model(v: dict[str, float]) -> list[float]:
        out = []
        for side in ("one_side", "two_sides"):
            m = mean_metrics(paper_values.TABLE5_CASES[side], "passive", (0,),
                             {**v, "flow_period_s": flow_period_s})
            out += [_in_table_units(m, "pitch_p2p"), _in_table_units(m, "roll_p2p")]
        return out

    return _fit("obstacle test on Table 5, passive", params, cells, model)


def fit_bandwidths(plant: dict[str, float], seeds: Sequence[int]) -> FitResult:
    """Fit 3: ω_c per channel (ω_o = 6 ω_c) on Table 2's ADRC column, the plant of fit 1."""
    params = tuple(Parameter(f"controller_bandwidth_{ch}_rad_s", "rad/s", 3.0, 0.2, 30.0)
                   for ch in ("heave", "pitch", "roll"))
    cells = _table2_cells("adrc")

    def model(v: dict[str, float]) -> list[float]:
        wc = tuple(v[p.name] for p in params)
        gains = {"controller_bandwidth_rad_s": wc,
                 "observer_bandwidth_rad_s": tuple(OBSERVER_RATIO * w for w in wc)}
        m = mean_metrics("paper_random", "adrc", seeds, plant, gains)
        return [_in_table_units(m, c[2]) for c in cells]

    return _fit("controller bandwidths on Table 2, ADRC", params, cells, model)


def fit_sine_amplitude(plant: dict[str, float], bandwidths: tuple[float, float, float]
                       ) -> FitResult:
    """Fit 4: the sine road's amplitude on Table 3's conventional-model heave cell (Table 3 has
    no passive column; the wavelength stays at :data:`SINE_WAVELENGTH_M`)."""
    params = (Parameter("amplitude_m", "m", 0.02, 1e-3, 0.2),)
    cells = [("heave p2p conventional", "Table 3", "heave_p2p",
              paper_values.TABLE3_P2P[("heave", "conventional")])]
    gains = {"controller_bandwidth_rad_s": bandwidths,
             "observer_bandwidth_rad_s": tuple(OBSERVER_RATIO * w for w in bandwidths)}

    def model(v: dict[str, float]) -> list[float]:
        kw = {"amplitude_m": v["amplitude_m"], "wavelength_m": SINE_WAVELENGTH_M,
              "max_flow_lps": plant["max_flow_lps"], "flow_period_s": plant["flow_period_s"]}
        m = mean_metrics("paper_sine", "conventional", (0,), kw, gains)
        return [_in_table_units(m, "heave_p2p")]

    return _fit("sine-road amplitude on Table 3, conventional heave", params, cells, model)


def calibrate(seeds: Sequence[int] = CALIBRATION_ROAD_SEEDS,
              echo: Callable[[str], None] | None = None
              ) -> tuple[PaperCalibration, list[FitResult]]:
    """All three fits from their starting points; the calibration and the fits' reports."""
    say = echo or (lambda _msg: None)
    say(f"fit 1/4: plant inputs on Table 2's passive column ({len(seeds)} road seeds)")
    plant = fit_plant_inputs(seeds)
    say("fit 2/4: obstacle on Table 5's passive rows")
    bump = fit_obstacle(plant.values["flow_period_s"])
    say("fit 3/4: ADRC bandwidths on Table 2's ADRC column")
    bw = fit_bandwidths(plant.values, seeds)
    wc = tuple(bw.values[f"controller_bandwidth_{ch}_rad_s"] for ch in ("heave", "pitch",
                                                                         "roll"))
    say("fit 4/4: sine-road amplitude on Table 3's conventional heave")
    sine = fit_sine_amplitude(plant.values, wc)
    cal = PaperCalibration(
        road_rms_m=plant.values["road_rms_m"], max_flow_lps=plant.values["max_flow_lps"],
        flow_period_s=plant.values["flow_period_s"], bump_height_m=bump.values["height_m"],
        bump_length_m=bump.values["length_m"], bump_max_flow_lps=bump.values["max_flow_lps"],
        controller_bandwidth_rad_s=wc, observer_ratio=OBSERVER_RATIO,
        sine_amplitude_m=sine.values["amplitude_m"], sine_wavelength_m=SINE_WAVELENGTH_M)
    return cal, [plant, bump, bw, sine]


def provenance(seeds: Sequence[int], fits: Sequence[FitResult]) -> dict[str, Any]:
    """How the values were made (stored beside them in the data file)."""
    return {
        "command": "python -m experiments.calibrate --write",
        "road_seeds": [int(seeds[0]), int(seeds[-1]), len(seeds)],
        "residual": "log(ours / paper) per cell, scipy.optimize.least_squares in log space",
        "not_fitted": {"observer_ratio": "design rule omega_o = 6 omega_c (baselines.gains)",
                       "sine_wavelength_m": "assumed 5 m (0.56 Hz at 10 km/h)"},
        "fits": [f.as_dict() for f in fits],
    }


def write_data_file(cal: PaperCalibration, prov: dict[str, Any], path: Path = DATA_FILE) -> None:
    """The data file the defaults read (values rounded to 6 significant digits)."""
    values = {k: ([float(f"{x:.6g}") for x in v] if isinstance(v, list) else float(f"{v:.6g}"))
              for k, v in cal.as_dict().items()}
    path.write_text(json.dumps({"values": values, "provenance": prov}, indent=2) + "\n",
                    encoding="utf-8")


def format_fits(fits: Sequence[FitResult]) -> str:
    lines = []
    for f in fits:
        lines.append(f"{f.name}: " + ", ".join(f"{k} = {v:.4g}" for k, v in f.values.items())
                     + f"  ({f.n_evaluations} evaluations, {f.wall_time_s:.1f} s)")
        for c in f.cells:
            lines.append(f"    {c['cell']:<28} paper {c['paper']:8.4g}  ours {c['ours']:8.4g}"
                         f"  ({c['difference_pct']:+.1f} %)")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.calibrate",
                                description="Fit the paper's open values to its tables.")
    p.add_argument("--seeds", type=int, default=len(CALIBRATION_ROAD_SEEDS),
                   help=f"calibration road seeds to use, 1..{len(CALIBRATION_ROAD_SEEDS)} "
                        f"(default all, from {CALIBRATION_ROAD_SEEDS[0]})")
    p.add_argument("--out", type=Path, default=None, help="write the fits' report (JSON)")
    p.add_argument("--write", action="store_true",
                   help=f"store the values as the defaults ({DATA_FILE.name})")
    args = p.parse_args(argv)
    if not 1 <= args.seeds <= len(CALIBRATION_ROAD_SEEDS):
        p.error(f"--seeds = {args.seeds}: allowed 1..{len(CALIBRATION_ROAD_SEEDS)}")
    seeds = CALIBRATION_ROAD_SEEDS[:args.seeds]
    cal, fits = calibrate(seeds, echo=lambda m: print(m, file=sys.stderr, flush=True))
    print(format_fits(fits))
    prov = provenance(seeds, fits)
    if args.out is not None:
        args.out.write_text(json.dumps({"values": cal.as_dict(), "provenance": prov},
                                       indent=2) + "\n", encoding="utf-8")
    if args.write:
        write_data_file(cal, prov)
        print(f"written to {DATA_FILE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
