"""Torch-free inference (agents/numpy_policy.py, agents/export.py): the exported policy gives
SB3's deterministic action for every actor our recipes produce, the shipped agents load by
name, and loading never unpickles anything."""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import agents
from agents import registry
from agents.numpy_policy import NumpyPolicy, load_policy, read_npz

SHORT = {"scenario_kwargs": {"duration_s": 1.0}}
BASE_KW: dict[str, Any] = {"scenario": "paper_random", "base_controller": "madrc",
                           "include_base_force": True, "preview_distances_m": (0.0, 0.5),
                           **SHORT}
ATOL = 1e-6
"""|numpy − SB3| bound asserted: SB3 computes in float32, the numpy policy in float64."""


def _observations(policy: NumpyPolicy, n: int = 200, seed: int = 0) -> np.ndarray:
    """Raw observations around the statistics, far outside the clip range, and zero."""
    from agents.export import check_observations

    return check_observations(policy.normalizer, policy.obs_dim, n=n, seed=seed)


def _sb3_float64(agent: Any, obs: np.ndarray, monkeypatch: pytest.MonkeyPatch) -> np.ndarray:
    """SB3's own ``predict`` run in float64 (the policy converted in place, obs normalised in
    float64, SB3's float32 cast of Box observations bypassed): the exact reference."""
    from stable_baselines3.common import policies

    policy = agent.model.policy.double()
    monkeypatch.setattr(policies, "preprocess_obs", lambda o, *_a, **_k: o.double())
    z = agent.obs_normalizer.normalize_obs(np.asarray(obs, dtype=np.float64))
    return policy.predict(z, deterministic=True)[0]


def _sb3_agent(algo: str, layout: str = "wheels", mirror: bool = False, **algo_kw: Any):
    """An SB3 model on the real env with random weights and non-trivial VecNormalize stats."""
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.agent import ResidualAgent, snapshot_normalizer
    from agents.config import algo_class
    from agents.envs import make_single_env

    kw = {**BASE_KW, "action_layout": layout}
    venv = VecNormalize(DummyVecEnv([lambda: make_single_env(kw)]))
    policy: Any = "MlpPolicy"
    policy_kwargs = dict(algo_kw.pop("policy_kwargs", {}))
    if mirror:
        from agents.symmetry import (
            MirrorActorCriticPolicy,
            mirror_policy_kwargs,
            observation_mirror_for,
            symmetrize_normalizer,
        )

        m = observation_mirror_for(kw)
        symmetrize_normalizer(venv, m)
        policy = MirrorActorCriticPolicy
        policy_kwargs.update(mirror_policy_kwargs(m, True, layout))
    if algo == "ppo":
        algo_kw.setdefault("n_steps", 64)
        algo_kw.setdefault("batch_size", 64)
    else:
        algo_kw.setdefault("buffer_size", 1000)
    torch.manual_seed(0)
    model = algo_class(algo)(policy, venv, seed=0, device="cpu", policy_kwargs=policy_kwargs,
                             **algo_kw)
    with torch.no_grad():
        for p in model.policy.parameters():  # weights of a trained agent's size
            p.add_(0.03 * torch.randn_like(p))
    venv.reset()
    rng = np.random.default_rng(2)
    for _ in range(20):
        venv.step(rng.uniform(-1, 1, (1, *venv.action_space.shape)).astype(np.float32))
    return ResidualAgent(model, snapshot_normalizer(venv), algo, kw)


ACTORS = {
    "ppo-linear-gsde": ("ppo", {"use_sde": True, "policy_kwargs": {
        "net_arch": {"pi": [], "vf": [16]}, "log_std_init": -3.0}}),
    "ppo-tanh": ("ppo", {"policy_kwargs": {"net_arch": {"pi": [16, 8], "vf": [16]}}}),
    "ppo-relu-gsde": ("ppo", {"use_sde": True, "policy_kwargs": {
        "net_arch": {"pi": [16], "vf": [16]}, "activation_fn": "relu"}}),
    "sac-relu": ("sac", {"policy_kwargs": {"net_arch": [16, 16]}}),
    "sac-gsde-clipped-mean": ("sac", {"use_sde": True, "policy_kwargs": {"net_arch": [16]}}),
    "td3-relu": ("td3", {"policy_kwargs": {"net_arch": [16, 16]}}),
}


