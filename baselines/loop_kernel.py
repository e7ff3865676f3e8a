"""A base controller's law in closed loop with the core's compiled plant loop (numba).

Contract 2's optional ``run_linear_loop`` (docs/architecture.md) for the ADRC family and
the LQR family (without preview): the env hands over its plant map of one plant step and
the control step's inputs, and :func:`run_law_loop` runs the n calls of the law and the n
plant steps in one compiled loop over the trucks (the plant's part is the core's,
truck_env.core.plant_loop: blocks of trucks, truck last), where the plain interface costs n
Python calls and n matrix products; the env gets each truck's output row back.

The ADRC law is :func:`baselines.adrc_floats.float_step` (eqs 31, 33–35 with fal; the same
constants and operation order; fal's square-root exponents as :func:`baselines.fal.fal`),
the observer start :func:`baselines.adrc.observer_start`; the LQR law
:meth:`baselines.lqr.LQRController.compute` (:func:`_lqr_block`). The readings are those of
the plain interface: the attitude as the map's measurement columns after each plant step,
the applied forces (the saturated command, or with servo lag the lag states: ``rows[3]``),
the jet force and pose of the step's start (held over the control step in the env's
measurement), at a start the rates of the reading it starts from; the LQR reads the plant
state itself, which its sensors reconstruct exactly (:func:`baselines.lqr.state_reconstruction`).
With imperfect sensors (the ADRC law only) the readings are the sensor chain's at each plant
instant (truck_env.core.sensor_chain.sense_block), MADRC's jet terms at each read pose
(:func:`_jet_terms`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from truck_env.core.checks import MAX_FORCE_SQ
from truck_env.core.parts import run_split
from truck_env.core.plant_loop import (
    N_ATTITUDE,
    advance,
    advance_map,
    block_arrays,
    block_maps,
    block_width,
    drive,
    finish,
    load,
    parallel_from,
)
from truck_env.core.sensor_chain import (
    NO_SENSORS,
    LoopSensors,
    SensorArgs,
    sense_block,
    sense_last,
)
from truck_env.physics.params import N_WHEELS
from truck_env.physics.plant import N_STATE
from truck_env.physics.sensors import I_ATTITUDE, I_JET_FORCE, I_POSE, I_RATES, N_LINEAR, N_MEAS
from truck_env.physics.spray import lever_arms_at

from .adrc_floats import N_CHANNEL_TERMS, N_PAIR_TERMS

_CH0 = N_PAIR_TERMS
"""Offset of the heave channel's constants in ``c`` (B's pair terms come first)."""
_T0 = N_PAIR_TERMS + 3 * N_CHANNEL_TERMS
"""Offset of T's pair terms in ``c``."""
_RATE = I_RATES.start
_ATT, _POSE = I_ATTITUDE.start, I_POSE.start
NO_GEO = np.zeros(0)
"""``geo`` without MADRC's jet model (numba takes no None)."""
N_Z = 9
"""Observer states: z1, z2, z3 of heave, pitch and roll."""
_ROW = N_PAIR_TERMS // 3
"""Constants per row of B or T in ``c``: 3 wheel-pair sums, then 3 differences."""
LAW_ADRC, LAW_LQR = 0, 1
"""The laws :func:`run_law_loop` runs: the ADRC family's, or LQR with integral action."""
N_HELD = N_WHEELS
"""Per-truck terms held over a control step (``d``): ADRC's F_l·H (3), LQR's jet
feedforward U_ff (6)."""
N_LQR_STATES = N_STATE
"""The plant states the LQR feeds back (its gains' columns; the lag states are not)."""


def lqr_constants(dt_s: float, anti_windup_n: float, kx: np.ndarray,
                  kxi: np.ndarray) -> np.ndarray:
    """LQR's ``c`` for :func:`run_law_loop`: [dt [s], anti-windup limit [N], K_x (6 × 18)
    row by row, K_ξ (6 × 3) row by row], U = K_x·x + K_ξ·ξ (+ U_ff)."""
    return np.concatenate(([dt_s, anti_windup_n], np.ravel(kx), np.ravel(kxi)))


