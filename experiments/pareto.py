"""J against force RMS on the Table-2 case: every controller, and the oracle's front.

``python -m experiments.pareto [--seeds N] [--out DIR] [--prices L ...] [--no-agent]
[--no-figure]`` runs ``paper_random`` on the first N held-out road seeds
(:data:`agents.seeds.HELD_OUT_ROAD_SEEDS`, default all 16) for passive, ADRC, MADRC, LQR,
LQR + jet FF, preview-LQR, the shipped agent (if it loads) and the oracle over a sweep of force
prices, and writes ``pareto.md``, ``pareto.csv``, ``pareto_front.csv``, ``pareto.json`` and
``pareto.png`` into DIR (default ``results/pareto``).

Definitions (those of the agent's bar, ``agents.evaluate``): J = Σ_c RMS_c / RMS_c,passive
per road seed against the passive truck on the same road, then the mean over seeds; force
RMS over the six struts and the episode, mean over seeds; everything from the env's info at
the control-step ends. "gap closed" = (J_MADRC − J_x) / (J_MADRC − J_oracle(F_MADRC)), the
front read at MADRC's force RMS by the chord between the two traced prices around it (an
upper estimate of the optimum; the price nearest MADRC's force is refined first, so the chord
is short). The oracle and preview-LQR run as the env's base controller when the env passes
the road preview (``baselines.preview_lqr``); until then preview-LQR runs on the bare closed
loop (``baselines.closed_loop``) with the env's episode inputs, which reproduces the env path
to rounding (``tests/test_pareto.py`` checks it with lqr_ff).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .metrics import N_TO_KN
from .oracle_front import (
    FrontPoint,
    OracleRun,
    gap_closed,
    oracle_j_at_force,
    oracle_j_bounds,
    per_seed_j,
    price_for_force,
    run_oracle_prices,
)
from .pareto_saturation import saturation_check
from .tables import QUANTITIES

SCENARIO = "paper_random"
BASELINES = ("passive", "adrc", "madrc", "lqr", "lqr_ff")
PREVIEW = "preview_lqr"
LABELS = {"passive": "Passive", "adrc": "ADRC", "madrc": "MADRC", "lqr": "LQR",
          "lqr_ff": "LQR + jet FF", "preview_lqr": "preview-LQR (2 m + wheelbase)",
          "agent": "RL agent (residual)"}
DEFAULT_PRICES_PER_KN = (1.0, 0.5, 0.3, 0.2, 0.15, 0.1, 0.07, 0.05, 0.03, 0.02, 0.01, 0.005,
                         0.002, 0.001)
"""Force prices λ of the oracle sweep [1/kN]: F from ≈2 to ≈6 kN on this case."""


def env_passes_preview() -> bool:
    """Whether the env calls ``compute(meas, preview)`` on a base controller that sets
    ``preview_distances_m`` (one control step of a probe controller)."""
    import gymnasium as gym

    import truck_env  # noqa: F401  (registers the env)

    from .cases import ENV_ID

    class Probe:
        name, n_envs, meas_used_during_call_only = "probe", 1, True
        preview_distances_m = (0.0,)
        got = False

        def reset(self, mask: Any = None) -> None:
            pass

        def compute(self, meas: np.ndarray, preview: np.ndarray | None = None) -> np.ndarray:
            Probe.got = Probe.got or preview is not None
            return np.zeros((1, 6))

    env = gym.make(ENV_ID, scenario=SCENARIO, base_controller=Probe())
    env.reset(seed=0)
    env.step(np.zeros(6, dtype=np.float32))
    env.close()
    return Probe.got


def closed_loop_summary(controller: Any, seed: int, scenario: str = SCENARIO,
                        scenario_kwargs: dict[str, Any] | None = None) -> dict[str, float]:
    """One episode of ``controller`` on the bare closed loop with the env's episode inputs
    (reset seed ``seed``), its metrics sampled as the env's info, plus ``force_rms_plant``
    over every plant step [N]."""
    import gymnasium as gym

    import truck_env  # noqa: F401
    from baselines.closed_loop import RoadPreview, simulate
    from baselines.oracle_lq import episode_inputs

    from .cases import ENV_ID, EVAL_ENV_KWARGS

    env = gym.make(ENV_ID, scenario=scenario, scenario_kwargs=scenario_kwargs,
                   **EVAL_ENV_KWARGS)
    env.reset(seed=int(seed))
    sim = env.unwrapped.sim
    spec, params = sim.specs[0], sim.params
    env.close()
    inputs = episode_inputs(spec, params, sim.control_dt, sim.lim)
    res = simulate(controller, inputs.params, inputs.road_m, inputs.jet_force_n,
                   pose=spec.pose(0.0), force_limit_n=sim.lim,
                   preview=RoadPreview(spec.road, spec.speed_m_s, spec.start_distance_m))
    e = inputs.every
    att = res.x[e::e, 0, :3]
    force = res.force_applied_n[e - 1::e, 0]
    out = {f"{q}_rms": float(np.sqrt(np.mean(att[:, i] ** 2))) for i, q in enumerate(QUANTITIES)}
    out["force_rms"] = float(np.sqrt(np.mean(force**2)))
    out["force_peak"] = float(np.max(np.abs(force)))
    out["force_rms_plant"] = float(np.sqrt(np.mean(res.force_applied_n**2)))
    return out


def env_batch(controller: Any, seeds: Sequence[int],
              scenario_kwargs: dict[str, Any] | None = None) -> list[dict[str, float]]:
    """Summaries of one object base controller on the seeds in one vector env."""
    from .batch import Slot, make_batch_env, rollout_batch, single_threaded_blas
    from .cases import ENV_ID, EVAL_ENV_KWARGS
    from .metrics import summarise
    from .rollout import ZeroResidualPolicy

    pairs = tuple(sorted((scenario_kwargs or {}).items()))
    slots = [Slot(("pareto", SCENARIO, controller.name, ""), int(s), SCENARIO, pairs)
             for s in seeds]
    with single_threaded_blas():
        venv = make_batch_env(ENV_ID, slots, EVAL_ENV_KWARGS, controller)
        try:
            return [summarise(t) for t in rollout_batch(venv, ZeroResidualPolicy(), slots)]
        finally:
            venv.close()


def run_controllers(seeds: Sequence[int], with_agent: bool
                    ) -> tuple[dict[str, list[dict[str, float]]], dict[str, str]]:
    """Summaries per seed of the baselines, preview-LQR and the agent; notes on how each ran."""
    from baselines import make_controller
    from truck_env.physics.params import TruckParams

    from .batch import Slot
    from .cases import AGENT_KEY, agent_status, collect, run_slots

    slots = [Slot(("pareto", SCENARIO, c, ""), int(s), SCENARIO) for c in BASELINES
             for s in seeds]
    tasks = collect([run_slots(slots)])
    out = {c: list(tasks["pareto", SCENARIO, c, ""].summaries) for c in BASELINES}
    notes = {c: "env" for c in BASELINES}
    params = TruckParams()
    dt = params.sim.plant_dt_s
    if env_passes_preview():
        out[PREVIEW] = env_batch(make_controller(PREVIEW, params, dt, len(seeds)), seeds)
        notes[PREVIEW] = "env"
    else:
        out[PREVIEW] = [closed_loop_summary(make_controller(PREVIEW, params, dt), s)
                        for s in seeds]
        notes[PREVIEW] = "closed loop (the env does not pass the road preview yet)"
    if with_agent:
        agent, note = agent_status()
        notes["agent status"] = note
        if agent is not None:
            notes["agent"] = "env (its own env kwargs)"
            a_slots = [Slot(("pareto", SCENARIO, AGENT_KEY, ""), int(s), SCENARIO)
                       for s in seeds]
            got = collect([run_slots(a_slots, agent=agent)])
            out["agent"] = list(got["pareto", SCENARIO, AGENT_KEY, ""].summaries)
    return out, notes


def sampling_check(seed: int = 0) -> dict[str, float]:
    """Plant-rate force RMS over the env's (control-step) force RMS, minus 1, per controller on
    one seed (bare closed loop): how far the env's force measure is from the one the oracle
    prices."""
    from baselines import make_controller
    from truck_env.physics.params import TruckParams

    params = TruckParams()
    out = {}
    for name in ("adrc", "madrc", "lqr_ff", PREVIEW):
        s = closed_loop_summary(make_controller(name, params, params.sim.plant_dt_s), seed)
        out[name] = s["force_rms_plant"] / s["force_rms"] - 1.0
    return out


MAX_WIDENINGS = 4
"""Tenfold steps the oracle's price sweep may take beyond the given prices."""


