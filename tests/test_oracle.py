"""oracle_lq: laws of the clairvoyant optimum (no pinned numbers).

Short episodes (1.5–2.5 s) on the paper's road kinds with the spray on; every controller is
run on the bare closed loop (plant-rate forces, ``baselines.closed_loop.simulate``) with the
same inputs the oracle plans on, and J is sampled at the control-step ends as in the env.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import baselines
import truck_env  # noqa: F401  (registers the env)
from baselines.closed_loop import RoadPreview, road_under_wheels, simulate, static_state
from baselines.oracle_cost import episode_cost, solve_oracle
from baselines.oracle_lq import (
    EpisodeInputs,
    OracleLQController,
    OracleLQGains,
    episode_inputs,
    passive_rms,
    plan_episode,
)
from baselines.oracle_solver import cost_gradient, simulate_open_loop
from truck_env.physics.params import TruckParams
from truck_env.physics.profiles import ConstantFlow, SinusoidalFlow
from truck_env.physics.random_roads import WhiteNoiseRoad
from truck_env.physics.roads import FlatRoad, TriangleBump
from truck_env.physics.spray import BoomPose, jet_lever_arms, jet_reaction_force_n

LIMIT_N = 25_000.0
EVERY = 10  # plant steps per 10 ms control step
CAUSAL = ("passive", "adrc", "madrc", "lqr", "lqr_ff", "preview_lqr")
PRICES_PER_KN = (0.3, 0.1, 0.03)


def _case(params: TruckParams, road, speed_m_s: float, duration_s: float,
          flow) -> tuple[EpisodeInputs, np.ndarray, RoadPreview]:
    """Inputs on the plant grid (jet held over each control step, as the env) and the jet
    force (T,) [N] for closed_loop.simulate."""
    dt = params.sim.plant_dt_s
    t_steps = round(duration_s / dt)
    road_m = road_under_wheels(road, params, speed_m_s, t_steps)
    t_ctrl = EVERY * dt * (np.arange(t_steps) // EVERY)
    force = np.asarray(jet_reaction_force_n(flow(t_ctrl), params.boom.outlet_area_m2))
    w = force[:, None] * jet_lever_arms(params.boom, BoomPose.nominal(params.boom))
    inputs = EpisodeInputs(params, road_m, w, static_state(params, road_m[0], w[0]), EVERY,
                           LIMIT_N)
    return inputs, force, RoadPreview(road, speed_m_s)


CASES = {
    "random": lambda p: _case(p, WhiteNoiseRoad(seed=3), 10 / 3.6, 2.0, SinusoidalFlow()),
    "random_other_seed": lambda p: _case(p, WhiteNoiseRoad(seed=11), 10 / 3.6, 1.5,
                                         SinusoidalFlow(period_s=2.0)),
    "bump": lambda p: _case(p, TriangleBump(start_m=0.3), 10 / 3.6, 2.5, ConstantFlow(60.0)),
}


def _j_and_force(x: np.ndarray, u: np.ndarray, den: np.ndarray) -> tuple[float, float]:
    """J over the control-step ends and the force RMS over every plant step [N]."""
    rms = np.sqrt(np.mean(x[EVERY::EVERY, :3] ** 2, axis=0))
    return float(np.sum(rms / den)), float(np.sqrt(np.mean(u**2)))


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    params = TruckParams()
    inputs, force, preview = CASES[request.param](params)
    den = passive_rms(inputs)
    causal = {}
    for name in CAUSAL:
        res = simulate(baselines.make_controller(name, params, params.sim.plant_dt_s), params,
                       inputs.road_m, force, force_limit_n=LIMIT_N, preview=preview)
        causal[name] = _j_and_force(res.x[:, 0], res.force_applied_n[:, 0], den)
    plans = []
    for lam in PRICES_PER_KN:
        plans.append(plan_episode(inputs, OracleLQGains(force_price_per_kn=lam), den,
                                  warm=plans[-1] if plans else None))
    return inputs, den, causal, plans


def test_passive_j_is_three_and_denominators_match_closed_loop(case) -> None:
    _, _, causal, _ = case
    assert causal["passive"] == pytest.approx((3.0, 0.0), abs=1e-9)


def test_oracle_lagrangian_below_every_causal_controller(case) -> None:
    """Φ* = min (J + λF) over all force sequences within the limit: no controller's J + λF
    is lower, at any of the prices."""
    _, _, causal, plans = case
    for plan in plans:
        lam_per_n = plan.solution.phi - plan.solution.cost_j
        lam_per_n /= plan.solution.force_rms_n
        for name, (j, f) in causal.items():
            assert plan.solution.phi <= j + lam_per_n * f + 1e-9, (name, plan.solution.phi)


def test_oracle_j_at_equal_force_below_every_causal_controller(case) -> None:
    """At the causal controller's force RMS the front (chord between the oracle points) lies
    below its J; an oracle point with at least its force has at most its J."""
    from experiments.oracle_front import FrontPoint, oracle_j_at_force

    _, _, causal, plans = case
    points = [FrontPoint(p.solution.phi - p.solution.cost_j, p.solution.force_rms_n,
                         p.solution.cost_j) for p in plans]
    for name, (j, f) in causal.items():
        if name == "passive":
            continue
        stronger = [p for p in points if p.force_rms_n >= f]
        assert all(p.cost_j <= j for p in stronger), name
        if min(p.force_rms_n for p in points) <= f <= max(p.force_rms_n for p in points):
            assert oracle_j_at_force(points, f) <= j, name


def test_oracle_respects_the_force_limit_and_is_stationary(case) -> None:
    _, _, _, plans = case
    for plan in plans:
        sol = plan.solution
        assert sol.peak_force_n <= LIMIT_N * (1 + 1e-9)
        assert sol.kkt_residual < 1e-4 and sol.sign_violations == 0


def _phi_gradient(inputs: EpisodeInputs, den: np.ndarray, u: np.ndarray, price: float
                  ) -> np.ndarray:
    """∂Φ/∂u (T, 6) of Φ = Σ RMS_c/P_c + price·F at u, by the adjoint (with Φ's own weights)."""
    a, b, d = inputs.disturbance()
    x = simulate_open_loop(a, b, d, inputs.x0, u)
    rms, f, _, _ = episode_cost(x, u, den, price, EVERY)
    n_s, n_f = u.shape[0] // EVERY, u.size
    q = 1.0 / (den * rms * n_s)  # ∂ρ_c/∂(Σx²) · 2 / P_c
    return cost_gradient(a, b, x, u, q, price / (f * n_f), EVERY)


def test_adjoint_gradient_matches_finite_differences(case) -> None:
    """The gradient behind the optimality certificate is the derivative of Φ."""
    inputs, den, _, plans = case
    a, b, d = inputs.disturbance()
    sol = plans[1].solution
    price = (sol.phi - sol.cost_j) / sol.force_rms_n
    rng = np.random.default_rng(1)
    u0 = sol.u + 0.1 * sol.force_rms_n * rng.standard_normal(sol.u.shape)
    g = _phi_gradient(inputs, den, u0, price)
    for _ in range(3):
        du = rng.standard_normal(u0.shape)
        h = 1e-3 * sol.force_rms_n / np.sqrt(np.mean(du**2))
        phi = [episode_cost(simulate_open_loop(a, b, d, inputs.x0, u0 + s * h * du),
                            u0 + s * h * du, den, price, EVERY)[3] for s in (1.0, -1.0)]
        fd = (phi[0] - phi[1]) / (2 * h)
        assert fd == pytest.approx(float(np.sum(g * du)), rel=1e-4)


def test_oracle_cost_not_above_perturbed_force_sequences(case) -> None:
    """Φ is convex and the oracle's forces minimise it over the box: no feasible perturbation
    lowers it — white noise, smooth random modes, single-strut pulses, and the steepest
    descent direction of Φ itself (projected on the box), each clipped to the limit."""
    inputs, den, _, plans = case
    a, b, d = inputs.disturbance()
    rng = np.random.default_rng(0)
    for plan in plans:
        sol = plan.solution
        price = (sol.phi - sol.cost_j) / sol.force_rms_n
        t = sol.u.shape[0]
        tt = np.arange(t)[:, None] / t
        descent = -_phi_gradient(inputs, den, sol.u, price)
        descent[(sol.u >= LIMIT_N) & (descent > 0)] = 0.0
        descent[(sol.u <= -LIMIT_N) & (descent < 0)] = 0.0
        for kind in ("white", "modes", "pulse", "descent"):
            for scale in (0.003, 0.03, 0.3):
                if kind == "white":
                    du = rng.standard_normal((t, 6))
                elif kind == "modes":
                    k = rng.integers(1, 20, size=8)
                    du = np.sin(2 * np.pi * k * tt + rng.uniform(0, 2 * np.pi, 8)) @ \
                        rng.standard_normal((8, 6))
                elif kind == "pulse":
                    du = np.zeros((t, 6))
                    k0 = int(rng.integers(0, t - 50))
                    du[k0:k0 + 50, int(rng.integers(6))] = 1.0
                else:
                    du = descent.copy()
                du *= scale * sol.force_rms_n / max(np.sqrt(np.mean(du**2)), 1e-300)
                u = np.clip(sol.u + du, -LIMIT_N, LIMIT_N)
                x = simulate_open_loop(a, b, d, inputs.x0, u)
                phi = episode_cost(x, u, den, price, EVERY)[3]
                assert phi >= sol.phi * (1 - 1e-12), (kind, scale, phi, sol.phi)


def test_above_the_front_slope_at_zero_force_the_oracle_is_passive(case) -> None:
    """F is a norm, not smooth at zero: at a price above the front's slope there the optimum
    is exactly zero force (J = 3 against the own passive truck), and just below it is not."""
    inputs, den, _, _ = case
    a, b, d = inputs.disturbance()
    high = solve_oracle(a, b, d, inputs.x0, den, 1e4, LIMIT_N, every=EVERY)
    assert np.all(high.u == 0.0) and high.cost_j == pytest.approx(3.0, rel=1e-9)
    low = solve_oracle(a, b, d, inputs.x0, den, 0.3, LIMIT_N, every=EVERY)
    assert low.force_rms_n > 0 and low.phi < high.phi


def test_zero_road_and_zero_jet_give_zero_force(params: TruckParams) -> None:
    n = 800
    inputs = EpisodeInputs(params, np.zeros((n, 6)), np.zeros((n, 3)), np.zeros(18), EVERY,
                           LIMIT_N)
    plan = plan_episode(inputs, OracleLQGains(), denominators=np.ones(3))
    assert np.all(plan.u_n == 0.0)
    a, b, d = inputs.disturbance()
    sol = solve_oracle(a, b, d, np.zeros(18), np.ones(3), 0.05, LIMIT_N, every=EVERY)
    assert np.all(sol.u == 0.0) and sol.cost_j == 0.0


def test_episode_inputs_reproduce_the_env_and_the_replay_the_plan() -> None:
    """Planned from the env's episode spec, replayed as its base controller: the env's info
    attitude is the plan's at every control-step end, and the passive RMS the env's."""
    params = TruckParams()
    dt = params.sim.plant_dt_s
    oracle = OracleLQController(params, dt, 1, gains=OracleLQGains(force_price_per_kn=0.05))
    kwargs = {"scenario": "paper_random", "scenario_kwargs": {"duration_s": 1.0},
              "termination": {"enabled": ()}}
    env = gym.make("FireTruckAttitude-v0", base_controller=oracle, **kwargs)
    oracle.attach(env.unwrapped.sim)
    env.reset(seed=5)
    att, force = [], []
    done = False
    while not done:
        _, _, term, trunc, info = env.step(np.zeros(6, dtype=np.float32))
        att.append([info["heave_m"], info["pitch_rad"], info["roll_rad"]])
        force.append(info["actuator_force_n"])
        done = term or trunc
    plan = oracle.plans[0]
    assert plan is not None
    att = np.asarray(att)
    want = plan.x[EVERY::EVERY, :3]
    np.testing.assert_allclose(att, want, rtol=0, atol=1e-9 * np.abs(want).max())
    np.testing.assert_allclose(np.asarray(force), plan.u_n[EVERY - 1::EVERY], rtol=0,
                               atol=1e-6)
    passive = gym.make("FireTruckAttitude-v0", base_controller="passive", **kwargs)
    passive.reset(seed=5)
    p_att = []
    for _ in range(att.shape[0]):
        info = passive.step(np.zeros(6, dtype=np.float32))[4]
        p_att.append([info["heave_m"], info["pitch_rad"], info["roll_rad"]])
    np.testing.assert_allclose(np.sqrt(np.mean(np.square(p_att), axis=0)), plan.denominators,
                               rtol=1e-9)


def test_flat_road_without_spray_needs_no_force() -> None:
    """From the env's spec of a flat road at zero flow the plan is exactly zero force."""
    from truck_env.core.spec import EpisodeSpec
    from truck_env.physics.profiles import PoseSchedule

    params = TruckParams()
    b = params.boom
    spec = EpisodeSpec("flat", FlatRoad(), None, 2.0, 0.0, ConstantFlow(0.0), 1.0,
                       PoseSchedule.hold(b.luffing_rad, b.rotation_rad, b.jet_elevation_rad,
                                         b.jet_azimuth_rad), 0.5, 1.0, 0)
    inputs = episode_inputs(spec, params, 0.01, LIMIT_N)
    assert np.all(inputs.road_m == 0) and np.all(inputs.jet_w == 0)
    plan = plan_episode(inputs, OracleLQGains(), denominators=np.ones(3))
    assert np.all(plan.u_n == 0.0)


def test_gains_validation() -> None:
    with pytest.raises(ValueError, match="force_price_per_kn"):
        OracleLQGains(force_price_per_kn=-1.0)
    with pytest.raises(ValueError, match="max_iterations"):
        OracleLQGains(max_iterations=0)
    with pytest.raises(TypeError, match="no gain"):
        OracleLQGains.from_overrides(force_weight=1.0)
    params = TruckParams()
    with pytest.raises(ValueError, match="dt_s"):
        OracleLQController(params, 0.01)
    inputs = EpisodeInputs(params, np.zeros((20, 6)), np.zeros((20, 3)), np.zeros(18), 10,
                           LIMIT_N)
    with pytest.raises(ValueError, match="denominators"):
        plan_episode(inputs, OracleLQGains(), denominators=np.array([1.0, 0.0, 1.0]))


def test_not_in_the_causal_registry() -> None:
    assert "oracle_lq" not in baselines.CONTROLLERS
    with pytest.raises(ValueError, match="unknown controller"):
        baselines.make_controller("oracle_lq", TruckParams(), 1e-3)
