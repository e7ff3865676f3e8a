"""action_layout="axle_pairs": one action per axle, applied to both of its struts."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import truck_env  # noqa: F401  (registers the env)

ENV_ID = "FireTruckAttitude-v0"
PAIRS = {"action_layout": "axle_pairs"}


def test_spaces_and_bad_input() -> None:
    env = gym.make(ENV_ID, **PAIRS)
    assert env.action_space.shape == (3,)
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", **PAIRS)
    assert venv.action_space.shape == (3, 3) and venv.single_action_space.shape == (3,)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(6,\); expected \(3,\)"):
        env.step(np.zeros(6, np.float32))
    with pytest.raises(ValueError, match="axle_pairs"):
        gym.make(ENV_ID, action_layout="diagonal")
    # one space per env: seeding one leaves the other alone
    other = gym.make(ENV_ID)
    assert other.action_space is not gym.make(ENV_ID).action_space


def test_checkers_pass() -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check

    check_env(gym.make(ENV_ID, **PAIRS).unwrapped, skip_render_check=True)
    sb3_check(gym.make(ENV_ID, base_controller="madrc", **PAIRS).unwrapped)


def _rollout(action_layout: str, actions: np.ndarray, scenario: str = "bump_one_side",
             base: str | None = "madrc") -> dict[str, np.ndarray]:
    env = gym.make(ENV_ID, base_controller=base, scenario=scenario,
                   action_layout=action_layout)
    env.reset(seed=0)
    keys = ("roll_rad", "heave_m", "pitch_rad", "actuator_force_n")
    rec: dict[str, list] = {k: [] for k in keys}
    for a in actions:
        info = env.step(a.astype(np.float32))[4]
        for k in keys:
            rec[k].append(np.copy(info[k]))
    return {k: np.array(v) for k, v in rec.items()}


def test_pairs_equal_the_same_force_on_both_struts() -> None:
    pairs = np.random.default_rng(0).uniform(-1, 1, (200, 3))
    got = _rollout("axle_pairs", pairs)
    ref = _rollout("wheels", np.repeat(pairs, 2, axis=1))
    for k in got:
        np.testing.assert_array_equal(got[k], ref[k])


@pytest.mark.parametrize("scenario", ["bump_one_side", "bump_two_sides", "paper_random"])
def test_pairs_cannot_roll_a_symmetric_truck(scenario: str) -> None:
    """Mirror symmetry: a left-right symmetric truck (boom on the centre line) driven by forces
    equal on left and right responds only in its symmetric modes, so the roll trajectory is
    MADRC's whatever the (paired) residual; heave and pitch do change."""
    steps = 300
    pairs = np.random.default_rng(1).uniform(-1, 1, (steps, 3))
    got = _rollout("axle_pairs", pairs, scenario)
    ref = _rollout("axle_pairs", np.zeros((steps, 3)), scenario)
    scale = np.abs(ref["roll_rad"]).max()
    np.testing.assert_allclose(got["roll_rad"], ref["roll_rad"], rtol=0, atol=1e-9 * scale)
    assert np.abs(got["heave_m"] - ref["heave_m"]).max() > 1e-4


def test_vector_env_matches_single_env_with_pairs() -> None:
    n, steps = 3, 50
    rng = np.random.default_rng(2)
    actions = rng.uniform(-1, 1, (steps, n, 3)).astype(np.float32)
    venv = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                        base_controller="madrc", **PAIRS)
    obs_v, _ = venv.reset(seed=[10, 11, 12])
    envs = [gym.make(ENV_ID, base_controller="madrc", **PAIRS) for _ in range(n)]
    obs_s = [e.reset(seed=10 + i)[0] for i, e in enumerate(envs)]
    np.testing.assert_allclose(obs_v, np.array(obs_s), rtol=1e-6, atol=1e-6)
    for a in actions:
        obs_v = venv.step(a)[0]
        obs_s = [e.step(a[i])[0] for i, e in enumerate(envs)]
        np.testing.assert_allclose(obs_v, np.array(obs_s), rtol=1e-5, atol=1e-6)
