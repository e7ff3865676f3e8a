"""One rollout path for every policy: run the env, record its ``info`` (Contract 4) as arrays.

A policy is anything with SB3's ``predict`` (Contract 3): a learned agent, a
``baselines.ControllerPolicy``, or :class:`ZeroResidualPolicy`, which commands a zero residual
so that the env's plant-rate base controller acts alone. The recording is a frozen
:class:`Trajectory` of numpy arrays in SI units; metrics are pure functions of it
(:mod:`experiments.metrics`). :func:`rollout_episode` runs one single env; the harness runs
many trucks at once through :func:`experiments.batch.rollout_batch`, which records the same
Trajectory from the native vector env (tests check the two agree).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any, Protocol

import numpy as np

N_ACTUATORS = 6

SCALAR_KEYS: tuple[str, ...] = (
    "time_s", "heave_m", "pitch_rad", "roll_rad", "heave_rate_m_s", "pitch_rate_rad_s",
    "roll_rate_rad_s", "vertical_acc_m_s2", "jet_force_n", "flow_lps", "n_clipped",
)
"""Contract 4 keys holding one number per step."""
WHEEL_KEYS: tuple[str, ...] = ("actuator_force_n", "base_force_n", "stroke_m",
                               "stroke_rate_m_s", "tyre_force_n", "road_height_m")
"""Contract 4 keys holding one number per wheel per step (wheel order of the architecture)."""
POSE_KEY = "pose_rad"
N_POSE = 4


class Policy(Protocol):
    """SB3's prediction interface (Contract 3)."""

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]: ...


class ZeroResidualPolicy:
    """Always commands a zero action: with ``env(base_controller=name)`` the base controller,
    running at the plant rate inside each control step, is the whole control."""

    def __init__(self, action_dim: int = N_ACTUATORS) -> None:
        if not (isinstance(action_dim, int) and action_dim > 0):
            raise ValueError(f"ZeroResidualPolicy.action_dim = {action_dim!r} must be a "
                             "positive int")
        self.action_dim = action_dim

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """Zeros of shape ``observation.shape[:-1] + (action_dim,)`` (batched or not)."""
        batch = np.shape(observation)[:-1]
        return np.zeros((*batch, self.action_dim), dtype=np.float32), state


