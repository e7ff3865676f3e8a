"""The clairvoyant oracle's rows in the harness tables, at MADRC's force (issue 11.4).

For each paper case the oracle (``baselines.oracle_lq``: the finite-horizon LQ optimum with the
episode's road and jet known in advance, force-limited) is priced so that its force RMS is at
least MADRC's: :data:`BRACKET_PRICES_PER_KN` (cheapened tenfold while none reaches it) on the
case's first :data:`BRACKET_SEEDS` seed give force RMS against price, and the oracle runs on
every seed of the case at the dearest price whose force was at least :data:`FORCE_MARGIN`
times MADRC's. Since the front's J falls with the force, its J is then at or below the optimum
at MADRC's force, so the gap closed computed with it is conservative (at or below the true
share). Its summaries enter the tables under the key ``"oracle_lq"`` like any
controller's, so every metric of every table is computed the same way; the gap closed by a
controller x is ``(J_MADRC − J_x) / (J_MADRC − J_oracle)``
(:func:`experiments.oracle_front.gap_closed`).

What it is: a reference computed on the nominal linear plant with the future known; at its
own force RMS no causal controller can have a lower J + λ·F on the same episode (its plan
minimises that), so its J is the attainable optimum at that force; the table reports its force
RMS beside MADRC's.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .cases import CASES, TaskResult
from .metrics import summarise

ORACLE_KEY = "oracle_lq"
BRACKET_PRICES_PER_KN = (3.0, 1.0, 0.3)
"""Force prices λ [1/kN] tried first: from ≈0.3 to ≈1.2 kN of force RMS on paper_random."""
BRACKET_SEEDS = 1
FORCE_MARGIN = 1.05
"""The bracket seed's force must exceed MADRC's mean by this factor (seeds differ)."""
MAX_CHEAPENINGS = 3


def oracle_at_force(seeds: Sequence[int], madrc_force_rms_n: float, scenario: str,
                    env_kwargs: Mapping[str, Any] | None = None,
                    scenario_kwargs: Mapping[str, Any] | None = None) -> tuple[Any, float, list]:
    """The oracle on ``seeds`` at the dearest bracket price whose force on the first seed(s)
    reaches :data:`FORCE_MARGIN` × MADRC's, cheapened tenfold while its mean force over all
    ``seeds`` stays below MADRC's: its ``OracleRun``, that price [1/kN] and the bracket
    (``OracleRun`` per price tried on the first seed)."""
    from .oracle_front import run_oracle_prices

    kw = {"env_kwargs": env_kwargs, "scenario_kwargs": scenario_kwargs}
    first = list(seeds[:BRACKET_SEEDS])
    bracket = run_oracle_prices(first, BRACKET_PRICES_PER_KN, scenario, **kw)
    need = FORCE_MARGIN * madrc_force_rms_n
    for _ in range(MAX_CHEAPENINGS):
        if any(r.point.force_rms_n >= need for r in bracket):
            break
        cheapest = min(r.force_price_per_kn for r in bracket)
        bracket += run_oracle_prices(first, [0.1 * cheapest], scenario, **kw)
    enough = [r for r in bracket if r.point.force_rms_n >= need]
    lam = max(r.force_price_per_kn for r in (enough or bracket))
    run = run_oracle_prices(list(seeds), [lam], scenario, **kw)[0]
    # the bracket's seed can mislead (20 km/h: 1.0/kN gave 0.92 x MADRC's force over 16 roads):
    # cheapen until the force over every seed reaches MADRC's, so J_oracle stays a bound there
    for _ in range(MAX_CHEAPENINGS):
        if run.point.force_rms_n >= madrc_force_rms_n:
            break
        lam *= 0.1
        run = run_oracle_prices(list(seeds), [lam], scenario, **kw)[0]
    return run, lam, bracket


def oracle_case(case: str, seeds: Sequence[int], madrc_force_rms_n: float,
                group: str = "main") -> tuple[TaskResult, dict[str, Any]]:
    """The oracle on one case at MADRC's force: its TaskResult and how it was priced."""
    t0 = time.perf_counter()
    run, lam, bracket = oracle_at_force(seeds, madrc_force_rms_n, CASES[case].scenario)
    sums = tuple(summarise(t, CASES[case].settle_s) for t in run.trajectories)
    task = TaskResult((group, case, ORACLE_KEY, ""), tuple(int(s) for s in seeds), sums,
                      tuple(t.terminated for t in run.trajectories),
                      tuple(t.reason for t in run.trajectories), run.trajectories[0])
    facts = {"case": case, "force_price_per_kn": lam, "madrc_force_rms_n": madrc_force_rms_n,
             "oracle_force_rms_n": float(np.mean([s["force_rms"] for s in sums])),
             "bracket": [{"force_price_per_kn": r.force_price_per_kn,
                          "force_rms_n": r.point.force_rms_n, "cost_j": r.point.cost_j}
                         for r in bracket],
             "wall_time_s": time.perf_counter() - t0}
    return task, facts


def _task(args: tuple[str, tuple[int, ...], float]) -> tuple[TaskResult, dict[str, Any]]:
    return oracle_case(*args)


def oracle_tasks(by_key: dict[tuple[str, str, str, str], TaskResult], seeds: Sequence[int],
                 jobs: int = 2) -> tuple[dict[tuple[str, str, str, str], TaskResult],
                                         list[dict[str, Any]]]:
    """The oracle's TaskResults for every main case (cases in worker processes)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    args = []
    for case, c in CASES.items():
        madrc = by_key[("main", case, "madrc", "")]
        force = float(np.mean([s["force_rms"] for s in madrc.summaries]))
        args.append((case, tuple(seeds if c.random_road else seeds[:1]), force))
    if jobs == 1:
        done = [oracle_case(*a) for a in args]
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(jobs, mp_context=ctx) as pool:
            done = list(pool.map(_task, args))
    return {t.key: t for t, _ in done}, [f for _, f in done]