@pytest.mark.parametrize("name", sorted(ACTORS))
def test_exported_actor_equals_sb3_deterministic_action(name: str,
                                                         monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    """Against SB3 as used (float32) within 1e-6, and against SB3's same code in float64
    within 1e-12 (so the float32 rounding is the only difference)."""
    from agents.config import build_policy_kwargs

    algo, kw = ACTORS[name]
    kw = {**kw, "policy_kwargs": build_policy_kwargs(kw["policy_kwargs"])}
    agent = _sb3_agent(algo, **kw)
    if name == "sac-gsde-clipped-mean":  # push 3 means past SAC's gSDE clip (±2) to test it
        import torch

        with torch.no_grad():
            agent.model.policy.actor.mu[0].bias[:3].add_(3.0)
    policy = agent.to_numpy(check=False)
    obs = _observations(policy)
    want = agent.predict(obs)[0]
    got = policy.predict(obs)[0]
    assert got.dtype == np.float32 and got.shape == want.shape == (len(obs), 6)
    assert np.abs(want).max() > 1e-2 and len(np.unique(want.round(6))) > 50  # non-trivial
    np.testing.assert_allclose(got, want, rtol=0, atol=ATOL)
    np.testing.assert_allclose(policy.predict(obs[3])[0], want[3], rtol=0, atol=ATOL)
    exact = _sb3_float64(agent, obs, monkeypatch)
    policy.action_dtype = np.float64  # the float64 result before its float32 rounding
    np.testing.assert_allclose(policy.predict(obs)[0], exact, rtol=0, atol=1e-12)
    if name == "sac-gsde-clipped-mean":
        assert policy.mean_clip == 2.0 and np.abs(got).max() == pytest.approx(np.tanh(2.0))


@pytest.mark.parametrize(("layout", "pi"), [("wheels", [8]), ("axle_pairs", [])])
def test_exported_mirror_actor_equals_sb3_and_stays_equivariant(layout: str, pi: list,
                                                                monkeypatch: pytest.MonkeyPatch
                                                                ) -> None:
    """½(f(z) + M_a f(M_o z)): hidden layers run twice; a linear actor folds into one map."""
    from agents.symmetry import action_mirror, observation_mirror_for

    agent = _sb3_agent("ppo", layout=layout, mirror=True, use_sde=True,
                       policy_kwargs={"net_arch": {"pi": pi, "vf": [16]}})
    policy = agent.to_numpy(check=False)
    assert policy.mirror is not None and (policy._wt is not None) == (not pi)
    obs = _observations(policy)
    want = agent.predict(obs)[0]
    np.testing.assert_allclose(policy.predict(obs)[0], want, rtol=0, atol=ATOL)
    m, ma = observation_mirror_for(agent.env_kwargs), action_mirror(layout)
    np.testing.assert_allclose(policy.predict(m.apply(obs[:50]))[0], ma.apply(want[:50]),
                               atol=1e-5)
    exact = _sb3_float64(agent, obs, monkeypatch)
    policy.action_dtype = np.float64
    np.testing.assert_allclose(policy.predict(obs)[0], exact, rtol=0, atol=1e-12)


def test_shipped_agent_numpy_equals_its_sb3_model_on_env_and_far_observations() -> None:
    """The shipped npz against the SB3 zip beside it: observations of a real rollout and
    far outside the clip range (there SB3's float32 sums of 43 terms of up to 10·0.2 round
    at ~1e-6: the bound is 2e-6; the numpy policy computes in float64)."""
    from agents.agent import ResidualAgent, load_sb3_model

    pytest.importorskip("stable_baselines3")
    policy = agents.load_pretrained()
    model = load_sb3_model(registry.pretrained_stem(), policy.algo)
    sb3 = ResidualAgent(model, policy.normalizer, policy.algo, policy.env_kwargs)
    venv = gym.make_vec("FireTruckAttitude-v0", num_envs=4,
                        vectorization_mode="vector_entry_point",
                        **{**policy.env_kwargs, **SHORT})
    obs, _ = venv.reset(seed=[0, 1, 2, 3])
    seen = []
    for _ in range(100):
        seen.append(obs)
        obs = venv.step(policy.predict(obs)[0])[0]
    env_obs = np.concatenate(seen)
    np.testing.assert_allclose(policy.predict(env_obs)[0], sb3.predict(env_obs)[0], rtol=0,
                               atol=ATOL)
    far = _observations(policy, n=400, seed=1)
    np.testing.assert_allclose(policy.predict(far)[0], sb3.predict(far)[0], rtol=0, atol=2e-6)


def test_batch_and_single_observation_give_the_same_action() -> None:
    policy = agents.load_pretrained()
    obs = _observations(policy, n=20)
    prev = obs[::-1].copy()  # a previous step's filter state (the shipped agent filters)
    batch, state = policy.predict(obs, state=prev, episode_start=np.zeros(20, bool))
    assert batch.shape == (20, 3)
    for i in range(20):
        single, s1 = policy.predict(obs[i], state=prev[i], episode_start=False)
        assert single.shape == (3,)
        np.testing.assert_allclose(single, batch[i], rtol=0, atol=1e-7)
        if policy.obs_filter_alpha is not None:
            np.testing.assert_allclose(s1, state[i], rtol=0, atol=1e-15)
    assert policy.predict(list(obs[0]))[0].shape == (3,)


def test_predict_rejects_wrong_shapes_and_stochastic_sampling() -> None:
    policy = agents.load_pretrained()
    with pytest.raises(ValueError, match=r"expected \(43,\)"):
        policy.predict(np.zeros(42))
    with pytest.raises(ValueError, match="expected"):
        policy.predict(np.zeros((2, 3, 43)))
    with pytest.raises(ValueError, match="deterministic"):
        policy.predict(np.zeros(43), deterministic=False)


def test_pretrained_names_default_and_unknown_name() -> None:
    names = agents.available_pretrained()
    assert agents.DEFAULT_PRETRAINED in names
    default = agents.load_pretrained()
    assert default.env_kwargs["base_controller"] == "madrc"
    assert default.metadata["held_out"]["meets_bar"] is True
    assert np.array_equal(agents.load_pretrained(agents.DEFAULT_PRETRAINED).weights[0],
                          default.weights[0])
    with pytest.raises(ValueError, match=r"residual_madrx.*available.*residual_madrc"):
        agents.load_pretrained("residual_madrx")
    env = gym.make("FireTruckAttitude-v0", **default.env_kwargs)
    assert env.action_space.contains(default.predict(env.reset(seed=0)[0])[0])


def test_shipped_files_are_data_and_the_sb3_zip_stays_for_fine_tuning() -> None:
    stem = registry.pretrained_stem()
    arrays = read_npz(stem.with_suffix(".npz"))  # allow_pickle=False: no object arrays
    assert all(a.dtype != object for a in arrays.values())
    assert {"obs_mean", "obs_var", "W0", "b0"} <= set(arrays)
    assert json.loads(stem.with_suffix(".json").read_text())["policy"]["mirror"] is True
    assert stem.with_suffix(".zip").is_file() and not stem.with_suffix(".pkl").exists()


def test_numpy_policy_save_load_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    from agents.numpy_policy import ObsNormalizer

    policy = NumpyPolicy([rng.normal(size=(5, 4)), rng.normal(size=(2, 5))],
                         [rng.normal(size=5), rng.normal(size=2)], activation="silu",
                         output="tanh", action_low=[-2.0, 0.0], action_high=[2.0, 1.0],
                         normalizer=ObsNormalizer(rng.normal(size=4), rng.uniform(1, 2, 4),
                                                  5.0, 1e-8),
                         algo="sac", env_kwargs={"scenario": "flat_jet"}, metadata={"n": 1})
    policy.save(tmp_path / "p", note="x")
    loaded = load_policy(tmp_path / "p.json")
    obs = rng.normal(scale=10, size=(9, 4))
    np.testing.assert_array_equal(loaded.predict(obs)[0], policy.predict(obs)[0])
    a = policy.predict(obs)[0]
    assert np.all((a >= -2) & (a <= 2)) and np.all((a[:, 1] >= 0) & (a[:, 1] <= 1))
    assert loaded.metadata["note"] == "x" and loaded.env_kwargs == {"scenario": "flat_jet"}
    with pytest.raises(ValueError, match="activation"):
        NumpyPolicy(policy.weights, policy.biases, activation="gelu", output="tanh",
                    action_low=[-1, -1], action_high=[1, 1])
    meta = json.loads((tmp_path / "p.json").read_text())
    meta["policy"]["layers"] = 2
    (tmp_path / "p.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="unknown policy key"):
        load_policy(tmp_path / "p")


# ------------------------------------------------------------------ no pickle on load

class _Marker:
    """Unpickling this creates ``path`` (stands in for any code a pickle can run)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (open, (str(self.path), "w"))


def _crafted_pickle(path: Path, marker: Path) -> None:
    data = pickle.dumps(_Marker(marker))
    probe = marker.with_name("probe")
    pickle.loads(pickle.dumps(_Marker(probe)))  # the crafted kind of file does run code
    assert probe.exists()
    path.write_bytes(data)


def test_crafted_pkl_next_to_an_agent_is_never_opened(tmp_path: Path, monkeypatch) -> None:
    pytest.importorskip("stable_baselines3")
    marker = tmp_path / "marker"
    shipped = tmp_path / "pretrained"
    shipped.mkdir()
    for ext in (".npz", ".json", ".zip"):
        shutil.copyfile(registry.pretrained_stem().with_suffix(ext),
                        shipped / f"residual_madrc{ext}")
    _crafted_pickle(shipped / "residual_madrc.pkl", marker)
    monkeypatch.setattr(registry, "PRETRAINED_DIR", shipped)
    agents.load_pretrained()
    agents.load_policy(shipped / "residual_madrc.pkl")
    sb3 = agents.load_agent(shipped / "residual_madrc")
    assert sb3.obs_normalizer is not None
    assert not marker.exists()


def test_agent_saved_before_the_npz_format_is_refused_not_unpickled(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    marker = tmp_path / "marker"
    stem = tmp_path / "old"
    shutil.copyfile(registry.pretrained_stem().with_suffix(".zip"), stem.with_suffix(".zip"))
    meta = json.loads(registry.pretrained_stem().with_suffix(".json").read_text())
    meta.pop("policy")
    stem.with_suffix(".json").write_text(json.dumps(meta))
    _crafted_pickle(stem.with_suffix(".pkl"), marker)
    with pytest.raises(ValueError, match=r"agents\.export"):
        agents.load_agent(stem)
    with pytest.raises(FileNotFoundError, match=r"agents\.export"):
        agents.load_policy(stem)
    from agents.export import main as export_main

    with pytest.raises(pickle.UnpicklingError, match="only numpy arrays"):
        export_main([str(stem), "--legacy-pkl"])
    assert not marker.exists()


def test_export_cli_migrates_a_legacy_statistics_pkl(tmp_path: Path) -> None:
    """The one pickle reader (agents.export --legacy-pkl) rebuilds numpy arrays only."""
    pytest.importorskip("stable_baselines3")
    src = registry.pretrained_stem()
    stem = tmp_path / "old"
    shutil.copyfile(src.with_suffix(".zip"), stem.with_suffix(".zip"))
    meta = json.loads(src.with_suffix(".json").read_text())
    meta.pop("policy")
    stem.with_suffix(".json").write_text(json.dumps(meta))
    n = agents.load_pretrained().normalizer
    stem.with_suffix(".pkl").write_bytes(pickle.dumps(
        {"mean": n.mean, "var": n.var, "clip_obs": n.clip_obs, "epsilon": n.epsilon}))
    from agents.export import main as export_main

    assert export_main([str(stem), "--legacy-pkl", "--out", str(tmp_path / "new")]) == 0
    new, ref = load_policy(tmp_path / "new"), agents.load_pretrained()
    obs = _observations(ref, n=50)
    np.testing.assert_array_equal(new.predict(obs)[0], ref.predict(obs)[0])
    assert (tmp_path / "new.zip").is_file()
