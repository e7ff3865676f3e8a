"""Bad inputs get clear errors, nothing runs on in NaN, time and memory are bounded (issue 13).

Each class of failure the fuzz found has a test here: non-finite runs (a user's controller,
extreme parameters), the hang and the memory blow-up, errors that did not name the
parameter, values accepted silently (bools and strings as numbers, numbers as bools, complex
actions, wrong controller output shapes).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from truck_env.core.checks import MAX_DESIRED_FORCE_N, NonFiniteError
from truck_env.core.steps import MAX_CHUNK_BYTES
from truck_env.env import FireTruckAttitudeEnv
from truck_env.physics.params import MIN_PLANT_DT_S
from truck_env.physics.plant import MAX_PLANT_STEPS
from truck_env.vector_env import FireTruckAttitudeVectorEnv

SHORT = {"scenario": "flat_jet", "scenario_kwargs": {"duration_s": 0.05}}


class Fixed:
    """A user's base controller (Contract 2) that returns ``output`` from the ``start``-th
    call on (zeros before)."""

    def __init__(self, output: Any, n_envs: int = 1, start: int = 0) -> None:
        self.output, self.calls, self.start = output, 0, start
        self.zeros = np.zeros((n_envs, 6))

    def reset(self, mask: Any = None) -> None:
        pass

    def compute(self, meas: np.ndarray) -> Any:
        self.calls += 1
        return self.output if self.calls > self.start else self.zeros


def _env(vector: int = 0, **kw: Any) -> Any:
    kw = {**SHORT, **kw}
    return FireTruckAttitudeVectorEnv(num_envs=vector, **kw) if vector else \
        FireTruckAttitudeEnv(**kw)


# ------------------------------------------------------------------------ non-finite runs


@pytest.mark.parametrize("n_envs", [1, 2])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 10 * MAX_DESIRED_FORCE_N])
@pytest.mark.parametrize("start", [0, 3, 9])  # first call, mid control step, its last call
def test_non_finite_controller_forces_raise(n_envs: int, value: float, start: int) -> None:
    """A controller's NaN/inf (or absurd) force at any plant step raises NonFiniteError naming
    base_controller; nothing is returned with NaN in it."""
    ctrl = Fixed(np.full((n_envs, 6), value), n_envs, start)
    env = _env(n_envs if n_envs > 1 else 0, base_controller=ctrl)
    env.reset(seed=0)
    with pytest.raises(NonFiniteError, match="base_controller returned non-finite"):
        env.step(env.action_space.sample() * 0)
    assert issubclass(NonFiniteError, ValueError)


def test_one_bad_truck_of_a_vector_env_is_named() -> None:
    out = np.zeros((3, 6))
    out[1, 4] = math.nan
    env = _env(3, base_controller=Fixed(out, 3))
    env.reset(seed=0)
    with pytest.raises(NonFiniteError, match=r"truck\(s\) \[1\]"):
        env.step(np.zeros((3, 6)))


def test_after_a_non_finite_error_a_reset_starts_clean() -> None:
    ctrl = Fixed(np.full((1, 6), math.nan), 1, start=25)
    env = _env(base_controller=ctrl)
    env.reset(seed=0)
    with pytest.raises(NonFiniteError):
        for _ in range(5):
            env.step(np.zeros(6))
    ctrl.start = 10**9  # the controller is fixed
    obs, _ = env.reset(seed=0)
    obs, reward, *_ = env.step(np.zeros(6))
    assert np.isfinite(obs).all() and math.isfinite(reward)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the NaN put in by hand
def test_a_non_finite_state_raises_in_both_paths() -> None:
    """Defence in depth: a state that turned NaN is caught from the reward (single env) and
    the limit margins (vector env) each step computes anyway."""
    single = _env()
    single.reset(seed=0)
    single.sim.out[0, 0] = math.nan
    with pytest.raises(NonFiniteError, match="state became non-finite"):
        single.step(np.zeros(6))
    vec = _env(2)
    vec.reset(seed=0)
    vec.sim.out[1, :3] = math.inf
    with pytest.raises(NonFiniteError, match=r"state became non-finite.*truck\(s\) \[1\]"):
        vec.step(np.zeros((2, 6)))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the overflow put in by hand
@pytest.mark.parametrize("value", [math.nan, math.inf, 1e300])
@pytest.mark.parametrize("n_envs", [1, 3, 600])
def test_a_state_whose_reward_overflows_raises_in_every_path(n_envs: int, value: float
                                                             ) -> None:
    """A finite 1e300 in the heave makes the reward −inf while every margin stays finite:
    the step raises instead of returning it (the last truck, at 600 in a helper thread's
    part)."""
    env = _env() if n_envs == 1 else _env(n_envs)
    env.reset(seed=0)
    env.sim.out[-1, 0] = value
    with pytest.raises(NonFiniteError, match="state became non-finite"):
        env.step(np.zeros(6) if n_envs == 1 else np.zeros((n_envs, 6)))


@pytest.mark.parametrize(("kw", "name"), [
    ({"actuator_lag_s": 1e-300}, "actuator_lag_s"),
    ({"reward_weights": {"heave_ref_m": 1e-300}}, "heave_ref_m"),
    ({"scenario": "monitor_sweep", "scenario_kwargs": {"luffing_deg": 1e308}}, "luffing_deg"),
    ({"scenario": "monitor_sweep", "scenario_kwargs": {"jet_azimuth_deg": math.nan}},
     "jet_azimuth_deg"),
    ({"sensors": {"noise_std": {"pitch": 1e308}}}, "noise_std"),
])
def test_parameters_that_ran_a_nan_episode_are_refused(kw: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        FireTruckAttitudeEnv(**kw)


# ------------------------------------------------------------------------ time and memory


def test_plant_step_and_steps_per_control_step_are_bounded() -> None:
    """plant_dt_s=1e-300 used to loop for ever (the fold's powers), 1e-6 took 10.8 s."""
    with pytest.raises(ValueError, match=r"plant_dt_s = 1e-300 is outside.*\[1e-05, 0.01\]"):
        FireTruckAttitudeEnv(plant_dt_s=1e-300)
    assert MIN_PLANT_DT_S == 1e-5
    too_many = MAX_PLANT_STEPS + 1
    with pytest.raises(ValueError, match=rf"at most {MAX_PLANT_STEPS} plant steps"):
        FireTruckAttitudeEnv(plant_dt_s=1e-5, control_dt_s=too_many * 1e-5)
    env = FireTruckAttitudeEnv(**SHORT, plant_dt_s=1e-4, control_dt_s=MAX_PLANT_STEPS * 1e-4)
    assert env.sim.n_sub == MAX_PLANT_STEPS


def test_the_chunk_memory_is_bounded_before_anything_is_allocated() -> None:
    with pytest.raises(ValueError, match=r"chunk_steps = 10000000 is outside"):
        FireTruckAttitudeEnv(chunk_steps=10**7)
    with pytest.raises(ValueError, match=r"chunk_steps = 1000000 needs .* GiB.*allowed at most"):
        FireTruckAttitudeEnv(chunk_steps=10**6)
    with pytest.raises(ValueError, match=r"num_envs = 5000000 trucks need"):
        FireTruckAttitudeVectorEnv(num_envs=5_000_000)
    big = FireTruckAttitudeVectorEnv(num_envs=4096, **SHORT)  # the automatic chunk fits
    assert big.sim.ext_buf.nbytes * 2 <= MAX_CHUNK_BYTES


# ------------------------------------------------------------- errors name the parameter


@pytest.mark.parametrize(("call", "names"), [
    (lambda: FireTruckAttitudeEnv(control_dt_s="abc"), ("control_dt_s", "'abc'")),
    (lambda: FireTruckAttitudeEnv(scenario_kwargs=1), ("scenario_kwargs", "1")),
    (lambda: FireTruckAttitudeEnv(scenario=[]), ("scenario", "[]")),
    (lambda: FireTruckAttitudeEnv(base_controller="lqr",
                                  controller_kwargs={"attitude_scale": 1e-300}),
     ("attitude_scale", "1e-300", "[1e-06, 1.0]")),
    (lambda: FireTruckAttitudeEnv(base_controller="madrc",
                                  controller_kwargs={"eso_fal_exponent": None}),
     ("eso_fal_exponent", "None")),
    (lambda: FireTruckAttitudeEnv(base_controller="madrc", residual_scale="0.2"),
     ("residual_scale", "'0.2'")),
    (lambda: FireTruckAttitudeEnv(sensor_noise_std=1.0), ("sensor_noise_std",)),
    (lambda: FireTruckAttitudeEnv(preview_distances_m=1.0), ("preview_distances_m",)),
    (lambda: FireTruckAttitudeEnv(actuator_lag_s=2.0), ("actuator_lag_s", "2.0")),
])
def test_errors_name_the_parameter_and_value(call: Any, names: tuple[str, ...]) -> None:
    with pytest.raises((ValueError, TypeError)) as err:
        call()
    for name in names:
        assert name in str(err.value)


def test_reset_options_errors_name_the_option() -> None:
    env = _env()
    for options, name in (({"scenario": []}, "scenario"), ({"scenario_kwargs": 1},
                                                          "scenario_kwargs"),
                          ({"scenario": "flat_jet", "scenario_kwargs": {"flow_lps": "x"}},
                           "flow_lps"), ([1], "options")):
        with pytest.raises((ValueError, TypeError), match=name):
            env.reset(options=options)


@pytest.mark.parametrize("output", [np.zeros((1, 5)), np.zeros((2, 6)), np.zeros(6), None,
                                    "abcdef", np.zeros((1, 6), complex),
                                    np.zeros((1, 6), bool)])
def test_a_controller_output_of_the_wrong_shape_or_kind_is_refused(output: Any) -> None:
    env = _env(base_controller=Fixed(output))
    env.reset(seed=0)
    with pytest.raises((ValueError, TypeError), match="base_controller"):
        env.step(np.zeros(6))


def test_a_controller_output_as_nested_lists_or_ints_is_converted() -> None:
    for output in ([[100.0] * 6], np.full((1, 6), 100)):
        env = _env(base_controller=Fixed(output))
        env.reset(seed=0)
        obs, *_ = env.step(np.zeros(6))
        assert np.isfinite(obs).all()


# ---------------------------------------------------------------- nothing taken silently


@pytest.mark.parametrize("name", ["control_dt_s", "force_limit_n", "actuator_lag_s",
                                  "preview_scale_m", "plant_dt_s"])
@pytest.mark.parametrize("bad", [True, False, "0.01", 1 + 0j])
def test_numbers_refuse_bools_strings_and_complex(name: str, bad: Any) -> None:
    with pytest.raises(TypeError, match=rf"{name} must be a real number"):
        FireTruckAttitudeEnv(**{name: bad})


@pytest.mark.parametrize("bad", ["nope", 5, 1, 0, object(), None])
def test_include_base_force_takes_only_a_bool(bad: Any) -> None:
    with pytest.raises(TypeError, match="include_base_force must be True or False"):
        FireTruckAttitudeEnv(base_controller="madrc", include_base_force=bad)


@pytest.mark.parametrize("bad", [5, 1.5, 0.0, -0.1])
def test_residual_scale_is_a_fraction_of_the_limit(bad: float) -> None:
    with pytest.raises(ValueError, match=r"residual_scale = .* \(0.0, 1.0\]"):
        FireTruckAttitudeEnv(base_controller="madrc", residual_scale=bad)
    FireTruckAttitudeEnv(base_controller="madrc", residual_scale=1.0)


@pytest.mark.parametrize("vector", [0, 2])
@pytest.mark.parametrize("action", ["abcdef", np.full(6, 0.5 + 0.5j), np.zeros(6, bool),
                                    [True, 0, 0, 0, 0, 0], np.full(6, None), None])
def test_actions_must_be_real_numbers(vector: int, action: Any) -> None:
    env = _env(vector)
    env.reset(seed=0)
    if vector and isinstance(action, np.ndarray):
        action = np.stack([action] * vector)
    elif vector and isinstance(action, list):
        action = [action] * vector
    with pytest.raises(TypeError, match="action must"):
        env.step(action)


def test_integer_and_list_actions_equal_float_actions() -> None:
    a, b = _env(), _env()
    a.reset(seed=0)
    b.reset(seed=0)
    for step in ([1, 0, -1, 0, 1, 0], (1, 0, -1, 0, 1, 0), np.array([1, 0, -1, 0, 1, 0])):
        oa, *_ = a.step(step)
        ob, *_ = b.step(np.array(step, dtype=np.float64))
        np.testing.assert_array_equal(oa, ob)


@pytest.mark.parametrize("base", [None, "madrc"])
@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.longdouble, np.dtype(">f8")])
def test_every_float_dtype_of_the_action_equals_its_float64_value(base: str | None,
                                                                   dtype: object) -> None:
    """Half, single, extended precision and non-native byte order: the action's values as
    float64 (the compiled single-env step takes float32 and float64 as they are)."""
    a, b = _env(base_controller=base), _env(base_controller=base)
    a.reset(seed=0)
    b.reset(seed=0)
    for step in ([0.5, -0.25, 0.125, 1.0, -1.0, 0.0], [0.3, 0.7, -0.9, 0.1, 0.2, -0.4]):
        action = np.array(step, dtype=dtype)
        oa, ra, *_ = a.step(action)
        ob, rb, *_ = b.step(action.astype(np.float64))
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb
    strided = np.zeros((6, 2), dtype=dtype)[:, 0]  # a view with a stride of two entries
    oa, *_ = a.step(strided)
    ob, *_ = b.step(np.zeros(6))
    np.testing.assert_array_equal(oa, ob)


def test_vector_env_integers_are_not_bools() -> None:
    for name in ("num_envs", "max_episode_steps"):
        with pytest.raises(TypeError, match=rf"{name} must be an int"):
            FireTruckAttitudeVectorEnv(**{"num_envs": 2, name: True}, **SHORT)
