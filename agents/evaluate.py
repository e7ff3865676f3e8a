"""Rollouts of any SB3-style policy and the bar's metrics (Table 2 and Table 5 cases).

``python -m agents.evaluate [AGENT]`` evaluates a shipped agent by name (default: the default
one) or an exported agent by path on the held-out road seeds against passive and MADRC, with
the numpy policy (no torch), and prints the bar's figures as a table (``--json``: all of them
as JSON for machines); a progress bar goes to stderr.

Definitions (all from the env's ``info``, Contract 4, sampled at the control rate):

* ``J = Σ_{heave,pitch,roll} RMS_c / RMS_c,passive`` per road seed (same seed for both), then
  averaged over seeds; the improvement is ``1 − mean J_agent / mean J_madrc``.
* actuator-force RMS: over all six actuators and the episode [N]; ratio agent / MADRC.
* peak-to-peak pitch and roll on ``bump_one_side`` and ``bump_two_sides`` [rad].
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from truck_env.spaces import n_action

from .envs import ATTITUDE_KEYS, FORCE_KEY, make_native_vec, make_single_env
from .seeds import HELD_OUT_ROAD_SEEDS

TABLE2_SCENARIO = "paper_random"
TABLE5_SCENARIOS = ("bump_one_side", "bump_two_sides")
BAR_IMPROVEMENT = 0.25  # J at least 25 % below MADRC (issue 10's nominal bar)
BAR_FORCE_RATIO = 1.25  # actuator-force RMS at most 25 % above MADRC (issue 10)
RECORDED = (*ATTITUDE_KEYS, FORCE_KEY)
PTP_ROUNDING = 1e-9
"""A peak-to-peak above MADRC's by less than this fraction of the passive one is rounding, not
worse (an axle-pair residual leaves the roll exactly MADRC's: equal to ~1e-17 rad)."""
Report = Callable[[float], None]
"""Progress callback: receives episodes' worth of work done (fractions while they run)."""


class ZeroPolicy:
    """All-zero action: with a base controller in the env, exactly that baseline.
    ``n_actions=None``: the env's action size, set by :func:`rollout` from ``env_kwargs``."""

    def __init__(self, n_actions: int | None = None) -> None:
        self.n_actions = n_actions

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        if self.n_actions is None:
            raise ValueError("ZeroPolicy.n_actions is None: give the action size (6, or 3 "
                             "for action_layout='axle_pairs'), or use it through rollout()")
        obs = np.asarray(observation)
        shape = (*obs.shape[:-1], self.n_actions)
        return np.zeros(shape, dtype=np.float32), state


def rollout(policy: Any, env_kwargs: Mapping[str, Any], seeds: Sequence[int],
            vectorized: bool = True, progress: Report | None = None
            ) -> list[dict[str, np.ndarray]]:
    """One episode per seed, the policy queried on the batch; info arrays per seed.

    ``vectorized``: all seeds in one native batched env (same trajectories as single envs to
    floating-point rounding, ~1e-12 relative); else one single env per seed. ``progress``:
    called with the episodes' worth of work done (fractions of episodes while they run).
    """
    if isinstance(policy, ZeroPolicy) and policy.n_actions is None:
        policy = ZeroPolicy(n_action(env_kwargs.get("action_layout", "wheels")))
    if vectorized:
        return _rollout_vec(policy, env_kwargs, seeds, progress)
    envs = [make_single_env(env_kwargs) for _ in seeds]
    obs = [env.reset(seed=int(s))[0] for env, s in zip(envs, seeds, strict=True)]
    logs: list[dict[str, list]] = [{k: [] for k in (*RECORDED, "reward")} for _ in seeds]
    alive = list(range(len(envs)))
    state, start = None, np.ones(len(envs), dtype=bool)
    while alive:
        # the whole batch every step (finished envs hold their last observation), so that a
        # policy's state (an observation filter, a recurrent memory) keeps one row per env
        actions, state = policy.predict(np.stack(obs), state=state, episode_start=start,
                                        deterministic=True)
        start = np.zeros(len(envs), dtype=bool)
        still = []
        for i in alive:
            obs[i], reward, terminated, truncated, info = envs[i].step(actions[i])
            for k in RECORDED:
                logs[i][k].append(np.asarray(info[k], dtype=float))
            logs[i]["reward"].append(float(reward))
            if not (terminated or truncated):
                still.append(i)
            else:
                logs[i]["terminated"] = bool(terminated)  # type: ignore[assignment]
        alive = still
    for env in envs:
        env.close()
    if progress is not None:
        progress(float(len(envs)))
    return [{k: (np.asarray(v) if k != "terminated" else v) for k, v in log.items()}
            for log in logs]


def _rollout_vec(policy: Any, env_kwargs: Mapping[str, Any], seeds: Sequence[int],
                 progress: Report | None = None) -> list[dict[str, np.ndarray]]:
    n = len(seeds)
    venv = make_native_vec(n, env_kwargs)
    obs, _ = venv.reset(seed=[int(s) for s in seeds])
    sim = getattr(venv.unwrapped, "sim", None)
    per_step = None if sim is None else 1.0 / np.asarray(sim.n_steps, dtype=float)
    logs: dict[str, list] = {k: [] for k in (*RECORDED, "reward")}
    alive = np.ones(n, dtype=bool)
    length = np.zeros(n, dtype=int)
    terminated_any = np.zeros(n, dtype=bool)
    state, start = None, np.ones(n, dtype=bool)
    while alive.any():
        actions, state = policy.predict(obs, state=state, episode_start=start,
                                        deterministic=True)
        start = np.zeros(n, dtype=bool)
        obs, reward, terminated, truncated, info = venv.step(actions)
        for k in RECORDED:
            logs[k].append(np.array(info[k], dtype=float))
        logs["reward"].append(np.asarray(reward, dtype=float))
        if progress is not None and per_step is not None:
            progress(float(per_step @ alive))
        length += alive
        terminated_any |= alive & terminated
        alive &= ~(terminated | truncated)
    venv.close()
    if progress is not None and per_step is None:
        progress(float(n))
    stacked = {k: np.stack(v) for k, v in logs.items()}  # (T, n, ...)
    return [{**{k: stacked[k][:length[i], i] for k in stacked},
             "terminated": bool(terminated_any[i])} for i in range(n)]  # type: ignore[misc]


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def episode_metrics(log: Mapping[str, np.ndarray]) -> dict[str, float]:
    """RMS and peak-to-peak of each attitude channel, force RMS [N], return, length."""
    out: dict[str, float] = {}
    for k in ATTITUDE_KEYS:
        out[f"rms_{k}"] = rms(log[k])
        out[f"ptp_{k}"] = float(np.ptp(log[k]))
    out["force_rms_n"] = rms(log[FORCE_KEY])
    out["return"] = float(np.sum(log["reward"]))
    out["length"] = float(len(log["reward"]))
    out["terminated"] = float(bool(log.get("terminated", False)))
    return out


def attitude_cost(metrics: Mapping[str, float], passive: Mapping[str, float]) -> float:
    """J = Σ_c RMS_c / RMS_c,passive (dimensionless; 3 for the passive suspension)."""
    return float(sum(metrics[f"rms_{k}"] / passive[f"rms_{k}"] for k in ATTITUDE_KEYS))


def with_base(env_kwargs: Mapping[str, Any], base: str | None) -> dict[str, Any]:
    kwargs = dict(env_kwargs)
    kwargs["base_controller"] = base
    return kwargs


def case_kwargs(env_kwargs: Mapping[str, Any], scenario: str) -> dict[str, Any]:
    kwargs = dict(env_kwargs)
    kwargs["scenario"] = scenario
    return kwargs


def compare_episodes(n_seeds: int, references: bool = True) -> int:
    """Episodes :func:`compare` runs (the total of its progress reports)."""
    per = n_seeds + len(TABLE5_SCENARIOS)
    return per + (2 * per if references else 0)


def compare(policy: Any, env_kwargs: Mapping[str, Any], seeds: Sequence[int] = HELD_OUT_ROAD_SEEDS,
            bump_seed: int = HELD_OUT_ROAD_SEEDS[0], references: Mapping[str, Any] | None = None,
            progress: Report | None = None) -> dict[str, Any]:
    """The bar's figures for ``policy`` (run in an env made with ``env_kwargs``).

    ``references``: a previous result's ``"references"`` entry (passive and MADRC metrics on
    the same seeds) to skip recomputing them, as the periodic evaluation does. ``progress``:
    see :func:`rollout` (:func:`compare_episodes` episodes in all).
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds = []: need at least one road seed")
    refs = dict(references) if references is not None else _references(env_kwargs, seeds,
                                                                       bump_seed, progress)
    table2 = case_kwargs(env_kwargs, TABLE2_SCENARIO)
    agent = [episode_metrics(log) for log in rollout(policy, table2, seeds, progress=progress)]
    passive, madrc = refs["passive"], refs["madrc"]
    j_agent = np.array([attitude_cost(a, p) for a, p in zip(agent, passive, strict=True)])
    j_madrc = np.array([attitude_cost(m, p) for m, p in zip(madrc, passive, strict=True)])
    force_ratio = (np.mean([a["force_rms_n"] for a in agent])
                   / np.mean([m["force_rms_n"] for m in madrc]))
    out: dict[str, Any] = {
        "seeds": seeds, "J_agent_mean": float(j_agent.mean()), "J_agent_std": float(j_agent.std()),
        "J_madrc_mean": float(j_madrc.mean()), "J_madrc_std": float(j_madrc.std()),
        "improvement_vs_madrc": float(1.0 - j_agent.mean() / j_madrc.mean()),
        "force_rms_ratio_vs_madrc": float(force_ratio),
        "return_agent_mean": float(np.mean([a["return"] for a in agent])),
        "terminated_episodes": int(sum(a["terminated"] for a in agent)),
        "per_seed_J_agent": j_agent.tolist(), "per_seed_J_madrc": j_madrc.tolist(),
    }
    ptp_ok = True
    for scen in TABLE5_SCENARIOS:
        a = episode_metrics(rollout(policy, case_kwargs(env_kwargs, scen), [bump_seed],
                                    progress=progress)[0])
        m, p = refs["bumps"][scen], refs["bumps_passive"][scen]
        case = {f"{c}_{who}": val[f"ptp_{c}"] for c in ("pitch_rad", "roll_rad")
                for who, val in (("agent", a), ("madrc", m), ("passive", p))}
        case["force_rms_ratio_vs_madrc"] = a["force_rms_n"] / m["force_rms_n"]
        ptp_ok &= all(a[f"ptp_{c}"] <= m[f"ptp_{c}"] + PTP_ROUNDING * p[f"ptp_{c}"]
                      for c in ("pitch_rad", "roll_rad"))
        out[scen] = case
    out["bump_ptp_not_worse"] = bool(ptp_ok)
    out["meets_bar"] = bool(out["improvement_vs_madrc"] >= BAR_IMPROVEMENT
                            and force_ratio <= BAR_FORCE_RATIO and ptp_ok)
    out["bar"] = {"improvement_vs_madrc_min": BAR_IMPROVEMENT,
                  "force_rms_ratio_vs_madrc_max": BAR_FORCE_RATIO, "bump_ptp_not_worse": True}
    out["references"] = refs
    return out


def _references(env_kwargs: Mapping[str, Any], seeds: Sequence[int], bump_seed: int,
                progress: Report | None = None) -> dict[str, Any]:
    zero = ZeroPolicy()
    table2 = case_kwargs(env_kwargs, TABLE2_SCENARIO)

    def one(kwargs: Mapping[str, Any], base: str, case_seeds: Sequence[int]) -> list[dict]:
        return [episode_metrics(g) for g in rollout(zero, with_base(kwargs, base), case_seeds,
                                                    progress=progress)]

    return {
        "passive": one(table2, "passive", seeds), "madrc": one(table2, "madrc", seeds),
        "bumps": {s: one(case_kwargs(env_kwargs, s), "madrc", [bump_seed])[0]
                  for s in TABLE5_SCENARIOS},
        "bumps_passive": {s: one(case_kwargs(env_kwargs, s), "passive", [bump_seed])[0]
                          for s in TABLE5_SCENARIOS},
    }


def score(result: Mapping[str, Any]) -> float:
    """Model-selection score (lower is better): J ratio to MADRC plus penalties for leaving the
    bar's force and peak-to-peak constraints. The peak-to-peak excess over MADRC is measured in
    units of the passive suspension's peak-to-peak (Table 5's reference), because MADRC's own
    can be ~0 (roll over a two-sided bump), where a ratio to it would swamp everything else.
    Its weight is small (0.5): no trained agent kept every bump peak-to-peak at or below
    MADRC's, and with a larger weight the zero residual (MADRC itself) would always win."""
    j_ratio = 1.0 - result["improvement_vs_madrc"]
    force_excess = max(0.0, result["force_rms_ratio_vs_madrc"] - BAR_FORCE_RATIO)
    ptp_excess = 0.0
    for scen in TABLE5_SCENARIOS:
        case = result[scen]
        for c in ("pitch_rad", "roll_rad"):
            ptp_excess += max(0.0, case[f"{c}_agent"] - case[f"{c}_madrc"]) \
                / case[f"{c}_passive"]
    return float(j_ratio + 2.0 * force_excess + 0.5 * ptp_excess)