def trace_oracle(seeds: Sequence[int], prices: Sequence[float], target_force_n: float
                 ) -> list[OracleRun]:
    """The sweep, widened tenfold at a time (at most :data:`MAX_WIDENINGS` times) until it
    brackets ``target_force_n`` (MADRC's) [N], then one more price at that force."""
    runs = run_oracle_prices(seeds, sorted(prices, reverse=True))
    for _ in range(MAX_WIDENINGS):
        forces = [r.point.force_rms_n for r in runs]
        lams = [r.force_price_per_kn for r in runs]
        if target_force_n < min(forces):  # dearer force, less of it
            runs += run_oracle_prices(seeds, [10.0 * max(lams)])
        elif target_force_n > max(forces):
            runs += run_oracle_prices(seeds, [0.1 * min(lams)])
        else:
            break
    lam = price_for_force(runs, target_force_n)
    if all(abs(lam / r.force_price_per_kn - 1) > 1e-6 for r in runs):
        runs += run_oracle_prices(seeds, [lam])
    return sorted(runs, key=lambda r: -r.force_price_per_kn)


def _stats(summaries: Sequence[dict[str, float]], passive: Sequence[np.ndarray]
           ) -> dict[str, float]:
    j = [per_seed_j(s, p) for s, p in zip(summaries, passive, strict=True)]
    out = {"j": float(np.mean(j)), "j_std": float(np.std(j, ddof=1)) if len(j) > 1 else 0.0,
           "force_rms_n": float(np.mean([s["force_rms"] for s in summaries])),
           "force_peak_n": float(np.max([s["force_peak"] for s in summaries]))}
    for q in QUANTITIES:
        out[f"{q}_rms"] = float(np.mean([s[f"{q}_rms"] for s in summaries]))
    return out


