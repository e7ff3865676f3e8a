"""Rollouts of any SB3-style policy and the bar's metrics (Table 2 and Table 5 cases).

``python -m agents.evaluate [AGENT]`` evaluates a saved agent (default: the shipped one) on the
held-out road seeds against passive and MADRC and prints the bar's figures as JSON.

Definitions (all from the env's ``info``, Contract 4, sampled at the control rate):

* ``J = Σ_{heave,pitch,roll} RMS_c / RMS_c,passive`` per road seed (same seed for both), then
  averaged over seeds; the improvement is ``1 − mean J_agent / mean J_madrc``.
* actuator-force RMS: over all six actuators and the episode [N]; ratio agent / MADRC.
* peak-to-peak pitch and roll on ``bump_one_side`` and ``bump_two_sides`` [rad].
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from truck_env.actuator import n_action

from .envs import ATTITUDE_KEYS, FORCE_KEY, make_native_vec, make_single_env
from .seeds import HELD_OUT_ROAD_SEEDS

TABLE2_SCENARIO = "paper_random"
TABLE5_SCENARIOS = ("bump_one_side", "bump_two_sides")
BAR_IMPROVEMENT = 0.20  # J at least 20 % below MADRC
BAR_FORCE_RATIO = 1.20  # actuator-force RMS at most 20 % above MADRC
RECORDED = (*ATTITUDE_KEYS, FORCE_KEY)
PTP_ROUNDING = 1e-9
"""A peak-to-peak above MADRC's by less than this fraction of the passive one is rounding, not
worse (an axle-pair residual leaves the roll exactly MADRC's: equal to ~1e-17 rad)."""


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
            vectorized: bool = True) -> list[dict[str, np.ndarray]]:
    """One episode per seed, the policy queried on the batch; info arrays per seed.

    ``vectorized``: all seeds in one native batched env (same trajectories as single envs to
    floating-point rounding, ~1e-12 relative); else one single env per seed.
    """
    if isinstance(policy, ZeroPolicy) and policy.n_actions is None:
        policy = ZeroPolicy(n_action(env_kwargs.get("action_layout", "wheels")))
    if vectorized:
        return _rollout_vec(policy, env_kwargs, seeds)
    envs = [make_single_env(env_kwargs) for _ in seeds]
    obs = [env.reset(seed=int(s))[0] for env, s in zip(envs, seeds, strict=True)]
    logs: list[dict[str, list]] = [{k: [] for k in (*RECORDED, "reward")} for _ in seeds]
    alive = list(range(len(envs)))
    while alive:
        actions, _ = policy.predict(np.stack([obs[i] for i in alive]), deterministic=True)
        still = []
        for row, i in enumerate(alive):
            obs[i], reward, terminated, truncated, info = envs[i].step(actions[row])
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
    return [{k: (np.asarray(v) if k != "terminated" else v) for k, v in log.items()}
            for log in logs]


def _rollout_vec(policy: Any, env_kwargs: Mapping[str, Any], seeds: Sequence[int]
                 ) -> list[dict[str, np.ndarray]]:
    n = len(seeds)
    venv = make_native_vec(n, env_kwargs)
    obs, _ = venv.reset(seed=[int(s) for s in seeds])
    logs: dict[str, list] = {k: [] for k in (*RECORDED, "reward")}
    alive = np.ones(n, dtype=bool)
    length = np.zeros(n, dtype=int)
    terminated_any = np.zeros(n, dtype=bool)
    while alive.any():
        actions, _ = policy.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = venv.step(actions)
        for k in RECORDED:
            logs[k].append(np.array(info[k], dtype=float))
        logs["reward"].append(np.asarray(reward, dtype=float))
        length += alive
        terminated_any |= alive & terminated
        alive &= ~(terminated | truncated)
    venv.close()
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


def compare(policy: Any, env_kwargs: Mapping[str, Any], seeds: Sequence[int] = HELD_OUT_ROAD_SEEDS,
            bump_seed: int = HELD_OUT_ROAD_SEEDS[0], references: Mapping[str, Any] | None = None
            ) -> dict[str, Any]:
    """The bar's figures for ``policy`` (run in an env made with ``env_kwargs``).

    ``references``: a previous result's ``"references"`` entry (passive and MADRC metrics on
    the same seeds) to skip recomputing them, as the periodic evaluation does.
    """
    seeds = [int(s) for s in seeds]
    refs = dict(references) if references is not None else _references(env_kwargs, seeds,
                                                                       bump_seed)
    table2 = case_kwargs(env_kwargs, TABLE2_SCENARIO)
    agent = [episode_metrics(log) for log in rollout(policy, table2, seeds)]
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
        a = episode_metrics(rollout(policy, case_kwargs(env_kwargs, scen), [bump_seed])[0])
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
    out["references"] = refs
    return out


def _references(env_kwargs: Mapping[str, Any], seeds: Sequence[int], bump_seed: int
                ) -> dict[str, Any]:
    zero = ZeroPolicy()
    table2 = case_kwargs(env_kwargs, TABLE2_SCENARIO)
    return {
        "passive": [episode_metrics(g) for g in rollout(zero, with_base(table2, "passive"), seeds)],
        "madrc": [episode_metrics(g) for g in rollout(zero, with_base(table2, "madrc"), seeds)],
        "bumps": {s: episode_metrics(rollout(zero, with_base(case_kwargs(env_kwargs, s), "madrc"),
                                             [bump_seed])[0]) for s in TABLE5_SCENARIOS},
        "bumps_passive": {s: episode_metrics(rollout(
            zero, with_base(case_kwargs(env_kwargs, s), "passive"), [bump_seed])[0])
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


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("agent", nargs="?", default=None,
                        help="saved agent (stem, .zip or .json); default: the shipped agent")
    parser.add_argument("--seeds", type=int, nargs="*", default=list(HELD_OUT_ROAD_SEEDS))
    args = parser.parse_args(argv)
    from .agent import load_pretrained

    agent = load_pretrained(args.agent)
    result = compare(agent, agent.env_kwargs, args.seeds)
    result.pop("references")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
