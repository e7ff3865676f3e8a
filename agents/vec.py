"""An SB3 ``VecEnv`` over the env's native batched twin (one array step for all trucks).

``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` steps N trucks with array
operations (MADRC batched too), an order of magnitude faster than N single envs in a
``DummyVecEnv`` here. Its Gymnasium next-step autoreset is turned into SB3's same-step reset:
a sub-env that ends is reset at once through the env's ``reset_mask`` option, and its last
observation goes to ``info["terminal_observation"]`` (``"TimeLimit.truncated"`` set on
truncation), exactly what SB3's ``DummyVecEnv`` does.

Per sub-env, every episode is reseeded from the training seed range and may draw its scenario
from a training mix (as :class:`agents.envs.TrainingRoadSeeds`); the reward may be the
J-shaped one of :class:`agents.envs.AttitudeCostReward` (same formula, batched).

``twin=True`` (with a shaped reward) runs a second batch of trucks on the same roads, seeds
and options with the zero residual, i.e. the base controller alone, and rewards the agent
with ``cost_twin − cost_agent`` per step (times the mix entry's ``reward_scale``). The twin's
cost does not depend on the agent's actions, so this leaves the optimal policy unchanged, but
it removes the road-to-road variation of the return (common random numbers): the advantage
left for PPO is the residual's own effect. While the twin is terminated its cost counts as 0.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ._deps import require_rl
from .envs import ATTITUDE_KEYS, FORCE_KEY, RewardShaping, _check_mix, draw_entry, make_native_vec
from .obs_filter import low_pass
from .seeds import draw_training_seed

require_rl("agents.vec (the training VecEnv)")

from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvWrapper  # noqa: E402


class TruckVecEnv(VecEnv):
    """N trucks of FireTruckAttitude-v0 as an SB3 VecEnv (training: training seeds only)."""

    def __init__(self, num_envs: int, env_kwargs: Mapping[str, Any],
                 reward: Mapping[str, Any] | None = None,
                 mix: Sequence[Mapping[str, Any]] | None = None, twin: bool = False) -> None:
        if twin and reward is None:
            raise ValueError("twin=True needs a shaped reward (reward kwargs)")
        self.venv = make_native_vec(num_envs, env_kwargs)
        self.twin = make_native_vec(num_envs, env_kwargs) if twin else None
        self._twin_alive = np.ones(num_envs, dtype=bool)
        self._scale = np.ones(num_envs)
        super().__init__(num_envs, self.venv.single_observation_space,
                         self.venv.single_action_space)
        self._mix = _check_mix(mix or [])
        self._seed_rngs = [np.random.default_rng() for _ in range(num_envs)]
        self._reward = None if reward is None else RewardShaping(**dict(reward))
        self._actions: np.ndarray | None = None
        self._started = False
        self.last_road_seeds: list[int | None] = [None] * num_envs

    # ------------------------------------------------------------------ resets
    def _reset_one(self, i: int) -> np.ndarray:
        seed = draw_training_seed(self._seed_rngs[i])
        self.last_road_seeds[i] = seed
        seeds: list[int | None] = [None] * self.num_envs
        seeds[i] = seed
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[i] = True
        opts, self._scale[i] = draw_entry(self._mix, self._seed_rngs[i])
        options = {**(opts or {}), **(self._options[i] or {}), "reset_mask": mask}
        obs, _ = self.venv.reset(seed=seeds, options=options)
        if self.twin is not None:
            self.twin.reset(seed=seeds, options=dict(options))
            self._twin_alive[i] = True
        return obs[i]

    def reset(self) -> np.ndarray:
        for i, s in enumerate(self._seeds):
            if s is not None:
                self._seed_rngs[i] = np.random.default_rng(s)
        if not self._started:  # the native env's first reset must cover every sub-env
            self.venv.reset(seed=list(range(self.num_envs)))
            if self.twin is not None:
                self.twin.reset(seed=list(range(self.num_envs)))
            self._started = True
        obs = np.stack([self._reset_one(i) for i in range(self.num_envs)])
        self._reset_seeds()
        self._reset_options()
        return obs

    # ------------------------------------------------------------------ steps
    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, env_reward, terminated, truncated, info = self.venv.step(self._actions)
        obs = np.array(obs)
        reward = np.asarray(env_reward, dtype=np.float64)
        if self._reward is not None:
            reward = self._shaped(info, terminated)
            if self.twin is not None:
                _, _, t_term, t_trunc, t_info = self.twin.step(np.zeros_like(self._actions))
                reward -= self._twin_alive * self._shaped(t_info, np.zeros(self.num_envs))
                self._twin_alive &= ~np.logical_or(t_term, t_trunc)
            reward = reward * self._scale
        dones = np.logical_or(terminated, truncated)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = obs[i].copy()
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            obs[i] = self._reset_one(int(i))
        return obs, reward.astype(np.float32), dones, infos

    def _shaped(self, info: Mapping[str, Any], terminated: np.ndarray) -> np.ndarray:
        x = np.stack([np.asarray(info[k], dtype=float) for k in ATTITUDE_KEYS], axis=1)
        return self._reward.reward(x, np.asarray(info[FORCE_KEY], dtype=float), terminated)

    # ------------------------------------------------------------------ VecEnv plumbing
    def close(self) -> None:
        self.venv.close()
        if self.twin is not None:
            self.twin.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        n = len(self._get_indices(indices))
        return [getattr(self.venv, attr_name, None)] * n

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        raise AttributeError(f"TruckVecEnv: cannot set {attr_name!r} on the batched env")

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                   **method_kwargs: Any) -> list[Any]:
        raise AttributeError(f"TruckVecEnv: no per-sub-env method {method_name!r}")

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs


class LowPassVecEnv(VecEnvWrapper):
    """The training envs' observations through the policy's low-pass (:mod:`agents.obs_filter`,
    config key ``obs_filter_alpha``), so that the policy learns on what it will see deployed.
    A sub-env that ends restarts its filter on the new episode's first observation; its
    ``terminal_observation`` is filtered as the step it ends."""

    def __init__(self, venv: VecEnv, alpha: float) -> None:
        super().__init__(venv)
        self.alpha = float(alpha)
        self._y: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self._y = low_pass(obs, None, None, self.alpha)
        return self._y.astype(obs.dtype)

    def step_wait(self):
        obs, reward, done, infos = self.venv.step_wait()
        prev = self._y
        for i in np.flatnonzero(done):
            term = infos[i].get("terminal_observation")
            if term is not None and prev is not None:
                infos[i]["terminal_observation"] = (
                    prev[i] + self.alpha * (term - prev[i])).astype(term.dtype)
        self._y = low_pass(obs, prev, done, self.alpha)
        return self._y.astype(obs.dtype), reward, done, infos