def build_tables(results: dict[str, list[dict[str, float]]], runs: Sequence[OracleRun],
                 notes: dict[str, str]) -> tuple[Any, Any, dict[str, Any]]:
    """The controllers' table, the oracle front's table and the JSON record."""
    from .report import Table

    passive = [np.array([s[f"{q}_rms"] for q in QUANTITIES]) for s in results["passive"]]
    stats = {c: _stats(v, passive) for c, v in results.items()}
    points = [r.point for r in runs]
    f_madrc, j_madrc = stats["madrc"]["force_rms_n"], stats["madrc"]["j"]
    j_star = oracle_j_at_force(points, f_madrc)
    rows = []
    for c, st in stats.items():
        lo = hi = None
        traced = min(q.force_rms_n for q in points) <= st["force_rms_n"] <= max(
            q.force_rms_n for q in points)
        if c != "passive" and traced:
            lo, hi = oracle_j_bounds(points, st["force_rms_n"])
        gap = None if c == "passive" else gap_closed(st["j"], j_madrc, j_star)
        rows.append((LABELS[c], st["j"], st["j_std"], N_TO_KN * st["force_rms_n"],
                     N_TO_KN * st["force_peak_n"], 1e3 * st["heave_rms"],
                     np.degrees(st["pitch_rms"]), np.degrees(st["roll_rms"]), hi, lo,
                     None if gap is None else 100 * gap, notes.get(c, "env")))
    j_orc = next(r for r in runs if abs(r.point.force_rms_n - f_madrc) == min(
        abs(q.point.force_rms_n - f_madrc) for q in runs))
    n = len(results["passive"])
    table = Table(
        "pareto", f"J against force RMS, {SCENARIO} over {n} held-out road seeds (means)",
        ("controller", "J [-]", "J std [-]", "force RMS [kN]", "force peak [kN]",
         "heave RMS [mm]", "pitch RMS [deg]", "roll RMS [deg]", "J oracle at this force [-]",
         "J oracle lower bound [-]", "gap closed [%]", "run"), tuple(rows),
        notes=(f"J oracle at MADRC's force RMS ({N_TO_KN * f_madrc:.3f} kN): {j_star:.4f} "
               f"(nearest traced price {j_orc.force_price_per_kn:.4g}/kN at "
               f"{N_TO_KN * j_orc.point.force_rms_n:.3f} kN).",
               "gap closed = (J_MADRC − J) / (J_MADRC − J_oracle at MADRC's force RMS).",
               "J oracle at this force: the chord of the traced front (an upper estimate of the"
               " optimum); lower bound: the tangents J_λ − λ(F − F_λ).",
               "J per seed against the passive truck on the same road, then the mean "
               "(agents.evaluate's bar)."), digits=4)
    front_rows = []
    for r in runs:
        sols = [p.solution for p in r.plans]
        front_rows.append((r.force_price_per_kn, r.point.cost_j,
                           N_TO_KN * r.point.force_rms_n,
                           N_TO_KN * float(np.mean(r.plan_force_rms_n)),
                           N_TO_KN * max(s.peak_force_n for s in sols),
                           sum(s.n_active > 0 for s in sols),
                           int(np.median([s.n_active for s in sols])),
                           statistics.median(s.iterations for s in sols),
                           statistics.median(s.solve_s for s in sols),
                           max(s.kkt_residual for s in sols)))
    front = Table("pareto_front", "The oracle's front (means over the seeds)",
                  ("force price [1/kN]", "J [-]", "force RMS [kN]", "force RMS plant rate [kN]",
                   "force peak [kN]", "seeds at the limit", "strut-steps at the limit (median)",
                   "iterations (median)", "plan time per episode [s] (median)",
                   "KKT residual (max)"), tuple(front_rows),
                  notes=("Saturation binds where strut-steps sit at the 25 kN limit: the "
                         "reported J is then the force-limited optimum (the QP), a bound on "
                         "every controller within the limit.",), digits=4)
    record = {"scenario": SCENARIO, "seeds": len(results["passive"]),
              "controllers": stats, "runs_as": notes,
              "oracle_j_at_madrc_force": j_star,
              "front": [{"force_price_per_kn": r.force_price_per_kn, "j": list(r.j),
                         "force_rms_n": list(r.force_rms_n),
                         "plan_force_rms_n": list(r.plan_force_rms_n),
                         "solve_s": [p.solution.solve_s for p in r.plans],
                         "n_active": [p.solution.n_active for p in r.plans]} for r in runs]}
    return table, front, record


