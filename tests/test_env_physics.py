"""The env's composition of the physics core: fused maps, lag, equilibrium start, base
controller, sensor noise, preview — each checked against an independent computation."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from test_env_support import ProportionalController, ZeroController, reference_rollout

from truck_env.core.fused import fold
from truck_env.physics.params import TruckParams
from truck_env.physics.plant import N_DOF, discretise
from truck_env.physics.roads import wheel_road_heights_m
from truck_env.physics.sensors import I_STROKE, MEAS_NAMES, MEAS_SCALE
from truck_env.physics.spray import BoomPose, jet_lever_arms, jet_reaction_force_n

ENV_ID = "FireTruckAttitude-v0"


def jet_heave_n(params: TruckParams, flow_lps: float) -> float:
    """Vertical jet force on the body at the nominal pose (eq 2 times the heave lever arm)."""
    b = params.boom
    force = jet_reaction_force_n(flow_lps, b.outlet_area_m2, params.water.density_kg_m3)
    return float(force * jet_lever_arms(b, BoomPose.nominal(b))[0])


def test_generic_fold_equals_plant_folded_map() -> None:
    """Composition of n ZOH steps: the env's generic fold is DiscretePlant.folded."""
    plant = discretise(TruckParams())
    f = plant.folded(7)
    phi, g_u, g_w, g_r = fold(plant.Ad, plant.Bd, 7)
    for a, b in ((phi, f.phi), (g_u, f.g_actuator), (g_w, f.g_jet), (g_r, f.g_road)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("lag_s", [0.0, 0.015])
def test_folded_control_step_equals_plant_sub_stepping(lag_s: float) -> None:
    """Folding n plant steps into one map is exact: the no-base env (folded) and the env
    with a zero base controller (sub-stepped, residual_scale 1) give the same trajectory."""
    kw = {"scenario": "paper_random", "actuator_lag_s": lag_s}
    folded = gym.make(ENV_ID, **kw)
    stepped = gym.make(ENV_ID, base_controller=ZeroController(), residual_scale=1.0, **kw)
    folded.reset(seed=4)
    stepped.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(120):
        a = rng.uniform(-1, 1, 6)
        of, rf, *_ = folded.step(a)
        os_, rs, *_ = stepped.step(a)
        np.testing.assert_allclose(of, os_, rtol=1e-9, atol=1e-9)
        assert rf == pytest.approx(rs, rel=1e-9, abs=1e-12)


def test_env_matches_reference_plant_step_loop_without_base() -> None:
    """Env (fused, folded) vs a plain loop of DiscretePlant.step + SensorModel on the same
    episode: same attitude and strokes (superposition of the exact ZOH steps)."""
    env = gym.make(ENV_ID, scenario="paper_random")
    env.reset(seed=9)
    rng = np.random.default_rng(2)
    actions = rng.uniform(-1, 1, (80, 6))
    ref = reference_rollout(env, actions)
    got_att, got_stroke = [], []
    for a in actions:
        *_, info = env.step(a)
        got_att.append([info["heave_m"], info["pitch_rad"], info["roll_rad"]])
        got_stroke.append(info["stroke_m"])
    np.testing.assert_allclose(got_att, ref["attitude"], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(got_stroke, ref["stroke"], rtol=1e-8, atol=1e-12)


def test_zero_residual_reproduces_base_controller_exactly() -> None:
    """With a base controller and a zero action, the applied force is the controller's
    (saturated) force at every plant step: compare with the reference loop."""
    ctrl, ref_ctrl = ProportionalController(), ProportionalController()
    env = gym.make(ENV_ID, scenario="paper_sine", base_controller=ctrl)
    env.reset(seed=1)
    actions = np.zeros((60, 6))
    ref = reference_rollout(env, actions, controller=ref_ctrl)
    att = []
    for a in actions:
        *_, info = env.step(a)
        att.append([info["heave_m"], info["pitch_rad"], info["roll_rad"]])
    np.testing.assert_allclose(att, ref["attitude"], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(info["actuator_force_n"], ref["actuator"][-1], rtol=1e-8)
    assert ctrl.calls == 60 * 10  # called at every plant step


def test_residual_is_scaled_and_saturated() -> None:
    env = gym.make(ENV_ID, scenario="flat_jet", base_controller=ZeroController(),
                   residual_scale=0.5)
    env.reset(seed=0)
    *_, info = env.step(np.array([1, -1, 0.5, 0, 1, 1]))
    np.testing.assert_allclose(info["actuator_force_n"], [12500, -12500, 6250, 0, 12500, 12500])
    env = gym.make(ENV_ID, scenario="flat_jet", base_controller=PushController(),
                   residual_scale=1.0)
    env.reset(seed=0)
    *_, info = env.step(np.array([1, 1, 1, -1, -1, -1]))  # 20 kN ± 25 kN
    np.testing.assert_allclose(info["actuator_force_n"],  # saturated at the limit
                               [25_000.0] * 3 + [-5_000.0] * 3)


class PushController(ZeroController):
    """A constant 20 kN on every strut."""

    def compute(self, meas: np.ndarray) -> np.ndarray:
        return super().compute(meas) + 20_000.0


def test_base_controller_is_reset_with_the_episode() -> None:
    ctrl = ProportionalController()
    env = gym.make(ENV_ID, base_controller=ctrl)
    env.reset(seed=0)
    env.reset(seed=1)
    assert len(ctrl.resets) == 2 and all(m is not None and m.all() for m in ctrl.resets)


def test_first_order_lag_step_response() -> None:
    """Servo lag τU̇ = U_cmd − U: after one control step T from rest,
    U = U_cmd (1 − e^(−T/τ)) exactly."""
    tau = 0.02
    env = gym.make(ENV_ID, scenario="flat_jet", actuator_lag_s=tau)
    env.reset(seed=0)
    *_, info = env.step(np.full(6, 0.4))
    np.testing.assert_allclose(info["actuator_force_n"], 0.4 * 25e3 * (1 - math.exp(-0.01 / tau)),
                               rtol=1e-10)
    *_, info = env.step(np.full(6, 0.4))
    np.testing.assert_allclose(info["actuator_force_n"], 0.4 * 25e3 * (1 - math.exp(-0.02 / tau)),
                               rtol=1e-10)


def test_episode_starts_in_static_equilibrium() -> None:
    """Static equilibrium is a fixed point: on a flat road under a constant jet, with zero
    force, the truck stays at rest (rates and vertical acceleration vanish)."""
    env = gym.make(ENV_ID, scenario="flat_jet")
    _, info0 = env.reset(seed=0)
    assert abs(info0["roll_rad"]) > 1e-3  # the jet does tilt it
    for _ in range(50):
        *_, info = env.step(np.zeros(6))
    for key in ("heave_m", "pitch_rad", "roll_rad"):
        assert info[key] == pytest.approx(info0[key], rel=1e-9, abs=1e-12)
    for key in ("heave_rate_m_s", "pitch_rate_rad_s", "roll_rate_rad_s", "vertical_acc_m_s2"):
        assert abs(info[key]) < 1e-9
    np.testing.assert_allclose(info["stroke_rate_m_s"], 0.0, atol=1e-9)


def test_tyre_forces_sum_to_the_weight_at_rest() -> None:
    """Vertical force balance at rest: Σ tyre loads = total weight + the jet's vertical force."""
    env = gym.make(ENV_ID, scenario="flat_jet")
    _, info = env.reset(seed=0)
    params = TruckParams()
    weight = params.vehicle.total_mass_kg * 9.81
    assert np.sum(info["tyre_force_n"]) == pytest.approx(weight - jet_heave_n(params, 60.0),
                                                         rel=1e-9)


def test_road_height_info_is_the_road_under_the_wheels() -> None:
    env = gym.make(ENV_ID, scenario="paper_random")
    env.reset(seed=5)
    for _ in range(30):
        *_, info = env.step(np.zeros(6))
    sim = env.unwrapped.sim
    spec = sim.specs[0]
    t_last = info["time_s"] - sim.dt  # the sample held over the last plant step
    want = wheel_road_heights_m(spec.road, sim.params.vehicle,
                                np.array(spec.start_distance_m + spec.speed_m_s * t_last))
    np.testing.assert_allclose(info["road_height_m"], want, rtol=1e-12, atol=1e-15)
    assert np.ptp(info["road_height_m"]) > 0.0


def test_sensor_noise_has_the_given_std_and_leaves_info_clean() -> None:
    """Noise is in the reading, never in the true state the info reports (equal to rounding:
    the noisy env steps at the plant rate, the clean one in one fused product)."""
    std = {"heave": 2e-3, "stroke_1": 5e-3}
    noisy = gym.make(ENV_ID, scenario="flat_jet", sensor_noise_std=std)
    clean = gym.make(ENV_ID, scenario="flat_jet")
    noisy.reset(seed=0)
    clean.reset(seed=0)
    diffs, infos = [], []
    for _ in range(400):
        on, *_, info_n = noisy.step(np.zeros(6))
        oc, *_, info_c = clean.step(np.zeros(6))
        diffs.append((on - oc) * MEAS_SCALE)
        infos.append(info_n["heave_m"] - info_c["heave_m"])
    d = np.array(diffs)
    h, s1 = MEAS_NAMES.index("heave"), MEAS_NAMES.index("stroke_1")
    assert np.std(d[:, h]) == pytest.approx(2e-3, rel=0.15)
    assert np.std(d[:, s1]) == pytest.approx(5e-3, rel=0.15)
    others = np.delete(d, [h, s1], axis=1)
    np.testing.assert_allclose(others, 0.0, atol=1e-6)
    np.testing.assert_allclose(infos, 0.0, atol=1e-15)


def test_preview_is_road_ahead_of_front_axle() -> None:
    dist = (0.5, 1.5, 3.0)
    env = gym.make(ENV_ID, scenario="paper_random", preview_distances_m=dist)
    obs, _ = env.reset(seed=2)
    for _ in range(20):
        obs, *_ = env.step(np.zeros(6))
    sim = env.unwrapped.sim
    spec = sim.specs[0]
    s = spec.start_distance_m + spec.speed_m_s * 20 * sim.control_dt
    h = spec.road.heights_m(s + np.array(dist))  # (3, 2)
    np.testing.assert_allclose(obs[31:], np.concatenate([h[:, 0], h[:, 1]]) / 0.05, rtol=1e-5)


def test_plant_maps_equilibrium_solves_static_balance() -> None:
    """K q = R z_r + P w: the start state is the static solution for road and jet."""
    maps = gym.make(ENV_ID).unwrapped.sim.nominal
    from truck_env.physics.plant import input_matrices, stiffness_matrix

    k = stiffness_matrix(TruckParams())
    _, f_r, f_w = input_matrices(TruckParams())
    z = np.array([[0.01, -0.02, 0.0, 0.005, 0.01, 0.0]])
    w = np.array([[-500.0, 2e4, -3e4]])
    x = maps.initial_state(z, w)
    np.testing.assert_allclose(k @ x[0, :N_DOF], f_r @ z[0] + f_w @ w[0], rtol=1e-9, atol=1e-6)


def test_strokes_in_info_match_measurement_layout() -> None:
    env = gym.make(ENV_ID)
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(obs[I_STROKE], info["stroke_m"] / MEAS_SCALE[I_STROKE],
                               rtol=1e-6)


def test_road_bank_interpolation_is_bit_identical_to_roads_heights() -> None:
    """The batched refill samples gridded roads exactly as their heights_m does."""
    from truck_env.core.refill import RoadBank, road_heights
    from truck_env.physics.params import VehicleParams
    from truck_env.physics.random_roads import ISO8608Road, WhiteNoiseRoad
    from truck_env.physics.roads import SineRoad

    vehicle = VehicleParams()
    roads = [WhiteNoiseRoad(seed=3, length_m=40.0), ISO8608Road(seed=4, length_m=60.0,
                                                                roughness_class="D"),
             SineRoad(), WhiteNoiseRoad(seed=5, length_m=30.0, dx_m=0.01)]
    bank = RoadBank(len(roads))
    for i, r in enumerate(roads):
        if hasattr(r, "grid_heights_m"):
            bank.set(i, r)
    rng = np.random.default_rng(0)
    front = rng.uniform(0.0, 25.0, (len(roads), 7, 3))
    got = road_heights(bank, roads, np.arange(len(roads)), vehicle, front)
    for i, r in enumerate(roads):
        np.testing.assert_array_equal(got[i], wheel_road_heights_m(r, vehicle, front[i]))


def test_observation_carries_what_a_base_controller_sees() -> None:
    """At control_dt = plant dt, a controller driven by the observation (through the action)
    and the same controller run as the base controller give the same trajectory, also with
    a time-varying jet: the measurement reported after a step is the one the base controller
    gets next."""
    dt = TruckParams().sim.plant_dt_s
    kw = {"scenario": "paper_random", "control_dt_s": dt}
    base = gym.make(ENV_ID, base_controller=ProportionalController(), **kw)
    agent_env = gym.make(ENV_ID, **kw)
    agent = ProportionalController()
    base.reset(seed=3)
    obs, _ = agent_env.reset(seed=3)
    for _ in range(400):
        force = agent.compute((obs.astype(np.float64) * MEAS_SCALE)[None])[0]
        obs, *_, info_a = agent_env.step(np.clip(force / 25e3, -1, 1))
        *_, info_b = base.step(np.zeros(6))
        np.testing.assert_allclose(info_a["stroke_m"], info_b["stroke_m"], rtol=1e-5,
                                   atol=1e-9)
    assert info_b["flow_lps"] != pytest.approx(0.0)
