"""The closed loop folded over a control step (truck_env.closed_fold) equals the exact path.

Law checked: inside the fal functions' linear zones, and with no force saturated, the ADRC
family is a linear map of (state, measurement), so n plant steps and n controller calls
compose into one linear map (superposition); outside, the env must take the exact path.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import baselines
import truck_env  # noqa: F401  (registers the env)
from truck_env import sim_one
from truck_env.params import TruckParams
from truck_env.sensors import I_POSE, N_MEAS

FOLDABLE = ("passive", "adrc", "madrc", "conventional", "ladrc", "lmadrc")


@pytest.mark.parametrize("name", FOLDABLE)
def test_zone_linear_model_equals_the_controller_inside_its_zones(name: str) -> None:
    ctrl = baselines.make_controller(name, TruckParams(), 0.001, 1)
    meas = np.zeros((1, N_MEAS))
    meas[0, I_POSE] = [1.45, 0.1, 0.3, 0.7]
    model = ctrl.zone_linear_model(meas)
    rng = np.random.default_rng(0)
    for _ in range(20):
        z = rng.normal(size=ctrl.n_state) * 1e-5
        m = meas.copy()
        m[0, :I_POSE.start] += rng.normal(size=I_POSE.start) * 1e-5
        m[0, I_POSE.stop:] += rng.normal(size=N_MEAS - I_POSE.stop) * 1e-5
        g = model.gz @ z + model.gm @ m[0]
        if g.size and np.abs(g).max() > 1.0:
            continue
        ctrl.set_state(z[None])
        u = ctrl.compute(m)[0].copy()
        scale = max(np.abs(u).max(), 1e-12)
        np.testing.assert_allclose(u, model.kz @ z + model.km @ m[0], rtol=0,
                                   atol=1e-12 * scale)
        np.testing.assert_allclose(ctrl.get_state()[0], model.az @ z + model.am @ m[0],
                                   rtol=0, atol=1e-12 * max(np.abs(z).max(initial=0.0), 1e-12))


def _rollout(base: str, scenario: str, fold: bool, steps: int = 400) -> tuple[np.ndarray, int]:
    env = gym.make("FireTruckAttitude-v0", base_controller=base, scenario=scenario)
    env.reset(seed=7)
    sim = env.unwrapped.sim
    exact = 0
    original = sim_one.substeps_one

    def counting(s: object, a: np.ndarray) -> np.ndarray:
        nonlocal exact
        exact += 1
        return original(s, a)

    rng = np.random.default_rng(1)
    rows = []
    sim_one.substeps_one = counting
    try:
        for _ in range(steps):
            if not fold:
                sim.one.fold = None
            env.step(rng.uniform(-0.6, 0.6, 6).astype(np.float32))
            rows.append(sim.out[0].copy())
    finally:
        sim_one.substeps_one = original
    return np.array(rows), exact


@pytest.mark.parametrize("base", ["madrc", "adrc", "passive", "ladrc"])
@pytest.mark.parametrize("scenario", ["paper_random", "paper_sine", "bump_two_sides"])
def test_folded_steps_equal_the_exact_path(base: str, scenario: str) -> None:
    folded, n_exact = _rollout(base, scenario, True)
    exact, n_all = _rollout(base, scenario, False)
    assert n_all == 400
    assert n_exact < 400  # the fold is used ...
    scale = np.abs(exact).max(axis=0) + 1e-12
    assert (np.abs(folded - exact) / scale).max() < 1e-9  # ... and changes only rounding


def test_fold_falls_back_outside_the_zones_and_for_a_moving_pose() -> None:
    _, n_exact = _rollout("madrc", "paper_sine", True, steps=1000)
    assert 1 < n_exact < 1000  # the sine road's crests leave MADRC's position-fal zones
    env = gym.make("FireTruckAttitude-v0", base_controller="madrc", scenario="monitor_sweep")
    env.reset(seed=0)
    env.step(np.zeros(6, np.float32))
    assert env.unwrapped.sim.one.fold is None  # H depends on the moving pose: not linear


def test_controllers_without_a_model_take_the_exact_path() -> None:
    _, n_exact = _rollout("lqr", "paper_random", True, steps=50)
    assert n_exact == 50
