"""Maps built for many trucks at once (fused.PlantMaps.build_many, issue 15's fast reset)
equal maps built one truck at a time, and a reset of many trucks equals resets one by one."""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

from truck_env.core.fused import OutputSpec, PlantMaps
from truck_env.core.lean import LEAN_MIN_ENVS
from truck_env.core.reward import RewardWeights
from truck_env.core.sim_reset import BUILD_CHUNK
from truck_env.core.spec import scaled_params
from truck_env.core.termination import TerminationLimits
from truck_env.episodes import sample_episode
from truck_env.physics.params import TruckParams
from truck_env.physics.plant import N_STATE, discretise

MASS_SCALES = [1.0, 0.93, 1.0712345, 0.5, 2.0, 1.0]
LAGS_S = [0.0, 0.01, 0.0537, 0.0, 0.2, 1e-5]
MAPS = ("w_control", "w_plant", "w_reset", "equilibrium")


def _spec(params: TruckParams) -> OutputSpec:
    return OutputSpec(25_000.0, params.vehicle.stroke_limit_m, RewardWeights(),
                      TerminationLimits())


@pytest.mark.parametrize("inertia_model", ["table_total", "parallel_axis"])
@pytest.mark.parametrize("road_sampling", ["plant", "control_linear"])
@pytest.mark.parametrize("lagged", [False, True])
def test_maps_built_together_equal_maps_built_one_by_one(inertia_model: str,
                                                         road_sampling: str,
                                                         lagged: bool) -> None:
    """Several mass scales and lags in one stacked build: each truck's maps are exactly
    those of a build of its own mass-scaled parameters alone."""
    params = TruckParams(inertia_model=inertia_model)
    lags = LAGS_S if lagged else [0.0] * len(MASS_SCALES)
    many = PlantMaps.build_many(params, 10, _spec(params), MASS_SCALES, lags, road_sampling,
                                lagged=lagged)
    assert many.w_control.shape[0] == len(MASS_SCALES)
    for j, (scale, lag) in enumerate(zip(MASS_SCALES, lags, strict=True)):
        one = PlantMaps.build(scaled_params(params, scale), 10, lag, _spec(params),
                              road_sampling, lagged=lagged)
        for name in MAPS:
            assert np.array_equal(getattr(many.truck(j), name), getattr(one, name)), name


def test_shared_matrices_give_each_trucks_own_plant() -> None:
    """K, C and the input maps are computed once for the stack: the state rows of each
    truck's maps are still exactly its own mass-scaled plant (physics.plant.discretise)."""
    params = TruckParams(inertia_model="parallel_axis")
    many = PlantMaps.build_many(params, 7, _spec(params), MASS_SCALES,
                                [0.0] * len(MASS_SCALES))
    for j, scale in enumerate(MASS_SCALES):
        plant = discretise(scaled_params(params, scale))
        maps = many.truck(j)
        assert np.array_equal(maps.w_plant[:N_STATE, :N_STATE], plant.Ad.T)
        assert np.array_equal(maps.w_control[:N_STATE, :N_STATE], plant.folded(7).phi.T)


def test_build_many_validates_its_inputs() -> None:
    params = TruckParams()
    with pytest.raises(ValueError, match="chassis_mass_kg"):
        PlantMaps.build_many(params, 10, _spec(params), [1.0, 1e9], [0.0, 0.0])
    with pytest.raises(ValueError, match="2 mass scales and 1 lags"):
        PlantMaps.build_many(params, 10, _spec(params), [1.0, 1.1], [0.0])
    with pytest.raises(ValueError, match="road_sampling"):
        PlantMaps.build_many(params, 10, _spec(params), [1.0], [0.0], "nearest")


@pytest.mark.parametrize(("n", "kwargs"), [
    (BUILD_CHUNK + 9, {}), (BUILD_CHUNK + 9, {"actuator_lag_s": 0.02}),
    (max(BUILD_CHUNK, LEAN_MIN_ENVS) + 9, {"randomization": {"actuator_lag_s": (0.0, 0.05)}})])
def test_reset_of_many_trucks_equals_resets_one_by_one(n: int, kwargs: dict) -> None:
    """More trucks than one build chunk, some with the nominal masses among the randomised
    (the wide maps, and the lean ones from LEAN_MIN_ENVS trucks on): resetting them together
    gives each truck what resetting it alone gives, exactly."""
    kw = {"randomization": {}, **kwargs}
    envs = [gym.make_vec("FireTruckAttitude-v0", num_envs=n,
                         vectorization_mode="vector_entry_point", **kw) for _ in range(2)]
    for env in envs:
        env.reset(seed=0)
    together, alone = (env.unwrapped.sim for env in envs)
    assert together.lean == (n >= LEAN_MIN_ENVS)
    config = envs[0].unwrapped.config
    rng = np.random.default_rng(7)
    specs = [sample_episode(config.scenario, config.params, rng, config.randomization)
             for _ in range(n)]
    specs = [replace(sp, sprung_mass_scale=1.0) if j % 5 == 0 else sp
             for j, sp in enumerate(specs)]
    with envs[0].unwrapped._blas:  # the env's BLAS threads, as in its own resets
        together.reset_trucks(np.arange(n), specs)
        for i, sp in enumerate(specs):
            alone.reset_trucks(np.array([i]), [sp])
    for name in ("out", "obs", "_w_ctrl", "_w_plant", "static_tyre", "ext_buf"):
        assert np.array_equal(getattr(together, name), getattr(alone, name)), name
    for i, sp in enumerate(specs):  # each truck's own maps: its masses and its lag
        lag = together.actuator.lag_s if sp.actuator_lag_s is None else sp.actuator_lag_s
        with envs[0].unwrapped._blas:  # the env's thread count: the same rounding
            maps = PlantMaps.build(scaled_params(config.params, sp.sprung_mass_scale),
                                   together.n_sub, lag, together.spec, lagged=together.lagged)
        w_ctrl, w_plant = together._narrow(maps)
        assert np.array_equal(together._w_ctrl[i], w_ctrl)
        assert np.array_equal(together._w_plant[i], w_plant)
