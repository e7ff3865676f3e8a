"""The clairvoyant bound in the robustness suite (issue 11.4), opt-in: ``--oracle``.

``baselines.oracle_lq`` plans each episode on the linear plant of that episode — it reads the
episode's mass scale, speed, road, flow and pose from its spec — and replays the plan with a
correction on the *measured* state (``OracleLQController.compute``: the replay gain that keeps
it on the plan to rounding). So its J is the clairvoyant optimum, and a bound, exactly where
the plant has no actuator lag and the sensors are exact (:func:`oracle_applies`): 12 of the 21
conditions (nominal, mass ±10 %, boom pose, flow ×0.5 and ×1.5, 5 and 20 km/h, ISO B, C and D,
full randomisation). Under sensor noise, bias or delay its correction would act on wrong
readings (measured: J 0.33 instead of 0.08 under the realistic noise), and under a lag the
plant is another than the one it plans on (``oracle_lq`` refuses it); there it is not run and
the report says so. Where it runs it is priced as in the main tables
(:func:`experiments.oracle_rows.oracle_at_force`: its force RMS at least MADRC's in that
condition) and enters the suite's cells as the controller ``"oracle_lq"``; the report then gives
every controller's gap closed, (J_MADRC − J_x) / (J_MADRC − J_oracle). Cost: the price bracket
on one road, then every road (again, cheaper, where the force over the roads falls short of
MADRC's): about 5 s of CPU per road and condition with the brackets, 517 s on 2 cores for the
12 conditions and 16 roads (2026-12-21); hence opt-in.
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
    """Whether the oracle's J is the optimum under ``cond``: no actuator lag (fixed or drawn)
    and exact sensors (no noise, bias, quantisation or delay)."""
    from truck_env.config import build_config

    cfg = build_config(scenario=CASE, scenario_kwargs=dict(cond.scenario_kwargs),
                       **{**EVAL_ENV_KWARGS, **env_kwargs_of(cond)})
    return not cfg.lag_states and cfg.sensors.ideal and cfg.max_delay_steps == 0


def oracle_condition(cond: Condition, seeds: Sequence[int], madrc_force_rms_n: float
                     ) -> tuple[list[Run], float, float]:
    """The oracle's runs on ``seeds`` under ``cond`` at MADRC's force [N] there, the price
    used [1/kN] and the wall time [s]."""
    if not oracle_applies(cond):
        raise ValueError(f"condition {cond.name!r} has an actuator lag or sensor errors: the "
                         "oracle's plan is not the optimum there, so it is no bound")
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
