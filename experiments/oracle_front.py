"""The oracle's J-against-force front in the env, and the pure functions the tables need.

Pure functions (numpy only, for the harness tables): :class:`FrontPoint`,
:func:`oracle_j_at_force` (the front at a force RMS: the chord between the traced points),
:func:`oracle_j_bounds` (chord above, tangents below), :func:`gap_closed`.

The front is convex and falls with the force: the oracle at force price λ minimises J + λF,
so its point (F_λ, J_λ) lies on the front with slope −λ there. Between two traced points the
chord is therefore an *upper* estimate of the front and the tangent lines J_λ − λ(F − F_λ)
*lower* estimates; :func:`oracle_j_bounds` gives both, and the harness should quote the chord
(conservative for a "gap closed": the true optimum is at or below it). Over many road seeds
the points are means at a common λ, which keeps them on the front of the mean J against the
mean force RMS (the per-seed problems are separate and share the price).

Runners (the pipeline): :func:`run_oracle_prices` runs the oracle as the vector env's base
controller (one truck per road seed, replanned at every reset) over a list of prices;
:func:`run_oracle_episode` runs one single-env episode and returns its Trajectory.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

N_TO_KN = 1e-3
QUANTITIES = ("heave", "pitch", "roll")


@dataclass(frozen=True)
class FrontPoint:
    """One traced point: the force price λ [1/kN], force RMS [N] and J [-] (means over seeds)."""

    force_price_per_kn: float
    force_rms_n: float
    cost_j: float


def _sorted(points: Sequence[FrontPoint]) -> list[FrontPoint]:
    if len(points) < 1:
        raise ValueError("the front needs at least one traced point")
    return sorted(points, key=lambda p: p.force_rms_n)


def oracle_j_at_force(points: Sequence[FrontPoint], force_rms_n: float) -> float:
    """J of the front at ``force_rms_n`` [N]: linear between the two traced points around it
    (an upper estimate of the convex front). Outside the traced range: ValueError."""
    pts = _sorted(points)
    f = np.array([p.force_rms_n for p in pts])
    if not (math.isfinite(force_rms_n) and f[0] <= force_rms_n <= f[-1]):
        raise ValueError(f"force_rms_n = {force_rms_n!r} N is outside the traced range "
                         f"[{f[0]!r}, {f[-1]!r}] N; trace more force prices")
    return float(np.interp(force_rms_n, f, [p.cost_j for p in pts]))


def oracle_j_bounds(points: Sequence[FrontPoint], force_rms_n: float) -> tuple[float, float]:
    """(lower, upper) bounds of the front at ``force_rms_n`` [N]: the highest tangent line
    J_λ − λ(F − F_λ) of the traced points (valid anywhere, floored at 0) and the chord."""
    pts = _sorted(points)
    lower = max(0.0, max(p.cost_j - p.force_price_per_kn * N_TO_KN
                         * (force_rms_n - p.force_rms_n) for p in pts))
    return lower, oracle_j_at_force(pts, force_rms_n)


def gap_closed(j_x: float, j_reference: float, j_oracle: float) -> float:
    """Share of the reference-to-optimum gap a controller closes [-]:
    (J_ref − J_x) / (J_ref − J_oracle), 0 = the reference, 1 = the optimum (the reference is
    MADRC and J_oracle the front at MADRC's force RMS in ``experiments.pareto``)."""
    for name, v in (("j_x", j_x), ("j_reference", j_reference), ("j_oracle", j_oracle)):
        if not math.isfinite(v):
            raise ValueError(f"gap_closed: {name} = {v!r} must be finite")
    if not j_reference > j_oracle:
        raise ValueError(f"gap_closed: j_reference = {j_reference!r} must exceed j_oracle = "
                         f"{j_oracle!r} (no gap to close)")
    return (j_reference - j_x) / (j_reference - j_oracle)


def per_seed_j(rms: Mapping[str, float], passive: Sequence[float]) -> float:
    """J of one episode from its heave, pitch, roll RMS (``experiments.metrics.summarise``
    keys ``<q>_rms``) and the passive RMS of the same road (3,) [m, rad, rad]."""
    return float(sum(rms[f"{q}_rms"] / p for q, p in zip(QUANTITIES, passive, strict=True)))


# ----------------------------------------------------------------------------- runners


@dataclass(frozen=True)
class OracleRun:
    """The oracle at one price over the seeds: env trajectories, plans and the mean point.
    ``j`` and ``force_rms_n`` per seed are from the env's info (control-step samples);
    ``plan_force_rms_n`` over every plant step (what the oracle prices)."""

    force_price_per_kn: float
    seeds: tuple[int, ...]
    trajectories: tuple[Any, ...]
    plans: tuple[Any, ...]
    j: tuple[float, ...]
    force_rms_n: tuple[float, ...]
    plan_force_rms_n: tuple[float, ...]

    @property
    def point(self) -> FrontPoint:
        return FrontPoint(self.force_price_per_kn, float(np.mean(self.force_rms_n)),
                          float(np.mean(self.j)))


def run_oracle_prices(seeds: Sequence[int], prices_per_kn: Sequence[float],
                      scenario: str = "paper_random", env_kwargs: Mapping[str, Any] | None = None,
                      scenario_kwargs: Mapping[str, Any] | None = None,
                      on_price: Callable[[OracleRun], None] | None = None) -> list[OracleRun]:
    """The oracle as the base controller of one vector env (a truck per reset seed, episodes
    drawn as the harness draws them), replanned at each reset with the next price (each plan
    warm-starts from the previous price's); J per seed against its own passive RMS."""
    from baselines.oracle_lq import OracleLQController, OracleLQGains
    from truck_env.config import build_config

    from .batch import Slot, make_batch_env, rollout_batch, single_threaded_blas
    from .cases import ENV_ID, EVAL_ENV_KWARGS
    from .metrics import summarise
    from .rollout import ZeroResidualPolicy

    kwargs = dict(EVAL_ENV_KWARGS if env_kwargs is None else env_kwargs)
    pairs = tuple(sorted((scenario_kwargs or {}).items()))
    slots = [Slot(("pareto", scenario, "oracle_lq", ""), int(s), scenario, pairs)
             for s in seeds]
    params = build_config(**kwargs).params
    oracle = OracleLQController(params, params.sim.plant_dt_s, len(slots),
                                gains=OracleLQGains(force_price_per_kn=prices_per_kn[0]))
    runs: list[OracleRun] = []
    with single_threaded_blas():
        venv = make_batch_env(ENV_ID, slots, kwargs, oracle)
        try:
            oracle.attach(venv.sim)
            for lam in prices_per_kn:
                oracle.set_gains(replace(oracle.gains, force_price_per_kn=float(lam)))
                trajs = rollout_batch(venv, ZeroResidualPolicy(), slots)
                plans = tuple(oracle.plans)
                sums = [summarise(t) for t in trajs]
                run = OracleRun(float(lam), tuple(int(s) for s in seeds), tuple(trajs), plans,
                                tuple(per_seed_j(s, p.denominators)
                                      for s, p in zip(sums, plans, strict=True)),
                                tuple(s["force_rms"] for s in sums),
                                tuple(p.solution.force_rms_n for p in plans))
                runs.append(run)
                if on_price is not None:
                    on_price(run)
        finally:
            venv.close()
    return runs


def price_for_force(runs: Sequence[OracleRun], force_rms_n: float) -> float:
    """The price [1/kN] at which the front's force RMS should be ``force_rms_n`` [N]: the
    traced log-price interpolated in force (the force falls with the price)."""
    pts = sorted((r.point for r in runs), key=lambda p: p.force_rms_n)
    f = [p.force_rms_n for p in pts]
    log_lam = [math.log(p.force_price_per_kn) for p in pts]
    return math.exp(float(np.interp(force_rms_n, f, log_lam)))


def run_oracle_episode(scenario: str, seed: int, force_price_per_kn: float,
                       scenario_kwargs: Mapping[str, Any] | None = None,
                       env_kwargs: Mapping[str, Any] | None = None) -> tuple[Any, Any]:
    """One single-env episode of the oracle (reset seed ``seed``, as the harness's road
    seeds): its :class:`experiments.rollout.Trajectory` and its ``OraclePlan``."""
    import gymnasium as gym

    import truck_env  # noqa: F401  (registers the env)
    from baselines.oracle_lq import OracleLQController, OracleLQGains
    from truck_env.config import build_config

    from .cases import ENV_ID, EVAL_ENV_KWARGS
    from .rollout import ZeroResidualPolicy, rollout_episode

    kwargs = dict(EVAL_ENV_KWARGS if env_kwargs is None else env_kwargs)
    params = build_config(**kwargs).params
    oracle = OracleLQController(params, params.sim.plant_dt_s, 1,
                                gains=OracleLQGains(force_price_per_kn=force_price_per_kn))
    env = gym.make(ENV_ID, scenario=scenario, scenario_kwargs=dict(scenario_kwargs or {}),
                   base_controller=oracle, **kwargs)
    try:
        oracle.attach(env.unwrapped.sim)
        traj = rollout_episode(env, ZeroResidualPolicy(), seed=int(seed),
                               policy_name="oracle_lq", scenario=scenario)
    finally:
        env.close()
    return traj, oracle.plans[0]
