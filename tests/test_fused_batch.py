"""Maps built for many trucks at once (fused.PlantMaps.build_many, issue 15's fast reset)
equal maps built one truck at a time."""

from __future__ import annotations

import numpy as np
import pytest

from truck_env.core.fused import OutputSpec, PlantMaps
from truck_env.core.reward import RewardWeights
from truck_env.core.spec import scaled_params
from truck_env.core.termination import TerminationLimits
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
