"""Baselines inside the env: base-controller path = bare closed loop = policy path.

The env (truck_env.core.sim) runs a base controller at the plant rate; ControllerPolicy runs the
same controller as the agent at the control rate. With equal rates and zero residual the
three paths must give the same trajectory (float32 observations aside).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import baselines
import truck_env  # noqa: F401  (registers FireTruckAttitude-v0)
from baselines.closed_loop import road_under_wheels, simulate
from truck_env.physics.params import TruckParams
from truck_env.physics.spray import BoomPose, jet_reaction_force_n

LIMIT_N = 25_000.0
PARITY = ("passive", "adrc", "madrc", "ladrc", "lqr_ff")


def _env(scenario: str = "paper_random", **kw):
    # episode cap well above the runs below (the registered cap is 1000 control steps)
    return gym.make("FireTruckAttitude-v0", scenario=scenario, force_limit_n=LIMIT_N,
                    max_episode_steps=20_000, **kw)


def _run_env(env, n_steps: int, policy=None) -> np.ndarray:
    random_road = env.unwrapped.config.scenario.is_random_road
    obs, _ = env.reset(seed=0, options={"road_seed": 7} if random_road else None)
    att = []
    start = True
    for _ in range(n_steps):
        if policy is None:
            action = np.zeros(6, dtype=np.float32)
        else:
            action, _ = policy.predict(obs, episode_start=np.array([start]))
            start = False
        obs, _, term, trunc, info = env.step(action)
        assert not (term or trunc)
        att.append([info["heave_m"], info["pitch_rad"], info["roll_rad"]])
    return np.asarray(att)


@pytest.mark.parametrize("name", PARITY)
def test_env_base_controller_matches_closed_loop(name: str) -> None:
    """Env at 10 ms with the base controller at 1 ms (zero residual) = closed_loop.simulate."""
    params = TruckParams()
    env = _env(base_controller=name)
    n_ctrl = 100
    att_env = _run_env(env, n_ctrl)
    spec = env.unwrapped.sim.specs[0]
    n_sub = round(0.01 / params.sim.plant_dt_s)
    road = road_under_wheels(spec.road, params, spec.speed_m_s, n_ctrl * n_sub,
                             start_m=spec.start_distance_m)
    t_ctrl = 0.01 * (np.arange(n_ctrl * n_sub) // n_sub)  # jet held over the control step
    jet = np.asarray(jet_reaction_force_n(spec.flow_scale * spec.flow(t_ctrl),
                                          params.boom.outlet_area_m2))
    res = simulate(baselines.make_controller(name, params, params.sim.plant_dt_s), params,
                   road, jet, pose=BoomPose.nominal(params.boom), force_limit_n=LIMIT_N)
    att_sim = res.attitude[n_sub::n_sub, 0]
    scale = np.abs(att_sim).max(axis=0)
    assert np.all(scale > 0)
    np.testing.assert_allclose(att_env, att_sim, rtol=0, atol=1e-6 * scale.max())


@pytest.mark.parametrize("name", PARITY)
def test_policy_matches_base_controller_at_equal_rates(name: str) -> None:
    """control_dt = plant dt: ControllerPolicy as the agent = the env's base controller.

    On the one-sided bump with steady spray. (With a time-varying flow the two differ by
    ~1e-3 relative in pitch: the env's observation after a step carries the jet force sampled
    at the start of that step, while the base controller sees the next step's value.)
    """
    params = TruckParams()
    dt = params.sim.plant_dt_s
    n = 1500  # the front wheel climbs the bump at ≈1.1 s
    att_base = _run_env(_env("bump_one_side", base_controller=name, control_dt_s=dt), n)
    policy = baselines.ControllerPolicy(name, params, dt, LIMIT_N)
    att_pol = _run_env(_env("bump_one_side", control_dt_s=dt), n, policy)
    scale = np.abs(att_base).max(axis=0)
    # float32 observations round the measurement by ~1e-7 relative
    assert np.all(np.abs(att_pol - att_base) <= 1e-6 * scale)
