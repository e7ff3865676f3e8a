""":func:`baselines.loop_kernel.run_loop` for many trucks that share one plant map, in blocks.

The same arithmetic in the same order as the per-truck loop (results equal bit for bit, a
test checks it), with the data of :data:`NB` trucks laid out truck-last: every inner loop runs
over the block's trucks with one map entry held, so that it compiles to vector instructions
(the per-truck loop's inner loops run over a map row). Measured at N = 4096 with MADRC on this
machine's 2 cores: 15.6 ms per control step in the per-truck loop, 7.5 ms in blocks with the
wide map, 5.5 ms with the narrow one (docs/kernel.md). Below ~16 trucks the per-truck loop is
faster (a block's inner loops then run a few iterations each); with a map per truck the entries
held would differ by truck, so those take the per-truck loop too.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from truck_env.core.checks import MAX_FORCE_SQ
from truck_env.physics.plant import N_BODY
from truck_env.physics.sensors import I_ATTITUDE, I_RATES

from .adrc_floats import N_CHANNEL_TERMS, N_PAIR_TERMS

NB = 32
"""Trucks per block: the block's inputs and next state (~14 kB at 33 + 21 rows) stay in L1."""
TASK = 8 * NB
"""Trucks per thread task of :func:`run_blocks_parallel`."""
_CH0 = N_PAIR_TERMS
_T0 = N_PAIR_TERMS + 3 * N_CHANNEL_TERMS
_ATT = I_ATTITUDE.start
_RATE = I_RATES.start


@numba.njit(cache=True, inline="always", error_model="numpy")
def _fal(e: float, p: float, dlt: float, slope: float) -> float:
    """fal as e·|e|^p outside the zone |e| <= dlt, e·slope inside (p = τ − 1; eq 34): for
    τ = ½, ¾ and ¼ by square roots (e / √max(|e|, δ) for ½), as :func:`baselines.fal.fal` (the same
    operations: ~20x cheaper than the power, and these loops then compile to vector
    instructions), any other τ by the power as :func:`baselines.adrc_floats.float_step`."""
    if p == 0.0:
        return e
    a = -e if e < 0.0 else e
    if p == -0.5:
        return e / math.sqrt(max(a, dlt))
    if p == -0.25:
        return e / math.sqrt(math.sqrt(max(a, dlt)))
    if p == -0.75:
        r = math.sqrt(math.sqrt(max(a, dlt)))
        return e / (r * r * r)
    return e * (a ** p if a > dlt else slope)


@numba.njit(cache=True, error_model="numpy")
def _law_block(nb: int, c: np.ndarray, z: np.ndarray, y: np.ndarray, u: np.ndarray,
               d: np.ndarray, s: np.ndarray, out: np.ndarray) -> None:
    """One call of the law (:func:`baselines.adrc_floats.float_step`, eqs 31, 33–35) for the
    trucks t < nb of a block: observer state ``z`` (9: z1, z2, z3 of heave, pitch, roll) in
    place, forces [N] into ``out`` (6); ``c`` float_constants flattened
    (adrc_floats.N_FLOAT_CONSTANTS), ``y`` the attitude [m, rad] (3), ``u`` the applied forces
    [N] (6), ``d`` the jet terms F_l·H (3), ``s`` scratch for the virtual control (3); arrays
    (·, ≥ nb), truck last. The observer start is the caller's (:func:`_start_block`)."""
    for ch in range(3):
        b = 6 * ch
        c0, c1, c2, c3, c4, c5 = c[b], c[b + 1], c[b + 2], c[b + 3], c[b + 4], c[b + 5]
        k = _CH0 + N_CHANNEL_TERMS * ch
        h, b1, b2, hb3, nkp, nkd = c[k], c[k + 1], c[k + 2], c[k + 3], c[k + 4], c[k + 5]
        p, dlt, slope = c[k + 6], c[k + 7], c[k + 8]
        pa, da, sla, pb, db, slb = (c[k + 9], c[k + 10], c[k + 11], c[k + 12], c[k + 13],
                                    c[k + 14])
        for t in range(nb):
            p0, p1, p2 = u[0, t] + u[1, t], u[2, t] + u[3, t], u[4, t] + u[5, t]
            q0, q1, q2 = u[0, t] - u[1, t], u[2, t] - u[3, t], u[4, t] - u[5, t]
            sa = c0 * p0 + c1 * p1 + c2 * p2 + c3 * q0 + c4 * q1 + c5 * q2
            dc = d[ch, t]
            z1, z2, z3 = z[3 * ch, t], z[3 * ch + 1, t], z[3 * ch + 2, t]
            e = z1 - y[ch, t]
            fe = _fal(e, p, dlt, slope)
            z1 = z1 + h * (z2 - b1 * e)
            z2 = z2 + h * (z3 - b2 * fe + dc + sa)
            z3 = z3 - hb3 * fe
            f1 = _fal(z1, pa, da, sla)
            f2 = _fal(z2, pb, db, slb)
            s[ch, t] = nkp * f1 + nkd * f2 - (z3 + dc)
            z[3 * ch, t], z[3 * ch + 1, t], z[3 * ch + 2, t] = z1, z2, z3
    for k in range(3):  # U = T·S per wheel pair
        q = _T0 + 6 * k
        a0, a1, a2, a3, a4, a5 = c[q], c[q + 1], c[q + 2], c[q + 3], c[q + 4], c[q + 5]
        for t in range(nb):
            pp = a0 * s[0, t] + a1 * s[1, t] + a2 * s[2, t]
            qq = a3 * s[0, t] + a4 * s[1, t] + a5 * s[2, t]
            out[2 * k, t] = pp + qq
            out[2 * k + 1, t] = pp - qq


