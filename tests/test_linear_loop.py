"""A base controller's compiled closed loop (Contract 2's ``run_linear_loop``) equals the
plain plant-rate path: the same n calls and n plant steps of a control step, only summed in
another order (the plant map's products as loops), so the outputs agree to rounding."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import baselines
import truck_env  # noqa: F401  (registers the env)
from baselines.base import PassiveController
from truck_env.controllers import register_controller
from truck_env.core.fused import Layout
from truck_env.core.lean import LEAN_MIN_ENVS
from truck_env.core.parts import PARALLEL_FROM
from truck_env.physics.plant import N_STATE
from truck_env.physics.sensors import I_ATTITUDE

LOOPED = ("passive", "adrc", "madrc", "conventional", "ladrc", "lmadrc", "lqr", "lqr_ff")


class _Plain:
    """A looped baselines controller behind the plain Contract 2 interface only (no
    ``run_linear_loop``): the env's plant-rate path, the reference."""

    meas_used_during_call_only = True

    def __init__(self, inner: object) -> None:
        self._inner = inner
        self.n_envs, self.n_state = inner.n_envs, inner.n_state

    def compute(self, meas: np.ndarray) -> np.ndarray:
        return self._inner.compute(meas)

    def reset(self, mask: np.ndarray | None = None) -> None:
        self._inner.reset(mask)

    def get_state(self) -> np.ndarray:
        return self._inner.get_state()

    def set_state(self, state: np.ndarray) -> None:
        self._inner.set_state(state)


def _plain(base: str) -> str:
    """The name of ``base`` behind :class:`_Plain` (registered on first use)."""
    name = f"test_plain_{base}"
    register_controller(name, lambda params, dt_s, n_envs, **kw: _Plain(
        baselines.make_controller(base, params, dt_s, n_envs, **kw)))
    return name


def _rollout(base: str | None, loop: bool, steps: int = 300, seeds: tuple[int, ...] = (7,),
             n_envs: int = 1, **kwargs: object) -> np.ndarray:
    """Output rows of ``steps`` random-action steps per seed; ``loop=False``: the same
    controller without its loop (the plain plant-rate path); ``base=None``: no controller."""
    name = base if loop else _plain(base)
    if name is not None:
        kwargs = {**kwargs, "base_controller": name}
    if n_envs == 1:
        env = gym.make("FireTruckAttitude-v0", **kwargs)
    else:
        env = gym.make_vec("FireTruckAttitude-v0", num_envs=n_envs,
                           vectorization_mode="vector_entry_point", **kwargs)
    shape = env.action_space.shape
    sim = env.unwrapped.sim
    assert sim.linear_loop == loop
    rng = np.random.default_rng(1)
    rows = []
    for seed in seeds:
        env.reset(seed=seed)
        for _ in range(steps):
            env.step(rng.uniform(-0.6, 0.6, shape).astype(np.float32))
            rows.append(sim.out.copy())
    return np.array(rows)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    scale = np.abs(b).max(axis=(0, 1)) + 1e-12
    return float((np.abs(a - b) / scale).max())


@pytest.mark.parametrize("base", LOOPED)
@pytest.mark.parametrize("scenario", ["paper_random", "paper_sine", "bump_two_sides"])
def test_compiled_loop_equals_the_plant_rate_path(base: str, scenario: str) -> None:
    looped = _rollout(base, True, scenario=scenario)
    plain = _rollout(base, False, scenario=scenario)
    assert _rel(looped, plain) < 1e-9


@pytest.mark.parametrize("kwargs", [
    {"chunk_steps": 7},
    {"randomization": {}},
    {"force_limit_n": 8000.0},
    {"scenario": "monitor_sweep"},
    {"n_envs": 5, "randomization": {}},
    {"n_envs": 8},
    {"road_sampling": "control_linear"},
    {"road_sampling": "control_linear", "n_envs": 40},
    {"actuator_lag_s": 0.02},
    {"actuator_lag_s": 0.02, "n_envs": 40},
    {"actuator_lag_s": 0.02, "n_envs": LEAN_MIN_ENVS + 2},
    {"n_envs": 5, "randomization": {"actuator_lag_s": (0.005, 0.04)}},
])
def test_compiled_loop_equals_the_plant_rate_path_in_other_configurations(kwargs: dict
                                                                           ) -> None:
    """Across refills (chunk of 7) and resets, with per-truck maps (randomisation),
    saturating forces, a moving pose (MADRC's F_l·H changes from step to step), small vector
    envs (a map per truck; one block of 8), the control-linear road (alone and in blocks)
    and servo lag (the law reads the lag states: alone, in blocks, with the narrow map, and
    drawn per truck)."""
    looped = _rollout("madrc", True, steps=80, seeds=(1, 2), **kwargs)
    plain = _rollout("madrc", False, steps=80, seeds=(1, 2), **kwargs)
    assert _rel(looped, plain) < 1e-9


