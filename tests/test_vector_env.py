"""The native vector env: Gymnasium 1.x semantics and parity with N single envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from test_env_support import ProportionalController

from truck_env.scenarios import SCENARIOS
from truck_env.vector_env import FireTruckAttitudeVectorEnv

ENV_ID = "FireTruckAttitude-v0"


def make_vec(n: int, **kw):
    return gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)


def run_parity(n: int, steps: int, seed: int, vec_kwargs: dict, single_kwargs: list[dict],
               action_seed: int = 0, tol: float = 1e-9) -> int:
    """Step the vector env and n single envs (seeded seed + i) with the same actions,
    applying next-step autoreset to the singles by hand; return the number of episode ends."""
    venv = make_vec(n, **vec_kwargs)
    singles = [gym.make(ENV_ID, **kw) for kw in single_kwargs]
    vo, vinfo = venv.reset(seed=seed)
    so = np.array([e.reset(seed=seed + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_allclose(vo, so, rtol=tol, atol=tol)
    rng = np.random.default_rng(action_seed)
    done = np.zeros(n, dtype=bool)
    ends = 0
    for _ in range(steps):
        a = rng.uniform(-1.2, 1.2, (n, 6)).astype(np.float32)
        vo, vr, vte, vtr, vinfo = venv.step(a)
        for i, e in enumerate(singles):
            if done[i]:
                o, info = e.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, info = e.step(a[i])
            np.testing.assert_allclose(vo[i], o, rtol=tol, atol=tol)
            assert vr[i] == pytest.approx(r, rel=tol, abs=tol)
            assert (vte[i], vtr[i]) == (te, tr)
            assert vinfo["termination"][i] == info["termination"]
            np.testing.assert_allclose(vinfo["stroke_m"][i], info["stroke_m"], rtol=tol,
                                       atol=tol)
            assert vinfo["time_s"][i] == pytest.approx(info["time_s"])
            done[i] = te or tr
        ends += int(np.sum(vte | vtr))
    return ends


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_parity_with_single_envs_on_every_scenario_across_autoresets(scenario: str) -> None:
    kw = {"scenario": scenario, "scenario_kwargs": {"duration_s": 0.3}, "chunk_steps": 7}
    ends = run_parity(3, 75, 100, kw, [kw] * 3)
    assert ends >= 6  # several autoresets happened


def test_parity_with_randomization_noise_preview_lag_and_terminations() -> None:
    kw = {"scenario": "paper_random", "scenario_kwargs": {"duration_s": 0.4},
          "randomization": {}, "sensor_noise_std": [1e-3] * 31,
          "preview_distances_m": (0.5, 2.0), "actuator_lag_s": 0.01, "chunk_steps": 9,
          "termination": {"max_roll_deg": 0.5}}
    assert run_parity(4, 90, 7, kw, [kw] * 4) >= 4


def test_parity_with_a_base_controller_object() -> None:
    kw = {"scenario": "paper_sine", "scenario_kwargs": {"duration_s": 0.25}}
    vec = dict(kw, base_controller=ProportionalController(n_envs=3), include_base_force=True)
    singles = [dict(kw, base_controller=ProportionalController(), include_base_force=True)
               for _ in range(3)]
    assert run_parity(3, 40, 0, vec, singles) >= 3


def test_parity_with_baselines_madrc() -> None:
    pytest.importorskip("baselines")
    kw = {"scenario": "paper_random", "scenario_kwargs": {"duration_s": 0.2},
          "base_controller": "madrc"}
    assert run_parity(2, 30, 3, kw, [kw] * 2, tol=1e-8) >= 2
    kw["include_base_force"] = True  # the single env's compiled reading and base force
    assert run_parity(2, 30, 3, kw, [kw] * 2, tol=1e-8) >= 2


def test_seed_list_and_spaces_and_info_masks() -> None:
    venv = make_vec(3)
    assert venv.observation_space.shape == (3, 31)
    assert venv.action_space.shape == (3, 6)
    assert venv.single_action_space.shape == (6,)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, info = venv.reset(seed=[5, 9, 5])
    np.testing.assert_array_equal(obs[0], obs[2])
    assert not np.array_equal(obs[0], obs[1])
    single = gym.make(ENV_ID)
    np.testing.assert_allclose(single.reset(seed=9)[0], obs[1], rtol=1e-12)
    _, _, _, _, info = venv.step(np.zeros((3, 6)))
    assert info["_heave_m"].all() and info["heave_m"].shape == (3,)
    assert info["stroke_m"].shape == (3, 6)
    sim = venv.unwrapped.sim
    for key in ("stroke_m", "heave_m", "tyre_force_n", "base_force_n"):  # fresh memory
        assert not np.shares_memory(info[key], sim.out)
        assert info[key].base is None  # its own: keeping it keeps nothing else alive
    assert not np.shares_memory(info["reward_terms"]["heave"], sim.terms)
    assert info["reward_terms"]["heave"].base is None
    out0 = sim.out.copy()
    info["stroke_m"][:] = 1.0
    info["reward_terms"]["heave"][:] = 1.0
    np.testing.assert_array_equal(sim.out, out0)  # writing into info changes nothing
    assert set(info["reward_terms"]) >= {"heave", "_heave"}


def test_reset_mask_resets_only_the_masked_sub_envs() -> None:
    venv = make_vec(2, scenario="flat_jet")
    venv.reset(seed=0)
    for _ in range(10):
        venv.step(np.full((2, 6), 0.5))
    _, info = venv.reset(options={"reset_mask": np.array([True, False])})
    assert info["time_s"][0] == 0.0 and info["time_s"][1] == pytest.approx(0.1)


def test_max_episode_steps_truncates() -> None:
    venv = make_vec(2, scenario="flat_jet", max_episode_steps=5)
    venv.reset(seed=0)
    for k in range(5):
        _, _, term, trunc, _ = venv.step(np.zeros((2, 6)))
        assert trunc.all() == (k == 4) and not term.any()
    _, rew, term, trunc, info = venv.step(np.zeros((2, 6)))
    assert (rew == 0).all() and not trunc.any() and (info["time_s"] == 0).all()


def test_registered_default_episode_length_applies() -> None:
    venv = make_vec(1)
    assert venv.unwrapped.sim.max_episode_steps == 1000


def test_bad_vector_arguments_raise() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        FireTruckAttitudeVectorEnv(num_envs=0)
    with pytest.raises(TypeError, match="wobble"):
        make_vec(2, wobble=1)
    venv = make_vec(2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 6)))
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.full((2, 6), np.nan))
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": [1, 0]})
    with pytest.raises(ValueError, match="human"):
        make_vec(2, render_mode="human")


def test_rgb_array_render_of_every_sub_env() -> None:
    pytest.importorskip("truck_env.render", reason="truck_env/render.py not present")
    venv = make_vec(2, render_mode="rgb_array")
    venv.reset(seed=0)
    frames = venv.render()
    assert len(frames) == 2 and frames[0].shape == (480, 640, 3) and frames[0].dtype == np.uint8


@pytest.mark.parametrize("extra", [
    {},
    {"actuator_lag_s": 0.01, "termination": {"max_roll_deg": 0.5}},
    {"randomization": {}, "sensor_noise_std": [1e-3] * 31, "preview_distances_m": (1.0,)},
], ids=["plain", "lag_terminations", "randomized"])
def test_large_n_narrow_product_equals_the_wide_fused_product(monkeypatch, extra: dict) -> None:
    """The vector env's large-N path (narrow product + array ops, truck_env.core.lean) gives the
    single env's wide-product results: forced here at N = 3."""
    kw = {"scenario": "paper_random", "scenario_kwargs": {"duration_s": 0.3}, **extra}
    run_parity_mixed(3, 60, 11, dict(kw), [dict(kw)] * 3, monkeypatch)