@dataclass(frozen=True)
class Trajectory:
    """One recorded episode, sampled at the control rate (one row per ``env.step``), SI units.

    Arrays are copies, made read-only. ``policy``, ``scenario`` and ``seed`` label the rollout;
    ``terminated``/``truncated`` are the final step's flags and ``reason`` the env's stated
    cause of termination (``info["termination"]``, "" if none).
    """

    time_s: np.ndarray
    heave_m: np.ndarray
    pitch_rad: np.ndarray
    roll_rad: np.ndarray
    heave_rate_m_s: np.ndarray
    pitch_rate_rad_s: np.ndarray
    roll_rate_rad_s: np.ndarray
    vertical_acc_m_s2: np.ndarray
    jet_force_n: np.ndarray
    flow_lps: np.ndarray
    n_clipped: np.ndarray
    actuator_force_n: np.ndarray
    base_force_n: np.ndarray
    stroke_m: np.ndarray
    stroke_rate_m_s: np.ndarray
    tyre_force_n: np.ndarray
    road_height_m: np.ndarray
    pose_rad: np.ndarray
    reward: np.ndarray
    terminated: bool = False
    truncated: bool = False
    reason: str = ""
    policy: str = ""
    scenario: str = ""
    seed: int | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = None
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, np.ndarray):
                continue
            a = np.array(v, dtype=float)  # a copy: the env may reuse its buffers
            a.setflags(write=False)
            object.__setattr__(self, f.name, a)
            n = a.shape[0] if n is None else n
            if a.shape[0] != n:
                raise ValueError(f"Trajectory.{f.name} has {a.shape[0]} samples; expected {n}")
            want = (N_ACTUATORS,) if f.name in WHEEL_KEYS else (N_POSE,) if (
                f.name == POSE_KEY) else ()
            if a.shape[1:] != want:
                raise ValueError(f"Trajectory.{f.name} has shape {a.shape}; expected "
                                 f"{(n, *want)}")
        if not n:
            raise ValueError("Trajectory: no samples")

    @property
    def n_steps(self) -> int:
        return int(self.time_s.shape[0])

    @property
    def dt_s(self) -> float:
        """Sampling interval (the env's control step) [s]."""
        return float(self.time_s[1] - self.time_s[0]) if self.n_steps > 1 else float("nan")

    def window(self, keep: np.ndarray) -> Trajectory:
        """The samples where the boolean ``keep`` (n_steps,) is True, as a new Trajectory."""
        keep = np.asarray(keep, dtype=bool)
        if keep.shape != (self.n_steps,):
            raise ValueError(f"Trajectory.window: keep has shape {keep.shape}; expected "
                             f"({self.n_steps},)")
        changes = {f.name: getattr(self, f.name)[keep] for f in fields(self)
                   if isinstance(getattr(self, f.name), np.ndarray)}
        return replace(self, **changes)

    @classmethod
    def from_infos(cls, infos: list[Mapping[str, Any]], rewards: list[float],
                   **labels: Any) -> Trajectory:
        """Stack per-step ``info`` dicts (Contract 4) into a Trajectory."""
        if not infos:
            raise ValueError("Trajectory.from_infos: no steps recorded")
        snaps = [snapshot_info(i) for i in infos]
        arrays = {k: np.stack([s[k] for s in snaps]) for k in RECORDED_KEYS}
        return cls(**arrays, reward=np.asarray(rewards, dtype=float), **labels)


RECORDED_KEYS: tuple[str, ...] = (*SCALAR_KEYS, *WHEEL_KEYS, POSE_KEY)


def snapshot_info(info: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Copy the Contract 4 arrays out of one step's ``info`` (the env may reuse its buffers,
    so a reference kept until the episode ends could show later values)."""
    missing = [k for k in RECORDED_KEYS if k not in info]
    if missing:
        raise KeyError(f"env info lacks Contract 4 key(s) {missing}")
    return {k: np.array(info[k], dtype=float) for k in RECORDED_KEYS}


def rollout_episode(env: Any, policy: Policy, *, seed: int | None = None,
                    options: Mapping[str, Any] | None = None, max_steps: int | None = None,
                    policy_name: str = "", scenario: str = "") -> Trajectory:
    """Run one episode of a single (non-vector) env with ``policy`` and record it.

    Stops at ``terminated`` or ``truncated`` (or after ``max_steps`` steps). The policy is
    queried deterministically with SB3's ``state``/``episode_start`` so recurrent policies work.
    """
    if max_steps is not None and max_steps < 1:
        raise ValueError(f"rollout_episode.max_steps = {max_steps!r} must be >= 1 or None")
    obs, _ = env.reset(seed=seed, options=dict(options) if options else None)
    state, start = None, np.array([True])
    infos: list[dict[str, np.ndarray]] = []
    rewards: list[float] = []
    terminated = truncated = False
    info: Mapping[str, Any] = {}
    while not (terminated or truncated):
        action, state = policy.predict(obs, state=state, episode_start=start,
                                       deterministic=True)
        start = np.array([False])
        obs, reward, terminated, truncated, info = env.step(action)
        infos.append(snapshot_info(info))
        rewards.append(float(reward))
        if max_steps is not None and len(infos) >= max_steps:
            break
    reason = str(info.get("termination", "")) if terminated else ""
    return Trajectory.from_infos(infos, rewards, terminated=bool(terminated),
                                 truncated=bool(truncated), reason=reason,
                                 policy=policy_name, scenario=scenario, seed=seed)
