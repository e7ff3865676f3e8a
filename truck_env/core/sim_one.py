"""The single env's hot path: :class:`truck_env.core.sim.TruckSim` at N = 1 with few numpy calls.

Same maps and inputs as ``TruckSim.step`` (the vector path), but with 1-D products, the
reward terms and the limit check in compiled calls (:mod:`truck_env.core.one_row`) and the
``info`` scalars in plain Python: at N = 1 each numpy call costs ~1 µs, more than the
arithmetic. The exogenous part of each map
(road, jet, pose) is multiplied out once per refill (:meth:`OneTruck.prefold`); a base
controller with a compiled closed loop (Contract 2's ``run_linear_loop``), or no controller
with unilateral tyres (the core's plant loop), takes the whole control step in it
(:func:`truck_env.core.sim_plant.loop_step`), any other controller the
plant-rate path of :func:`substeps_one`. Results equal the batched path to floating-point
rounding (~1e-14 relative: the sums run in another order); tests compare the two.

Lifetimes of :class:`OneTruck`'s attributes: layout constants (per sim), maps and
``pre*`` (per refill), ``k0``, ``n_clip``, ``code`` (per step or reset).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..physics.params import N_WHEELS
from ..physics.plant import N_JET
from ..physics.sensors import (
    I_ACTUATOR,
    I_FLOW,
    I_JET_FORCE,
    I_POSE,
    I_STROKE,
    I_STROKE_RATE,
    I_VERT_ACC,
    MEAS_SCALE,
    N_MEAS,
)
from .blas import BlasThreads
from .checks import MAX_FORCE_SQ, checked_forces, non_finite_forces, non_finite_state
from .fused import N_SIG
from .one_row import fold_step, row_terms, scaled_obs
from .sim_plant import loop_step
from .termination import TERMINATIONS

if TYPE_CHECKING:
    from .sim import TruckSim

_ZERO = np.zeros(1, dtype=np.intp)
assert I_FLOW == I_JET_FORCE + 1, "info_one reads the jet force and flow as one slice"
_F32, _F64 = np.dtype(np.float32), np.dtype(np.float64)


class OneTruck:
    """Precomputed positions and constants for :func:`step_one` on one :class:`TruckSim`."""

    def __init__(self, sim: TruckSim) -> None:
        lay = sim.lay_c
        self.s = sim.s
        self.feat0 = lay.feat.start
        self.m0 = lay.meas.start
        self.n_out = lay.n_out
        # Python ints of the last step / reset (cheaper than reading the numpy arrays)
        self.k0, self.n_clip, self.code = 0, 0, 0
        self.sl_margin = lay.margin
        # no controller and no compiled loop: the control map's one product (fold_row)
        self.folds = sim.controller is None and not sim.linear_loop
        self.neg_w = -sim.spec.reward.weights  # reward = Σ neg_w · term
        self.terms = np.zeros(len(self.neg_w) + 1)  # row_terms' output (reused)
        self.summed: np.ndarray | None = None  # cache of _summed_plant_map
        # the exogenous part of the maps (road, jet, pose: known in advance), multiplied out
        # once per refill for the whole chunk (prefold), so that a step multiplies only by
        # the rows of the state and the forces
        self.pre: np.ndarray | None = None       # (K, n_out) control map
        self.pre_sub: np.ndarray | None = None   # (K, n_sub, n_out) plant map, per plant step
        self.w_xa: np.ndarray | None = None      # control map rows [x | a]
        self.w_xb: np.ndarray | None = None      # summed plant map rows [x | base]
        self.w_xub: np.ndarray | None = None     # plain plant map rows [x | u | base]
        self.w_u: np.ndarray | None = None       # plant map rows [u] (the residual's part)
        self.inp_xub = np.zeros(self.s + 2 * N_WHEELS)  # [x | u | base] of the plain map
        # the refill's products are the single env's only ones above OpenBLAS's threading
        # threshold: on more threads its workers spin after each refill, and the process
        # took 2.0 cores for 1.0 (measured: 64k steps/s on 2.0 cores, 71k on 1.0)
        self.blas = BlasThreads(1)
        self.width = self.s + N_MEAS  # [x⁺ | meas]: what an intermediate plant step yields
        self.rows = (np.zeros(self.width), np.zeros(self.width))  # substeps_one's work rows
        self.row_meas = tuple(r[None, self.s:] for r in self.rows)  # their meas, (1, 31)
        self.w_xb_n: np.ndarray | None = None    # their [x⁺ | meas] columns, contiguous
        self.w_xub_n: np.ndarray | None = None
        self.sl = {  # info arrays: slices of the output row
            "actuator_force_n": slice(self.m0 + I_ACTUATOR.start, self.m0 + I_ACTUATOR.stop),
            "base_force_n": lay.base,
            "stroke_m": slice(self.m0 + I_STROKE.start, self.m0 + I_STROKE.stop),
            "stroke_rate_m_s": slice(self.m0 + I_STROKE_RATE.start,
                                     self.m0 + I_STROKE_RATE.stop),
            "tyre_force_n": lay.tyre, "road_height_m": lay.road_last,
            "pose_rad": slice(self.m0 + I_POSE.start, self.m0 + I_POSE.stop)}

    def __getstate__(self) -> dict[str, Any]:
        # the meas rows must stay views of the work rows (a copy would make them separate
        # arrays)
        return {k: v for k, v in self.__dict__.items() if k != "row_meas"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.row_meas = tuple(r[None, self.s:] for r in self.rows)

    def prefold(self, sim: TruckSim, slot0: int) -> None:
        """Multiply the precomputed inputs of slots ``slot0``… by the exogenous rows of the
        maps (after every refill; linearity: ``[x | a | e] @ W = [x | a] @ W_xa + e @ W_e``,
        equal to the one product up to the order of the sums, ~1e-16 relative)."""
        s = self.s
        if sim.linear_loop:  # the compiled loop (controller's or core's) reads them as they are
            return
        if sim.controller is None:
            w = sim._w_ctrl if not sim.per_truck else sim._w_ctrl[0]
            # the observation's meas / MEAS_SCALE as extra columns (one cast instead of a
            # division per step; without sensor noise, which is added before the scaling)
            w = np.hstack((w, w[:, sim._sl_meas] / MEAS_SCALE))
            self.w_xa = np.ascontiguousarray(w[:s + N_WHEELS])
            pre = self.pre
            if pre is None or pre.shape != (sim.k_chunk, w.shape[1]):
                pre = self.pre = np.zeros((sim.k_chunk, w.shape[1]))
            with self.blas:
                np.matmul(sim.ext_buf[slot0:, 0], w[s + N_WHEELS:], out=pre[slot0:])
            return
        lay = sim.lay_p
        w = sim._w_plant if not sim.per_truck else sim._w_plant[0]
        ws = _summed_plant_map(sim)
        self.w_xb = np.ascontiguousarray(np.vstack((ws[:s], ws[lay.base_in])))
        self.w_xub = np.ascontiguousarray(w[:lay.base_in.stop])
        self.w_xb_n = np.ascontiguousarray(self.w_xb[:, :self.width])
        self.w_xub_n = np.ascontiguousarray(self.w_xub[:, :self.width])
        self.w_u = np.ascontiguousarray(w[lay.u])
        ext = sim.ext_buf[slot0:, 0]  # (m, ·) [w | road (n_road) | sig(k) | 1 | sig(k+1) | 1]
        n, col = sim.n_sub, sim._col_now
        if sim.road_linear:
            z0, z1 = ext[:, sim._sl_road0_ext], ext[:, sim._sl_road_ext]
            roads = [(1.0 - j / n) * z0 + (j / n) * z1 for j in range(n)]
        else:
            roads = [ext[:, N_JET + N_WHEELS * j:N_JET + N_WHEELS * (j + 1)] for j in range(n)]
        tail_now, tail_next = ext[:, col:col + N_SIG + 1], ext[:, -1 - N_SIG:]
        w_ext = w[lay.w.start:]  # rows [w | road | sig | 1]
        pre = self.pre_sub
        if pre is None or pre.shape != (sim.k_chunk, n, w.shape[1]):
            pre = self.pre_sub = np.zeros((sim.k_chunk, n, w.shape[1]))
        with self.blas:
            for j in range(n):
                tail = tail_next if j == n - 1 else tail_now
                np.matmul(np.hstack((ext[:, :N_JET], roads[j], tail)), w_ext,
                          out=pre[slot0:, j])



def step_one(sim: TruckSim, action: Any, n_clip: int) -> None:
    """Advance the single truck one control step; ``action`` (6,) finite, ``n_clip`` the
    number of its entries outside [-1, 1] (then it is clipped here)."""
    one = sim.one
    if sim.p == sim.k_chunk:
        sim._fill_many(_ZERO, 0, sim.k)
        sim.p = 0
    p = sim.p
    if n_clip:
        action = np.clip(action, -1.0, 1.0)
    sim.n_clipped[0] = n_clip
    if one.folds:
        # float16, longdouble, non-native byte order (not compiled for) and strided arrays
        # (another compile) as float64
        if (action.dtype is not _F32 and action.dtype is not _F64) or \
                not action.flags.c_contiguous:
            action = np.ascontiguousarray(action, dtype=np.float64)
        full, top = fold_step(sim.out[0], one.s, action, one.w_xa, one.pre[p], one.n_out,
                              one.feat0, one.neg_w, one.sl_margin.start, one.terms,
                              sim._obs_scaled)
        out = full[:one.n_out]
    else:
        a = np.asarray(action, dtype=np.float64)
        if sim.linear_loop:  # a compiled loop (sim_plant.loop_step); the action scales to
            # the force itself without a controller, else to the residual
            scale = sim.lim if sim.controller is None else sim.actuator.residual_scale * sim.lim
            out = loop_step(sim, scale * a[None], sim.ext_buf[p])[0]
        else:
            out = substeps_one(sim, a)
        top = row_terms(out, one.feat0, one.neg_w, one.sl_margin.start, one.terms)
    sim.out = out2 = out[None]
    # the single env's terms live in sim._last_terms (a list: a numpy row costs ~1 µs here);
    # sim.terms is the batched path's and is written at resets only
    sim._last_terms = t = one.terms.tolist()
    if not math.isfinite(t[-1]):  # a non-finite state reaches the reward's features
        raise non_finite_state(_ZERO, f"at env step {sim.t}")
    one.n_clip = n_clip
    if not top < 0.0:  # a crossed limit, or a NaN margin (_codes raises)
        sim._codes(out2[:, one.sl_margin])
        sim._any_code = True
        one.code = int(sim.code[0])
    else:
        if sim._any_code:
            sim.code[:] = 0
            sim._any_code = False
        one.code = 0
    sim.t += 1
    sim.p = p + 1
    if one.folds:  # the reading is written (fold_step)
        if sim._obs_base is not None:
            np.divide(out[sim._sl_base], sim.lim, out=sim._obs_base[0])
    else:
        scaled_obs(out, one.m0, MEAS_SCALE, sim._obs_scaled, sim._sl_base.start, sim.lim)
    if sim.prev_buf is not None:
        np.divide(sim.prev_buf[p, 0], sim.obs_config.preview_scale_m, out=sim._obs_prev[0])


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


def substeps_one(sim: TruckSim, a: np.ndarray) -> np.ndarray:
    """:func:`truck_env.core.sim_plant.substeps` at N = 1: the n plant steps of a control step
    with the base controller called at each, 1-D arrays, the saturation checked in plain
    Python and the sum base + residual left to the product while no force saturates (the
    residual's and the exogenous inputs' parts precomputed: :meth:`OneTruck.prefold`; the
    intermediate steps multiply only by the [x⁺ | meas] columns, which is all the controller
    reads). Returns the output row."""
    one = sim.one
    s, lim, n = sim.s, sim.lim, sim.n_sub
    residual = (sim.actuator.residual_scale * lim) * a
    r0, r1, r2, r3, r4, r5 = residual.tolist()
    # base b is inside the limit with the residual added iff lo_i <= b_i <= hi_i
    lo0, lo1, lo2, lo3, lo4, lo5 = -lim - r0, -lim - r1, -lim - r2, -lim - r3, -lim - r4, \
        -lim - r5
    hi0, hi1, hi2, hi3, hi4, hi5 = lim - r0, lim - r1, lim - r2, lim - r3, lim - r4, lim - r5
    pre = one.pre_sub[sim.p]
    pre_r = pre + residual.dot(one.w_u)  # (n, n_out): exogenous + residual, summed map
    width = one.width
    pre_n, pre_rn = pre[:, :width], pre_r[:, :width]
    # two [x | meas] rows used in turn: the controller reads meas of the current one, its
    # forces then overwrite the (consumed) first meas entries, so that the current row
    # starts with the product's input [x | base]; the product writes the other row
    cur, nxt = one.rows
    cur_meas, nxt_meas = one.row_meas
    cur[:] = sim.out[0, :width]
    inp3 = one.inp_xub
    compute = sim.controller.compute
    # the rows are overwritten after each call: only controllers that say they do not keep
    # ``meas`` (Contract 2, ``baselines``) get the row itself, others a copy
    lends = bool(getattr(sim.controller, "meas_used_during_call_only", False))
    w_xb_n, w_xub_n = one.w_xb_n, one.w_xub_n
    xb = slice(0, s + N_WHEELS)
    last = n - 1
    for j in range(n):
        res = compute(cur_meas if lends else cur_meas.copy())
        if getattr(res, "shape", None) != (1, N_WHEELS) or res.dtype.kind != "f":
            res = checked_forces(res, 1)
        base = res[0]
        b0, b1, b2, b3, b4, b5 = base.tolist()
        # NaN fails every comparison: a non-finite force always takes the saturating branch
        if (lo0 <= b0 <= hi0 and lo1 <= b1 <= hi1 and lo2 <= b2 <= hi2 and lo3 <= b3 <= hi3
                and lo4 <= b4 <= hi4 and lo5 <= b5 <= hi5):
            cur[s:s + N_WHEELS] = base
            if j == last:
                out = cur[xb].dot(one.w_xb)
                out += pre_r[j]
                return out
            np.dot(cur[xb], w_xb_n, out=nxt)
            nxt += pre_rn[j]
        else:
            if not (b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3 + b4 * b4 + b5 * b5) <= MAX_FORCE_SQ:
                raise non_finite_forces(base, f"at plant step {j} of env step {sim.t}")
            u = base + residual
            np.minimum(u, lim, out=u)
            np.maximum(u, -lim, out=u)
            inp3[:s] = cur[:s]
            inp3[s:s + N_WHEELS] = u
            inp3[s + N_WHEELS:] = base
            if j == last:
                out = inp3.dot(one.w_xub)
                out += pre[j]
                return out
            np.dot(inp3, w_xub_n, out=nxt)
            nxt += pre_n[j]
        cur, nxt, cur_meas, nxt_meas = nxt, cur, nxt_meas, cur_meas
    raise AssertionError("unreachable: the last plant step returns")


def info_one(sim: TruckSim) -> dict[str, Any]:
    """Contract 4 for the single truck: Python floats and (6,)/(4,) arrays, views of one
    fresh copy of the output row (so a caller writing into them changes nothing else)."""
    one = sim.one
    row = sim.out[0].copy()
    m0, sl = one.m0, one.sl
    # the floats: attitude, rates and vertical acceleration, then jet force and flow (next
    # to each other); two short lists cost ~0.3 µs less than the whole reading's
    v = row[m0:m0 + I_VERT_ACC + 1].tolist()
    jet, flow = row[m0 + I_JET_FORCE:m0 + I_FLOW + 1].tolist()
    t = sim._last_terms
    return {
        "time_s": (sim.t - one.k0) * sim.control_dt,
        "heave_m": v[0], "pitch_rad": v[1], "roll_rad": v[2],
        "heave_rate_m_s": v[3], "pitch_rate_rad_s": v[4],
        "roll_rate_rad_s": v[5], "vertical_acc_m_s2": v[I_VERT_ACC],
        "actuator_force_n": row[sl["actuator_force_n"]],
        "base_force_n": row[sl["base_force_n"]],
        "stroke_m": row[sl["stroke_m"]],
        "stroke_rate_m_s": row[sl["stroke_rate_m_s"]],
        "tyre_force_n": row[sl["tyre_force_n"]],
        "road_height_m": row[sl["road_height_m"]],
        "jet_force_n": jet, "flow_lps": flow,
        "pose_rad": row[sl["pose_rad"]], "n_clipped": one.n_clip,
        "reward_terms": {"heave": t[0], "pitch": t[1], "roll": t[2], "effort": t[3],
                         "stroke": t[4]},
        "termination": TERMINATIONS[one.code],
    }
