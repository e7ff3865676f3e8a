"""What the harness runs: the paper's cases, the controllers compared, and how a batch runs.

Why the baselines run as the env's *base controller* with a zero residual (rather than as a
``ControllerPolicy`` at the 10 ms control rate): the paper's controllers ran at the fast
sampling rate of the real controller board (Section 5), i.e. at the plant rate, and the env
runs a base controller at the plant rate inside each control step. ``ZeroResidualPolicy`` then
goes through the same ``predict`` path as any agent. The agent runs in its own batch with the
env kwargs it was trained with (``agent.env_kwargs``), only the scenario set per case.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, is_dataclass
from dataclasses import fields as dc_fields
from typing import Any

import numpy as np

from .batch import (
    Slot,
    make_batch_env,
    order_slots,
    reset_all,
    rollout_batch,
    single_threaded_blas,
    stacked_controller,
)
from .metrics import summarise
from .rollout import Trajectory, ZeroResidualPolicy

ENV_ID = "FireTruckAttitude-v0"
KMH_PER_M_S = 3.6

CONTROLLER_ORDER: tuple[str, ...] = ("passive", "adrc", "madrc", "conventional", "ladrc",
                                     "lmadrc", "lqr", "lqr_ff", "preview_lqr")
"""Preferred row order; only names that ``baselines.CONTROLLERS`` provides are used."""
CONTROLLER_LABELS: dict[str, str] = {
    "passive": "Passive", "adrc": "ADRC", "madrc": "MADRC",
    "conventional": "Conventional-model ADRC", "ladrc": "LADRC", "lmadrc": "LMADRC",
    "lqr": "LQR", "lqr_ff": "LQR + jet FF", "preview_lqr": "Preview-LQR",
    "agent": "RL agent (residual)", "oracle_lq": "Oracle LQ (clairvoyant)",
}
AGENT_KEY = "agent"

EVAL_ENV_KWARGS: dict[str, Any] = {"termination": {"enabled": ()}, "randomization": None}
"""Env kwargs of every evaluation batch: the paper's cases as they are (no domain
randomisation), and every episode run to its full length like the paper's 10 s runs, whatever
the strokes do (the env's terminations are for RL). Crossing a physical limit (bump stop,
wheel lift) is reported from the recorded strokes and tyre loads instead."""


@dataclass(frozen=True)
class Case:
    """A paper case: env scenario, title, whether its road is random (then many seeds), and
    the start-up ``settle_s`` [s] left out of its metrics.

    ``settle_s`` is 0 for every paper case: the env starts each truck at rest in the static
    equilibrium with the spray off (every case's flow starts at 0 L/s), so no controller has
    to level the body first and the metrics cover the whole run, as in the paper. (A case
    spraying from t = 0 would start the active trucks in the *passive* equilibrium under the
    jet, and their levelling would have to be left out.)"""

    key: str
    scenario: str
    title: str
    random_road: bool
    settle_s: float = 0.0


CASES: dict[str, Case] = {c.key: c for c in (
    Case("paper_random", "paper_random",
         "Random road at 10 km/h with sinusoidal spray, 10 s (Table 2, Figs 4-6)", True),
    Case("paper_sine", "paper_sine", "Sinusoidal road (Table 3, Figs 7-9)", False),
    Case("bump_one_side", "bump_one_side",
         "Triangular obstacle under one side at 3.2 km/h (Table 5, Fig 13)", False),
    Case("bump_two_sides", "bump_two_sides",
         "Triangular obstacle under both sides at 3.2 km/h (Table 5, Fig 14)", False),
)}


@dataclass(frozen=True)
class SlotResult:
    """One truck's outcome: its summary (SI), end flags, and its trajectory if kept."""

    slot: Slot
    summary: dict[str, float]
    terminated: bool
    reason: str
    trajectory: Trajectory | None = None


@dataclass(frozen=True)
class BatchResult:
    slots: tuple[SlotResult, ...]
    elapsed_s: float
    cpu_s: float
    """CPU time of the process running the batch [s] (wall time minus waiting for a core)."""
    scenarios: Mapping[str, Any]
    """Scenario description (:func:`describe_episode`) per case of the main group."""


@dataclass(frozen=True)
class TaskResult:
    """Everything for one (group, case, controller, variant), per seed in seed order."""

    key: tuple[str, str, str, str]
    seeds: tuple[int, ...]
    summaries: tuple[dict[str, float], ...]
    terminated: tuple[bool, ...]
    reasons: tuple[str, ...]
    trajectory: Trajectory | None = None


class AgentLoadError(RuntimeError):
    """The agent asked for by path could not be loaded: the harness must not run without the
    row it was asked for (the message is the note it would have printed)."""


def agent_status(path: str | None = None) -> tuple[Any | None, str]:
    """The shipped agent (or the exported one saved at ``path``: a stem or any of its files)
    as a numpy policy, which needs neither torch nor SB3; or None and why not (agents absent,
    no shipped agent). An agent asked for by ``path`` that fails to load raises
    :class:`AgentLoadError` instead, so that the run fails rather than drop its row."""
    where = path or "agents/pretrained/"
    try:
        from agents import load_policy, load_pretrained, pretrained_available
    except ImportError as exc:  # the agents package is not installed
        note = f"no agent row: agents not importable ({exc})"
        if path is not None:
            raise AgentLoadError(note) from exc
        return None, note
    if path is None and not pretrained_available():
        return None, f"no agent row: no saved agent at {where}"
    try:
        agent = load_pretrained() if path is None else load_policy(path)
    except (ImportError, FileNotFoundError, OSError, KeyError, ValueError) as exc:
        note = f"no agent row: the agent at {where} failed to load ({exc})"
        if path is not None:
            raise AgentLoadError(note) from exc
        return None, note
    return agent, f"agent row: the residual agent saved at {where}"


def available_controllers() -> tuple[str, ...]:
    """The baselines present, in :data:`CONTROLLER_ORDER` (then any others)."""
    import baselines

    names = tuple(baselines.CONTROLLERS)
    return tuple(n for n in CONTROLLER_ORDER if n in names) + tuple(
        n for n in names if n not in CONTROLLER_ORDER)


def _fields(obj: Any, skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """A dataclass's fields (kind first), or its repr for anything else."""
    if is_dataclass(obj) and not isinstance(obj, type):
        return {"kind": type(obj).__name__,
                **{f.name: getattr(obj, f.name) for f in dc_fields(obj) if f.name not in skip}}
    return {"value": repr(obj)}


def describe_episode(venv: Any, i: int) -> dict[str, Any]:
    """Truck ``i``'s episode as the env drew it: road, speed, flow, pose, rates, actuator.

    A random road's seed and generated length are left out (they vary per episode)."""
    spec, cfg = venv.sim.specs[i], venv.config
    random_road = spec.road_seed is not None
    return {
        "scenario": spec.scenario, "speed_kmh": spec.speed_m_s * KMH_PER_M_S,
        "duration_s": spec.duration_s, "start_distance_m": spec.start_distance_m,
        "road": _fields(spec.road, skip=("seed", "length_m") if random_road else ()),
        "flow": _fields(spec.flow), "flow_scale": spec.flow_scale,
        "flow_at_start_lps": float(spec.flow_scale * np.asarray(spec.flow(np.zeros(1)))[0]),
        "pose_deg_at_t0": {name: round(math.degrees(float(getattr(spec.pose, name)(0.0))), 6)
                           for name in ("luffing", "rotation", "jet_elevation",
                                        "jet_azimuth")},
        "control_dt_s": cfg.control_dt_s, "plant_dt_s": cfg.params.sim.plant_dt_s,
        "force_limit_n": cfg.actuator.force_limit_n, "actuator_lag_s": cfg.actuator.lag_s,
        "stroke_limit_m": (cfg.termination.stroke_limit_m
                           or cfg.params.vehicle.stroke_limit_m),
    }


def run_slots(slots: Sequence[Slot], env_id: str = ENV_ID, agent: Any | None = None,
              progress: Any | None = None, agent_path: str | None = None) -> BatchResult:
    """Run ``slots`` in one vector env and summarise every truck (with one BLAS thread).

    Baseline slots (no agent): a :class:`StackedController` with a zero residual. Agent slots
    (``agent`` given, or loaded here when every slot's controller is ``"agent"``): the agent's
    env kwargs and base controller, the agent as the policy (loaded from ``agent_path``, or the
    shipped one, if ``agent`` is None). ``progress``: a queue (e.g. a
    ``multiprocessing.Manager().Queue()``) that receives the trucks' worth of work done, or
    a callable taking that number."""
    report = progress if progress is None or callable(progress) else progress.put
    if agent is None and slots and all(s.controller == AGENT_KEY for s in slots):
        agent, note = agent_status(agent_path)  # before the thread limits: imports torch
        if agent is None:
            raise RuntimeError(note)
    with single_threaded_blas():
        return _run_slots(slots, env_id, agent, report)


def _run_slots(slots: Sequence[Slot], env_id: str, agent: Any | None,
               report: Callable[[float], None] | None) -> BatchResult:
    from truck_env.config import build_config

    t0, c0 = time.perf_counter(), time.process_time()
    is_agent = all(s.controller == AGENT_KEY for s in slots)
    if is_agent:
        if agent is None:
            raise ValueError("run_slots: agent slots need an agent")
        ordered = list(slots)
        kwargs = {**dict(agent.env_kwargs), **EVAL_ENV_KWARGS}
        policy: Any = agent
        base = kwargs.pop("base_controller", None)
    elif any(s.controller == AGENT_KEY for s in slots):
        raise ValueError("run_slots: agent and baseline slots cannot share a batch")
    else:
        ordered = order_slots(slots)
        kwargs, policy = dict(EVAL_ENV_KWARGS), ZeroResidualPolicy()
        cfg = build_config(**kwargs)
        base = stacked_controller(ordered, cfg.params, cfg.params.sim.plant_dt_s)
    venv = make_batch_env(env_id, ordered, kwargs, base)
    try:
        reset_all(venv, ordered)
        scenarios: dict[str, Any] = {}
        for i, s in enumerate(ordered):
            if s.key[1] not in scenarios and not s.scenario_kwargs:
                scenarios[s.key[1]] = describe_episode(venv, i)
        trajs = rollout_batch(venv, policy, ordered, report)
    finally:
        venv.close()
    results = tuple(SlotResult(s, summarise(t, CASES[s.key[1]].settle_s), t.terminated,
                               t.reason,
                               t if s.keep else None)
                    for s, t in zip(ordered, trajs, strict=True))
    return BatchResult(results, time.perf_counter() - t0, time.process_time() - c0, scenarios)


def collect(batches: Sequence[BatchResult]) -> dict[tuple[str, str, str, str], TaskResult]:
    """Regroup truck results by (group, case, controller, variant), seeds ascending."""
    by: dict[tuple[str, str, str, str], list[SlotResult]] = {}
    for b in batches:
        for r in b.slots:
            by.setdefault(r.slot.key, []).append(r)
    out = {}
    for key, rs in by.items():
        rs = sorted(rs, key=lambda r: r.slot.seed)
        kept = next((r.trajectory for r in rs if r.trajectory is not None), None)
        out[key] = TaskResult(key, tuple(r.slot.seed for r in rs),
                              tuple(r.summary for r in rs), tuple(r.terminated for r in rs),
                              tuple(r.reason for r in rs), kept)
    return out
