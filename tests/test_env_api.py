"""FireTruckAttitude-v0: registration, Gymnasium/SB3 API checks, determinism, bad input."""

from __future__ import annotations

import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from test_env_support import ProportionalController

from truck_env.core.reward import REWARD_TERMS
from truck_env.physics.params import TruckParams, VehicleParams
from truck_env.scenarios import SCENARIOS

ENV_ID = "FireTruckAttitude-v0"
CONTRACT4 = {
    "time_s": (), "heave_m": (), "pitch_rad": (), "roll_rad": (), "heave_rate_m_s": (),
    "pitch_rate_rad_s": (), "roll_rate_rad_s": (), "vertical_acc_m_s2": (),
    "actuator_force_n": (6,), "base_force_n": (6,), "stroke_m": (6,), "stroke_rate_m_s": (6,),
    "tyre_force_n": (6,), "road_height_m": (6,), "jet_force_n": (), "flow_lps": (),
    "pose_rad": (4,), "n_clipped": (),
}


def rollout(env: gym.Env, seed: int, n: int = 60, actions: np.ndarray | None = None,
            options: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed, options=options)
    rng = np.random.default_rng(123)
    obs_list, rewards = [obs], []
    for k in range(n):
        a = rng.uniform(-1, 1, 6) if actions is None else actions[k]
        obs, r, term, trunc, _ = env.step(a.astype(np.float32))
        obs_list.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(obs_list), np.array(rewards)


def quiet_check(env: gym.Env) -> None:
    """Both checkers; Gymnasium warns about the (honest) infinite observation bounds."""
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env, warn=False)


def test_registered_with_time_limit() -> None:
    spec = gym.spec(ENV_ID)
    assert spec.max_episode_steps == 1000
    assert spec.vector_entry_point == "truck_env.vector_env:FireTruckAttitudeVectorEnv"


