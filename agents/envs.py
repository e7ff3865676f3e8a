"""Environments for training and evaluation: road-seed control, the J-shaped reward, VecEnvs.

* :class:`TrainingRoadSeeds` reseeds every episode from the training seed range of
  :mod:`agents.seeds`, so no training road can coincide with a held-out one.
* :class:`FixedRoadSeed` runs every episode of an env on one given seed (evaluation).
* :class:`AttitudeCostReward` replaces the env's reward by the per-step linearisation of the
  bar's cost ``J = Σ_c RMS_c / RMS_c,passive`` around MADRC, plus a force term: see its doc.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from .config import ENV_ID
from .seeds import draw_training_seed

ATTITUDE_KEYS = ("heave_m", "pitch_rad", "roll_rad")
"""Info keys of the three attitude channels of J (Contract 4), SI."""
FORCE_KEY = "actuator_force_n"


def make_single_env(env_kwargs: Mapping[str, Any]) -> gym.Env:
    """``gymnasium.make(FireTruckAttitude-v0, **env_kwargs)`` (imports truck_env)."""
    import truck_env  # noqa: F401  (registers the env id)

    return gym.make(ENV_ID, **dict(env_kwargs))


def _check_mix(mix: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Validate a training mix (see :class:`TrainingRoadSeeds`); unknown keys raise."""
    out = []
    for i, entry in enumerate(mix):
        unknown = sorted(set(entry) - set(MIX_KEYS))
        if unknown:
            raise ValueError(f"train_mix[{i}]: unknown key(s) {unknown}; allowed: "
                             f"{list(MIX_KEYS)}")
        if "scenario" not in entry:
            raise ValueError(f"train_mix[{i}]: 'scenario' is required")
        weight = float(entry.get("weight", 1.0))
        if not weight > 0:
            raise ValueError(f"train_mix[{i}].weight = {weight!r} must be > 0")
        kwargs = dict(entry.get("scenario_kwargs") or {})
        for k, v in kwargs.items():
            if isinstance(v, list | tuple) and (len(v) != 2 or not float(v[0]) <= float(v[1])):
                raise ValueError(f"train_mix[{i}].scenario_kwargs.{k} = {v!r}: a range must "
                                 "be [low, high] with low <= high")
        scale = float(entry.get("reward_scale", 1.0))
        if not scale > 0:
            raise ValueError(f"train_mix[{i}].reward_scale = {scale!r} must be > 0")
        out.append({"scenario": entry["scenario"], "weight": weight, "scenario_kwargs": kwargs,
                    "randomization": entry.get("randomization"), "reward_scale": scale})
    return out


MIX_KEYS = ("scenario", "weight", "scenario_kwargs", "randomization", "reward_scale")
"""Keys of one ``train_mix`` entry: scenario name, relative weight, scenario kwargs (a
``[low, high]`` pair is drawn uniformly per episode, ``[a, b, ...]`` of strings one of them),
the env's ``randomization`` dict for it (null: none) and a factor on its shaped reward (1:
balances scenarios whose costs differ by an order of magnitude, e.g. bumps vs rough road)."""


def draw_entry(mix: Sequence[Mapping[str, Any]], rng: np.random.Generator
               ) -> tuple[dict[str, Any] | None, float]:
    """(reset options, reward scale) of one training episode drawn from a checked ``mix``."""
    if not mix:
        return None, 1.0
    w = np.array([m["weight"] for m in mix], dtype=float)
    entry = mix[int(rng.choice(len(mix), p=w / w.sum()))]
    kwargs = {}
    for k, v in entry["scenario_kwargs"].items():
        if isinstance(v, list | tuple) and v and isinstance(v[0], str):
            kwargs[k] = v[int(rng.integers(len(v)))]
        elif isinstance(v, list | tuple):
            kwargs[k] = float(rng.uniform(float(v[0]), float(v[1])))
        else:
            kwargs[k] = v
    return ({"scenario": entry["scenario"], "scenario_kwargs": kwargs,
             "randomization": entry["randomization"]}, float(entry["reward_scale"]))


def make_native_vec(num_envs: int, env_kwargs: Mapping[str, Any]) -> Any:
    """The env's native batched twin with ``num_envs`` trucks (Gymnasium VectorEnv)."""
    import truck_env  # noqa: F401  (registers the env id)

    return gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        **dict(env_kwargs))


class TrainingRoadSeeds(gym.Wrapper):
    """Reset every episode with a fresh seed from the training range (never a held-out one).

    The seeds are drawn from this wrapper's own generator, itself seeded by the first
    ``reset(seed=...)`` (as SB3's ``VecEnv.seed`` does), so a run is reproducible. With a
    ``mix`` (list of :data:`MIX_KEYS` mappings), each episode also draws a scenario by weight,
    its scenario kwargs, and passes them with its randomisation as reset options.
    """

    def __init__(self, env: gym.Env, mix: Sequence[Mapping[str, Any]] | None = None) -> None:
        super().__init__(env)
        self._seed_rng = np.random.default_rng()
        self._mix = _check_mix(mix or [])
        self.last_road_seed: int | None = None
        self.last_options: dict[str, Any] | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._seed_rng = np.random.default_rng(seed)
        self.last_road_seed = draw_training_seed(self._seed_rng)
        drawn, _ = draw_entry(self._mix, self._seed_rng)
        self.last_options = {**(drawn or {}), **(options or {})} or None
        return self.env.reset(seed=self.last_road_seed, options=self.last_options)


