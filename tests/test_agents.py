"""Residual RL agents (agents/): zero-initialised residual = MADRC exactly, save/load round trip,
learning on an easy case, the CLI with checkpoints and resume, and the shipped agent vs MADRC."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

import agents
from agents import agent as agent_mod
from agents.config import ALGOS, load_config, validate_section
from agents.envs import AttitudeCostReward, TrainingRoadSeeds, make_single_env
from agents.evaluate import RECORDED, ZeroPolicy, compare, rollout
from agents.seeds import (
    HELD_OUT_ROAD_SEEDS,
    VALIDATION_ROAD_SEEDS,
    is_training_seed,
)

SHORT = {"scenario_kwargs": {"duration_s": 1.0}}  # 100 control steps
BASE_KW = {"scenario": "paper_random", "base_controller": "madrc", "include_base_force": True,
           "preview_distances_m": (0.0, 0.5), **SHORT}


def _model(algo: str, env_kwargs: dict, seed: int = 0, residual: bool = True):
    """An untrained SB3 model on a DummyVecEnv + VecNormalize, zero-initialised if residual."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.config import algo_class
    from agents.policies import zero_init_residual

    venv = VecNormalize(DummyVecEnv([lambda: make_single_env(env_kwargs)]))
    kwargs = {"n_steps": 64, "batch_size": 64} if algo == "ppo" else {"learning_starts": 10}
    model = algo_class(algo)(
        "MlpPolicy", venv, seed=seed, device="cpu",
        policy_kwargs={"net_arch": [16]} if algo == "ppo" else {"net_arch": [16, 16]},
        **kwargs)
    if residual:
        zero_init_residual(model)
    return model, venv


def _agent(algo: str, env_kwargs: dict, **kw):
    model, venv = _model(algo, env_kwargs, **kw)
    # some observation statistics, so that normalisation is not the identity
    venv.reset()
    for _ in range(20):
        venv.step(np.zeros((1, 6), dtype=np.float32))
    return agent_mod.ResidualAgent(model, agent_mod.snapshot_normalizer(venv), algo, env_kwargs)


# --------------------------------------------------------------------------- seeds, config

def test_held_out_validation_and_training_seeds_are_disjoint() -> None:
    held, val = set(HELD_OUT_ROAD_SEEDS), set(VALIDATION_ROAD_SEEDS)
    assert len(held) >= 8 and not held & val
    assert not any(is_training_seed(s) for s in held | val)
    env = TrainingRoadSeeds(make_single_env(SHORT))
    env.reset(seed=3)
    drawn = [env.last_road_seed]
    for _ in range(5):
        env.reset()
        drawn.append(env.last_road_seed)
    assert all(is_training_seed(s) for s in drawn) and len(set(drawn)) == len(drawn)
    env.reset(seed=3)  # reproducible from the VecEnv seed
    assert env.last_road_seed == drawn[0]


@pytest.mark.parametrize("algo", ALGOS)
def test_shipped_configs_validate(algo: str) -> None:
    cfg = load_config(algo)
    assert cfg.env_kwargs["base_controller"] == "madrc" and cfg.n_timesteps > 0


def test_shipped_recipe_validates_and_builds_its_env() -> None:
    """configs/ppo_pairs.yaml, the recipe of the shipped agent: one action per axle."""
    cfg = load_config("ppo", Path(agent_mod.__file__).parent / "configs" / "ppo_pairs.yaml")
    assert cfg.env_kwargs["action_layout"] == "axle_pairs"
    env = gym.make("FireTruckAttitude-v0", **cfg.env_kwargs)
    assert env.action_space.shape == (3,)
    shipped = agents.load_pretrained() if agents.pretrained_available() else None
    if shipped is not None:
        assert shipped.env_kwargs["action_layout"] == "axle_pairs"


def test_config_rejects_unknown_keys() -> None:
    with pytest.raises(ValueError, match="n_stepz"):
        validate_section("ppo", {"n_timesteps": 10, "n_stepz": 5})
    with pytest.raises(ValueError, match="norm_obz"):
        validate_section("ppo", {"normalize": {"norm_obz": True}})
    with pytest.raises(ValueError, match="net_arc"):
        validate_section("sac", {"policy_kwargs": {"net_arc": [8]}})
    with pytest.raises(ValueError, match="scenari"):
        validate_section("ppo", {"train_mix": [{"scenari": "flat_jet"}]})
    with pytest.raises(ValueError, match="learning_rate"):
        validate_section("ppo", {"learning_rate": "cos_1e-3"})


# ------------------------------------------------------------------------- zero residual

