"""Contract 4 ``info`` of the batched core (:class:`truck_env.core.sim.TruckSim`), SI units."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..physics.sensors import (
    I_ACTUATOR,
    I_FLOW,
    I_JET_FORCE,
    I_POSE,
    I_STROKE,
    I_STROKE_RATE,
    I_VERT_ACC,
)
from .reward import REWARD_TERMS
from .termination import TERMINATIONS

if TYPE_CHECKING:
    from .sim import TruckSim


def info_batch(sim: TruckSim) -> dict[str, Any]:
    """Contract 4 for every truck: arrays (N, ...) in SI units, all fresh copies, one per
    entry (views of one shared copy cost 0.14 ms against 0.30 at N = 4096, but keeping one
    entry kept all 49 columns alive: 482 MB against 9.8 MB for 300 steps' ``roll_rad``)."""
    out = sim.out
    m = out[:, sim._sl_meas]
    terms = {name: sim.terms[:, j].copy() for j, name in enumerate(REWARD_TERMS)}
    return {
        "time_s": sim.k * sim.control_dt,
        "heave_m": m[:, 0].copy(), "pitch_rad": m[:, 1].copy(), "roll_rad": m[:, 2].copy(),
        "heave_rate_m_s": m[:, 3].copy(), "pitch_rate_rad_s": m[:, 4].copy(),
        "roll_rate_rad_s": m[:, 5].copy(), "vertical_acc_m_s2": m[:, I_VERT_ACC].copy(),
        "actuator_force_n": m[:, I_ACTUATOR].copy(),
        "base_force_n": out[:, sim._sl_base].copy(), "stroke_m": m[:, I_STROKE].copy(),
        "stroke_rate_m_s": m[:, I_STROKE_RATE].copy(),
        "tyre_force_n": out[:, sim._sl_tyre].copy(),
        "road_height_m": out[:, sim._sl_road].copy(),
        "jet_force_n": m[:, I_JET_FORCE].copy(), "flow_lps": m[:, I_FLOW].copy(),
        "pose_rad": m[:, I_POSE].copy(), "n_clipped": sim.n_clipped.copy(),
        "reward_terms": terms,
        "termination": np.asarray(TERMINATIONS, dtype=object)[sim.code],
    }


def info_row(sim: TruckSim, i: int = 0) -> dict[str, Any]:
    """Contract 4 for truck i: Python floats and (6,)/(4,) arrays (fresh copies)."""
    row = sim.out[i]
    m = row[sim._sl_meas]
    v = m.tolist()
    t = sim.terms[i].tolist()
    return {
        "time_s": (sim.t - int(sim.k0[i])) * sim.control_dt,
        "heave_m": v[0], "pitch_rad": v[1], "roll_rad": v[2], "heave_rate_m_s": v[3],
        "pitch_rate_rad_s": v[4], "roll_rate_rad_s": v[5], "vertical_acc_m_s2": v[6],
        "actuator_force_n": m[I_ACTUATOR].copy(), "base_force_n": row[sim._sl_base].copy(),
        "stroke_m": m[I_STROKE].copy(), "stroke_rate_m_s": m[I_STROKE_RATE].copy(),
        "tyre_force_n": row[sim._sl_tyre].copy(),
        "road_height_m": row[sim._sl_road].copy(),
        "jet_force_n": v[I_JET_FORCE], "flow_lps": v[I_FLOW],
        "pose_rad": m[I_POSE].copy(), "n_clipped": int(sim.n_clipped[i]),
        "reward_terms": dict(zip(REWARD_TERMS, t[:-1], strict=True)),
        "termination": TERMINATIONS[int(sim.code[i])],
    }
