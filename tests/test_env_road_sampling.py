"""Speed paths of the env core: uniform-grid road sampling, the opt-in ``control_linear`` road
input, the single env's N = 1 fast path and the BLAS thread limiter."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import truck_env  # noqa: F401  (registers the env)
from truck_env.core.blas import BlasThreads, _openblas
from truck_env.core.fused import Layout, linear_road_fold
from truck_env.core.refill import RoadBank
from truck_env.physics.params import VehicleParams
from truck_env.physics.random_roads import ISO8608Road, WhiteNoiseRoad
from truck_env.physics.roads import wheel_road_heights_m

ENV_ID = "FireTruckAttitude-v0"


def test_uniform_grid_sampling_equals_linear_interpolation_of_the_road() -> None:
    """RoadBank.plant_grid (index grows by v·dt/dx) = roads' heights_m at the wheels, 1e-12."""
    vehicle = VehicleParams()
    roads = [WhiteNoiseRoad(seed=3, length_m=40.0),
             ISO8608Road(seed=4, length_m=60.0, roughness_class="D"),
             WhiteNoiseRoad(seed=5, length_m=30.0, dx_m=0.01)]
    bank = RoadBank(len(roads))
    for i, r in enumerate(roads):
        bank.set(i, r)
    rng = np.random.default_rng(0)
    m, n = 7, 10
    front0 = rng.uniform(0.0, 20.0, (m, len(roads)))
    step = rng.uniform(0.0, 0.01, len(roads))
    out = np.empty((m, len(roads), n * 6))
    bank.plant_grid(np.arange(len(roads)), front0, step, n, _offsets(vehicle), out)
    out = out.reshape(m, len(roads), n, 6)
    for i, r in enumerate(roads):
        front = front0[:, i, None] + step[i] * np.arange(n)
        want = wheel_road_heights_m(r, vehicle, front)
        np.testing.assert_allclose(out[:, i], want, rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError, match="outside its generated range"):
        bank.plant_grid(np.arange(1), np.full((1, 1), 1e4), step[:1], n, _offsets(vehicle),
                        np.empty((1, 1, n * 6)))


def _offsets(vehicle: VehicleParams) -> np.ndarray:
    return np.array([x - vehicle.front_axle_m for x in vehicle.wheel_x_m])


def test_control_linear_map_is_the_exact_fold_of_a_linear_road() -> None:
    """Superposition: the control_linear map fed (z_k, z_k+1) equals the default map fed the
    plant-step samples (1 − j/n) z_k + (j/n) z_k+1 (linearity of the ZOH plant, 1e-12)."""
    env_p = gym.make(ENV_ID).unwrapped
    env_l = gym.make(ENV_ID, road_sampling="control_linear").unwrapped
    sp, sl = env_p.sim, env_l.sim
    n, s = sp.n_sub, sp.s
    lp, ll = Layout(s, n, with_now=True), Layout(s, 2, with_now=True)
    rng = np.random.default_rng(1)
    x_in = rng.standard_normal((5, ll.n_in))
    z0, z1 = x_in[:, ll.road(0)], x_in[:, ll.road(1)]
    p_in = np.zeros((5, lp.n_in))
    p_in[:, :lp.ext.start + 3] = x_in[:, :ll.ext.start + 3]  # x, u, w
    for j in range(n):
        p_in[:, lp.road(j)] = (1 - j / n) * z0 + (j / n) * z1
    p_in[:, lp.road(n - 1).stop:] = x_in[:, ll.road(1).stop:]  # sig now, 1, sig, 1
    np.testing.assert_allclose(x_in @ sl.nominal.w_control, p_in @ sp.nominal.w_control,
                               rtol=1e-12, atol=1e-9)
    g, last = linear_road_fold(np.ones((2, 6 * n)), n)
    np.testing.assert_allclose(g.sum(axis=1), 6.0 * n)  # weights of each sample sum to 1
    assert last == pytest.approx((1 / n, 1 - 1 / n))


@pytest.mark.parametrize("scenario,base", [("paper_random", None), ("paper_sine", None),
                                           ("bump_one_side", None), ("bump_two_sides", None),
                                           ("paper_random", "madrc")])
