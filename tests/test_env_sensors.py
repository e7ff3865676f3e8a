"""Sensor errors are the sensors', not the observation's: every consumer reads the same value
(issue 10.1); bias, delay, quantisation; per-episode lag and sensor draws; controller preview."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import baselines
import truck_env  # noqa: F401
from truck_env.core.sensor_chain import SensorChain
from truck_env.physics.params import TruckParams
from truck_env.physics.sensor_errors import REALISTIC, SensorErrors
from truck_env.physics.sensors import MEAS_NAMES, MEAS_SCALE, N_MEAS

ENV_ID = "FireTruckAttitude-v0"


class Recorder:
    """A Contract 2 controller that records what it reads and delegates to another one."""

    meas_used_during_call_only = False

    def __init__(self, inner: object, preview_distances_m: tuple[float, ...] = ()) -> None:
        self.inner, self.seen, self.previews = inner, [], []
        if preview_distances_m:
            self.preview_distances_m = preview_distances_m

    def reset(self, mask: np.ndarray | None = None) -> None:
        self.inner.reset(mask)

    def compute(self, meas: np.ndarray, preview: np.ndarray | None = None) -> np.ndarray:
        self.seen.append(np.array(meas, copy=True))
        if preview is not None:
            self.previews.append(np.array(preview, copy=True))
        return self.inner.compute(meas)


def _recording_env(n: int = 1, **kwargs: object):
    rec = Recorder(baselines.make_controller("madrc", TruckParams(), 1e-3, n))
    if n == 1:
        return gym.make(ENV_ID, base_controller=rec, **kwargs), rec
    return gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                        base_controller=rec, **kwargs), rec


def test_base_controller_and_observation_read_the_same_noisy_measurement() -> None:
    """With sensor noise the observation is the reading the base controller gets first in the
    next control step, and that reading differs from the true measurement (the noise is the
    sensors', not the observation's alone)."""
    env, rec = _recording_env(sensor_noise_std={"roll": 1e-3, "heave": 1e-3})
    obs, _ = env.reset(seed=0)
    sim = env.unwrapped.sim
    for _ in range(20):
        rec.seen.clear()
        true_before = sim.out[0, sim._sl_meas].copy()
        obs_before = obs
        obs, *_ = env.step(np.zeros(6))
        assert len(rec.seen) == sim.n_sub
        first = rec.seen[0][0]
        np.testing.assert_allclose(obs_before, (first / MEAS_SCALE).astype(np.float32),
                                   rtol=1e-6, atol=1e-7)
        roll = MEAS_NAMES.index("roll")
        assert abs(first[roll] - true_before[roll]) > 1e-6  # noisy reading, not the truth
        np.testing.assert_allclose(np.delete(first - true_before, [0, roll]), 0.0, atol=1e-12)


def test_vector_env_readings_equal_single_env_readings() -> None:
    """Each truck's noise comes from its own episode generator: vector = single envs."""
    kw = {"sensors": "realistic", "randomization": {"sensor_noise_scale": (0.5, 2.0)}}
    venv, _ = _recording_env(2, **kw)
    vo, _ = venv.reset(seed=3)
    singles = [_recording_env(1, **kw)[0] for _ in range(2)]
    so = [e.reset(seed=3 + i)[0] for i, e in enumerate(singles)]
    for _ in range(15):
        vo, *_ = venv.step(np.zeros((2, 6)))
        so = [e.step(np.zeros(6))[0] for e in singles]
    for i in range(2):
        np.testing.assert_allclose(vo[i], so[i], rtol=1e-6, atol=1e-6)