def format_result(res: Mapping[str, Any], title: str) -> str:
    """The bar's figures as a plain-text table (what ``python -m agents.evaluate`` prints)."""
    def yes(ok: bool) -> str:
        return "yes" if ok else "NO"

    n = len(res["seeds"])
    rows = [("", "agent", "MADRC", "agent vs MADRC"),
            (f"J, {n} roads (mean ± std)", f"{res['J_agent_mean']:.4f} ± {res['J_agent_std']:.4f}",
             f"{res['J_madrc_mean']:.4f} ± {res['J_madrc_std']:.4f}",
             f"{-100 * res['improvement_vs_madrc']:+.1f} %"),
            ("force RMS", "", "", f"x{res['force_rms_ratio_vs_madrc']:.3f}")]
    for scen in TABLE5_SCENARIOS:
        case = res[scen]
        for c, label in (("pitch_rad", "pitch"), ("roll_rad", "roll")):
            a, m = case[f"{c}_agent"], case[f"{c}_madrc"]
            rows.append((f"{scen} {label} p2p [mrad]", f"{1e3 * a:.3f}", f"{1e3 * m:.3f}",
                         f"{100 * (a / m - 1):+.1f} %" if m > 0 else "-"))
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    lines = [title, ""] + ["  ".join(cell.rjust(w) if i else cell.ljust(w)
                                     for i, (cell, w) in enumerate(zip(r, widths, strict=True)))
                           for r in rows]
    bar = res.get("bar", {})
    imp_min = bar.get("improvement_vs_madrc_min", BAR_IMPROVEMENT)
    force_max = bar.get("force_rms_ratio_vs_madrc_max", BAR_FORCE_RATIO)
    lines += ["", f"bar: J at least {100 * imp_min:.0f} % below MADRC "
              f"{yes(res['improvement_vs_madrc'] >= imp_min)}; force RMS at most x{force_max:.2f} "
              f"{yes(res['force_rms_ratio_vs_madrc'] <= force_max)}; bump p2p not worse "
              f"{yes(res['bump_ptp_not_worse'])} -> meets bar: {yes(res['meets_bar'])}"]
    if res.get("terminated_episodes"):
        lines.append(f"terminated episodes: {res['terminated_episodes']}")
    return "\n".join(lines)


