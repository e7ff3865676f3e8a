"""Envs pickle at any time and continue bit for bit (multiprocessing, SubprocVecEnv start
methods and checkpoints rely on it; issue 13 part 5)."""

from __future__ import annotations

import copy
import pickle
from typing import Any

import numpy as np
import pytest

import baselines
from truck_env.env import FireTruckAttitudeEnv
from truck_env.vector_env import FireTruckAttitudeVectorEnv

KW = {"scenario": "paper_random", "scenario_kwargs": {"duration_s": 0.25}}
"""25 control steps per episode: the runs after the copy cross resets and chunk refills."""


def _same(a: Any, b: Any) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _same(a[k], b[k])
    elif isinstance(a, tuple):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _same(x, y)
    else:
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def _continue_identically(env: Any, clone: Any, steps: int, vector: bool) -> None:
    rng = np.random.default_rng(5)
    for _ in range(steps):
        a = rng.uniform(-1.1, 1.1, env.action_space.shape)
        out_a, out_b = env.step(a), clone.step(a)
        _same(out_a, out_b)
        if not vector and (out_a[2] or out_a[3]):
            _same(env.reset(), clone.reset())


@pytest.mark.parametrize("controller", [None, *baselines.CONTROLLERS])
@pytest.mark.parametrize("vector", [False, True])
def test_pickle_mid_episode_continues_bit_for_bit(controller: str | None, vector: bool) -> None:
    kw = dict(KW, base_controller=controller, chunk_steps=8)
    env = FireTruckAttitudeVectorEnv(num_envs=3, **kw) if vector else \
        FireTruckAttitudeEnv(**kw)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(11):  # mid-episode, mid-chunk
        env.step(rng.uniform(-1, 1, env.action_space.shape))
    clone = pickle.loads(pickle.dumps(env))
    _continue_identically(env, clone, 40, vector)


@pytest.mark.parametrize("vector", [False, True])
def test_pickle_before_reset_and_with_sensors_randomisation_and_lag(vector: bool) -> None:
    kw = dict(KW, base_controller="madrc", sensors="realistic", actuator_lag_s=0.01,
              randomization={"actuator_lag_s": (0.005, 0.02)})
    env = FireTruckAttitudeVectorEnv(num_envs=2, **kw) if vector else \
        FireTruckAttitudeEnv(**kw)
    clone = pickle.loads(pickle.dumps(env))  # before the first reset
    _same(env.reset(seed=1), clone.reset(seed=1))
    _continue_identically(env, clone, 5, vector)
    clone = copy.deepcopy(env)
    _continue_identically(env, clone, 30, vector)


@pytest.mark.parametrize("name", baselines.CONTROLLERS)
@pytest.mark.parametrize("n_envs", [1, 3])
def test_every_controller_pickles_with_its_state(name: str, n_envs: int) -> None:
    from truck_env.physics.params import TruckParams
    from truck_env.physics.sensors import I_POSE, N_MEAS

    ctrl = baselines.make_controller(name, TruckParams(), 1e-3, n_envs)
    meas = np.zeros((n_envs, N_MEAS))
    meas[:, I_POSE] = (1.48, 0.0, 0.35, 0.78)
    meas[:, 2] = 0.01
    extra: tuple = ()
    distances = getattr(ctrl, "preview_distances_m", ())
    if distances:  # a preview controller: speed [m/s] and the road ahead [m] (Contract 2)
        preview = np.zeros((n_envs, 1 + 2 * len(distances)))
        preview[:, 0] = 2.8
        extra = (preview,)
    ctrl.compute(meas, *extra)
    clone = pickle.loads(pickle.dumps(ctrl))
    for k in range(5):
        meas[:, 0] = 1e-3 * k
        np.testing.assert_array_equal(ctrl.compute(meas, *extra), clone.compute(meas, *extra))
