"""Unilateral tyre contact (``tyre_contact="unilateral"``): a tyre carries no tension."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import truck_env  # noqa: F401  (registers the env)
from truck_env.core.fused import MARGIN_LIFT, MARGIN_TRANSFER
from truck_env.physics.params import TruckParams
from truck_env.physics.plant import N_BODY, N_DOF, N_STATE, discretise, mechanical_energy
from truck_env.physics.tyre_contact import (
    contact_energy_j,
    effective_road_m,
    static_deflection_m,
    tyre_loads_n,
)

ENV_ID = "FireTruckAttitude-v0"
TALL_BUMP = {"height_m": 0.1, "speed_kmh": 20.0, "max_flow_lps": 0.0}
"""A 10 cm obstacle under both front wheels at 20 km/h, no spray: the wheels are thrown off
the road behind it (the linear tyre ends the episode with wheel_lift after 0.28 s)."""


def _episode(**kwargs: object) -> tuple[list[np.ndarray], list[np.ndarray], dict]:
    env = gym.make(ENV_ID, **kwargs)
    obs, _ = env.reset(seed=3)
    observations, loads, info = [obs], [], {}
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(np.zeros(env.action_space.shape))
        observations.append(obs)
        loads.append(env.unwrapped.sim.tyre[0].copy())
        done = term or trunc
    return observations, loads, info


def test_energy_of_a_dropped_passive_truck_never_grows() -> None:
    """Law: with no input (no actuator, no jet, flat road) the mechanical energy of the
    unilateral system, kinetic + springs + the loaded tyres', never grows, step by step;
    the truck dropped from 20 cm leaves all six tyres unloaded, lands and settles."""
    params = TruckParams()
    plant = discretise(params, 1e-3)
    reach = static_deflection_m(params)
    x = np.zeros(N_STATE)
    x[0], x[1] = 0.2, 0.01  # 20 cm up, 0.6° nose up
    x[N_BODY:N_DOF] = 0.2
    road = np.zeros(6)
    energy = [contact_energy_j(params, x, road)]
    airborne = []
    for _ in range(3000):
        x = plant.step(x, np.zeros(6), effective_road_m(x[N_BODY:N_DOF], road, reach),
                       np.zeros(3))
        energy.append(contact_energy_j(params, x, road))
        airborne.append(int(np.sum(x[N_BODY:N_DOF] - road > reach)))
    e = np.array(energy)
    assert np.all(np.diff(e) <= 1e-12 * e[0])
    assert airborne[0] == 6 and airborne[-1] == 0
    assert e[-1] < 1e-3 * e[0]


def test_contact_energy_is_the_linear_energy_while_every_tyre_is_loaded() -> None:
    params = TruckParams()
    rng = np.random.default_rng(0)
    x = 1e-3 * rng.standard_normal((50, N_STATE))
    road = 1e-3 * rng.standard_normal((50, 6))
    np.testing.assert_allclose(contact_energy_j(params, x, road),
                               mechanical_energy(params, x, road), rtol=1e-15)
    loads = tyre_loads_n(np.ones(6), np.ones(6), np.array([2.0, 0, 0, 0, 0, 0]),
                         np.zeros(6), unilateral=True)
    assert loads[0] == 0.0 and np.all(loads[1:] == 1.0)


def test_tall_bump_lifts_a_wheel_which_lands_again_with_finite_states() -> None:
    *_, info_linear = _episode(scenario="bump_two_sides", scenario_kwargs=TALL_BUMP)
    assert info_linear["termination"] == "wheel_lift"
    obs, loads, info = _episode(scenario="bump_two_sides", scenario_kwargs=TALL_BUMP,
                                tyre_contact="unilateral")
    loads = np.array(loads)
    off = np.flatnonzero((loads == 0.0).any(axis=1))
    assert off.size > 0 and np.all(loads >= 0.0)  # lifted, never in tension
    assert np.all(loads[off[-1] + 1:] > 0.0) and off[-1] + 1 < len(loads)  # landed
    assert info["termination"] == "" and len(loads) == 1000  # ran to the time limit
    assert np.all(np.isfinite(obs))


def test_a_truck_with_every_wheel_in_the_air_is_no_rollover_and_lands() -> None:
    """Dropped from 5 cm in the env (state raised after the reset): all six loads are 0 at
    the first step, which is no load transfer (0/0), so the episode runs on and lands."""
    env = gym.make(ENV_ID, scenario="flat_jet", scenario_kwargs={"flow_lps": 0.0},
                   tyre_contact="unilateral")
    env.reset(seed=0)
    sim = env.unwrapped.sim
    sim.out[0, 0] += 0.05
    sim.out[0, N_BODY:N_DOF] += 0.05
    loads = []
    for _ in range(200):
        _, _, term, _, info = env.step(np.zeros(6))
        loads.append(sim.tyre[0].copy())
        assert not term, info["termination"]
        if len(loads) == 1:  # the closed form of the outputs with no load at all
            _, lift, transfer = _contact_reference(sim)
            np.testing.assert_array_equal(sim.out[:, sim._sl_margin][:, MARGIN_TRANSFER],
                                          transfer)
            np.testing.assert_array_equal(sim.out[:, sim._sl_margin][:, MARGIN_LIFT], lift)
    assert np.all(loads[0] == 0.0) and np.all(loads[-1] > 0.0)


def _contact_reference(sim) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The closed form of the unilateral outputs from the state and the true road: the loads
    max(0, F0 − k_t (z_w − z_r)), the wheel-lift margins and the load-transfer margins
    (−r·ΣF0 for a truck with no load at all)."""
    lim = sim.limits
    loads = tyre_loads_n(sim.static_tyre, sim._kt, sim.x[:, N_BODY:N_DOF], sim.road_last,
                         unilateral=True)
    left, right = loads[:, 0::2].sum(axis=1), loads[:, 1::2].sum(axis=1)
    total = left + right
    transfer = np.stack((left - right, right - left), axis=1) \
        - lim.max_load_transfer_ratio * total[:, None]
    air = total <= 0.0
    transfer[air] = -lim.max_load_transfer_ratio * sim.static_tyre[air].sum(axis=1)[:, None]
    return loads, lim.min_tyre_force_n - loads, transfer