@pytest.mark.parametrize("algo", ALGOS)
def test_untrained_residual_reproduces_madrc_rollout_exactly(algo: str) -> None:
    """Zero-initialised action mean: deterministic action exactly 0 (SAC/TD3: tanh(0) = 0),
    so the env's force is MADRC's, bit for bit, over a whole episode."""
    agent = _agent(algo, BASE_KW)
    obs = np.random.default_rng(0).normal(size=(5, *agent.model.observation_space.shape))
    assert np.all(agent.predict(obs)[0] == 0.0)
    got = rollout(agent, BASE_KW, [HELD_OUT_ROAD_SEEDS[0]], vectorized=False)[0]
    ref = rollout(ZeroPolicy(), BASE_KW, [HELD_OUT_ROAD_SEEDS[0]], vectorized=False)[0]
    assert got["heave_m"].shape == (100,)
    for key in RECORDED:
        np.testing.assert_array_equal(got[key], ref[key])
    assert np.abs(ref["actuator_force_n"]).max() > 100.0  # MADRC really acts


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_save_load_predict_round_trip_exactly(algo: str, tmp_path: Path) -> None:
    import torch

    agent = _agent(algo, BASE_KW, residual=False)  # random weights: non-trivial actions
    with torch.no_grad():
        for p in agent.model.policy.parameters():
            p.add_(0.1 * torch.randn_like(p))
    obs = np.random.default_rng(1).normal(size=(7, *agent.model.observation_space.shape))
    before, single = agent.predict(obs)[0], agent.predict(obs[0])[0]
    assert np.abs(before).max() > 1e-3
    agent.save(tmp_path / "a", note="test")
    loaded = agent_mod.load_agent(tmp_path / "a.zip")
    np.testing.assert_array_equal(loaded.predict(obs)[0], before)
    np.testing.assert_array_equal(loaded.predict(obs[0])[0], single)
    assert loaded.env_kwargs["base_controller"] == "madrc" and loaded.metadata["note"] == "test"
    assert agents.pretrained_available(tmp_path / "a")
    numpy_policy = agents.load_policy(tmp_path / "a")  # the torch-free export beside the zip
    np.testing.assert_allclose(numpy_policy.predict(obs)[0], before, rtol=0, atol=1e-6)


def test_attitude_cost_reward_matches_its_formula() -> None:
    """r = −Σ_c x_c²/(P_c M_c) − w_F·mean(F²)/F_M² (− penalty if terminated)."""
    p, m, f_m = [2e-3, 5e-3, 3e-2], [1e-4, 1e-4, 2e-4], 5e3
    env = AttitudeCostReward(make_single_env(BASE_KW), passive_rms=p, base_rms=m,
                             base_force_rms_n=f_m, force_weight=0.2, termination_penalty=7.0)
    env.reset(seed=0)
    _, r, term, _, info = env.step(np.zeros(6, dtype=np.float32))
    x = np.array([info["heave_m"], info["pitch_rad"], info["roll_rad"]])
    f = np.asarray(info["actuator_force_n"])
    want = -np.sum(x**2 / (np.array(p) * np.array(m))) - 0.2 * np.mean(f**2) / f_m**2
    assert not term and r == pytest.approx(want, rel=1e-12)
    assert info["env_reward"] != r


# ----------------------------------------------------------------------------- learning

EASY_KW = {"scenario": "flat_jet", "base_controller": "passive", "residual_scale": 1.0,
           "scenario_kwargs": {"duration_s": 1.0}}


def _eval_return(policy) -> float:
    return float(np.mean([log["reward"].sum() for log in rollout(policy, EASY_KW, [0, 1])]))


