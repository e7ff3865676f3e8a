"""One truck's concrete episode: what the batched core needs to run it (no randomness left).

:func:`truck_env.episodes.sample_episode` draws one per reset from a scenario; the core
(:class:`truck_env.core.sim.TruckSim`) builds the truck's maps, road, jet and pose inputs from it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from ..physics.params import TruckParams
from ..physics.profiles import FlowProfile, PoseSchedule


@dataclass(frozen=True)
class EpisodeSpec:
    """Everything one truck's episode needs, concrete (no randomness left)."""

    scenario: str
    road: Any
    road_seed: int | None
    speed_m_s: float
    start_distance_m: float
    flow: FlowProfile
    flow_scale: float
    """The flow is ``flow_scale · flow(t)`` [L/s]."""
    pose: PoseSchedule
    duration_s: float
    sprung_mass_scale: float
    noise_seed: int
    actuator_lag_s: float | None = None
    """The servo lag of this episode [s]; None: the env's ``actuator_lag_s``."""
    sensor_noise_scale: float = 1.0
    sensor_bias_scale: float = 1.0
    sensor_delay_steps: int | None = None
    """None: the env's ``sensors.delay_steps``."""


def scaled_params(params: TruckParams, sprung_mass_scale: float) -> TruckParams:
    """Params with chassis and boom masses and the body inertias scaled by one factor."""
    if sprung_mass_scale == 1.0:
        return params
    v, s = params.vehicle, sprung_mass_scale
    vehicle = replace(v, chassis_mass_kg=v.chassis_mass_kg * s, boom_mass_kg=v.boom_mass_kg * s,
                      pitch_inertia_kgm2=v.pitch_inertia_kgm2 * s,
                      roll_inertia_kgm2=v.roll_inertia_kgm2 * s)
    return params.with_changes(vehicle=vehicle)
