"""The compiled loops with imperfect sensors equal the plant-rate path: at each plant
instant the ADRC family's law reads the sensor chain's reading (noise, bias, delay,
quantisation), the loop (also the core's plant loop without a controller) writes the
chain's delay line and draws its noise in the same order, so the readings, observations
and outputs agree to rounding (the plant's products summed in another order)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from test_linear_loop import _plain, _rel

import truck_env  # noqa: F401  (registers the env)
from truck_env.core.lean import LEAN_MIN_ENVS
from truck_env.core.parts import PARALLEL_FROM

DRAWN = {"sensor_delay_steps": (0, 5), "sensor_noise_scale": (0.0, 3.0),
         "actuator_lag_s": (0.0, 0.03)}
"""Per-episode draws of the robust training recipe (agents/configs/ppo_robust.yaml)."""


def _rollout(base: str | None, loop: bool, n_envs: int, steps: int, **kwargs: object
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(output rows, observations, last readings) of ``steps`` random-action steps (with
    the vector env's autoresets), the controller with or without its loop (``base=None``:
    no controller, the core's plant loop)."""
    name = base if loop or base is None else _plain(base)
    if n_envs == 1:
        env = gym.make("FireTruckAttitude-v0", base_controller=name, **kwargs)
    else:
        env = gym.make_vec("FireTruckAttitude-v0", num_envs=n_envs, base_controller=name,
                           vectorization_mode="vector_entry_point", **kwargs)
    sim = env.unwrapped.sim
    assert sim.linear_loop == loop
    rng = np.random.default_rng(2)
    env.reset(seed=11)
    outs, obs, seen = [], [], []
    for _ in range(steps):
        o, *_ = env.step(rng.uniform(-0.8, 0.8, env.action_space.shape).astype(np.float32))
        outs.append(sim.out.copy())
        obs.append(np.asarray(o, dtype=float).reshape(n_envs, -1))
        seen.append(sim.seen.copy())
    return np.array(outs), np.array(obs), np.array(seen)


@pytest.mark.parametrize("base", ["madrc", "adrc", "lmadrc", "conventional"])
@pytest.mark.parametrize(("n_envs", "kwargs"), [
    (1, {"sensors": "realistic"}),
    (3, {"sensors": "realistic", "randomization": DRAWN}),
    (LEAN_MIN_ENVS + 2, {"sensors": "realistic", "scenario_kwargs": {"duration_s": 0.5}}),
    (3, {"sensors": "realistic", "scenario": "bump_two_sides", "tyre_contact": "unilateral",
         "scenario_kwargs": {"height_m": 0.1, "speed_kmh": 20.0, "max_flow_lps": 0.0}}),
])
def test_the_loop_reading_sensors_equals_the_plant_rate_path(base: str, n_envs: int,
                                                             kwargs: dict) -> None:
    """Realistic sensors alone (single env), with drawn delays, noise scales and servo lags
    per truck (a map per truck), in blocks with the narrow map across episode ends (0.5 s
    episodes: autoresets restart the chain's rows), and with wheels that leave the road
    (unilateral tyres over a 10 cm bump)."""
    kw = {"scenario": "paper_random", **kwargs}
    looped = _rollout(base, True, n_envs, 120, **kw)
    plain = _rollout(base, False, n_envs, 120, **kw)
    for a, b in zip(looped, plain, strict=True):
        assert _rel(a, b) < 1e-9


@pytest.mark.parametrize(("n_envs", "kwargs"), [
    (1, {"sensors": "realistic"}),
    (1, {"sensors": "realistic", "actuator_lag_s": 0.02}),  # no delay: the last instant's
    (3, {"sensors": "realistic", "randomization": DRAWN}),  # applied forces are the lag's
    (LEAN_MIN_ENVS + 2, {"sensors": "realistic"}),
])
def test_the_cores_plant_loop_reads_sensors_as_the_plant_rate_path(n_envs: int,
                                                                   kwargs: dict) -> None:
    """Without a base controller (and with the passive suspension) the core's plant loop
    reads the sensors for the observation: equal to the plant-rate path, which the passive
    suspension without its loop and the full force as residual gives (the same forces)."""
    kw = {"scenario": "paper_random", **kwargs}
    plain = _rollout("passive", False, n_envs, 80, residual_scale=1.0, **kw)
    for a, b in zip(_rollout(None, True, n_envs, 80, **kw), plain, strict=True):
        assert _rel(a, b) < 1e-9
    passive = (_rollout("passive", True, n_envs, 80, **kw),
               _rollout("passive", False, n_envs, 80, **kw))
    for a, b in zip(*passive, strict=True):
        assert _rel(a, b) < 1e-9


def test_the_loop_reading_sensors_equals_the_plant_rate_path_over_threads() -> None:
    """More trucks than PARALLEL_FROM (the loop in parts over threads) and more plant
    instants than the chain's noise block (SensorChain.take draws across its refills)."""
    kw = {"scenario": "monitor_sweep", "sensors": "realistic", "randomization": DRAWN}
    n = PARALLEL_FROM + 7
    looped = _rollout("madrc", True, n, 60, **kw)
    plain = _rollout("madrc", False, n, 60, **kw)
    for a, b in zip(looped, plain, strict=True):
        assert _rel(a, b) < 1e-9


def test_the_chain_hands_a_loop_the_noise_of_its_reads() -> None:
    """SensorChain.take(n) gives the noise rows n reads would use (each truck's own stream
    after its reset's draws), across refills of the noise block, and leaves the chain
    where n reads leave it."""
    from truck_env.core.sensor_chain import SensorChain
    from truck_env.physics.sensor_errors import REALISTIC

    n_reads, block = 11, 4
    chains = [SensorChain(2, REALISTIC, 0, block=block) for _ in range(2)]
    for chain in chains:
        for i in range(2):
            chain.reset(i, np.random.default_rng(i), np.zeros(31))
    for _ in range(n_reads):
        chains[0].read(np.zeros((2, 31)))
    noise, head = chains[1].take(n_reads)
    assert noise.shape == (n_reads, 2, 31) and head == 0
    assert (chains[1].head, chains[1].pos) == (chains[0].head, chains[0].pos)
    for i in range(2):
        g = np.random.default_rng(i)
        g.standard_normal(31)  # the bias
        g.standard_normal(31)  # the reset instant's noise
        np.testing.assert_array_equal(noise[:, i], g.standard_normal((n_reads, 31)))


def test_a_subclass_that_overrides_the_loop_with_the_plain_signature_is_not_sent_sensors(
        ) -> None:
    """loop_reads_sensors belongs to the class that defines run_linear_loop: a subclass
    that overrides the loop with Contract 2's plain signature (no ``sensing``) takes the
    plant-rate path with sensor errors, and its loop with exact sensors."""
    from baselines.adrc import ADRCController
    from baselines.registry import default_gains
    from truck_env.controllers import register_controller

    class Counting(ADRCController):
        def run_linear_loop(self, plant_map, rows, meas, x, residual, w, road, n_sub,
                            limit_n, tail, out, reach, fed):
            return super().run_linear_loop(plant_map, rows, meas, x, residual, w, road,
                                           n_sub, limit_n, tail, out, reach, fed)

    register_controller("test_counting_madrc", lambda params, dt_s, n_envs: Counting(
        params, dt_s, n_envs, gains=default_gains("madrc"), jet_model=True))
    for kwargs, loops in (({"sensors": "realistic"}, False), ({}, True)):
        env = gym.make("FireTruckAttitude-v0", base_controller="test_counting_madrc",
                       **kwargs)
        assert env.unwrapped.sim.linear_loop == loops
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.zeros(6, np.float32))
