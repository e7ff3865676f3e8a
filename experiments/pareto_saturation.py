"""Does the force limit bind for the oracle on the paper's cases? (``experiments.pareto``).

For each case on one road seed: the oracle (baselines.oracle_lq) over a sweep of force prices
and at the price of MADRC's force RMS, how often its plan sits at the 25 kN limit and when,
with MADRC's J beside it. The table ``pareto_saturation`` of ``python -m experiments.pareto``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .metrics import N_TO_KN
from .oracle_front import per_seed_j, price_for_force, run_oracle_prices
from .tables import QUANTITIES

SATURATION_CASES = ("paper_random", "paper_sine", "bump_one_side", "bump_two_sides")
SATURATION_PRICES_PER_KN = (1.0, 0.3, 0.1, 0.03, 0.01)
MAX_EXTENSIONS = 4
"""Tenfold cheaper prices tried at most when MADRC's force RMS lies above the traced ones."""


def saturation_check(seed: int = 0, prices: Sequence[float] = SATURATION_PRICES_PER_KN
                     ) -> Any:
    """Whether the force limit binds for the oracle on each paper case (the harness's first
    seed): the sweep plus the price at MADRC's force RMS, with MADRC's J beside it."""
    from .batch import Slot
    from .cases import collect, run_slots
    from .report import Table

    rows = []
    for case in SATURATION_CASES:
        got = collect([run_slots([Slot(("sat", case, c, ""), seed, case)
                                  for c in ("passive", "madrc")])])
        passive = got["sat", case, "passive", ""].summaries[0]
        madrc = got["sat", case, "madrc", ""].summaries[0]
        den = [passive[f"{q}_rms"] for q in QUANTITIES]
        runs = run_oracle_prices([seed], sorted(prices, reverse=True), scenario=case)
        lam = min(prices)
        for _ in range(MAX_EXTENSIONS):  # MADRC above the traced forces: cheaper force
            if max(r.force_rms_n[0] for r in runs) >= madrc["force_rms"]:
                break
            lam /= 10.0
            runs += run_oracle_prices([seed], [lam], scenario=case)
        runs += run_oracle_prices([seed], [price_for_force(runs, madrc["force_rms"])],
                                  scenario=case)
        for r in runs:
            sol, dt = r.plans[0].solution, r.trajectories[0].dt_s / r.plans[0].every
            hit = np.flatnonzero(np.any(sol.active != 0, axis=1))
            when = f"{dt * hit[0]:.3f}-{dt * (hit[-1] + 1):.3f}" if hit.size else ""
            rows.append((case, r.force_price_per_kn, r.j[0], N_TO_KN * r.force_rms_n[0],
                         N_TO_KN * sol.peak_force_n, sol.n_active, when,
                         per_seed_j(madrc, den), N_TO_KN * madrc["force_rms"], sol.solve_s))
    return Table("pareto_saturation", f"Does the 25 kN limit bind for the oracle? (seed {seed}; "
                 "the last row per case is at MADRC's force RMS)",
                 ("case", "force price [1/kN]", "J oracle [-]", "force RMS [kN]",
                  "force peak [kN]", "strut-steps at the limit", "at the limit during [s]",
                  "J MADRC [-]", "MADRC force RMS [kN]", "plan time [s]"), tuple(rows),
                 digits=4)