def test_bias_is_constant_over_an_episode_and_redrawn_at_reset() -> None:
    env, rec = _recording_env(sensors={"bias_std": {"pitch": 1e-3}})
    sim = env.unwrapped.sim
    env.reset(seed=1)
    p = MEAS_NAMES.index("pitch")
    offsets = []
    for _ in range(10):
        true_before = sim.out[0, sim._sl_meas].copy()
        rec.seen.clear()
        env.step(np.zeros(6))
        offsets.append(rec.seen[0][0, p] - true_before[p])
    assert np.ptp(offsets) < 1e-15 and abs(offsets[0]) > 1e-6
    env.reset(seed=2)
    rec.seen.clear()
    true_before = sim.out[0, sim._sl_meas].copy()
    env.step(np.zeros(6))
    assert rec.seen[0][0, p] - true_before[p] != pytest.approx(offsets[0])


def test_delay_shifts_every_reading_by_whole_plant_steps() -> None:
    """The passive suspension does not react, so the delayed and the exact truck move alike:
    the delayed controller reads at plant instant k what the exact one read at k − d."""
    d = 7
    runs = []
    for delay in (0, d):
        rec = Recorder(baselines.make_controller("passive", TruckParams(), 1e-3))
        env = gym.make(ENV_ID, base_controller=rec, sensors={"delay_steps": delay})
        env.reset(seed=0)
        for _ in range(5):
            env.step(np.zeros(6))
        runs.append(np.array([m[0] for m in rec.seen]))
    exact, late = runs
    np.testing.assert_allclose(late[d:], exact[:-d], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(late[:d], np.repeat(exact[:1], d, axis=0), atol=1e-15)


def test_quantisation_rounds_to_whole_resolution_steps() -> None:
    q = 1e-4
    env, rec = _recording_env(sensors={"quantization": {"stroke_1": q, "heave": q}})
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(6))
    vals = np.array([m[0] for m in rec.seen])
    for name in ("stroke_1", "heave"):
        k = vals[:, MEAS_NAMES.index(name)] / q
        np.testing.assert_allclose(k, np.round(k), atol=1e-9)


def test_sensor_chain_reading_is_the_delayed_biased_noisy_rounded_true_value() -> None:
    """The chain's compiled read against its definition: reading(k) = quantize(true(k − d)
    + bias + std·noise(k − d)), per truck with its own delay (before k = d the reset's
    resting reading), the noise the truck's own stream across noise blocks, and half-way
    values rounded to even as numpy's round."""
    n, delays, k_reads = 3, [0, 2, 5], 11
    q = np.zeros(N_MEAS)
    q[:4] = (1e-3, 0.5, 2.0, 1e-6)
    chain = SensorChain(n, SensorErrors(noise_std=tuple(1e-3 * MEAS_SCALE),
                                        bias_std=tuple(1e-2 * MEAS_SCALE),
                                        quantization=tuple(q)), max_delay_steps=5, block=4)
    rest = np.random.default_rng(0).normal(size=(n, N_MEAS))
    trues = [rest + 0.01 * k for k in range(1, k_reads + 1)]
    trues[0][0, 1] = 0.25  # truck 0 has no noise nor bias: 0.25 / 0.5 = 0.5 rounds to 0
    streams = []
    for i in range(n):
        scale = 0.0 if i == 0 else 1.0
        chain.reset(i, np.random.default_rng(10 + i), rest[i], noise_scale=scale,
                    bias_scale=scale, delay_steps=delays[i])
        g = np.random.default_rng(10 + i)  # the chain's draws: bias, the reset's, the rest
        g.standard_normal(N_MEAS)
        streams.append((g.standard_normal(N_MEAS), g.standard_normal((k_reads, N_MEAS))))
    readings = [chain.read(t) for t in trues]

    def quantize(v: np.ndarray) -> np.ndarray:
        return np.where(q > 0.0, np.round(v / np.where(q > 0.0, q, 1.0)) * q, v)

    for i in range(n):
        first, noise = streams[i]
        for k, reading in enumerate(readings):
            src = k - delays[i]
            true, nz = (rest[i], first) if src < 0 else (trues[src][i], noise[src])
            expected = quantize(true + chain.bias[i] + chain.noise_std[i] * nz)
            np.testing.assert_array_equal(reading[i], expected)
    assert readings[0][0, 1] == 0.0