def test_import_is_light_and_module_prefix_works() -> None:
    """`import truck_env` registers without importing the env, baselines or scipy users."""
    code = ("import sys, gymnasium as gym; import truck_env; "
            "heavy = [m for m in ('truck_env.env', 'truck_env.core.sim', 'baselines') "
            "if m in sys.modules]; assert not heavy, heavy; "
            "env = gym.make('truck_env:FireTruckAttitude-v0'); env.reset(seed=0); "
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_checkers_pass_for_every_scenario(scenario: str) -> None:
    quiet_check(gym.make(ENV_ID, scenario=scenario))


@pytest.mark.parametrize("kwargs", [
    {"actuator_lag_s": 0.02},
    {"sensor_noise_std": {"heave": 1e-3, "roll": 1e-3}},
    {"preview_distances_m": (0.5, 1.0, 2.0)},
    {"randomization": {}},
    {"control_dt_s": 0.005},
    {"base_controller": ProportionalController(), "include_base_force": True},
], ids=["lag", "noise", "preview", "randomization", "dt5ms", "base_object"])
def test_checkers_pass_with_options(kwargs: dict) -> None:
    quiet_check(gym.make(ENV_ID, **kwargs))


def test_checkers_pass_for_every_baseline() -> None:
    baselines = pytest.importorskip("baselines")
    for name in baselines.CONTROLLERS:
        quiet_check(gym.make(ENV_ID, base_controller=name))


def test_info_has_contract4_keys_shapes_and_copies() -> None:
    env = gym.make(ENV_ID)
    _, info0 = env.reset(seed=0)
    _, _, _, _, info1 = env.step(np.zeros(6, np.float32))
    for info in (info0, info1):
        for key, shape in CONTRACT4.items():
            assert np.shape(info[key]) == shape, key
            if shape:  # fresh memory (views of one fresh copy), never the env's own
                assert isinstance(info[key], np.ndarray), key
                assert not np.shares_memory(info[key], env.unwrapped.sim.out), key
        assert tuple(info["reward_terms"]) == REWARD_TERMS  # the single env spells them out
        assert info["termination"] == ""
    assert info1["time_s"] == pytest.approx(0.01)
    # mutating a returned array must not touch the env: the next step is unaffected
    env2 = gym.make(ENV_ID)
    env2.reset(seed=0)
    env2.step(np.zeros(6, np.float32))
    info1["stroke_m"][:] = 99.0
    info1["tyre_force_n"][:] = -1.0
    _, _, _, _, a = env.step(np.zeros(6, np.float32))
    _, _, _, _, b = env2.step(np.zeros(6, np.float32))
    np.testing.assert_array_equal(a["stroke_m"], b["stroke_m"])


def test_same_seed_same_rollout_and_different_seeds_differ() -> None:
    env = gym.make(ENV_ID)
    o1, r1 = rollout(env, 7)
    o2, r2 = rollout(env, 7)
    o3, _ = rollout(env, 8)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert not np.array_equal(o1, o3)


def test_same_seed_same_rollout_in_another_process(tmp_path) -> None:
    code = ("import sys, numpy as np, gymnasium as gym, truck_env; env = gym.make("
            "'FireTruckAttitude-v0', randomization={}, sensor_noise_std=[1e-3]*31); "
            "env.reset(seed=11); rng = np.random.default_rng(5); out = []\n"
            "for _ in range(30): out.append(env.step(rng.uniform(-1, 1, 6))[0])\n"
            "np.save(sys.argv[1], np.array(out))")
    results = []
    for k in range(2):
        path = str(tmp_path / f"roll{k}.npy")
        out = subprocess.run([sys.executable, "-c", code, path], capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        results.append(np.load(path))
    env = gym.make(ENV_ID, randomization={}, sensor_noise_std=[1e-3] * 31)
    env.reset(seed=11)
    rng = np.random.default_rng(5)
    here = np.array([env.step(rng.uniform(-1, 1, 6))[0] for _ in range(30)])
    np.testing.assert_array_equal(results[0], results[1])
    np.testing.assert_array_equal(results[0], here)


def test_pickle_roundtrip_continues_identically() -> None:
    env = gym.make(ENV_ID, randomization={}, sensor_noise_std=[1e-3] * 31)
    env.reset(seed=3)
    for _ in range(55):  # cross a chunk boundary (50 steps)
        env.step(np.full(6, 0.1, np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(60):
        a = env.step(np.full(6, -0.2, np.float32))
        b = clone.step(np.full(6, -0.2, np.float32))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]


def test_runs_under_sb3_subproc_vec_env() -> None:
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = SubprocVecEnv([lambda: gym.make("truck_env:" + ENV_ID) for _ in range(2)],
                         start_method="spawn")
    try:
        venv.seed(0)
        obs = venv.reset()
        assert obs.shape == (2, 31)
        for _ in range(5):
            obs, rew, _, infos = venv.step(np.zeros((2, 6), np.float32))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))
        assert "heave_m" in infos[0]
    finally:
        venv.close()


def test_unknown_kwargs_and_options_raise_naming_them() -> None:
    with pytest.raises(TypeError, match="bogus"):
        gym.make(ENV_ID, bogus=1)
    with pytest.raises(TypeError, match="speed_kmhh"):
        gym.make(ENV_ID, scenario_kwargs={"speed_kmhh": 3})
    with pytest.raises(ValueError, match="no_such_scenario"):
        gym.make(ENV_ID, scenario="no_such_scenario")
    with pytest.raises(TypeError, match="weight_x"):
        gym.make(ENV_ID, reward_weights={"weight_x": 1.0})
    with pytest.raises(TypeError, match="foo"):
        gym.make(ENV_ID, randomization={"foo": (0, 1)})
    env = gym.make(ENV_ID)
    with pytest.raises(ValueError, match="sceanrio"):
        env.reset(seed=0, options={"sceanrio": "flat_jet"})
    with pytest.raises(ValueError, match="road_seed"):
        env.reset(seed=0, options={"road_seed": -1})
    with pytest.raises(ValueError, match="force_limit_n"):
        gym.make(ENV_ID, force_limit_n=-5.0)
    with pytest.raises(ValueError, match="render_mode"), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Gymnasium warns about the mode before we raise
        gym.make(ENV_ID, render_mode="video")
    with pytest.raises(ValueError, match="include_base_force"):
        gym.make(ENV_ID, include_base_force=True)


def test_control_step_not_a_multiple_of_plant_step_raises() -> None:
    with pytest.raises(ValueError, match="whole number of plant steps"):
        gym.make(ENV_ID, control_dt_s=0.0105)
    env = gym.make(ENV_ID, control_dt_s=0.02, plant_dt_s=0.002)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(6))
    assert info["time_s"] == pytest.approx(0.02)


@pytest.mark.parametrize("kw", [{}, {"base_controller": "madrc"},
                                {"action_layout": "axle_pairs"}])