@numba.njit(cache=True)
def _start_block(c: np.ndarray, z: np.ndarray, u: np.ndarray, d: np.ndarray, t: int) -> None:
    """observer_start's z3 + d = −S_applied for truck t (z1, z2 are set from the reading)."""
    p0, p1, p2 = u[0, t] + u[1, t], u[2, t] + u[3, t], u[4, t] + u[5, t]
    q0, q1, q2 = u[0, t] - u[1, t], u[2, t] - u[3, t], u[4, t] - u[5, t]
    for ch in range(3):
        b = 6 * ch
        sa = (c[b] * p0 + c[b + 1] * p1 + c[b + 2] * p2 + c[b + 3] * q0 + c[b + 4] * q1
              + c[b + 5] * q2)
        z[3 * ch + 2, t] = -(sa + d[ch, t])


@numba.njit(cache=True, inline="always")
def _accumulate(w: np.ndarray, b: int, col0: int, n_col: int, acc: np.ndarray, a0: int,
                v: np.ndarray, nb: int) -> None:
    """acc[a0 + a, t] += w[b, col0 + a]·v[b, t] for a < n_col, t < nb (one input row)."""
    for a in range(n_col):
        wv = w[b, col0 + a]
        for t in range(nb):
            acc[a0 + a, t] += wv * v[b, t]