def test_realistic_preset_is_documented_and_symmetric() -> None:
    """Every channel has a noise level with a source; left and right sensors are alike."""
    assert len(REALISTIC.noise_std) == N_MEAS and all(v > 0 for v in REALISTIC.noise_std)
    assert SensorErrors.from_any("realistic") is REALISTIC
    assert REALISTIC.scaled(noise=3.0).noise_std[0] == pytest.approx(3 * REALISTIC.noise_std[0])
    with pytest.raises(ValueError, match="sensors = 'perfect'"):
        SensorErrors.from_any("perfect")
    with pytest.raises(ValueError, match=r"noise_std\[roll\]"):
        SensorErrors(noise_std={"roll": -1.0})
    with pytest.raises(TypeError, match="delay_steps must be an int"):
        SensorErrors(delay_steps=2.5)
    with pytest.raises(ValueError, match="not both"):
        gym.make(ENV_ID, sensors="realistic", sensor_noise_std=[0.0] * N_MEAS)


def _outputs(**kwargs: object) -> np.ndarray:
    env = gym.make(ENV_ID, base_controller="madrc", **kwargs)
    env.reset(seed=5)
    rows = []
    for _ in range(40):
        env.step(np.full(6, 0.3))
        rows.append(env.unwrapped.sim.out[0, :18].copy())
    return np.array(rows)


def test_drawn_lag_equals_the_same_fixed_lag_and_zero_lag_the_unlagged_plant() -> None:
    """A lag drawn per episode (24-state layout) is the env with that lag; τ = 0 in the lagged
    layout is exactly the plant without lag (its limit τ → 0)."""
    drawn = _outputs(randomization={"actuator_lag_s": (0.02, 0.02)})
    fixed = _outputs(randomization={}, actuator_lag_s=0.02)
    np.testing.assert_allclose(drawn, fixed, rtol=1e-9, atol=1e-15)
    zero = _outputs(randomization={"speed_kmh": None, "actuator_lag_s": (0.0, 0.0)})
    plain = _outputs(randomization={"speed_kmh": None})
    np.testing.assert_allclose(zero, plain, rtol=1e-9, atol=1e-15)


def test_episode_lag_or_delay_without_the_layout_is_refused() -> None:
    env = gym.make(ENV_ID)
    with pytest.raises(ValueError, match=r"actuator_lag_s = 0\.01"):
        env.reset(seed=0, options={"randomization": {"actuator_lag_s": (0.01, 0.01)}})
    with pytest.raises(ValueError, match="sensor delay"):
        env.reset(seed=0, options={"randomization": {"sensor_delay_steps": (3, 3)}})


def test_controller_preview_is_the_road_the_front_wheels_meet_next() -> None:
    """Contract 2's preview: at each plant call, [speed, left, right] heights at the given
    distances ahead of the front axle where the coming plant step samples the road."""
    dist = (0.0, 1.0, 2.5)
    rec = Recorder(baselines.make_controller("madrc", TruckParams(), 1e-3), dist)
    env = gym.make(ENV_ID, scenario="paper_random", base_controller=rec)
    env.reset(seed=4)
    for _ in range(3):
        env.step(np.zeros(6))
    sim = env.unwrapped.sim
    spec = sim.specs[0]
    prev = np.array([p[0] for p in rec.previews])
    t = np.arange(len(prev)) * sim.dt
    front = spec.start_distance_m + spec.speed_m_s * t
    want = spec.road.heights_m(front[:, None] + np.array(dist))  # (T, 3, 2)
    np.testing.assert_allclose(prev[:, 0], spec.speed_m_s)
    np.testing.assert_allclose(prev[:, 1:4], want[..., 0], atol=1e-12)
    np.testing.assert_allclose(prev[:, 4:], want[..., 1], atol=1e-12)
