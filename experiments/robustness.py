"""The robustness suite: every controller and agent on the same held-out roads, off the ideal
point (issue 10.2).

``python -m experiments.robustness [--seeds N] [--conditions a,b] [--agents a,b] [--out DIR]
[--jobs J] [--quick] [--ray [--address HOST:PORT]] [--oracle]`` runs each
:mod:`experiments.conditions` condition on road seeds 0…N−1 (the held-out seeds,
:data:`agents.seeds.HELD_OUT_ROAD_SEEDS`) for the baselines (a zero residual on each as the
env's base controller, at the plant rate) and for every shipped agent
(``agents.available_pretrained()``; its own env kwargs plus the condition's). Per controller and
condition: J = Σ_c RMS_c / RMS_c,passive (passive on the same road in the same condition), force
RMS, the ratio of mean J to MADRC's with a paired bootstrap 95 % interval over the roads, the
roads won against MADRC, and the episodes that crossed a physical limit. Written as
``robustness.{md,csv}``, ``robustness.json`` and the heatmap ``robustness.png``
(:mod:`experiments.robustness_report`). ``--ray``: the batches as Ray tasks, same numbers
(:mod:`experiments.robustness_ray`, ``docs/ray.md``). ``--oracle``: the clairvoyant bound and
the gap closed where the plant is the oracle's model (:mod:`experiments.robustness_oracle`).
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .batch import (
    Slot,
    make_batch_env,
    order_slots,
    rollout_batch,
    single_threaded_blas,
    stacked_controller,
)
from .cases import EVAL_ENV_KWARGS
from .conditions import CONDITIONS, QUICK_CONDITIONS, Condition, env_kwargs_of
from .metrics import summarise
from .rollout import ZeroResidualPolicy

ENV_ID = "FireTruckAttitude-v0"
SUITE_CONTROLLERS = ("passive", "adrc", "madrc", "lqr", "lqr_ff", "preview_lqr")
"""Baselines of the suite (passive is the J reference, MADRC the ratio's). The clairvoyant
oracle is not among them: it bounds only the conditions without lag or sensor errors, and its
price bracket and ~2–5 s of CPU per episode would multiply the suite's time; ``--oracle``
adds it where it applies (:mod:`experiments.robustness_oracle`)."""
OWN_BATCH = ("preview_lqr",)
"""Baselines that read the road preview, run in a batch of their own: a batch holding one of
them samples the preview for every truck at every plant step (nominal, 16 roads: the six
baselines together 11.3 s, apart 2.4 s + 3.4 s)."""
QUANTITIES = ("heave", "pitch", "roll")
BOOTSTRAP = 2000
"""Paired bootstrap resamples of the roads for the ratio's interval."""
CASE = "paper_random"


@dataclass(frozen=True)
class Run:
    """One truck's outcome: condition, controller (or agent name), seed, summary."""

    condition: str
    controller: str
    seed: int
    summary: dict[str, float]
    terminated: bool


def _agent(name: str) -> Any:
    """A shipped agent by name, or an exported one by stem or file (agents.resolve_policy)."""
    from agents.registry import resolve_policy

    return resolve_policy(name)[0]


def run_condition(cond: Condition, seeds: Sequence[int], controllers: Sequence[str] = (),
                  agent: str | None = None, env_id: str = ENV_ID,
                  progress: Callable[[float], None] | None = None) -> tuple[list[Run], float]:
    """One batch: the baselines ``controllers`` (stacked) or the shipped ``agent`` on
    ``seeds`` under ``cond``; its runs and wall time [s]."""
    t0 = time.perf_counter()
    skw = tuple(sorted(cond.scenario_kwargs.items()))
    # one BLAS thread from the controllers' design on (LQR's Riccati solution rounds
    # differently with 2 threads: 1e-10 in the figures), so that the numbers do not depend
    # on where the batch runs (a worker process, a Ray task with one thread, this process)
    with single_threaded_blas():
        policy, kwargs, base, slots = _batch_setup(cond, seeds, controllers, agent, skw)
        venv = make_batch_env(env_id, slots, kwargs, base)
        try:
            trajs = rollout_batch(venv, policy, slots, progress)
        finally:
            venv.close()
    runs = [Run(cond.name, s.controller, s.seed, summarise(t), t.terminated)
            for s, t in zip(slots, trajs, strict=True)]
    return runs, time.perf_counter() - t0


def _batch_setup(cond: Condition, seeds: Sequence[int], controllers: Sequence[str],
                 agent: str | None, skw: tuple[tuple[str, Any], ...]
                 ) -> tuple[Any, dict[str, Any], Any, list[Slot]]:
    """Policy, env kwargs, base controller and slots of one batch of :func:`run_condition`."""
    from truck_env.config import build_config

    if agent is not None:
        policy: Any = _agent(agent)
        kwargs = {**dict(policy.env_kwargs), **EVAL_ENV_KWARGS, **env_kwargs_of(cond)}
        base = kwargs.pop("base_controller", None)
        slots = [Slot(("robust", CASE, agent, cond.name), int(s), CASE, skw) for s in seeds]
    else:
        kwargs = {**EVAL_ENV_KWARGS, **env_kwargs_of(cond)}
        slots = order_slots([Slot(("robust", CASE, c, cond.name), int(s), CASE, skw)
                             for c in controllers for s in seeds])
        cfg = build_config(**kwargs)
        base = stacked_controller(slots, cfg.params, cfg.params.sim.plant_dt_s)
        policy = ZeroResidualPolicy()
    return policy, kwargs, base, slots


def _task(args: tuple[Condition, tuple[int, ...], tuple[str, ...], str | None, str, Any]
          ) -> tuple[list[Run], float]:
    cond, seeds, ctrls, agent, env_id, queue = args
    return run_condition(cond, seeds, ctrls, agent, env_id,
                         None if queue is None else queue.put)


Batch = tuple[Condition, tuple[int, ...], tuple[str, ...], str | None]
"""One call of :func:`run_condition`: condition, seeds, baselines, agent."""


def suite_batches(conditions: Sequence[Condition], seeds: Sequence[int],
                  controllers: Sequence[str], agents: Sequence[str]) -> list[Batch]:
    """The suite's batches: per condition one of the baselines (and one of those in
    :data:`OWN_BATCH`) and one per agent."""
    groups = [g for g in ([x for x in controllers if x not in OWN_BATCH],
                          [x for x in controllers if x in OWN_BATCH]) if g]
    tasks = [(c, tuple(seeds), tuple(g), None) for c in conditions for g in groups]
    tasks += [(c, tuple(seeds), (), a) for c in conditions for a in agents]
    # the baselines' batches cost most (one Python call per block and plant step): first
    tasks.sort(key=lambda t: t[3] is not None)
    return tasks


def batch_episodes(batch: Batch) -> int:
    """Episodes (trucks) of one batch."""
    return len(batch[1]) * (len(batch[2]) if batch[3] is None else 1)


def run_suite(conditions: Sequence[Condition], seeds: Sequence[int],
              controllers: Sequence[str] = SUITE_CONTROLLERS, agents: Sequence[str] = (),
              jobs: int = 2, progress: bool = True, env_id: str = ENV_ID
              ) -> tuple[list[Run], dict[str, Any]]:
    """Every (condition, baselines) and (condition, agent) batch, in ``jobs`` spawned worker
    processes (spawned: a fork after a library has started threads can deadlock); on Ray:
    :func:`experiments.robustness_ray.run_suite_ray`."""
    from agents.progress import Progress

    tasks = suite_batches(conditions, seeds, controllers, agents)
    total = sum(batch_episodes(t) for t in tasks)
    bar = Progress(total, "robustness", "episodes", enabled=progress)
    runs: list[Run] = []
    times: list[float] = []
    t0 = time.perf_counter()
    if jobs == 1:
        for c, s, ctrls, agent in tasks:
            r, dt = run_condition(c, s, ctrls, agent, env_id, bar.update)
            runs += r
            times.append(dt)
    else:
        ctx = multiprocessing.get_context("spawn")
        with ctx.Manager() as manager, ProcessPoolExecutor(jobs, mp_context=ctx) as pool:
            queue = manager.Queue()
            pending = {pool.submit(_task, (*t, env_id, queue)) for t in tasks}
            while pending:
                done, pending = wait(pending, timeout=0.25)
                while not queue.empty():
                    bar.update(queue.get())
                for f in done:
                    r, dt = f.result()
                    runs += r
                    times.append(dt)
    bar.close()
    facts = {"wall_time_s": time.perf_counter() - t0, "batch_times_s": times, "jobs": jobs,
             "n_episodes": len(runs), "seeds": list(seeds), "agents": list(agents),
             "controllers": list(controllers)}
    return runs, facts


def cost_j(summary: dict[str, float], passive: dict[str, float]) -> float:
    """J = Σ_c RMS_c / RMS_c,passive of one episode against the passive one on its road."""
    return float(sum(summary[f"{q}_rms"] / passive[f"{q}_rms"] for q in QUANTITIES))


def crossed_limit(summary: dict[str, float], stroke_limit_m: float) -> bool:
    return summary["stroke_max_abs"] > stroke_limit_m or summary["tyre_force_min"] < 0.0


@dataclass(frozen=True)
class Cell:
    """One controller in one condition, over the roads (paired with passive and MADRC)."""

    condition: str
    controller: str
    j: np.ndarray
    force_rms_n: np.ndarray
    j_madrc: np.ndarray
    force_madrc_n: np.ndarray
    crossed: int
    madrc_crossed: int

    @property
    def ratio(self) -> float:
        """Mean J over mean MADRC J on the same roads."""
        return float(self.j.mean() / self.j_madrc.mean())

    @property
    def force_ratio(self) -> float:
        return float(np.sqrt(np.mean(self.force_rms_n ** 2) / np.mean(self.force_madrc_n ** 2)))

    @property
    def wins(self) -> int:
        """Roads on which J is below MADRC's."""
        return int(np.sum(self.j < self.j_madrc))

    def interval(self, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
        """Paired bootstrap interval of :attr:`ratio` over the roads."""
        n = self.j.size
        if n < 2:
            return self.ratio, self.ratio
        idx = np.random.default_rng(seed).integers(0, n, size=(BOOTSTRAP, n))
        r = self.j[idx].mean(axis=1) / self.j_madrc[idx].mean(axis=1)
        lo, hi = np.quantile(r, [(1 - level) / 2, (1 + level) / 2])
        return float(lo), float(hi)


def cells(runs: Sequence[Run], stroke_limit_m: float) -> list[Cell]:
    """Per (condition, controller) cells, conditions in suite order (pure: runs in)."""
    by: dict[tuple[str, str], dict[int, Run]] = {}
    for r in runs:
        by.setdefault((r.condition, r.controller), {})[r.seed] = r
    conds = [c for c in CONDITIONS if any(k[0] == c for k in by)]
    out = []
    for cond in conds:
        passive, madrc = by.get((cond, "passive")), by.get((cond, "madrc"))
        if passive is None or madrc is None:
            raise ValueError(f"condition {cond!r}: the suite needs passive and madrc runs")
        seeds = sorted(passive)
        ref = {s: passive[s].summary for s in seeds}
        jm = np.array([cost_j(madrc[s].summary, ref[s]) for s in seeds])
        fm = np.array([madrc[s].summary["force_rms"] for s in seeds])
        m_cross = sum(crossed_limit(madrc[s].summary, stroke_limit_m) for s in seeds)
        names = [k[1] for k in by if k[0] == cond]
        for name in names:
            runs_c = by[(cond, name)]
            missing = sorted(set(seeds) - set(runs_c))
            if missing:
                raise ValueError(f"{cond}/{name}: no runs for seeds {missing}")
            j = np.array([cost_j(runs_c[s].summary, ref[s]) for s in seeds])
            f = np.array([runs_c[s].summary["force_rms"] for s in seeds])
            crossed = sum(crossed_limit(runs_c[s].summary, stroke_limit_m) for s in seeds)
            out.append(Cell(cond, name, j, f, jm, fm, crossed, m_cross))
    return out


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m experiments.robustness",
                                description="Every controller and agent off the ideal point.")
    p.add_argument("--seeds", type=int, default=16,
                   help="the first N road seeds of the set (default 16: the held-out 0..15)")
    p.add_argument("--conditions", default=None,
                   help=f"comma-separated names (default all): {', '.join(CONDITIONS)}")
    p.add_argument("--agents", default=None,
                   help="comma-separated shipped agent names or exported agents' stems "
                        "(default: every shipped agent; 'none' for none)")
    p.add_argument("--validation", action="store_true",
                   help="run on the validation road seeds (agents.seeds, for model "
                        "selection) instead of the held-out ones")
    p.add_argument("--quick", action="store_true",
                   help=f"conditions {', '.join(QUICK_CONDITIONS)} on 4 roads")
    p.add_argument("--out", type=Path, default=Path("results/robustness"),
                   help="output folder (default results/robustness/), written whole at the end")
    p.add_argument("--force", action="store_true",
                   help="replace a previous run in --out (refused without it)")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes (default: min(2, CPUs)); with --ray the CPUs of the "
                        "embedded Ray, with --address at most that many batches at once "
                        "(default: as the cluster's CPUs allow)")
    p.add_argument("--ray", action="store_true",
                   help="run the batches as Ray tasks (the [sweep] extra): an embedded local "
                        "Ray with --jobs CPUs, or the cluster of --address")
    p.add_argument("--address", default=None,
                   help="with --ray: an existing Ray cluster, HOST:PORT of its head")
    p.add_argument("--oracle", action="store_true",
                   help="add the clairvoyant LQ bound and every controller's gap closed in the "
                        "conditions without lag or sensor errors (experiments."
                        "robustness_oracle; ~9 min more on 2 cores, in local processes)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p.parse_args(argv)


def selected(names: str | None, allowed: Sequence[str], what: str) -> list[str]:
    """Comma-separated names checked against ``allowed`` (None: all)."""
    if names is None:
        return list(allowed)
    if names.strip() == "none":
        return []
    out = [n.strip() for n in names.split(",") if n.strip()]
    bad = [n for n in out if n not in allowed]
    if bad:
        raise SystemExit(f"unknown {what} {bad}; allowed: {list(allowed)}")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    from agents import available_pretrained

    from . import robustness_report

    args = parse_args(argv)
    if args.address is not None and not args.ray:
        raise SystemExit("--address needs --ray (it names the Ray cluster to run on)")
    if args.jobs is None and args.address is None:
        args.jobs = min(2, os.cpu_count() or 1)
    if args.seeds < 1 or (args.jobs is not None and args.jobs < 1):
        raise SystemExit(f"--seeds = {args.seeds} and --jobs = {args.jobs} must be >= 1")
    if args.ray:
        from agents._ray import require_ray

        try:
            require_ray("python -m experiments.robustness --ray", local=args.address is None)
        except ImportError as exc:
            raise SystemExit(f"error: {exc}") from exc
    from agents.seeds import HELD_OUT_ROAD_SEEDS, VALIDATION_ROAD_SEEDS

    names = selected(args.conditions, list(CONDITIONS), "condition(s)")
    pool = VALIDATION_ROAD_SEEDS if args.validation else HELD_OUT_ROAD_SEEDS
    n = 4 if args.quick else args.seeds
    if n > len(pool):
        raise SystemExit(f"--seeds = {n}: at most {len(pool)} road seeds in this set")
    seeds = pool[:n]
    if args.quick and not args.conditions:
        names = list(QUICK_CONDITIONS)
    agents = (list(available_pretrained()) if args.agents is None
              else [] if args.agents.strip() == "none"
              else [a.strip() for a in args.agents.split(",") if a.strip()])
    from .outdir import OutputError, check_output, staged_output

    try:
        check_output(args.out, args.force)  # before any work
    except OutputError as exc:
        raise SystemExit(f"error: {exc}") from exc
    if args.ray:
        from .robustness_ray import run_suite_ray

        runs, facts = run_suite_ray([CONDITIONS[n] for n in names], list(seeds),
                                    agents=agents, workers=args.jobs, address=args.address,
                                    progress=not args.no_progress)
    else:
        runs, facts = run_suite([CONDITIONS[n] for n in names], list(seeds), agents=agents,
                                jobs=args.jobs, progress=not args.no_progress)
    if args.oracle:
        from .robustness_oracle import oracle_runs

        extra, facts["oracle"] = oracle_runs(runs, list(seeds), jobs=args.jobs or 2)
        runs += extra
        print(f"oracle: {len(extra)} episodes in {facts['oracle']['wall_time_s']:.1f} s",
              file=sys.stderr)
    with staged_output(args.out, args.force) as tmp:
        paths = robustness_report.write(runs, facts, tmp)
    print(robustness_report.text(runs))
    where = " on Ray" if args.ray else ""
    print(f"\n{facts['n_episodes']} episodes in {facts['wall_time_s']:.1f} s ({facts['jobs']} "
          f"jobs{where}); written {', '.join(p.name for p in paths)} to {args.out}/",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