@pytest.mark.parametrize("kwargs", [
    {"force_limit_n": 8000.0, "controller_kwargs": {"anti_windup_limit_n": 3000.0}},
    {"scenario": "monitor_sweep"},
    {"actuator_lag_s": 0.02, "n_envs": 40},
    {"n_envs": 5, "randomization": {}},
])
def test_the_lqr_loop_equals_its_plant_rate_path(kwargs: dict) -> None:
    """LQR with jet feedforward: the integrators held while a force exceeds the limit (a
    low anti-windup limit: they hold on some plant steps), a moving pose (U_ff changes from
    step to step), servo lag in blocks and a map per truck."""
    looped = _rollout("lqr_ff", True, steps=80, seeds=(1, 2), **kwargs)
    plain = _rollout("lqr_ff", False, steps=80, seeds=(1, 2), **kwargs)
    assert _rel(looped, plain) < 1e-9
    if "controller_kwargs" in kwargs:  # the case is not vacuous: the integrators held
        assert _held_calls("lqr_ff", steps=80, **kwargs) > 0


def _held_calls(base: str, steps: int, **kwargs: object) -> int:
    """Plant-rate calls of ``base`` (plain path, single env, seed 1) after which its
    integrators had not moved: the anti-windup held them."""
    env = gym.make("FireTruckAttitude-v0", base_controller=_plain(base), **kwargs)
    inner = env.unwrapped.sim.controller._inner
    compute, held = inner.compute, [0]

    def counting(meas: np.ndarray) -> np.ndarray:
        before = inner.get_state()
        forces = compute(meas)
        moving = bool(np.any(meas[:, I_ATTITUDE] != 0.0))  # an integrator that can move
        held[0] += int(moving and np.array_equal(inner.get_state(), before))
        return forces

    inner.compute = counting
    rng = np.random.default_rng(1)
    env.reset(seed=1)
    for _ in range(steps):
        env.step(rng.uniform(-0.6, 0.6, env.action_space.shape).astype(np.float32))
    return held[0]


@pytest.mark.parametrize("kwargs", [
    {"sensors": "realistic"},
    {"sensors": {"delay_steps": 2}},
])
def test_only_the_adrc_family_reads_sensors_in_the_loop(kwargs: dict) -> None:
    """With sensor errors the ADRC family's loop reads the chain
    (tests/test_linear_loop_sensors.py); LQR's law reads the plant state, which imperfect
    sensors do not give: it takes the plant-rate path."""
    for base, loops in (("madrc", True), ("adrc", True), ("lqr", False), ("lqr_ff", False)):
        env = gym.make("FireTruckAttitude-v0", base_controller=base, **kwargs)
        assert env.unwrapped.sim.linear_loop == loops, base


@pytest.mark.parametrize("base", ["madrc", "passive"])
def test_compiled_loop_with_unilateral_tyres_equals_the_plant_rate_path(base: str) -> None:
    """Over a 10 cm bump at 20 km/h the front wheels leave the road and land again: the
    loop's effective road (max(z_r, z_w − δ0) at every plant step) is the plain path's."""
    kw = {"scenario": "bump_two_sides", "tyre_contact": "unilateral",
          "scenario_kwargs": {"height_m": 0.1, "speed_kmh": 20.0, "max_flow_lps": 0.0}}
    looped = _rollout(base, True, steps=200, **kw)
    plain = _rollout(base, False, steps=200, **kw)
    tyre = Layout(N_STATE, 10, with_now=True).tyre  # the output row's tyre loads
    assert (looped[:, 0, tyre] == 0.0).any()  # a wheel was in the air
    assert _rel(looped, plain) < 1e-9


@pytest.mark.parametrize("n_envs", [1, 40, LEAN_MIN_ENVS + 2])
def test_without_a_controller_unilateral_tyres_take_the_cores_plant_loop(n_envs: int) -> None:
    """No base controller with unilateral tyres: the core's own compiled plant loop
    (core/plant_loop.py) equals the plant-rate path, here reached through the passive
    suspension without its loop and with the full force as residual (residual_scale 1: the
    same forces), in the single env, in blocks and with the narrow map."""
    kw = {"scenario": "bump_two_sides", "tyre_contact": "unilateral", "n_envs": n_envs,
          "scenario_kwargs": {"height_m": 0.1, "speed_kmh": 20.0, "max_flow_lps": 0.0}}
    looped = _rollout(None, True, steps=200, **kw)
    plain = _rollout("passive", False, steps=200, residual_scale=1.0, **kw)
    tyre = Layout(N_STATE, 10, with_now=True).tyre
    assert (looped[:, :, tyre] == 0.0).any()  # a wheel was in the air
    assert _rel(looped, plain) < 1e-9