def _seed(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"seed {value} must be >= 0")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    from .registry import DEFAULT_PRETRAINED, resolve_policy

    parser = argparse.ArgumentParser(prog="python -m agents.evaluate",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("agent", nargs="?", default=None,
                        help="a shipped agent's name (agents.available_pretrained()) or the "
                             f"stem / file of an exported agent; default {DEFAULT_PRETRAINED}")
    parser.add_argument("--seeds", type=_seed, nargs="+", default=list(HELD_OUT_ROAD_SEEDS),
                        metavar="SEED",
                        help="road seeds of the Table 2 case (default: the held-out seeds "
                             f"{HELD_OUT_ROAD_SEEDS[0]}-{HELD_OUT_ROAD_SEEDS[-1]}); the bump "
                             "cases run on the first")
    parser.add_argument("--json", action="store_true",
                        help="print every figure as JSON (for machines) instead of the table")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        agent, label = resolve_policy(args.agent)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    from .progress import Progress

    bar = Progress(compare_episodes(len(args.seeds)), "evaluating", enabled=not args.no_progress)
    result = compare(agent, agent.env_kwargs, args.seeds, bump_seed=args.seeds[0],
                     progress=bar.update)
    bar.close()
    result.pop("references")
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(format_result(result, f"{label} ({agent.algo}) vs MADRC, {TABLE2_SCENARIO} on "
                                    f"road seeds {_seed_list(args.seeds)}; p2p over the bumps "
                                    f"on seed {args.seeds[0]}"))
    sys.stdout.flush()
    return 0


def _seed_list(seeds: Sequence[int]) -> str:
    s = list(seeds)
    if len(s) > 2 and s == list(range(s[0], s[0] + len(s))):
        return f"{s[0]}-{s[-1]}"
    return ", ".join(map(str, s))


if __name__ == "__main__":
    raise SystemExit(main())