def test_short_ppo_run_improves_on_the_untrained_residual() -> None:
    """Flat road, full jet, passive base: the zero residual leaves the jet's pitch and roll; 30k
    PPO steps (≈5 s; 62–76 % over training seeds 0, 1 and two learning rates) must raise the
    evaluation return by a third (fails if learning is broken: wrong
    sign, no gradient, frozen layer). Observation normalisation is off here: on a flat road
    most components are nearly constant, and a running variance near 0 would amplify noise."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.policies import zero_init_residual
    from agents.vec import TruckVecEnv

    torch.set_num_threads(1)
    venv = VecNormalize(TruckVecEnv(16, EASY_KW), norm_obs=False, norm_reward=True)
    venv.seed(0)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", n_steps=50, batch_size=200,
                n_epochs=10, learning_rate=1e-3, gamma=0.9,
                policy_kwargs={"net_arch": {"pi": [], "vf": [32]}, "log_std_init": -1.5})
    zero_init_residual(model)
    untrained = _eval_return(agent_mod.ResidualAgent(model, None, "ppo", EASY_KW))
    model.learn(30_000)
    trained = _eval_return(agent_mod.ResidualAgent(model, None, "ppo", EASY_KW))
    assert trained > untrained + abs(untrained) / 3, (untrained, trained)


def test_native_vec_env_matches_single_env_rollouts() -> None:
    """The batched evaluation path equals single envs (to floating-point rounding)."""
    vec = rollout(ZeroPolicy(), BASE_KW, [0, 1], vectorized=True)
    single = rollout(ZeroPolicy(), BASE_KW, [0, 1], vectorized=False)
    for a, b in zip(vec, single, strict=True):
        for key in RECORDED:
            np.testing.assert_allclose(a[key], b[key], rtol=1e-9, atol=1e-12)


# ----------------------------------------------------------------------------- CLI

def _tiny_config(tmp_path: Path) -> Path:
    import yaml

    section = {"n_timesteps": 1024, "n_envs": 4, "policy": "MlpPolicy",
               "normalize": {"norm_obs": True, "norm_reward": True},
               "env_kwargs": {**BASE_KW, "preview_distances_m": [0.0, 0.5]},
               "train_mix": [{"scenario": "paper_random", "weight": 1.0,
                              "scenario_kwargs": {"duration_s": 1.0}},
                             {"scenario": "bump_one_side", "weight": 1.0,
                              "scenario_kwargs": {"duration_s": 1.0, "height_m": [0.02, 0.05]},
                              "randomization": None}],
               "reward": {"force_weight": 0.1, "reference_seeds": 1},
               "eval_freq": 512, "eval_seeds": 1, "checkpoint_freq": 512,
               "policy_kwargs": {"net_arch": {"pi": [], "vf": [16]}},
               "n_steps": 64, "batch_size": 128, "n_epochs": 2}
    path = tmp_path / "ppo.yaml"
    path.write_text(yaml.safe_dump({"FireTruckAttitude-v0": section}))
    return path


def test_train_cli_writes_checkpoints_best_and_resumes(tmp_path: Path) -> None:
    from agents.train import main

    cfg, out = _tiny_config(tmp_path), tmp_path / "run"
    args = ["--algo", "ppo", "--config", str(cfg), "--out", str(out), "--no-progress",
            "--no-final-eval", "--seed", "3"]
    main([*args, "--timesteps", "512"])
    assert (out / "best.zip").exists() and (out / "final.zip").exists()
    assert sorted(p.name for p in (out / "checkpoints").glob("ckpt_*_steps.zip"))
    assert any((out / "tb").rglob("events.out.tfevents*"))
    state = json.loads((out / "state.json").read_text())
    assert state["steps"] == 512 and state["seed"] == 3
    best = agent_mod.load_agent(out / "best")
    assert best.env_kwargs["base_controller"] == "madrc"
    main([*args, "--timesteps", "1024", "--resume"])
    state = json.loads((out / "state.json").read_text())
    assert state["steps"] == 1024


# --------------------------------------------------------------------------- shipped agent

needs_pretrained = pytest.mark.skipif(not agents.pretrained_available(),
                                      reason="no shipped agent in agents/pretrained/")


@needs_pretrained
def test_shipped_agent_loads_and_meets_the_nominal_bar_on_held_out_seeds() -> None:
    """The nominal bar (agents.evaluate: J at least 25 % below MADRC's, force RMS at most
    ×1.25, bump peak-to-peak not worse) on the 16 held-out seeds."""
    from agents.evaluate import BAR_FORCE_RATIO, BAR_IMPROVEMENT

    agent = agents.load_pretrained()
    assert agent.env_kwargs["base_controller"] == "madrc"
    res = compare(agent, agent.env_kwargs, HELD_OUT_ROAD_SEEDS)
    assert res["improvement_vs_madrc"] >= BAR_IMPROVEMENT
    assert res["force_rms_ratio_vs_madrc"] <= BAR_FORCE_RATIO
    assert res["meets_bar"]


@needs_pretrained
@pytest.mark.slow
def test_shipped_agent_held_out_figures_match_its_json() -> None:
    agent = agents.load_pretrained()
    res = compare(agent, agent.env_kwargs, HELD_OUT_ROAD_SEEDS)
    recorded = agent.metadata["held_out"]
    assert res["J_agent_mean"] == pytest.approx(recorded["J_agent_mean"], rel=1e-6)
    assert res["J_madrc_mean"] == pytest.approx(recorded["J_madrc_mean"], rel=1e-6)
    assert res["improvement_vs_madrc"] > 0.0
    assert res["force_rms_ratio_vs_madrc"] == pytest.approx(
        recorded["force_rms_ratio_vs_madrc"], rel=1e-6)
