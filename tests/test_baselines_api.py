"""Controller and policy API (Contracts 2, 3): batching, reset, policy wrapper, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import baselines
from baselines import ControllerPolicy, make_controller
from baselines.closed_loop import paper_random_case, simulate
from truck_env.physics.params import TruckParams
from truck_env.physics.sensors import MEAS_SCALE, N_MEAS

DT_S = 1e-3
MEASUREMENT_ONLY = tuple(n for n in baselines.CONTROLLERS
                         if n not in baselines.PREVIEW_CONTROLLERS)
"""Controllers that run on the measurements alone (preview-LQR has tests of its own)."""


def test_controller_names_and_gains_registry() -> None:
    assert {"passive", "adrc", "madrc", "conventional", "ladrc", "lqr"} <= set(
        baselines.CONTROLLERS)
    assert set(baselines.GAINS) == set(baselines.CONTROLLERS)
    assert not any("oracle" in n for n in baselines.CONTROLLERS)  # none reads hidden state


@pytest.mark.parametrize("name", MEASUREMENT_ONLY)
def test_batched_equals_per_truck(name: str, params: TruckParams) -> None:
    """Three trucks on different roads/jets in one batch = three single-truck runs."""
    cases = [paper_random_case(params, duration_s=1.5, seed=s) for s in range(3)]
    road = np.stack([c[0] for c in cases], axis=1)
    jet = np.stack([c[1] * f for c, f in zip(cases, (1.0, 0.5, 0.0), strict=True)], axis=1)
    batched = simulate(make_controller(name, params, DT_S, 3), params, road, jet)
    for i in range(3):
        single = simulate(make_controller(name, params, DT_S, 1), params, road[:, i],
                          jet[:, i])
        np.testing.assert_allclose(batched.force_desired_n[:, i], single.force_desired_n[:, 0],
                                   rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("name", MEASUREMENT_ONLY)
def test_reset_mask_and_state_roundtrip(name: str, params: TruckParams) -> None:
    rng = np.random.default_rng(0)
    for n_envs in (1, 3):
        ctrl = make_controller(name, params, DT_S, n_envs)
        assert ctrl.get_state().shape == (n_envs, ctrl.n_state)
        state = rng.normal(size=(n_envs, ctrl.n_state))
        ctrl.set_state(state)
        np.testing.assert_array_equal(ctrl.get_state(), state)
        mask = np.zeros(n_envs, bool)
        mask[0] = True
        ctrl.reset(mask)
        np.testing.assert_array_equal(ctrl.get_state()[0], 0.0)
        np.testing.assert_array_equal(ctrl.get_state()[1:], state[1:])
        ctrl.set_state(state)
        ctrl.reset()
        np.testing.assert_array_equal(ctrl.get_state(), 0.0)


@pytest.mark.parametrize("name", MEASUREMENT_ONLY)
def test_policy_round_trip(name: str, params: TruckParams) -> None:
    """predict(obs) = clip(compute(obs[:N_MEAS]·scale)/limit); episode_start resets."""
    limit, dt = 25_000.0, 1e-2
    rng = np.random.default_rng(1)
    meas_seq = rng.normal(size=(5, 2, N_MEAS)) * MEAS_SCALE * 0.3
    extra = rng.normal(size=(5, 2, 4))  # the env may append more observation entries
    ref = make_controller(name, params, dt, 2)
    policy = ControllerPolicy(name, params, dt, limit, n_envs=2)
    for k in range(5):
        obs = np.concatenate([meas_seq[k] / MEAS_SCALE, extra[k]], axis=1)
        action, state = policy.predict(obs, state=None,
                                       episode_start=np.array([k == 0, k == 0]))
        expected = np.clip(ref.compute(meas_seq[k]) / limit, -1, 1)
        assert action.dtype == np.float32 and action.shape == (2, 6) and state is None
        np.testing.assert_allclose(action, expected, rtol=1e-6, atol=1e-7)
    # episode_start for env 1 only: env 1 behaves as a fresh controller again.
    fresh = make_controller(name, params, dt, 1)
    obs = np.concatenate([meas_seq[0] / MEAS_SCALE, extra[0]], axis=1)
    action, _ = policy.predict(obs, episode_start=np.array([False, True]))
    np.testing.assert_allclose(action[1], np.clip(fresh.compute(meas_seq[0][1:]) / limit,
                                                  -1, 1)[0], rtol=1e-6, atol=1e-7)
    single = ControllerPolicy(make_controller(name, params, dt, 1), params, dt, limit)
    a1, _ = single.predict(obs[0])
    assert a1.shape == (6,) and np.all(np.abs(a1) <= 1.0)


def test_bad_names_and_gains_are_rejected(params: TruckParams) -> None:
    with pytest.raises(ValueError, match="unknown controller name 'pid'"):
        make_controller("pid", params, DT_S)
    with pytest.raises(TypeError, match=r"no gain.*'omega'"):
        make_controller("adrc", params, DT_S, omega=3.0)
    with pytest.raises(TypeError, match="PassiveGains has no gain"):
        make_controller("passive", params, DT_S, observer_bandwidth_rad_s=10.0)
    with pytest.raises(ValueError, match=r"observer_bandwidth_rad_s\[pitch\] = -1 is outside"):
        make_controller("madrc", params, DT_S, observer_bandwidth_rad_s=(60, -1, 60))
    with pytest.raises(ValueError, match="eso_fal_exponent"):
        make_controller("adrc", params, DT_S, eso_fal_exponent=1.5)
    with pytest.raises(ValueError, match="3 required"):
        make_controller("ladrc", params, DT_S, controller_bandwidth_rad_s=(1, 2))
    with pytest.raises(ValueError, match="Euler ESO unstable"):
        make_controller("ladrc", params, 1e-2, observer_bandwidth_rad_s=400.0)
    with pytest.raises(ValueError, match="force_scale_n"):
        make_controller("lqr", params, DT_S, force_scale_n=0.0)
    with pytest.raises(ValueError, match="dt_s"):
        make_controller("adrc", params, 0.0)
    with pytest.raises(ValueError, match="n_envs"):
        make_controller("adrc", params, DT_S, 0)
    with pytest.raises(TypeError, match="TruckParams"):
        make_controller("adrc", {"mass": 1}, DT_S)  # type: ignore[arg-type]


def test_bad_shapes_are_rejected(params: TruckParams) -> None:
    ctrl = make_controller("madrc", params, DT_S, 2)
    with pytest.raises(ValueError, match=r"meas must have shape \(2, 31\)"):
        ctrl.compute(np.zeros((1, N_MEAS)))
    with pytest.raises(ValueError, match="mask"):
        ctrl.reset(np.array([1, 0]))
    with pytest.raises(ValueError, match="state must have shape"):
        ctrl.set_state(np.zeros((2, 3)))
    policy = ControllerPolicy("adrc", params, 1e-2, 25_000.0, n_envs=2)
    with pytest.raises(ValueError, match="observation"):
        policy.predict(np.zeros((3, N_MEAS)))
    with pytest.raises(ValueError, match="episode_start"):
        policy.predict(np.zeros((2, N_MEAS)), episode_start=np.array([True]))
    with pytest.raises(ValueError, match="control_dt_s"):
        ControllerPolicy(make_controller("adrc", params, DT_S), params, 1e-2, 25_000.0)
    with pytest.raises(ValueError, match="force_limit_n"):
        ControllerPolicy("adrc", params, 1e-2, -1.0)


def test_gain_dataclasses_are_frozen_and_derive_paper_gains() -> None:
    g = baselines.NonlinearADRCGains(observer_bandwidth_rad_s=50.0, eso_fal_delta=1e-4)
    assert g.observer_bandwidth_rad_s == (50.0, 50.0, 50.0)
    np.testing.assert_allclose(g.beta1, 150.0)
    np.testing.assert_allclose(g.beta2, 3 * 50.0**2 * 1e-4**0.5)  # matched in the fal zone
    np.testing.assert_allclose(g.beta3, 50.0**3 * 1e-4**0.5)
    with pytest.raises(AttributeError):
        g.eso_fal_exponent = 0.7  # type: ignore[misc]