def plot(stats: dict[str, dict[str, float]], points: Sequence[FrontPoint], path: Path) -> Path:
    """J (log) against force RMS [kN]: the oracle's front as a line, the controllers as
    markers; (a) the whole front, (b) zoomed on the controllers."""
    from .figures import _pyplot, _save

    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
    pts = sorted(points, key=lambda p: p.force_rms_n)
    active = {c: st for c, st in stats.items() if c != "passive"}
    forces = [N_TO_KN * st["force_rms_n"] for st in active.values()]
    for ax, title in zip(axes, ("(a) the front", "(b) near the controllers"), strict=True):
        ax.plot([N_TO_KN * p.force_rms_n for p in pts], [p.cost_j for p in pts], "k.-",
                label="oracle (clairvoyant, force-limited optimum)")
        for c, st in active.items():
            ax.plot(N_TO_KN * st["force_rms_n"], st["j"], "o", ms=7, label=LABELS[c])
        ax.set_yscale("log")
        ax.set_xlabel("force RMS [kN] (mean over seeds)")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, which="both")
    if forces:  # margin of 0.3 kN around the controllers' forces
        axes[1].set_xlim(min(forces) - 0.3, max(forces) + 0.3)
        axes[1].set_ylim(0.5 * min(p.cost_j for p in pts), 1.5 * max(
            st["j"] for st in active.values()))
    axes[0].set_ylabel("J = Σ RMS / passive RMS [-] (passive = 3)")
    axes[1].legend(fontsize=7)
    fig.suptitle(f"{SCENARIO}: attitude cost against actuator force", fontsize=11)
    return _save(fig, path)


