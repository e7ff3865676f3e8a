"""The state picture handed to :class:`truck_env.render.TruckRenderer`: made from the core
(:func:`snapshot`) and checked (:func:`check_snapshot`); no drawing here."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .physics.params import N_WHEELS
from .physics.plant import N_BODY, N_DOF
from .physics.sensors import I_ACTUATOR, I_FLOW, I_JET_FORCE, I_POSE

SNAPSHOT_KEYS: tuple[str, ...] = (
    "heave_m", "pitch_rad", "roll_rad", "wheel_z_m", "road_height_m", "road_ahead_m",
    "road_ahead_x_m", "pose_rad", "jet_force_n", "flow_lps", "time_s", "speed_m_s",
    "actuator_force_n",
)
"""Exactly the keys :meth:`TruckRenderer.frame` accepts (all SI, deviations from equilibrium)."""

_SCALAR_KEYS = ("heave_m", "pitch_rad", "roll_rad", "jet_force_n", "flow_lps", "time_s",
                "speed_m_s")
_VECTOR_SHAPES = {"wheel_z_m": (N_WHEELS,), "road_height_m": (N_WHEELS,), "pose_rad": (4,),
                  "actuator_force_n": (N_WHEELS,)}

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
    front_m = spec.start_distance_m + spec.speed_m_s * float(sim.k[i]) * sim.control_dt
    ahead = spec.road.heights_m(front_m + x_rel)  # (K, 2) at the front axle's distance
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


def _as_float(name: str, value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"snapshot[{name!r}] must be a number, got {value!r}") from exc
    if not math.isfinite(out):
        raise ValueError(f"snapshot[{name!r}] = {out!r} is not finite")
    return out


def _as_array(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"snapshot[{name!r}] has shape {arr.shape}; expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"snapshot[{name!r}] contains non-finite values")
    return arr


def check_snapshot(snapshot: dict[str, Any]) -> dict[str, Any]:
    """Validate a snapshot; return floats and float arrays. Missing or unknown keys: KeyError."""
    keys = set(snapshot)
    missing = [k for k in SNAPSHOT_KEYS if k not in keys]
    unknown = sorted(str(k) for k in keys - set(SNAPSHOT_KEYS))
    if missing or unknown:
        raise KeyError(f"render snapshot: missing keys {missing}, unknown keys {unknown}; "
                       f"expected exactly {list(SNAPSHOT_KEYS)}")
    out: dict[str, Any] = {k: _as_float(k, snapshot[k]) for k in _SCALAR_KEYS}
    for k, shape in _VECTOR_SHAPES.items():
        out[k] = _as_array(k, snapshot[k], shape)
    x = np.asarray(snapshot["road_ahead_x_m"], dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ValueError(f"snapshot['road_ahead_x_m'] has shape {x.shape}; expected (K,), K >= 2")
    out["road_ahead_x_m"] = _as_array("road_ahead_x_m", x, x.shape)
    out["road_ahead_m"] = _as_array("road_ahead_m", snapshot["road_ahead_m"], (2, x.size))
    if out["jet_force_n"] < 0.0 or out["flow_lps"] < 0.0:
        raise ValueError(f"snapshot jet_force_n = {out['jet_force_n']!r} and flow_lps = "
                         f"{out['flow_lps']!r} must be >= 0")
    return out
