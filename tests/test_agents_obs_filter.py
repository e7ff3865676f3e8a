"""The policy's observation low-pass (agents/obs_filter.py): the first-order filter law, its
state through ``predict`` (SB3's recurrent protocol), the training wrapper, the config key."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from agents.numpy_policy import NumpyPolicy, load_policy
from agents.obs_filter import check_alpha, low_pass


def _linear_policy(alpha: float | None, obs_dim: int = 4) -> NumpyPolicy:
    w = np.arange(2 * obs_dim, dtype=float).reshape(2, obs_dim) / 10.0
    return NumpyPolicy([w], [np.zeros(2)], activation=None, output="clip",
                       action_low=-np.full(2, 100.0), action_high=np.full(2, 100.0),
                       obs_filter_alpha=alpha)


def test_first_order_filter_step_response_is_geometric() -> None:
    """y_k = y_{k-1} + α (x_k − y_{k-1}) from y_0 = x_0: a unit step after a zero start gives
    1 − (1 − α)^k, the discrete first-order law."""
    alpha = 0.3
    y = low_pass(np.zeros(3), None, None, alpha)
    for k in range(1, 8):
        y = low_pass(np.ones(3), y, None, alpha)
        np.testing.assert_allclose(y, 1.0 - (1.0 - alpha) ** k, rtol=0, atol=1e-15)


def test_white_noise_std_falls_by_sqrt_alpha_over_two_minus_alpha() -> None:
    alpha, n = 0.3, 200_000
    x = np.random.default_rng(0).standard_normal((n, 1))
    y, out = None, np.empty(n)
    for k in range(n):
        y = low_pass(x[k], y, None, alpha)
        out[k] = y[0]
    expected = math.sqrt(alpha / (2.0 - alpha))
    assert abs(out[1000:].std() / expected - 1.0) < 0.02


def test_predict_threads_the_filter_through_state_and_restarts_on_episode_start() -> None:
    raw = _linear_policy(None)
    filt = _linear_policy(0.5)
    obs = np.random.default_rng(1).standard_normal((5, 3, 4))  # steps, envs, obs
    state, y = None, obs[0].copy()
    for k in range(5):
        start = np.array([k == 0, k == 3, False])
        if k:
            y = y + 0.5 * (obs[k] - y)
            y[start] = obs[k][start]
        action, state = filt.predict(obs[k], state=state, episode_start=start)
        np.testing.assert_allclose(action, raw.predict(y)[0], rtol=1e-6)
        np.testing.assert_allclose(state, y, rtol=0, atol=1e-15)
    _, s1 = filt.predict(obs[0, 0])
    np.testing.assert_allclose(s1, obs[0, 0])  # no state: the episode's first step
    with pytest.raises(ValueError, match="state of shape"):
        filt.predict(obs[1], state=np.zeros((2, 4)))


def test_alpha_one_is_no_filter_and_the_range_is_checked() -> None:
    obs = np.random.default_rng(2).standard_normal((3, 4))
    a1, _ = _linear_policy(1.0).predict(obs, state=np.zeros((3, 4)))
    np.testing.assert_array_equal(a1, _linear_policy(None).predict(obs)[0])
    for bad in (0.0, -0.1, 1.5, float("nan"), True, "0.3"):
        with pytest.raises(ValueError, match="obs_filter_alpha"):
            check_alpha(bad)


def test_alpha_is_saved_with_the_policy(tmp_path: Path) -> None:
    _linear_policy(0.25).save(tmp_path / "p", algo="ppo")
    assert load_policy(tmp_path / "p").obs_filter_alpha == 0.25
    _linear_policy(None).save(tmp_path / "q", algo="ppo")
    assert load_policy(tmp_path / "q").obs_filter_alpha is None


def test_training_wrapper_filters_and_restarts_where_an_episode_ends() -> None:
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.vec import LowPassVecEnv

    class Counter(gym.Env):
        """obs = the step count; ends after 3 steps."""

        observation_space = gym.spaces.Box(-1e9, 1e9, (1,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

        def reset(self, *, seed=None, options=None):
            self.k = 0
            return np.array([10.0], np.float32), {}

        def step(self, action):
            self.k += 1
            return np.array([10.0 + self.k], np.float32), 0.0, self.k == 3, False, {}

    venv = LowPassVecEnv(DummyVecEnv([Counter]), 0.5)
    y = venv.reset()
    assert y[0, 0] == 10.0
    seen = []
    for _ in range(4):
        obs, _, done, infos = venv.step(np.zeros((1, 1)))
        seen.append((float(obs[0, 0]), bool(done[0]), infos[0].get("terminal_observation")))
    # 10 -> 10.5 (x=11) -> 11.25 (x=12); step 3 ends: terminal filtered 11.25 + .5(13 - 11.25)
    assert seen[0][0] == 10.5 and seen[1][0] == 11.25
    assert seen[2][1] and float(seen[2][2][0]) == pytest.approx(12.125)
    assert seen[2][0] == 10.0  # the new episode's first observation, unfiltered
    assert seen[3][0] == 10.5


def test_config_key_is_validated() -> None:
    pytest.importorskip("stable_baselines3")
    from agents.config import validate_section

    ok = validate_section("ppo", {"n_timesteps": 10, "obs_filter_alpha": 0.3})
    assert ok.obs_filter_alpha == 0.3 and ok.to_dict()["obs_filter_alpha"] == 0.3
    with pytest.raises(ValueError, match="obs_filter_alpha"):
        validate_section("ppo", {"n_timesteps": 10, "obs_filter_alpha": 2})
