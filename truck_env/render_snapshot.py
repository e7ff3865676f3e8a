"""The state picture handed to :class:`truck_env.render.TruckRenderer` (no drawing here)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .physics.plant import N_BODY, N_DOF
from .physics.sensors import I_ACTUATOR, I_FLOW, I_JET_FORCE, I_POSE

RENDER_AHEAD_M = 4.0
"""The rendered road extends this far ahead of the front axle [m]."""
RENDER_BEHIND_M = 1.0
"""... and this far behind the rear axle [m]."""
RENDER_POINTS = 64
"""Road samples per track in a snapshot."""


def snapshot(sim: Any, i: int) -> dict[str, Any]:
    """Truck ``i`` of a :class:`truck_env.core.sim.TruckSim` as the renderer's snapshot dict
    (SI)."""
    spec = sim.specs[i]
    if spec is None:
        raise RuntimeError("snapshot: the truck has not been reset yet")
    v = sim.params.vehicle
    m = sim.meas[i]
    x_rel = np.linspace(-(v.front_axle_m + v.rear_axle_m) - RENDER_BEHIND_M, RENDER_AHEAD_M,
                        RENDER_POINTS)
    ahead = spec.road.heights_m(sim.front_distance_m(i) + x_rel)  # (K, 2)
    return {
        "heave_m": float(m[0]), "pitch_rad": float(m[1]), "roll_rad": float(m[2]),
        "wheel_z_m": sim.x[i, N_BODY:N_DOF].copy(),
        "road_height_m": sim.road_last[i].copy(),
        "road_ahead_m": np.ascontiguousarray(ahead.T),
        "road_ahead_x_m": x_rel,
        "pose_rad": m[I_POSE].copy(),
        "jet_force_n": float(m[I_JET_FORCE]), "flow_lps": float(m[I_FLOW]),
        "time_s": float(sim.k[i] * sim.control_dt), "speed_m_s": float(spec.speed_m_s),
        "actuator_force_n": m[I_ACTUATOR].copy(),
    }