def test_controllers_without_a_loop_take_the_plain_path() -> None:
    """Preview-LQR reads the road ahead, which the loop does not carry."""
    env = gym.make("FireTruckAttitude-v0", base_controller="preview_lqr")
    assert not env.unwrapped.sim.linear_loop


@pytest.mark.parametrize("base", ["madrc", "lqr_ff"])
@pytest.mark.parametrize("n", [40, PARALLEL_FROM + 3])
def test_batches_loop_in_blocks_with_the_map_of_their_size(n: int, base: str) -> None:
    """From plant_loop.BLOCKS_FROM trucks on a shared map runs in blocks, from
    PARALLEL_FROM on in parts over threads; from LEAN_MIN_ENVS on
    with the narrow map, completed as on the plain path; the ADRC and the LQR law. The plain
    path is the reference."""
    sim = gym.make_vec("FireTruckAttitude-v0", num_envs=n, base_controller=base,
                       vectorization_mode="vector_entry_point").unwrapped.sim
    assert sim.linear_loop and sim.lean == (n >= LEAN_MIN_ENVS) and not sim.per_truck
    looped = _rollout(base, True, steps=30, n_envs=n)
    plain = _rollout(base, False, steps=30, n_envs=n)
    assert _rel(looped, plain) < 1e-9


@pytest.mark.parametrize("tyres", [{}, {"tyre_contact": "unilateral",
                                       "scenario": "bump_two_sides",
                                       "scenario_kwargs": {"height_m": 0.1, "speed_kmh": 20.0}}])
def test_randomised_trucks_loop_each_over_its_own_narrow_map(tyres: dict) -> None:
    """Per-truck maps (mass randomisation) take blocks of one truck, with the narrow map from
    LEAN_MIN_ENVS trucks on; with bilateral and with unilateral tyres (a tall bump)."""
    n = LEAN_MIN_ENVS + 2
    sim = gym.make_vec("FireTruckAttitude-v0", num_envs=n, base_controller="madrc",
                       vectorization_mode="vector_entry_point", randomization={},
                       **tyres).unwrapped.sim
    assert sim.linear_loop and sim.lean and sim.per_truck
    steps = 120 if tyres else 30
    looped = _rollout("madrc", True, steps=steps, n_envs=n, randomization={}, **tyres)
    plain = _rollout("madrc", False, steps=steps, n_envs=n, randomization={}, **tyres)
    assert _rel(looped, plain) < 1e-9


def test_a_subclass_with_its_own_law_takes_the_plain_path() -> None:
    """A controller that overrides ``compute`` below the class that defines the loop must not
    run the parent's loop (its law would be lost)."""

    class Push(PassiveController):
        def compute(self, meas: np.ndarray) -> np.ndarray:
            return np.full((self.n_envs, 6), 5000.0)

    register_controller("test_push", lambda params, dt_s, n_envs, **kw: Push(params, dt_s,
                                                                              n_envs))
    env = gym.make("FireTruckAttitude-v0", base_controller="test_push")
    env.reset(seed=0)
    *_, info = env.step(np.zeros(6, np.float32))
    assert not env.unwrapped.sim.linear_loop
    np.testing.assert_array_equal(info["base_force_n"], 5000.0)


@pytest.mark.parametrize("kwargs", [{}, {"sensors": "realistic"}])
def test_forces_beyond_the_bound_from_the_loop_raise(kwargs: dict) -> None:
    """Contract 2's check (finite, |U| <= 1e30 N) holds inside the loop, with exact sensors
    and with the loop reading the sensors: an observer state that makes the law's forces
    ~1e40 N from the first call on raises (the saturated plant stays finite: only this
    check can catch it)."""
    from truck_env.core.checks import NonFiniteError

    env = gym.make("FireTruckAttitude-v0", base_controller="madrc", **kwargs)
    env.reset(seed=0)
    env.step(np.zeros(6, np.float32))
    assert env.unwrapped.sim.linear_loop
    ctrl = env.unwrapped.sim.controller
    state = ctrl.get_state()
    state[0, :] = 1e40  # forces beyond 1e30 N from the first call on
    ctrl.set_state(state)
    with pytest.raises(NonFiniteError, match="base_controller returned non-finite"):
        env.step(np.zeros(6, np.float32))


def test_a_non_finite_force_from_the_loop_raises() -> None:
    from truck_env.core.checks import NonFiniteError

    env = gym.make("FireTruckAttitude-v0", base_controller="madrc")
    env.reset(seed=0)
    env.unwrapped.sim.out[0, :3] = np.nan  # a corrupted state reaches the law's attitude
    with pytest.raises(NonFiniteError):
        env.step(np.zeros(6, np.float32))
