"""The clairvoyant bound in the robustness suite (issue 11.4), opt-in: ``--oracle``.

``baselines.oracle_lq`` plans each episode on the linear plant of that episode — it reads the
episode's mass scale, speed, road, flow and pose from its spec, and it reads no sensor — so its
plan is exact, and its J a bound, in every condition whose plant has no actuator lag
(:func:`oracle_applies`): the 16 conditions other than the four lags and "everything" (sensor
noise, bias and delay change what the causal controllers see, not the plant). There it runs
on the suite's roads, priced as in the main tables (:func:`experiments.oracle_rows.
oracle_at_force`: its force RMS at least MADRC's in that condition), and enters the suite's
cells as the controller ``"oracle_lq"``; the report then gives every controller's gap closed,
(J_MADRC − J_x) / (J_MADRC − J_oracle). Under a lag the plant is not the one it plans on
(``oracle_lq`` refuses it), so it is not run and the report says so. Cost: the price bracket
on one road, then every road (again, cheaper, where the force over the roads falls short of
MADRC's): 357 s on 2 cores for the 9 speed, road, flow and pose conditions and 16 roads
(2026-12-21), about 5 s of CPU per road and condition with the brackets; hence opt-in.
"""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .cases import EVAL_ENV_KWARGS
from .conditions import CONDITIONS, Condition, env_kwargs_of
from .metrics import summarise
from .oracle_rows import ORACLE_KEY, oracle_at_force
from .robustness import CASE, Run


def oracle_applies(cond: Condition) -> bool:
    """Whether the oracle's plan is exact under ``cond``: no actuator lag, fixed or drawn."""
    from truck_env.config import build_config

    cfg = build_config(scenario=CASE, scenario_kwargs=dict(cond.scenario_kwargs),
                       **{**EVAL_ENV_KWARGS, **env_kwargs_of(cond)})
    return not cfg.lag_states


def oracle_condition(cond: Condition, seeds: Sequence[int], madrc_force_rms_n: float
                     ) -> tuple[list[Run], float, float]:
    """The oracle's runs on ``seeds`` under ``cond`` at MADRC's force [N] there, the price
    used [1/kN] and the wall time [s]."""
    if not oracle_applies(cond):
        raise ValueError(f"condition {cond.name!r} has an actuator lag: the plant is not the "
                         "one the oracle plans on, so it is no bound there")
    t0 = time.perf_counter()
    kwargs = {**EVAL_ENV_KWARGS, **env_kwargs_of(cond)}
    run, lam, _ = oracle_at_force(list(seeds), madrc_force_rms_n, CASE, env_kwargs=kwargs,
                                  scenario_kwargs=cond.scenario_kwargs)
    runs = [Run(cond.name, ORACLE_KEY, int(s), summarise(t), t.terminated)
            for s, t in zip(seeds, run.trajectories, strict=True)]
    return runs, lam, time.perf_counter() - t0


def _task(args: tuple[Condition, tuple[int, ...], float]) -> tuple[list[Run], float, float]:
    return oracle_condition(*args)


def oracle_runs(runs: Sequence[Run], seeds: Sequence[int], jobs: int = 2
                ) -> tuple[list[Run], dict[str, object]]:
    """The oracle in every condition of ``runs`` (the suite's) where it applies, priced at
    that condition's MADRC force; its runs and facts (price, force over MADRC's and time per
    condition)."""
    args = []
    for name in dict.fromkeys(r.condition for r in runs):
        cond = CONDITIONS[name]
        madrc = [r.summary["force_rms"] for r in runs
                 if r.condition == name and r.controller == "madrc"]
        if madrc and oracle_applies(cond):
            args.append((cond, tuple(int(s) for s in seeds), float(np.mean(madrc))))
    t0 = time.perf_counter()
    if jobs == 1 or len(args) < 2:
        done = [_task(a) for a in args]
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(min(jobs, len(args)), mp_context=ctx) as pool:
            done = list(pool.map(_task, args))
    out = [r for d in done for r in d[0]]
    facts = {"wall_time_s": time.perf_counter() - t0,
             "conditions": {a[0].name: {
                 "madrc_force_rms_n": a[2], "force_price_per_kn": d[1], "wall_time_s": d[2],
                 "oracle_force_over_madrc": float(np.mean([r.summary["force_rms"]
                                                           for r in d[0]]) / a[2])}
                 for a, d in zip(args, done, strict=True)}}
    return out, facts


__all__ = ["oracle_applies", "oracle_condition", "oracle_runs"]
