"""The closed loop folded over a control step (truck_env.core.closed_fold) equals the exact path.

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
from truck_env.core import sim_one
from truck_env.physics.params import TruckParams
from truck_env.physics.sensors import I_POSE, N_MEAS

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


def test_imperfect_sensors_take_the_plant_rate_path() -> None:
    """With sensor errors each plant instant has its own reading: no fold, no fast path."""
    env = gym.make("FireTruckAttitude-v0", base_controller="madrc",
                   sensor_noise_std={"pitch": 1e-4})
    assert env.unwrapped.sim.one is None and env.unwrapped.sim.sensors is not None


def test_controllers_without_a_model_take_the_exact_path() -> None:
    _, n_exact = _rollout("lqr", "paper_random", True, steps=50)
    assert n_exact == 50


@pytest.mark.parametrize("kwargs", [
    {"chunk_steps": 7},
    {"actuator_lag_s": 0.02},
    {"road_sampling": "control_linear"},
    {"randomization": {}},
    {"force_limit_n": 8000.0},
])
def test_folded_steps_equal_the_exact_path_in_other_configurations(kwargs: dict) -> None:
    """The fold against the exact path across refills (chunk of 7), resets, servo lag, the
    control-linear road, domain randomisation and saturating forces."""
    runs = []
    for fold in (True, False):
        env = gym.make("FireTruckAttitude-v0", base_controller="madrc", **kwargs)
        sim = env.unwrapped.sim
        rng = np.random.default_rng(4)
        rows, used = [], 0
        for seed in (1, 2):
            env.reset(seed=seed)
            for _ in range(60):
                if not fold:
                    sim.one.fold = None
                used += sim.one.fold is not None
                env.step(rng.uniform(-0.5, 0.5, 6).astype(np.float32))
                rows.append(sim.out[0].copy())
        runs.append((np.array(rows), used))
    (folded, used), (exact, _) = runs
    assert used > 0
    scale = np.abs(exact).max(axis=0) + 1e-12
    assert (np.abs(folded - exact) / scale).max() < 1e-9


@pytest.mark.parametrize("name", ["madrc", "ladrc"])
def test_zone_linear_model_holds_up_to_its_zone_edges_and_not_beyond(name: str) -> None:
    """Inside |g| <= 1 the model is the controller; outside a fal's zone (non-linear fal) it
    is not: the margins are what decides."""
    ctrl = baselines.make_controller(name, TruckParams(), 0.001, 1)
    meas = np.zeros((1, N_MEAS))
    meas[0, I_POSE] = [1.45, 0.1, 0.3, 0.7]
    model = ctrl.zone_linear_model(meas)
    rng = np.random.default_rng(3)
    inside = outside = 0
    for _ in range(400):
        z = rng.normal(size=ctrl.n_state) * 10.0 ** rng.uniform(-6, -2)
        m = meas.copy()
        m[0, :I_POSE.start] += rng.normal(size=I_POSE.start) * 10.0 ** rng.uniform(-6, -2)
        g = model.gz @ z + model.gm @ m[0]
        ctrl.set_state(z[None])
        u = ctrl.compute(m)[0].copy()
        err = np.abs(u - (model.kz @ z + model.km @ m[0])).max() / max(np.abs(u).max(), 1e-9)
        if g.size == 0 or np.abs(g).max() <= 1.0:
            inside += 1
            assert err < 1e-9
        elif np.abs(g).max() > 1.5:
            outside += 1
            assert err > 1e-6
    assert inside > 20
    assert outside > 20 or model.gz.shape[0] == 0  # LADRC has no zones


def test_copies_of_an_env_with_a_base_controller_continue_identically() -> None:
    """deepcopy and pickle keep the single env's reused rows consistent (views rebuilt)."""
    import copy
    import pickle

    from test_env_support import ProportionalController

    for base, make_copy in (("madrc", copy.deepcopy), ("lqr", copy.deepcopy),
                            (ProportionalController(), lambda e: pickle.loads(pickle.dumps(e)))):
        env = gym.make("FireTruckAttitude-v0", base_controller=base, scenario="paper_sine")
        env.reset(seed=3)
        for _ in range(5):
            env.step(np.full(6, 0.1, np.float32))
        other = make_copy(env)
        for a in np.random.default_rng(0).uniform(-1, 1, (150, 6)).astype(np.float32):
            np.testing.assert_array_equal(env.step(a)[0], other.step(a)[0])


class _KeepsMeas:
    """A Contract 2 controller that keeps a reference to the last meas (allowed for objects
    that do not declare meas_used_during_call_only)."""

    n_state = 0

    def __init__(self, n_envs: int) -> None:
        self.prev: np.ndarray | None = None

    def reset(self, mask: np.ndarray | None = None) -> None:
        self.prev = None

    def compute(self, meas: np.ndarray) -> np.ndarray:
        prev = meas if self.prev is None else self.prev
        self.prev = meas
        d = meas[:, 0:3] - prev[:, 0:3]
        return np.repeat(-1e6 * d, 2, axis=1)


def test_a_controller_that_keeps_meas_sees_what_it_was_given() -> None:
    single = gym.make("FireTruckAttitude-v0", base_controller=_KeepsMeas(1))
    venv = gym.make_vec("FireTruckAttitude-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        base_controller=_KeepsMeas(2))
    o1, _ = single.reset(seed=5)
    ov, _ = venv.reset(seed=[5, 6])
    for _ in range(50):
        o1 = single.step(np.zeros(6, np.float32))[0]
        ov = venv.step(np.zeros((2, 6), np.float32))[0]
    np.testing.assert_allclose(o1, ov[0], rtol=1e-5, atol=1e-6)