@pytest.mark.parametrize("base", [None, "madrc"])
def test_lifted_wheels_outputs_are_the_closed_form(base: str | None) -> None:
    """Law: a tyre carries no tension, so each output of a step with a wheel in the air (its
    load, the lift margin, the rollover check's load transfer) is the closed form of the
    state over the true road: the compiled rewrite of the fused outputs checked step by step
    over the tall bump, in the single env and at N = 3 (trucks on and off the road)."""
    kw = {"scenario": "bump_two_sides", "scenario_kwargs": TALL_BUMP,
          "tyre_contact": "unilateral", "base_controller": base}
    single = gym.make(ENV_ID, **kw)
    single.reset(seed=3)
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", **kw)
    venv.reset(seed=[3, 4, 5])
    lifted = 0
    for _ in range(300):
        single.step(np.zeros(6))
        venv.step(np.zeros((3, 6)))
        for sim in (single.unwrapped.sim, venv.unwrapped.sim):
            loads, lift, transfer = _contact_reference(sim)
            margin = sim.out[:, sim._sl_margin]
            np.testing.assert_allclose(sim.tyre, loads, rtol=1e-12, atol=1e-6)
            np.testing.assert_allclose(margin[:, MARGIN_LIFT], lift, rtol=1e-12, atol=1e-6)
            np.testing.assert_allclose(margin[:, MARGIN_TRANSFER], transfer, rtol=1e-12,
                                       atol=1e-6)
            lifted += int((sim.tyre == 0.0).any(axis=1).sum())
    assert lifted > 0  # the bump threw wheels off the road


def test_unilateral_equals_the_linear_model_exactly_while_no_wheel_lifts() -> None:
    """Law: the effective road is the road while every tyre is loaded, so the plant-rate
    path gives MADRC's episode (observations bit for bit; the loads to rounding, as the
    single env's fast path computes them in another order); the option off is the linear
    model itself."""
    kw = {"scenario": "paper_random", "base_controller": "madrc"}
    obs_linear, loads_linear, _ = _episode(**kw)
    obs_default, _, _ = _episode(**kw, tyre_contact="bilateral")
    obs_contact, loads_contact, _ = _episode(**kw, tyre_contact="unilateral")
    assert np.min(loads_linear) > 0.0
    np.testing.assert_array_equal(np.array(obs_default), np.array(obs_linear))
    np.testing.assert_array_equal(np.array(obs_contact), np.array(obs_linear))
    np.testing.assert_allclose(np.array(loads_contact), np.array(loads_linear), rtol=1e-13)


def test_vector_env_with_unilateral_tyres_equals_the_single_env() -> None:
    kw = {"scenario": "bump_two_sides", "scenario_kwargs": TALL_BUMP,
          "tyre_contact": "unilateral"}
    single, _, _ = _episode(**kw)
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", **kw)
    obs, _ = venv.reset(seed=[3, 4])
    rows = [obs[0]]
    for _ in range(len(single) - 1):
        obs, *_ = venv.step(np.zeros((2, 6)))
        rows.append(obs[0])
    np.testing.assert_allclose(np.array(rows), np.array(single), rtol=0, atol=1e-6)


@pytest.mark.parametrize("bad", ["one-sided", 1, None, True])
def test_tyre_contact_is_validated(bad: object) -> None:
    with pytest.raises(ValueError, match=r"tyre_contact = .*allowed: \('bilateral', "
                                         r"'unilateral'\)"):
        gym.make(ENV_ID, tyre_contact=bad)
