"""The single env's hot path: :class:`truck_env.sim.TruckSim` at N = 1 with few numpy calls.

Same maps, same inputs, same order of operations as ``TruckSim.step`` (the vector path), but
with one 1-D product per step and the small derived quantities (reward terms, limit check,
``info`` scalars) in plain Python: at N = 1 each numpy call costs ~1 µs, more than the
arithmetic. Results equal the batched path to floating-point rounding of the product (a
matrix-vector instead of a matrix-matrix product, ~1e-16 relative); tests compare the two.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .fused import N_SIG
from .params import N_WHEELS
from .plant import N_JET
from .reward import REWARD_TERMS
from .sensors import (
    I_ACTUATOR,
    I_FLOW,
    I_JET_FORCE,
    I_POSE,
    I_STROKE,
    I_STROKE_RATE,
    I_VERT_ACC,
    MEAS_SCALE,
)
from .termination import TERMINATIONS

if TYPE_CHECKING:
    from .sim import TruckSim

_ZERO = np.zeros(1, dtype=np.intp)


class OneTruck:
    """Precomputed positions and constants for :func:`step_one` on one :class:`TruckSim`."""

    def __init__(self, sim: TruckSim) -> None:
        lay = sim.lay_c
        self.s = sim.s
        self.feat0 = lay.feat.start
        self.m0 = lay.meas.start
        self.sl_margin = lay.margin
        w = sim.spec.reward.weights.tolist()
        self.weights = [-x for x in w]
        self.summed: np.ndarray | None = None  # cache of _summed_plant_map
        self.sl = {  # info arrays: slices of the output row
            "actuator_force_n": slice(self.m0 + I_ACTUATOR.start, self.m0 + I_ACTUATOR.stop),
            "base_force_n": lay.base,
            "stroke_m": slice(self.m0 + I_STROKE.start, self.m0 + I_STROKE.stop),
            "stroke_rate_m_s": slice(self.m0 + I_STROKE_RATE.start,
                                     self.m0 + I_STROKE_RATE.stop),
            "tyre_force_n": lay.tyre, "road_height_m": lay.road_last,
            "pose_rad": slice(self.m0 + I_POSE.start, self.m0 + I_POSE.stop)}

    def terms(self, v: list[float]) -> list[float]:
        """[5 reward terms | reward] from the output row as a list (reward.py)."""
        f0 = self.feat0
        h, p, r, u1, u2, u3, u4, u5, u6, s1, s2, s3, s4, s5, s6 = v[f0:f0 + 15]
        t = [h * h, p * p, r * r,
             (u1 * u1 + u2 * u2 + u3 * u3 + u4 * u4 + u5 * u5 + u6 * u6) / 6.0,
             (s1 * s1 + s2 * s2 + s3 * s3 + s4 * s4 + s5 * s5 + s6 * s6) / 6.0]
        w = self.weights
        t.append(w[0] * t[0] + w[1] * t[1] + w[2] * t[2] + w[3] * t[3] + w[4] * t[4])
        return t


def step_one(sim: TruckSim, action: Any, n_clip: int) -> list[float]:
    """Advance the single truck one control step; ``action`` (6,) finite, ``n_clip`` the
    number of its entries outside [-1, 1] (then it is clipped here). Returns the output row
    as a list (for :func:`info_one`)."""
    one = sim.one
    if sim.p == sim.k_chunk:
        sim._fill_many(_ZERO, 0, sim.k)
        sim.p = 0
    p = sim.p
    if n_clip:
        action = np.clip(action, -1.0, 1.0)
    sim.n_clipped[0] = n_clip
    ext = sim.ext_buf[p, 0]
    if sim.controller is None:
        w = sim._w_ctrl if not sim.per_truck else sim._w_ctrl[0]
        out = np.concatenate((sim.out[0, :one.s], action, ext)) @ w
        sim.out = out2 = out[None]
    else:
        out = substeps_one(sim, np.asarray(action, dtype=np.float64), ext)
        sim.out = out2 = out[None]
    v = out.tolist()
    t = one.terms(v)
    sim.terms[0] = t
    sim._last_terms = t
    if max(v[one.sl_margin]) >= 0.0:
        sim._codes(out2[:, one.sl_margin])
        sim._any_code = True
    elif sim._any_code:
        sim.code[:] = 0
        sim._any_code = False
    sim.t += 1
    sim.p = p + 1
    meas = out[sim._sl_meas]
    if sim.noise_buf is not None:
        meas = meas + sim.noise_buf[p, 0]
    np.divide(meas, MEAS_SCALE, out=sim._obs_meas[0])
    if sim._obs_base is not None:
        np.divide(out[sim._sl_base], sim.lim, out=sim._obs_base[0])
    if sim.prev_buf is not None:
        np.divide(sim.prev_buf[p, 0], sim.obs_config.preview_scale_m, out=sim._obs_prev[0])
    return v


def _summed_plant_map(sim: TruckSim) -> np.ndarray:
    """The plant map with the residual in the force rows and the base force added to them:
    ``[x | r | b | …] @ W'`` = ``[x | b + r | b | …] @ W`` (linearity; valid while b + r is
    inside the force limit, which :func:`substeps_one` checks)."""
    w = sim._w_plant if not sim.per_truck else sim._w_plant[0]
    cached = sim.one.summed
    if cached is not None and not sim.per_truck:
        return cached
    lay = sim.lay_p
    ws = w.copy()
    ws[lay.base_in] += w[lay.u]
    sim.one.summed = ws
    return ws


def substeps_one(sim: TruckSim, a: np.ndarray, ext: np.ndarray) -> np.ndarray:
    """``TruckSim._substeps`` at N = 1: the n plant steps of a control step with the base
    controller called at each, 1-D arrays, the saturation checked in plain Python and the sum
    base + residual left to the product while no force saturates. Returns the output row."""
    s, lim, n = sim.s, sim.lim, sim.n_sub
    w_plain = sim._w_plant if not sim.per_truck else sim._w_plant[0]
    w_sum = _summed_plant_map(sim)
    residual = (sim.actuator.residual_scale * lim) * a
    r = residual.tolist()
    w = ext[:N_JET]
    col = sim._col_now
    tail_now, tail_next = ext[col:col + N_SIG + 1], ext[-1 - N_SIG:]
    if sim.road_linear:
        z0, z1 = ext[sim._sl_road0_ext], ext[sim._sl_road_ext]
        roads = [(1.0 - j / n) * z0 + (j / n) * z1 for j in range(n)]
    else:
        roads = [ext[N_JET + N_WHEELS * j:N_JET + N_WHEELS * (j + 1)] for j in range(n)]
    out = sim.out[0]
    meas = sim.out[:, sim._sl_meas]
    sl_meas = sim._sl_meas
    compute = sim.controller.compute
    for j in range(n):
        base = compute(meas)[0]
        b = base.tolist()
        tail = tail_next if j == n - 1 else tail_now
        if all(-lim <= bi + ri <= lim for bi, ri in zip(b, r, strict=True)):
            out = np.concatenate((out[:s], residual, base, w, roads[j], tail)) @ w_sum
        else:
            u = base + residual
            np.minimum(u, lim, out=u)
            np.maximum(u, -lim, out=u)
            out = np.concatenate((out[:s], u, base, w, roads[j], tail)) @ w_plain
        meas = out[None, sl_meas]
    return out


def info_one(sim: TruckSim, v: list[float] | None = None) -> dict[str, Any]:
    """Contract 4 for the single truck: Python floats and fresh (6,)/(4,) arrays."""
    one = sim.one
    row = sim.out[0]
    if v is None:
        v = row.tolist()
        t = sim.terms[0].tolist()
    else:
        t = sim._last_terms
    m0, sl = one.m0, one.sl
    return {
        "time_s": (sim.t - int(sim.k0[0])) * sim.control_dt,
        "heave_m": v[m0], "pitch_rad": v[m0 + 1], "roll_rad": v[m0 + 2],
        "heave_rate_m_s": v[m0 + 3], "pitch_rate_rad_s": v[m0 + 4],
        "roll_rate_rad_s": v[m0 + 5], "vertical_acc_m_s2": v[m0 + I_VERT_ACC],
        "actuator_force_n": row[sl["actuator_force_n"]].copy(),
        "base_force_n": row[sl["base_force_n"]].copy(),
        "stroke_m": row[sl["stroke_m"]].copy(),
        "stroke_rate_m_s": row[sl["stroke_rate_m_s"]].copy(),
        "tyre_force_n": row[sl["tyre_force_n"]].copy(),
        "road_height_m": row[sl["road_height_m"]].copy(),
        "jet_force_n": v[m0 + I_JET_FORCE], "flow_lps": v[m0 + I_FLOW],
        "pose_rad": row[sl["pose_rad"]].copy(), "n_clipped": int(sim.n_clipped[0]),
        "reward_terms": dict(zip(REWARD_TERMS, t[:-1], strict=True)),
        "termination": TERMINATIONS[int(sim.code[0])],
    }
