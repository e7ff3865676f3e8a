"""Left-right mirror symmetry (agents/symmetry.py): the maps, the env's consistency with them,
the symmetric observation statistics and the equivariant, zero-initialised PPO policy."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

from agents import agent as agent_mod
from agents.config import CONFIG_DIR, load_config, validate_section
from agents.evaluate import RECORDED, ZeroPolicy, rollout
from agents.symmetry import (
    MirrorActorCriticPolicy,
    MirroredRunningMeanStd,
    MirrorMap,
    action_mirror,
    mirror_policy_kwargs,
    observation_mirror,
    observation_mirror_for,
    symmetrize_normalizer,
)
from truck_env.physics.sensors import MEAS_NAMES

PREVIEW = (0.0, 0.25, 0.5)
BASE_KW: dict[str, Any] = {"scenario": "paper_random", "base_controller": "madrc",
                           "include_base_force": True, "preview_distances_m": PREVIEW,
                           "scenario_kwargs": {"duration_s": 1.0}}


# ------------------------------------------------------------------------------ the maps

def test_observation_mirror_layout_and_involution() -> None:
    m = observation_mirror(include_base_force=True, n_preview=len(PREVIEW))
    assert m.size == 31 + 6 + 6
    idx = {n: i for i, n in enumerate(MEAS_NAMES)}
    flipped = {n for n in MEAS_NAMES if m.sign[idx[n]] < 0}
    assert flipped == {"roll", "roll_rate", "rotation", "jet_azimuth"}
    assert m.offset[idx["jet_azimuth"]] == pytest.approx(math.pi)  # β → π − β, scale 1 rad
    assert np.count_nonzero(m.offset) == 1
    for prefix in ("stroke_", "stroke_rate_", "actuator_force_"):
        got = [MEAS_NAMES[m.perm[idx[f"{prefix}{w}"]]] for w in range(1, 7)]
        assert got == [f"{prefix}{w}" for w in (2, 1, 4, 3, 6, 5)]
    unchanged = ("heave", "pitch", "heave_rate", "pitch_rate", "vertical_acc", "jet_force",
                 "flow", "luffing", "jet_elevation")
    assert all(m.perm[idx[n]] == idx[n] and m.sign[idx[n]] == 1 for n in unchanged)
    np.testing.assert_array_equal(m.perm[31:37], 31 + np.array([1, 0, 3, 2, 5, 4]))
    np.testing.assert_array_equal(m.perm[37:], [40, 41, 42, 37, 38, 39])  # left <-> right
    x = np.random.default_rng(0).normal(size=(9, m.size))
    np.testing.assert_allclose(m.apply(m.apply(x)), x, atol=1e-12)
    np.testing.assert_array_equal(action_mirror().perm, [1, 0, 3, 2, 5, 4])
    np.testing.assert_array_equal(action_mirror("axle_pairs").perm, [0, 1, 2])
    assert observation_mirror_for(BASE_KW).size == m.size
    with pytest.raises(ValueError, match="involutive"):
        MirrorMap(np.array([1, 2, 0]), np.ones(3), np.zeros(3))


def _bump_run(side: str, rotation_deg: float, azimuth_deg: float, scenario: str = "bump_one_side"
              ) -> tuple[np.ndarray, dict[str, Any]]:
    """Observations (T, n) of MADRC (zero residual) over a 2 s bump case, bump 0.5 m ahead."""
    import gymnasium as gym

    import truck_env  # noqa: F401  (registers the env)
    from truck_env.physics.params import table1_params
    from truck_env.scenarios import make_scenario

    p = table1_params()
    p = p.with_changes(boom=dataclasses.replace(p.boom, rotation_deg=rotation_deg,
                                                jet_azimuth_deg=azimuth_deg))
    sc = make_scenario(scenario, duration_s=2.0, start_m=0.5)
    sc = sc.with_changes(road_kwargs=tuple({**sc.road_kwargs_dict, "side": side}.items()))
    kw = {**BASE_KW, "scenario": sc, "params": p}
    kw.pop("scenario_kwargs")
    env = gym.make_vec("FireTruckAttitude-v0", num_envs=1, vectorization_mode="vector_entry_point",
                       **kw)
    obs, _ = env.reset(seed=[0])
    out = [obs[0]]
    for _ in range(199):
        obs, *_ = env.step(np.zeros((1, 6), dtype=np.float32))
        out.append(obs[0])
    env.close()
    return np.array(out, dtype=np.float64), kw


def test_env_observation_of_the_mirrored_case_is_the_mirrored_observation() -> None:
    """Bump under the left track, boom slewed γ = 7°, monitor β = 45°, versus the bump under
    the right track with γ = −7°, β = 135° (the mirror image: β is measured from +y, so
    β → π − β): every observation of the second run is M(observation of the first), to float32
    rounding, with MADRC acting, base forces and preview in the observation. β → −β would not
    be (checked too), so the map is not the naive sign flip."""
    left, kw = _bump_run("left", 7.0, 45.0)
    right, _ = _bump_run("right", -7.0, 135.0)
    m = observation_mirror_for(kw)
    mirrored = m.apply(left)
    assert np.abs(left - mirrored).max() > 0.1  # a genuinely asymmetric case
    assert np.ptp(left[:, MEAS_NAMES.index("roll")]) > 0.01  # the bump rolls the truck
    np.testing.assert_allclose(right, mirrored, rtol=0.0, atol=1e-5)
    naive, _ = _bump_run("right", -7.0, -45.0)
    naive_map = MirrorMap(m.perm, m.sign, np.zeros(m.size))
    assert np.abs(naive - naive_map.apply(left)).max() > 1e-2


def test_symmetric_case_is_a_fixed_point_of_the_mirror() -> None:
    """Bump under both tracks, boom straight ahead, monitor forward (β = 90°): M(o) = o."""
    obs, kw = _bump_run("both", 0.0, 90.0, scenario="bump_two_sides")
    m = observation_mirror_for(kw)
    np.testing.assert_allclose(m.apply(obs), obs, rtol=0.0, atol=1e-6)
    assert np.abs(obs[:, MEAS_NAMES.index("pitch")]).max() > 0.01


# --------------------------------------------------------------- normalisation statistics

def test_mirrored_running_statistics_commute_with_the_mirror() -> None:
    m = observation_mirror(True, 2)
    rms = MirroredRunningMeanStd(m)
    rng = np.random.default_rng(1)
    for _ in range(5):  # deliberately asymmetric data (offsets per component)
        rms.update(rng.normal(loc=np.arange(m.size) * 0.1, scale=1 + np.arange(m.size) / 10,
                              size=(32, m.size)))
    np.testing.assert_allclose(m.apply(rms.mean), rms.mean, atol=1e-12)
    np.testing.assert_array_equal(rms.var[m.perm], rms.var)
    o = rng.normal(size=(7, m.size)) * 3

    def norm(x: np.ndarray) -> np.ndarray:
        return np.clip((x - rms.mean) / np.sqrt(rms.var + 1e-8), -10, 10)

    np.testing.assert_allclose(norm(m.apply(o)), m.linear().apply(norm(o)), atol=1e-9)
    assert rms.copy().mean.tolist() == rms.mean.tolist()


# ------------------------------------------------------------------------------ the policy

def _mirror_agent(use_sde: bool, zero: bool = True, layout: str = "wheels"
                  ) -> agent_mod.ResidualAgent:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.envs import make_single_env
    from agents.policies import zero_init_residual

    kw = {**BASE_KW, "action_layout": layout}
    mirror = observation_mirror_for(kw)
    venv = VecNormalize(DummyVecEnv([lambda: make_single_env(kw)]))
    symmetrize_normalizer(venv, mirror)
    model = PPO(MirrorActorCriticPolicy, venv, n_steps=64, batch_size=64, seed=0, device="cpu",
                use_sde=use_sde,
                policy_kwargs={"net_arch": {"pi": [], "vf": [16]},
                               **mirror_policy_kwargs(mirror, normalized=True,
                                                      action_layout=layout)})
    if zero:
        zero_init_residual(model)
    venv.reset()
    for _ in range(20):  # non-trivial statistics
        venv.step(np.random.default_rng(2).uniform(-1, 1, (1, *venv.action_space.shape))
                  .astype(np.float32))
    return agent_mod.ResidualAgent(model, agent_mod.snapshot_normalizer(venv), "ppo", kw)


def test_untrained_mirror_policy_is_exactly_madrc() -> None:
    from agents.policies import is_zero_residual

    agent = _mirror_agent(use_sde=True)
    assert is_zero_residual(agent.model)
    obs = np.random.default_rng(0).normal(size=(5, 43))
    assert np.all(agent.predict(obs)[0] == 0.0)
    got = rollout(agent, BASE_KW, [0], vectorized=False)[0]
    ref = rollout(ZeroPolicy(), BASE_KW, [0], vectorized=False)[0]
    for key in RECORDED:
        np.testing.assert_array_equal(got[key], ref[key])


@pytest.mark.parametrize(("use_sde", "layout"), [(True, "wheels"), (False, "wheels"),
                                               (True, "axle_pairs")])
def test_trained_mirror_policy_is_equivariant_and_survives_save_load(use_sde: bool, layout: str,
                                                                     tmp_path: Path) -> None:
    """Random weights: π(M_o o) = M_a π(o) on raw observations, through the saved normaliser
    (axle pairs: M_a the identity, an invariant policy); the same after save / load."""
    import torch

    agent = _mirror_agent(use_sde, zero=False, layout=layout)
    with torch.no_grad():
        for p in agent.model.policy.parameters():
            p.add_(0.05 * torch.randn_like(p))
    m, ma = observation_mirror_for(agent.env_kwargs), action_mirror(layout)
    obs = np.random.default_rng(3).normal(scale=0.3, size=(11, m.size))
    obs[:, MEAS_NAMES.index("jet_azimuth")] = np.deg2rad(45.0)  # a realistic pose
    a = agent.predict(obs)[0]
    assert a.shape == (11, ma.size) and np.abs(a).max() > 1e-3
    assert layout == "axle_pairs" or np.abs(a - a[:, ma.perm]).max() > 1e-3
    np.testing.assert_allclose(agent.predict(m.apply(obs))[0], ma.apply(a), atol=1e-5)
    agent.save(tmp_path / "a")
    loaded = agent_mod.load_agent(tmp_path / "a")
    assert isinstance(loaded.model.policy, MirrorActorCriticPolicy)
    np.testing.assert_array_equal(loaded.predict(obs)[0], a)
    np.testing.assert_allclose(loaded.predict(m.apply(obs))[0], ma.apply(a), atol=1e-5)


# ------------------------------------------------------------------------------ config

def test_symmetry_config_key() -> None:
    assert load_config("ppo").symmetry is None  # the old recipes are unchanged
    assert load_config("ppo", CONFIG_DIR / "ppo_pairs.yaml").symmetry is None
    cfg = load_config("ppo", CONFIG_DIR / "ppo_mirror.yaml")
    assert cfg.symmetry == "mirror" and cfg.to_dict()["symmetry"] == "mirror"
    pairs = load_config("ppo", CONFIG_DIR / "ppo_pairs_mirror.yaml")
    assert pairs.symmetry == "mirror" and pairs.env_kwargs["action_layout"] == "axle_pairs"
    assert "symmetry" not in load_config("ppo").to_dict()
    with pytest.raises(ValueError, match="mirrorr"):
        validate_section("ppo", {"symmetry": "mirrorr"})
    with pytest.raises(ValueError, match="PPO only"):
        validate_section("sac", {"symmetry": "mirror"})


def test_train_cli_with_mirror_symmetry(tmp_path: Path) -> None:
    import json

    import yaml

    from agents.train import main

    section = {"n_timesteps": 512, "n_envs": 4, "policy": "MlpPolicy", "symmetry": "mirror",
               "normalize": {"norm_obs": True, "norm_reward": True},
               "env_kwargs": {**BASE_KW, "preview_distances_m": list(PREVIEW)},
               "train_mix": [{"scenario": "paper_random", "weight": 1.0,
                              "scenario_kwargs": {"duration_s": 1.0}}],
               "reward": {"force_weight": 0.1, "reference_seeds": 1, "twin": True},
               "eval_freq": 512, "eval_seeds": 1, "checkpoint_freq": 512,
               "policy_kwargs": {"net_arch": {"pi": [], "vf": [16]}, "log_std_init": -3.0},
               "use_sde": True, "n_steps": 64, "batch_size": 128, "n_epochs": 2}
    cfg = tmp_path / "ppo.yaml"
    cfg.write_text(yaml.safe_dump({"FireTruckAttitude-v0": section}))
    out = tmp_path / "run"
    main(["--algo", "ppo", "--config", str(cfg), "--out", str(out), "--no-progress",
          "--no-final-eval"])
    state = json.loads((out / "state.json").read_text())
    assert state["steps"] == 512 and state["config"]["symmetry"] == "mirror"
    final = agent_mod.load_agent(out / "final")
    assert isinstance(final.model.policy, MirrorActorCriticPolicy)
    m = observation_mirror_for(final.env_kwargs)
    norm = final.obs_normalizer
    np.testing.assert_allclose(m.apply(norm.mean), norm.mean, atol=1e-9)
    ckpt = agent_mod.load_checkpoint(out)  # the VecNormalize state (npz) loads too
    np.testing.assert_allclose(m.apply(ckpt.obs_normalizer.mean), ckpt.obs_normalizer.mean,
                               atol=1e-9)
    obs = np.random.default_rng(4).normal(scale=0.3, size=(6, m.size))
    a = final.predict(obs)[0]
    np.testing.assert_allclose(final.predict(m.apply(obs))[0], action_mirror().apply(a),
                               atol=1e-5)