def test_non_finite_or_misshaped_action_raises(kw: dict) -> None:
    """A NaN or ±inf in any entry names the action (not the plant or the controller)."""
    env = gym.make(ENV_ID, **kw)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    for position in range(n):
        for value in (np.nan, np.inf, -np.inf):
            bad = np.zeros(n)
            bad[position] = value
            with pytest.raises(ValueError, match="action must be finite"):
                env.unwrapped.step(bad)
    with pytest.raises(ValueError, match="shape"):
        env.unwrapped.step(np.zeros(n - 1))


def test_out_of_range_actions_are_clipped_and_counted() -> None:
    a, b = gym.make(ENV_ID), gym.make(ENV_ID)
    a.reset(seed=1)
    b.reset(seed=1)
    wild = np.array([3.0, -2.0, 0.5, 1.0, -1.0, 1.5])
    oa, _, _, _, ia = a.step(wild)
    ob, _, _, _, ib = b.step(np.clip(wild, -1, 1))
    np.testing.assert_array_equal(oa, ob)
    assert ia["n_clipped"] == 3 and ib["n_clipped"] == 0
    np.testing.assert_allclose(ia["actuator_force_n"], 25_000.0 * np.clip(wild, -1, 1))


def test_reward_is_minus_weighted_sum_of_named_terms() -> None:
    env = gym.make(ENV_ID)
    env.reset(seed=2)
    w = env.unwrapped.config.reward_weights
    for _ in range(5):
        _, r, _, _, info = env.step(np.full(6, 0.3, np.float32))
        t = info["reward_terms"]
        assert r == pytest.approx(-sum(getattr(w, k) * v for k, v in t.items()), rel=1e-12)
        assert t["heave"] == pytest.approx((info["heave_m"] / w.heave_ref_m) ** 2, rel=1e-12)
        assert t["roll"] == pytest.approx((info["roll_rad"] / np.radians(w.roll_ref_deg)) ** 2,
                                          rel=1e-12)
        assert t["effort"] == pytest.approx(np.mean((info["actuator_force_n"] / 25e3) ** 2))
        stroke_limit_m = TruckParams().vehicle.stroke_limit_m
        assert t["stroke"] == pytest.approx(np.mean((info["stroke_m"] / stroke_limit_m) ** 2))


def test_passive_truck_scores_order_one_per_step_on_paper_random() -> None:
    env = gym.make(ENV_ID)
    _, rewards = rollout(env, 0, n=1000, actions=np.zeros((1000, 6)))
    assert len(rewards) == 1000
    assert 0.3 < -rewards.mean() < 10.0


def test_truncated_at_time_limit_not_terminated() -> None:
    env = gym.make(ENV_ID, scenario="flat_jet")
    env.reset(seed=0)
    n_steps = 0
    for _ in range(1000):
        _, _, term, trunc, info = env.step(np.zeros(6))
        n_steps += 1
        assert not term
        if trunc:
            break
    assert n_steps == 1000 and info["time_s"] == pytest.approx(10.0)


def test_bump_stop_terminates_and_says_why() -> None:
    env = gym.make(ENV_ID, scenario="flat_jet")
    env.reset(seed=0)
    for _ in range(200):
        _, _, term, _, info = env.step(np.ones(6, np.float32))  # lift the body: 150 kN up
        if term:
            break
    assert term and info["termination"] == "bump_stop"
    assert np.max(np.abs(info["stroke_m"])) > 0.1


def test_rollover_indicator_terminates_and_says_why() -> None:
    env = gym.make(ENV_ID, scenario="flat_jet", termination={"max_roll_deg": 1.0})
    env.reset(seed=0)
    for _ in range(200):
        _, _, term, _, info = env.step(np.array([1, -1, 1, -1, 1, -1], np.float32))
        if term:
            break
    assert term and info["termination"] == "rollover"
    assert abs(info["roll_rad"]) > np.radians(1.0)


def test_wheel_lift_terminates_and_says_why() -> None:
    """A 0.3 m obstacle under both tracks at 20 km/h throws the front wheels off the road;
    with the bump stops moved out of the way, wheel lift (tyre load < 0) is what ends it."""
    params = TruckParams(vehicle=VehicleParams(stroke_limit_m=1.0))
    env = gym.make(ENV_ID, params=params, scenario="bump_two_sides",
                   scenario_kwargs={"height_m": 0.3, "speed_kmh": 20.0})
    env.reset(seed=0)
    for _ in range(1000):
        _, _, term, trunc, info = env.step(np.zeros(6))
        if term or trunc:
            break
    assert term and info["termination"] == "wheel_lift"
    assert np.min(info["tyre_force_n"]) < 0.0