@numba.njit(cache=True)
def _run_blocks(i0: int, i1: int, c: np.ndarray, z: np.ndarray, start: np.ndarray,
                d: np.ndarray, x: np.ndarray, meas: np.ndarray, r: np.ndarray, w: np.ndarray,
                road: np.ndarray, wp: np.ndarray, rows: np.ndarray, n_sub: int, lim: float,
                act0: int, tail: np.ndarray, base_out: np.ndarray, out: np.ndarray,
                with_law: bool, reach: np.ndarray, fed: np.ndarray) -> None:
    """loop_kernel.run_loop for trucks i0 … i1−1 with the shared map ``wp[0]``, NB at a time.
    The map may be the wide one or the narrow one (rows [x | u | w | road], no base or
    tail rows: ``rows[1] == rows[0] + 6`` and ``n_in == rows[2] + 6``)."""
    s = x.shape[1]
    ru, rw, rr = rows[0], rows[1], rows[2]
    m = wp[0]
    n_in, n_out = m.shape
    has_base, has_tail = rw > ru + 6, n_in > rr + 6
    unilateral = reach.shape[0] > 0
    inp = np.zeros((n_in, NB))  # the map's input, its rows in the map's order
    nxt = np.empty((s + 3, NB))  # x⁺ and the attitude reading
    res = np.empty((n_out, NB))
    zb, db, yb = np.empty((9, NB)), np.empty((3, NB)), np.empty((3, NB))
    vb, fb, rb = np.empty((3, NB)), np.empty((6, NB)), np.empty((6, NB))
    flagged = np.zeros(NB, dtype=np.bool_)
    u = inp[ru:ru + 6]
    for j0 in range(i0, i1, NB):
        nb = min(NB, i1 - j0)
        for t in range(nb):
            i = j0 + t
            for a in range(s):
                inp[a, t] = x[i, a]
            for a in range(6):
                u[a, t] = meas[i, act0 + a]
                rb[a, t] = r[i, a]
            for a in range(3):
                inp[rw + a, t] = w[i, a]
                yb[a, t] = meas[i, _ATT + a]
                db[a, t] = d[i, a]
            for a in range(9):
                zb[a, t] = z[i, a]
            if has_tail:
                for a in range(n_in - rr - 6):
                    inp[rr + 6 + a, t] = tail[i, a]
            flagged[t] = False
            if with_law and start[i]:  # observer_start: z1 = y, z2 = rate, then z3
                for ch in range(3):
                    zb[3 * ch, t] = meas[i, _ATT + ch]
                    zb[3 * ch + 1, t] = meas[i, _RATE + ch]
                _start_block(c, zb, u, db, t)
        for j in range(n_sub):
            if with_law:
                _law_block(nb, c, zb, yb, u, db, vb, fb)
                for t in range(nb):
                    ss = 0.0
                    for a in range(6):
                        ss += fb[a, t] * fb[a, t]
                    if not flagged[t] and not ss <= MAX_FORCE_SQ:  # NaN fails it too
                        flagged[t] = True
                        for a in range(6):
                            base_out[j0 + t, a] = fb[a, t]
            else:
                fb[:, :nb] = 0.0
            for a in range(6):
                for t in range(nb):
                    v = fb[a, t] + rb[a, t]
                    u[a, t] = lim if v > lim else (-lim if v < -lim else v)
                for t in range(nb):
                    v = road[j0 + t, 6 * j + a]
                    if unilateral:  # physics.tyre_contact.effective_road_m
                        v = max(v, inp[N_BODY + a, t] - reach[j0 + t, a])
                    inp[rr + a, t] = v
            if j == n_sub - 1:
                break
            nxt[:, :nb] = 0.0  # the rows of x, u, w and road (loop_kernel's order)
            for b in range(ru + 6):
                _accumulate(m, b, 0, s, nxt, 0, inp, nb)
                _accumulate(m, b, s + _ATT, 3, nxt, s, inp, nb)
            for b in range(rw, rr + 6):
                _accumulate(m, b, 0, s, nxt, 0, inp, nb)
                _accumulate(m, b, s + _ATT, 3, nxt, s, inp, nb)
            for a in range(s):
                for t in range(nb):
                    inp[a, t] = nxt[a, t]
            for a in range(3):
                for t in range(nb):
                    yb[a, t] = nxt[s + a, t]
        if has_base:
            for a in range(6):
                for t in range(nb):
                    inp[ru + 6 + a, t] = fb[a, t]
        res[:, :nb] = 0.0  # the output row: every input row, in order
        for b in range(n_in):
            _accumulate(m, b, 0, n_out, res, 0, inp, nb)
        for t in range(nb):
            i = j0 + t
            for a in range(n_out):
                out[i, a] = res[a, t]
            for a in range(9):
                z[i, a] = zb[a, t]
            for a in range(6):
                if not flagged[t]:
                    base_out[i, a] = fb[a, t]
                if unilateral:
                    fed[i, a] = inp[rr + a, t]


@numba.njit(cache=True)
def run_blocks(c: np.ndarray, z: np.ndarray, start: np.ndarray, d: np.ndarray,
               x: np.ndarray, meas: np.ndarray, r: np.ndarray, w: np.ndarray,
               road: np.ndarray, wp: np.ndarray, rows: np.ndarray, n_sub: int, lim: float,
               act0: int, tail: np.ndarray, base_out: np.ndarray, out: np.ndarray,
               with_law: bool, reach: np.ndarray, fed: np.ndarray) -> None:
    """loop_kernel.run_loop (its arguments) with one shared map, in blocks of NB trucks."""
    _run_blocks(0, x.shape[0], c, z, start, d, x, meas, r, w, road, wp, rows, n_sub, lim,
                act0, tail, base_out, out, with_law, reach, fed)


@numba.njit(cache=True, parallel=True)
def run_blocks_parallel(c: np.ndarray, z: np.ndarray, start: np.ndarray, d: np.ndarray,
                        x: np.ndarray, meas: np.ndarray, r: np.ndarray, w: np.ndarray,
                        road: np.ndarray, wp: np.ndarray, rows: np.ndarray, n_sub: int,
                        lim: float, act0: int, tail: np.ndarray, base_out: np.ndarray,
                        out: np.ndarray, with_law: bool, reach: np.ndarray,
                        fed: np.ndarray) -> None:
    """:func:`run_blocks` with tasks of TASK trucks over numba's threads."""
    n = x.shape[0]
    for kb in numba.prange((n + TASK - 1) // TASK):
        _run_blocks(kb * TASK, min(n, (kb + 1) * TASK), c, z, start, d, x, meas, r, w, road,
                    wp, rows, n_sub, lim, act0, tail, base_out, out, with_law, reach, fed)