def main(argv: Sequence[str] | None = None) -> int:
    from agents.seeds import HELD_OUT_ROAD_SEEDS

    from .report import table_as_records, to_text, write_json, write_table

    p = argparse.ArgumentParser(prog="python -m experiments.pareto", description=__doc__
                                .splitlines()[0])
    p.add_argument("--seeds", type=int, default=len(HELD_OUT_ROAD_SEEDS),
                   help="the first N held-out road seeds")
    p.add_argument("--out", type=Path, default=Path("results/pareto"), help="output folder")
    p.add_argument("--prices", type=float, nargs="+", default=DEFAULT_PRICES_PER_KN,
                   help="force prices of the oracle sweep [1/kN]")
    p.add_argument("--no-agent", action="store_true", help="skip the shipped agent")
    p.add_argument("--no-figure", action="store_true", help="skip the PNG")
    p.add_argument("--no-saturation", action="store_true",
                   help="skip the force-limit check on the four paper cases")
    args = p.parse_args(argv)
    if not 1 <= args.seeds <= len(HELD_OUT_ROAD_SEEDS):
        raise SystemExit(f"--seeds = {args.seeds} must be in [1, {len(HELD_OUT_ROAD_SEEDS)}]")
    seeds = HELD_OUT_ROAD_SEEDS[:args.seeds]
    t0 = time.perf_counter()
    results, notes = run_controllers(seeds, not args.no_agent)
    t1 = time.perf_counter()
    f_madrc = float(np.mean([s["force_rms"] for s in results["madrc"]]))
    runs = trace_oracle(seeds, args.prices, f_madrc)
    t2 = time.perf_counter()
    table, front, record = build_tables(results, runs, notes)
    record["force_rms_plant_over_env_minus_1"] = {
        **sampling_check(), "oracle_lq (per traced price; null: no force at that price)": {
            r.force_price_per_kn: (float(np.mean(r.plan_force_rms_n) / np.mean(r.force_rms_n)
                                         - 1) if np.mean(r.force_rms_n) > 0 else None)
            for r in runs}}
    tables = [table, front]
    if not args.no_saturation:
        tables.append(saturation_check())  # experiments/pareto_saturation.py
    t3 = time.perf_counter()
    record["wall_s"] = {"controllers": t1 - t0, "oracle": t2 - t1, "saturation": t3 - t2}
    record["tables"] = {t.key: table_as_records(t) for t in tables}
    for t in tables:
        write_table(t, args.out)
    write_json(record, args.out / "pareto.json")
    if not args.no_figure:
        plot(record["controllers"], [r.point for r in runs], args.out / "pareto.png")
    for t in tables:
        print(to_text(t), end="\n\n")
    print(f"controllers {t1 - t0:.1f} s, oracle {t2 - t1:.1f} s, saturation check "
          f"{t3 - t2:.1f} s; written to {args.out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