def test_control_linear_stays_close_to_plant_rate_sampling(scenario: str, base: str | None
                                                           ) -> None:
    """Bound of the opt-in approximation on the paper scenarios over the 10 s run: rms heave,
    pitch and roll within 1 % of the default's, strokes within 0.2 mm at every step (measured:
    ≤ 0.52 % and ≤ 0.12 mm; the road input itself differs by ≤ 0.25 mm)."""
    res = {}
    for rs in ("plant", "control_linear"):
        env = gym.make(ENV_ID, scenario=scenario, base_controller=base, road_sampling=rs,
                       termination={"enabled": ()})
        env.reset(seed=1)
        att, stroke = [], []
        for _ in range(1000):
            _, _, _, trunc, info = env.step(np.zeros(6, np.float32))
            att.append([info["heave_m"], info["pitch_rad"], info["roll_rad"]])
            stroke.append(info["stroke_m"])
            if trunc:
                break
        res[rs] = np.array(att), np.array(stroke)
    (a0, s0), (a1, s1) = res["plant"], res["control_linear"]
    rms0, rms1 = np.sqrt((a0 ** 2).mean(0)), np.sqrt((a1 ** 2).mean(0))
    sym = rms0 > 1e-12  # bump_two_sides has no roll
    np.testing.assert_allclose(rms1[sym], rms0[sym], rtol=0.01)
    assert np.abs(s1 - s0).max() < 2e-4
    assert not np.array_equal(s0, s1)  # it is a different road input


def test_control_linear_vector_single_parity_and_bad_value() -> None:
    """The option goes through the same core: vector = singles; unknown values raise."""
    kw = {"road_sampling": "control_linear", "base_controller": "madrc"}
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", **kw)
    singles = [gym.make(ENV_ID, **kw) for _ in range(2)]
    vo, _ = venv.reset(seed=4)
    for i, e in enumerate(singles):
        np.testing.assert_allclose(vo[i], e.reset(seed=4 + i)[0], rtol=1e-6, atol=1e-7)
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = rng.uniform(-1, 1, (2, 6)).astype(np.float32)
        vo, vr, *_ = venv.step(a)
        for i, e in enumerate(singles):
            o, r, *_ = e.step(a[i])
            np.testing.assert_allclose(vo[i], o, rtol=1e-6, atol=1e-7)
            assert vr[i] == pytest.approx(r, rel=1e-9, abs=1e-12)
    with pytest.raises(ValueError, match="road_sampling"):
        gym.make(ENV_ID, road_sampling="cubic")


@pytest.mark.parametrize("kw", [{}, {"base_controller": "madrc", "force_limit_n": 1500.0},
                                {"base_controller": "adrc", "actuator_lag_s": 0.01}])
def test_single_fast_path_equals_batched_core(kw: dict) -> None:
    """The N = 1 fast path (truck_env.core.sim_one) = TruckSim.step at N = 1: same rewards, obs
    and info, clipping, force saturation (small force limit) and termination included."""
    fast = gym.make(ENV_ID, scenario="bump_one_side", **kw).unwrapped
    slow = gym.make(ENV_ID, scenario="bump_one_side", **kw).unwrapped
    slow.sim.one = None  # force the batched path
    fast.reset(seed=2)
    slow.reset(seed=2)
    rng = np.random.default_rng(3)
    saturated = 0
    for _ in range(150):
        a = rng.uniform(-1.5, 1.5, 6).astype(np.float32)
        of, rf, tf, uf, inf_ = fast.step(a)
        saturated += int(np.any(np.abs(inf_["actuator_force_n"]) >= fast.sim.lim))
        os_, rs, ts, us, ins = slow.step(a)
        np.testing.assert_allclose(of, os_, rtol=1e-6, atol=1e-7)
        assert rf == pytest.approx(rs, rel=1e-10, abs=1e-15)
        assert (tf, uf, inf_["termination"], inf_["n_clipped"]) == \
            (ts, us, ins["termination"], ins["n_clipped"])
        np.testing.assert_allclose(inf_["stroke_m"], ins["stroke_m"], rtol=1e-10, atol=1e-15)
        np.testing.assert_allclose(inf_["actuator_force_n"], ins["actuator_force_n"],
                                   rtol=1e-10, atol=1e-9)
        for k, v in inf_["reward_terms"].items():
            assert v == pytest.approx(ins["reward_terms"][k], rel=1e-10, abs=1e-15)
        if tf or uf:
            fast.reset()
            slow.reset()
    assert saturated > 0 or "force_limit_n" not in kw  # the saturated branch ran


def test_blas_limiter_restores_the_thread_count_and_validates() -> None:
    """BlasThreads sets the count inside the block and restores it after."""
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="blas_threads"):
            BlasThreads(bad)  # type: ignore[arg-type]
    libs = _openblas()
    if not libs:
        pytest.skip("no OpenBLAS found in this process")
    before = [get() for _, get in libs]
    with BlasThreads(1):
        assert [get() for _, get in libs] == [1] * len(libs)  # numpy's and scipy's alike
    assert [get() for _, get in libs] == before
    with BlasThreads(None):
        assert [get() for _, get in libs] == before