@numba.njit(cache=True)
def _lqr_block(nb: int, c: np.ndarray, xi: np.ndarray, x: np.ndarray, y: np.ndarray,
               ff: np.ndarray, out: np.ndarray) -> None:
    """One call of :meth:`baselines.lqr.LQRController.compute` for the trucks t < nb of a
    block: forces [N] U = K_x·x + K_ξ·ξ + U_ff into ``out`` (6), from the plant state ``x``
    (its first 18 rows: the state the sensors reconstruct exactly), the integrals ``xi`` (3)
    of the attitude ``y`` [m, rad] (3), advanced by dt·y unless a force exceeds the
    anti-windup limit (conditional integration; a NaN force holds them too, and the env
    raises on it); ``c`` :func:`lqr_constants`."""
    dt, aw = c[0], c[1]
    k0 = 2 + N_WHEELS * N_LQR_STATES
    for a in range(N_WHEELS):
        for t in range(nb):
            out[a, t] = 0.0
        for b in range(N_LQR_STATES):
            g = c[2 + N_LQR_STATES * a + b]
            for t in range(nb):
                out[a, t] += g * x[b, t]
        for k in range(3):
            g = c[k0 + 3 * a + k]
            for t in range(nb):
                out[a, t] += g * xi[k, t]
        for t in range(nb):
            out[a, t] += ff[a, t]
    for t in range(nb):
        held = False
        for a in range(N_WHEELS):
            if not -aw <= out[a, t] <= aw:
                held = True
        if not held:
            for k in range(3):
                xi[k, t] += dt * y[k, t]


@numba.njit(cache=True, error_model="numpy")
def _fal_pass(v: np.ndarray, out: np.ndarray, nb: int, p: float, dlt: float,
              slope: float) -> None:
    """``out[t]`` = fal(v[t]) for t < nb: e·|e|^p outside the zone |e| <= dlt, e·slope inside
    (p = τ − 1; eq 34). For τ = ½, ¾ and ¼ by square roots (e / √max(|e|, δ) for ½), as
    :func:`baselines.fal.fal` (the same operations; ~20x cheaper than the power), any other τ
    by the power as :func:`baselines.adrc_floats.float_step`. The case is chosen once per
    pass, so each loop is branch-free and compiles to vector instructions (measured: the law
    1.6x faster in blocks of 32 than with a fal per truck; ~20 ns slower per call for one
    truck)."""
    if p == 0.0:
        for t in range(nb):
            out[t] = v[t]
    elif p == -0.5:
        for t in range(nb):
            out[t] = v[t] / math.sqrt(max(abs(v[t]), dlt))
    elif p == -0.25:
        for t in range(nb):
            out[t] = v[t] / math.sqrt(math.sqrt(max(abs(v[t]), dlt)))
    elif p == -0.75:
        for t in range(nb):
            r = math.sqrt(math.sqrt(max(abs(v[t]), dlt)))
            out[t] = v[t] / (r * r * r)
    else:
        for t in range(nb):
            a = abs(v[t])
            out[t] = v[t] * (a ** p if a > dlt else slope)