class FixedRoadSeed(gym.Wrapper):
    """Every episode of this env runs on road seed ``road_seed`` (evaluation envs)."""

    def __init__(self, env: gym.Env, road_seed: int) -> None:
        super().__init__(env)
        self.road_seed = int(road_seed)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        return self.env.reset(seed=self.road_seed, options=options)


class RewardShaping:
    """Weights of the J-shaped reward (see :class:`AttitudeCostReward`), validated."""

    def __init__(self, passive_rms: Sequence[float], base_rms: Sequence[float],
                 base_force_rms_n: float, force_weight: float = 0.1,
                 termination_penalty: float = 100.0) -> None:
        p, m = np.asarray(passive_rms, dtype=float), np.asarray(base_rms, dtype=float)
        if p.shape != (3,) or m.shape != (3,) or not (np.all(p > 0) and np.all(m > 0)):
            raise ValueError(f"passive_rms = {p} and base_rms = {m} must be 3 positive values")
        if not base_force_rms_n > 0:
            raise ValueError(f"base_force_rms_n = {base_force_rms_n!r} must be > 0 N")
        if not force_weight >= 0 or not termination_penalty >= 0:
            raise ValueError(f"force_weight = {force_weight!r} and termination_penalty = "
                             f"{termination_penalty!r} must be >= 0")
        self.w = 1.0 / (p * m)  # [1/m², 1/rad², 1/rad²]
        self.w_force = float(force_weight) / (6.0 * float(base_force_rms_n) ** 2)  # [1/N²]
        self.penalty = float(termination_penalty)

    def reward(self, attitude: np.ndarray, force_n: np.ndarray, terminated: np.ndarray
               ) -> np.ndarray:
        """(N,) rewards from attitude (N, 3) [m, rad, rad], forces (N, 6) [N], flags (N,)."""
        cost = (attitude * attitude) @ self.w + self.w_force * np.einsum("ij,ij->i", force_n,
                                                                          force_n)
        return -cost - self.penalty * np.asarray(terminated, dtype=float)


class AttitudeCostReward(gym.Wrapper):
    """Reward shaped by the same normalised terms as the bar's cost J.

    ``r = −Σ_c x_c² / (P_c · M_c) − w_F · mean_i(F_i²) / F_M² − [terminated] · penalty``

    with ``x_c`` heave [m], pitch, roll [rad] at the end of the control step, ``P_c`` and
    ``M_c`` their RMS under the passive suspension and under MADRC on reference roads, ``F_i``
    the applied actuator forces [N] and ``F_M`` MADRC's force RMS. Why: the episode mean of the
    first sum equals Σ_c RMS_c² / (P_c M_c), whose first-order change about MADRC is twice that
    of J; the force term is the squared force-RMS ratio that the bar caps at 1.2. The penalty
    (dimensionless, in units of the per-step cost) removes the incentive to end an episode
    early that a negative per-step reward would otherwise give. The env's own reward is kept
    in ``info["env_reward"]``.
    """

    def __init__(self, env: gym.Env, **reward_kwargs: Any) -> None:
        super().__init__(env)
        self.shaping = RewardShaping(**reward_kwargs)

    def step(self, action):
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        x = np.array([[info[k] for k in ATTITUDE_KEYS]], dtype=float)
        force = np.asarray(info[FORCE_KEY], dtype=float)[None]
        reward = float(self.shaping.reward(x, force, np.array([terminated]))[0])
        info = dict(info)
        info["env_reward"] = env_reward
        return obs, reward, terminated, truncated, info


def env_factory(env_kwargs: Mapping[str, Any], reward: Mapping[str, Any] | None,
                road_seed: int | None = None, monitor: bool = True,
                mix: Sequence[Mapping[str, Any]] | None = None) -> Callable[[], gym.Env]:
    """A picklable-enough thunk for SB3 VecEnvs.

    ``road_seed=None``: training env (:class:`TrainingRoadSeeds` with ``mix``); otherwise a
    fixed-seed evaluation env. ``reward``: kwargs of :class:`AttitudeCostReward`, or None
    for the env's own reward.
    """
    kwargs = dict(env_kwargs)
    reward = None if reward is None else dict(reward)
    mix = _check_mix(mix or [])

    def thunk() -> gym.Env:
        from stable_baselines3.common.monitor import Monitor

        env = make_single_env(kwargs)
        env = TrainingRoadSeeds(env, mix) if road_seed is None else FixedRoadSeed(env, road_seed)
        if reward is not None:
            env = AttitudeCostReward(env, **reward)
        return Monitor(env) if monitor else env

    return thunk


def make_vec_env(thunks: Sequence[Callable[[], gym.Env]], kind: str = "dummy"):
    """DummyVecEnv or SubprocVecEnv over ``thunks``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if kind == "subproc" and len(thunks) > 1:
        return SubprocVecEnv(list(thunks), start_method="fork")
    return DummyVecEnv(list(thunks))