def test_large_n_narrow_product_with_a_base_controller(monkeypatch) -> None:
    kw = {"scenario": "paper_sine", "scenario_kwargs": {"duration_s": 0.2},
          "include_base_force": True}
    vec = dict(kw, base_controller=ProportionalController(n_envs=3))
    singles = [dict(kw, base_controller=ProportionalController()) for _ in range(3)]
    run_parity_mixed(3, 40, 2, vec, singles, monkeypatch)


def run_parity_mixed(n: int, steps: int, seed: int, vec_kwargs: dict, single_kwargs: list,
                     monkeypatch) -> None:
    """Vector env with the narrow product (lean) vs single envs with the wide one."""
    monkeypatch.setattr("truck_env.core.sim.LEAN_MIN_ENVS", 1)
    venv = make_vec(n, **vec_kwargs)
    assert venv.unwrapped.sim.lean
    monkeypatch.setattr("truck_env.core.sim.LEAN_MIN_ENVS", 10**9)
    singles = [gym.make(ENV_ID, **kw) for kw in single_kwargs]
    assert not singles[0].unwrapped.sim.lean
    vo, _ = venv.reset(seed=seed)
    for i, e in enumerate(singles):
        np.testing.assert_allclose(vo[i], e.reset(seed=seed + i)[0], rtol=1e-9, atol=1e-9)
    rng = np.random.default_rng(0)
    done = np.zeros(n, dtype=bool)
    for _ in range(steps):
        a = rng.uniform(-1.1, 1.1, (n, 6))
        vo, vr, vte, vtr, vinfo = venv.step(a)
        for i, e in enumerate(singles):
            if done[i]:
                o, info = e.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, info = e.step(a[i])
            np.testing.assert_allclose(vo[i], o, rtol=1e-7, atol=1e-7)
            assert vr[i] == pytest.approx(r, rel=1e-9, abs=1e-12)
            assert (vte[i], vtr[i]) == (te, tr)
            for key in ("tyre_force_n", "stroke_m", "road_height_m", "base_force_n",
                        "actuator_force_n"):
                np.testing.assert_allclose(vinfo[key][i], info[key], rtol=1e-9, atol=1e-6)
            done[i] = te or tr