@numba.njit(cache=True, error_model="numpy")
def _law_block(nb: int, c: np.ndarray, z: np.ndarray, y: np.ndarray, u: np.ndarray,
               d: np.ndarray, s: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> None:
    """One call of the law (:func:`baselines.adrc_floats.float_step`, eqs 31, 33–35) for the
    trucks t < nb of a block: observer state ``z`` (9: z1, z2, z3 of heave, pitch, roll) in
    place, forces [N] into ``out`` (6); ``c`` float_constants flattened
    (adrc_floats.N_FLOAT_CONSTANTS), ``y`` the attitude [m, rad] (3), ``u`` the applied forces
    [N] (6), ``d`` the jet terms F_l·H (3), ``s`` scratch for the virtual control (3), ``tmp``
    scratch (4); arrays (·, ≥ nb), truck last. Each channel in passes over the block (the
    fals by :func:`_fal_pass`). The observer start is the caller's (:func:`_start_block`)."""
    e_, fe_, f1_, f2_ = tmp[0], tmp[1], tmp[2], tmp[3]
    for ch in range(3):
        b = _ROW * ch
        c0, c1, c2, c3, c4, c5 = c[b], c[b + 1], c[b + 2], c[b + 3], c[b + 4], c[b + 5]
        k = _CH0 + N_CHANNEL_TERMS * ch
        h, b1, b2, hb3, nkp, nkd = c[k], c[k + 1], c[k + 2], c[k + 3], c[k + 4], c[k + 5]
        p, dlt, slope = c[k + 6], c[k + 7], c[k + 8]
        pa, da, sla, pb, db, slb = (c[k + 9], c[k + 10], c[k + 11], c[k + 12], c[k + 13],
                                    c[k + 14])
        z1, z2, z3, yc, dc, sc = z[3 * ch], z[3 * ch + 1], z[3 * ch + 2], y[ch], d[ch], s[ch]
        for t in range(nb):
            e_[t] = z1[t] - yc[t]
        _fal_pass(e_, fe_, nb, p, dlt, slope)
        for t in range(nb):  # the ESO (eq 33), from the old z1, z2, z3
            sa = _s_applied(c0, c1, c2, c3, c4, c5, u, t)
            e, fe, z2t = e_[t], fe_[t], z2[t]
            z1[t] = z1[t] + h * (z2t - b1 * e)
            z2[t] = z2t + h * (z3[t] - b2 * fe + dc[t] + sa)
            z3[t] = z3[t] - hb3 * fe
        _fal_pass(z1, f1_, nb, pa, da, sla)
        _fal_pass(z2, f2_, nb, pb, db, slb)
        for t in range(nb):  # the NLSEF (eq 35) and the known terms
            sc[t] = nkp * f1_[t] + nkd * f2_[t] - (z3[t] + dc[t])
    for k in range(3):  # U = T·S per wheel pair
        q = _T0 + _ROW * k
        a0, a1, a2, a3, a4, a5 = c[q], c[q + 1], c[q + 2], c[q + 3], c[q + 4], c[q + 5]
        for t in range(nb):
            pp = a0 * s[0, t] + a1 * s[1, t] + a2 * s[2, t]
            qq = a3 * s[0, t] + a4 * s[1, t] + a5 * s[2, t]
            out[2 * k, t] = pp + qq
            out[2 * k + 1, t] = pp - qq


@numba.njit(cache=True, inline="always")
def _s_applied(c0: float, c1: float, c2: float, c3: float, c4: float, c5: float,
               u: np.ndarray, t: int) -> float:
    """One channel of S_applied = B·U (eq 31) for truck t: its row of B as wheel-pair sums
    c0–c2 and differences c3–c5 (adrc_floats.float_constants)."""
    p0, p1, p2 = u[0, t] + u[1, t], u[2, t] + u[3, t], u[4, t] + u[5, t]
    q0, q1, q2 = u[0, t] - u[1, t], u[2, t] - u[3, t], u[4, t] - u[5, t]
    return c0 * p0 + c1 * p1 + c2 * p2 + c3 * q0 + c4 * q1 + c5 * q2


@numba.njit(cache=True)
def _start_block(c: np.ndarray, z: np.ndarray, u: np.ndarray, d: np.ndarray, t: int) -> None:
    """observer_start's z3 + d = −S_applied for truck t (z1, z2 are set from the reading)."""
    for ch in range(3):
        b = _ROW * ch
        sa = _s_applied(c[b], c[b + 1], c[b + 2], c[b + 3], c[b + 4], c[b + 5], u, t)
        z[3 * ch + 2, t] = -(sa + d[ch, t])


@numba.njit(cache=True, inline="always")
def _law_blocks(i0: int, i1: int, width: int, law: int, c: np.ndarray, z: np.ndarray,
                start: np.ndarray, d: np.ndarray, x: np.ndarray, meas: np.ndarray,
                r: np.ndarray, w: np.ndarray, road: np.ndarray, wp: np.ndarray,
                rows: np.ndarray, n_sub: int, lim: float, act0: int, tail: np.ndarray,
                base_out: np.ndarray, out: np.ndarray, reach: np.ndarray,
                fed: np.ndarray, sens: SensorArgs, head0: int, geo: np.ndarray) -> None:
    """:func:`_law_range`'s loop over the blocks (inlined into it twice). With sensors
    (``sens`` not empty) the law reads, at each plant instant, the reading of the sensor
    chain (:func:`truck_env.core.sensor_chain.sense_block`), as it does on the plant-rate
    path: the attitude, the forces and, for MADRC, the jet terms at the read pose."""
    noise, bias, std, line, delay, q, _, sig_now = sens
    sensing = noise.shape[0] > 0
    s = x.shape[1]
    n_lin = N_LINEAR if sensing else N_ATTITUDE  # sensors read the whole linear measurement
    inp, nxt, res, yb, rb, fb = block_arrays(wp, s, width, n_lin)
    adv, fin = block_maps(wp, rows, s, width, n_lin)
    zb, db, vb = np.empty((N_Z, width)), np.empty((N_HELD, width)), np.empty((3, width))
    tmp = np.empty((4, width))  # the law's scratch
    flagged = np.zeros(width, dtype=np.bool_)
    reading = np.empty((N_MEAS, width))
    # the applied forces the law reads: the plant's input u, or with servo lag its lag
    # states (rows of x, updated by each plant step); with sensors their reading's
    u_true = inp[rows[3]:rows[3] + N_WHEELS]
    u = reading[N_LINEAR:N_LINEAR + N_WHEELS] if sensing else u_true

    for j0 in range(i0, i1, width):
        nb = 1 if width == 1 else min(width, i1 - j0)  # a constant in the copy for width 1
        m = wp[j0] if wp.shape[0] > 1 else wp[0]
        if wp.shape[0] > 1:  # a map per truck (blocks of one)
            advance_map(m, rows, s, adv)
        load(j0, nb, x, meas, r, w, tail, rows, act0, inp, rb, yb)
        for t in range(nb):
            i = j0 + t
            for a in range(N_Z):
                zb[a, t] = z[i, a]
            for a in range(N_HELD):
                db[a, t] = d[i, a]
            if sensing:  # the step's first reading is ``meas`` (the last one's)
                for a in range(N_MEAS):
                    reading[a, t] = meas[i, a]
            flagged[t] = False
        if sensing:
            _jet_terms(nb, geo, reading, db)
        for t in range(nb):
            if start[j0 + t]:  # observer_start: z1 = y, z2 = rate, then z3
                for ch in range(3):
                    zb[3 * ch, t] = yb[ch, t]
                    zb[3 * ch + 1, t] = meas[j0 + t, _RATE + ch]
                _start_block(c, zb, u, db, t)
        for j in range(n_sub):
            if law == LAW_ADRC:
                _law_block(nb, c, zb, yb, u, db, vb, fb, tmp)
            else:
                _lqr_block(nb, c, zb, inp, yb, db, fb)
            for t in range(nb):
                ss = 0.0
                for a in range(N_WHEELS):
                    ss += fb[a, t] * fb[a, t]
                if not flagged[t] and not ss <= MAX_FORCE_SQ:  # NaN fails it too
                    flagged[t] = True  # Contract 2's check: the env raises on these
                    for a in range(N_WHEELS):
                        base_out[j0 + t, a] = fb[a, t]
            drive(j, j0, nb, fb, rb, lim, road, reach, rows, inp)
            if j < n_sub - 1:
                advance(adv, s, nb, inp, nxt, yb)
                if sensing:  # plant instant j + 1: its applied forces are u_true
                    sense_block(j0, nb, nxt, s, inp, rows[3], sig_now, noise[j], bias, std,
                                line, (head0 + j + 1) % line.shape[1], delay, q, reading)
                    _reading_to_law(nb, reading, yb, geo, db)
        finish(j0, nb, m, fin, rows, fb, inp, res, out, fed)
        if sensing:  # the last instant, from the output row
            sense_last(j0, nb, res, inp, s, rows, tail, sens, head0, reading)
        for t in range(nb):
            for a in range(N_Z):
                z[j0 + t, a] = zb[a, t]
            if not flagged[t]:
                for a in range(N_WHEELS):
                    base_out[j0 + t, a] = fb[a, t]


@numba.njit(cache=True)
def _reading_to_law(nb: int, reading: np.ndarray, yb: np.ndarray, geo: np.ndarray,
                    db: np.ndarray) -> None:
    """A new reading (31, nb) for the law: its attitude into ``yb``, its jet terms into
    ``db`` (:func:`_jet_terms`); the law reads its forces from the reading itself."""
    for a in range(3):
        for t in range(nb):
            yb[a, t] = reading[_ATT + a, t]
    _jet_terms(nb, geo, reading, db)


@numba.njit(cache=True)
def _jet_terms(nb: int, geo: np.ndarray, reading: np.ndarray, db: np.ndarray) -> None:
    """MADRC's F_l·H (eq 30) at each truck's reading of the pose and the jet force, as its
    ``compute`` evaluates them (physics.spray.lever_arms_at, the arms over the design
    inertias, times the force); ``geo`` = [boom sign, length, hinge distance, hinge height
    [m], m_b, I_θ, I_φ], empty without the jet model (the terms stay 0)."""
    if geo.shape[0] == 0:
        return
    for t in range(nb):
        arms = lever_arms_at(geo[0], geo[1], geo[2], geo[3], reading[_POSE, t],
                             reading[_POSE + 1, t], reading[_POSE + 2, t],
                             reading[_POSE + 3, t])
        f_l = reading[I_JET_FORCE, t]
        for k in range(3):
            db[k, t] = f_l * (arms[k] / geo[4 + k])


@numba.njit(cache=True, nogil=True)
def _law_range(i0: int, i1: int, width: int, law: int, c: np.ndarray, z: np.ndarray,
               start: np.ndarray, d: np.ndarray, x: np.ndarray, meas: np.ndarray,
               r: np.ndarray, w: np.ndarray, road: np.ndarray, wp: np.ndarray,
               rows: np.ndarray, n_sub: int, lim: float, act0: int, tail: np.ndarray,
               base_out: np.ndarray, out: np.ndarray, reach: np.ndarray,
               fed: np.ndarray, noise: np.ndarray, bias: np.ndarray, std: np.ndarray,
               line: np.ndarray, delay: np.ndarray, q: np.ndarray, seen: np.ndarray,
               sig_now: np.ndarray, head0: int, geo: np.ndarray) -> None:
    """:func:`run_law_loop` for trucks i0 … i1−1, blocks of ``width``. Blocks of one take a
    copy of the loop compiled for that width (a literal 1: the loops over a block's trucks
    fold away; with the BLAS plant step 6.7 -> 4.2 µs per truck and control step with
    MADRC and a map per truck). The sensor arrays come flat, as in
    ``truck_env.core.plant_loop._plant_range`` (a named tuple argument costs ~1 µs more a
    call)."""
    sens = SensorArgs(noise, bias, std, line, delay, q, seen, sig_now)
    if width == 1:
        _law_blocks(i0, i1, 1, law, c, z, start, d, x, meas, r, w, road, wp, rows, n_sub,
                    lim, act0, tail, base_out, out, reach, fed, sens, head0, geo)
    else:
        _law_blocks(i0, i1, width, law, c, z, start, d, x, meas, r, w, road, wp, rows, n_sub,
                    lim, act0, tail, base_out, out, reach, fed, sens, head0, geo)


@numba.njit(cache=True)
def states_to_rows(zc: np.ndarray, z: np.ndarray) -> None:
    """The ADRC observer's states (3 [z1, z2, z3], 3 channels, N) into the loop's rows
    (N, 9) channel-major, ``z[i, 3·ch + k] = zc[k, ch, i]`` (numpy's copy through the
    transposed view took ~80 µs at N = 4096, this pass ~13 µs; the way back, which writes
    contiguous rows of ``zc``, is as fast in numpy, ~29 µs)."""
    for i in range(z.shape[0]):
        for ch in range(3):
            for k in range(3):
                z[i, 3 * ch + k] = zc[k, ch, i]


def run_law_loop(law: int, c: np.ndarray, z: np.ndarray, start: np.ndarray, d: np.ndarray,
                 x: np.ndarray, meas: np.ndarray, r: np.ndarray, w: np.ndarray,
                 road: np.ndarray, wp: np.ndarray, rows: np.ndarray, n_sub: int, lim: float,
                 act0: int, tail: np.ndarray, base_out: np.ndarray, out: np.ndarray,
                 reach: np.ndarray, fed: np.ndarray, sensing: LoopSensors | None = None,
                 geo: np.ndarray = NO_GEO) -> None:
    """Every truck one control step: n_sub calls of the law and n_sub plant steps.

    The plant's arguments are those of :func:`truck_env.core.plant_loop.run_plant` (``r``
    the residual [N]); ``law`` LAW_ADRC or LAW_LQR, ``c`` its constants
    (adrc_floats.N_FLOAT_CONSTANTS, or :func:`lqr_constants`), ``z`` (N, 9) the law's states
    (updated: the observer's, or in the first 3 columns LQR's integrals), ``start`` (N,)
    whose observer starts from this reading (ADRC), ``d`` (N, 6) the terms held over the
    step (ADRC's F_l·H in the first 3 columns, LQR's U_ff). Writes the output rows to
    ``out`` and the last call's forces [N] to ``base_out`` (N, 6), or a call's forces that
    were non-finite or beyond 1e30 N, for the env's check. ``sensing``
    (:meth:`truck_env.core.sensor_chain.SensorChain.loop_args`, ADRC only): the law reads
    the sensors' readings (``meas`` is then the step's first reading), which the loop
    writes into the chain; ``geo`` MADRC's jet geometry (:func:`_jet_terms`)."""
    n = x.shape[0]
    # numba checks no bounds: the layouts the loop indexes
    if rows.shape != (4,) or d.shape != (n, N_HELD) or z.shape != (n, N_Z):
        raise ValueError(f"run_law_loop: rows {rows.shape} (need (4,)), d {d.shape} (need "
                         f"({n}, {N_HELD})), z {z.shape} (need ({n}, {N_Z}))")
    sens, head0 = NO_SENSORS if sensing is None else sensing
    if sensing is not None and law != LAW_ADRC:
        raise ValueError("run_law_loop: only the ADRC law reads sensors in the loop")
    width = block_width(n, wp.shape[0])
    run_split(_law_range, n, width, law, c, z, start, d, x, meas, r, w, road, wp, rows, n_sub,
              lim, act0, tail, base_out, out, reach, fed, *sens, head0, geo, block=width,
              parallel_from=parallel_from(wp))
