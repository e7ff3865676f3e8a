"""A base controller in closed loop with the env's linear plant map, compiled (numba).

Contract 2's optional ``run_linear_loop`` (docs/architecture.md): the env hands over its
plant map of one plant step (the wide fused map of truck_env.core.fused) and the control
step's inputs, and the controller runs its n calls and the n plant steps in one compiled
loop over the trucks, where the plain interface costs n Python calls and n matrix products;
the env gets each truck's output row back. :func:`run_loop` serves the ADRC family (its law
:func:`_law`) and the passive suspension (zero force).

The law is :func:`baselines.adrc_floats.float_step` (eqs 31, 33–35 with fal; the same
constants and operation order), the observer start :func:`baselines.adrc.observer_start`.
The readings are those of the plain interface: the attitude as the map's measurement
columns after each plant step, the applied forces (no servo lag: the saturated command),
the jet force and pose of the step's start (held over the control step in the env's
measurement), at a start the rates of the reading it starts from.
"""

from __future__ import annotations

import numba
import numpy as np

from truck_env.core.checks import MAX_FORCE_SQ
from truck_env.physics.plant import N_BODY
from truck_env.physics.sensors import I_ATTITUDE, I_RATES

from .adrc_floats import N_CHANNEL_TERMS, N_PAIR_TERMS

_CH0 = N_PAIR_TERMS
"""Offset of the heave channel's constants in ``c`` (B's pair terms come first)."""
_T0 = N_PAIR_TERMS + 3 * N_CHANNEL_TERMS
"""Offset of T's pair terms in ``c``."""
_ATT = I_ATTITUDE.start
_RATE = I_RATES.start


@numba.njit(cache=True)
def _law(c: np.ndarray, z: np.ndarray, y: np.ndarray, u: np.ndarray, d: np.ndarray,
         start: bool, rates: np.ndarray, s: np.ndarray, out: np.ndarray) -> None:
    """One call (float_step): state ``z`` (9: z1, z2, z3 of heave, pitch, roll) in place,
    forces [N] into ``out``; ``c`` float_constants flattened (adrc_floats.N_FLOAT_CONSTANTS),
    ``y`` the attitude [m, rad], ``u`` the applied forces [N], ``d`` the jet terms F_l·H (3), ``s``
    scratch for the virtual control (3)."""
    p0, p1, p2 = u[0] + u[1], u[2] + u[3], u[4] + u[5]
    q0, q1, q2 = u[0] - u[1], u[2] - u[3], u[4] - u[5]
    for ch in range(3):
        b = 6 * ch
        sa = (c[b] * p0 + c[b + 1] * p1 + c[b + 2] * p2 + c[b + 3] * q0 + c[b + 4] * q1
              + c[b + 5] * q2)
        if start:  # observer_start: z1 = y, z2 = rate, z3 + d = −S_applied
            z[3 * ch], z[3 * ch + 1], z[3 * ch + 2] = y[ch], rates[ch], -(sa + d[ch])
        k = _CH0 + N_CHANNEL_TERMS * ch
        h, b1, b2, hb3, nkp, nkd = c[k], c[k + 1], c[k + 2], c[k + 3], c[k + 4], c[k + 5]
        p, dlt, slope = c[k + 6], c[k + 7], c[k + 8]
        pa, da, sla, pb, db, slb = (c[k + 9], c[k + 10], c[k + 11], c[k + 12], c[k + 13],
                                    c[k + 14])
        z1, z2, z3 = z[3 * ch], z[3 * ch + 1], z[3 * ch + 2]
        e = z1 - y[ch]
        a = -e if e < 0.0 else e
        fe = e if p == 0.0 else e * (a ** p if a > dlt else slope)
        z1 = z1 + h * (z2 - b1 * e)
        z2 = z2 + h * (z3 - b2 * fe + d[ch] + sa)
        z3 = z3 - hb3 * fe
        a = -z1 if z1 < 0.0 else z1
        f1 = z1 if pa == 0.0 else z1 * (a ** pa if a > da else sla)
        a = -z2 if z2 < 0.0 else z2
        f2 = z2 if pb == 0.0 else z2 * (a ** pb if a > db else slb)
        s[ch] = nkp * f1 + nkd * f2 - (z3 + d[ch])
        z[3 * ch], z[3 * ch + 1], z[3 * ch + 2] = z1, z2, z3
    for k in range(3):  # U = T·S per wheel pair
        t = _T0 + 6 * k
        pp = c[t] * s[0] + c[t + 1] * s[1] + c[t + 2] * s[2]
        qq = c[t + 3] * s[0] + c[t + 4] * s[1] + c[t + 5] * s[2]
        out[2 * k] = pp + qq
        out[2 * k + 1] = pp - qq


@numba.njit(cache=True, inline="always")
def _axpy(wp: np.ndarray, k: int, row: int, v: float, xn: np.ndarray, y: np.ndarray,
          s: int) -> None:
    """xn += v·wp[k, row, :s] and y += v·wp[k, row, s + attitude] (one input's map row;
    indexed, not sliced: a view per row costs more than its arithmetic)."""
    for a in range(s):
        xn[a] += wp[k, row, a] * v
    for a in range(3):
        y[a] += wp[k, row, s + _ATT + a] * v


@numba.njit(cache=True)
def _last_step(wp: np.ndarray, k: int, rows: np.ndarray, x: np.ndarray, u: np.ndarray,
               base: np.ndarray, w: np.ndarray, road: np.ndarray, tail: np.ndarray,
               out: np.ndarray) -> None:
    """out = [x | u | base | w | road | sig | 1] @ wp[k] (the wide plant map's whole row)."""
    ru, rw, rr = rows[0], rows[1], rows[2]
    n_out = out.shape[0]
    for a in range(n_out):
        out[a] = 0.0
    for b in range(wp.shape[1]):
        if b < ru:
            v = x[b]
        elif b < ru + 6:
            v = u[b - ru]
        elif b < rw:
            v = base[b - ru - 6]
        elif b < rr:
            v = w[b - rw]
        elif b < rr + 6:
            v = road[b - rr]
        else:
            v = tail[b - rr - 6]
        for a in range(n_out):
            out[a] += wp[k, b, a] * v


@numba.njit(cache=True)
def _run_range(i0: int, i1: int, c: np.ndarray, z: np.ndarray, start: np.ndarray,
               d: np.ndarray, x: np.ndarray, meas: np.ndarray, r: np.ndarray, w: np.ndarray,
               road: np.ndarray, wp: np.ndarray, rows: np.ndarray, n_sub: int, lim: float,
               act0: int, tail: np.ndarray, base_out: np.ndarray, out: np.ndarray,
               with_law: bool, reach: np.ndarray, fed: np.ndarray) -> None:
    """:func:`run_loop` for trucks i0 … i1−1, with its own scratch arrays."""
    s = x.shape[1]
    ru, rw, rr = rows[0], rows[1], rows[2]
    unilateral = reach.shape[0] > 0
    xs = np.empty(s)
    xn = np.empty(s)
    y = np.empty(3)
    rates = np.empty(3)
    u = np.empty(6)
    base = np.empty(6)
    virtual = np.empty(3)
    zi = np.empty(9)
    di = np.empty(3)
    zr = np.empty(6)
    for i in range(i0, i1):
        k = i if wp.shape[0] > 1 else 0
        flagged = False  # a call's forces non-finite or beyond 1e30 N (Contract 2's check)
        for a in range(s):
            xs[a] = x[i, a]
        for a in range(3):
            y[a] = meas[i, _ATT + a]
            rates[a] = meas[i, _RATE + a]
        for a in range(6):
            u[a] = meas[i, act0 + a]
        for a in range(9):
            zi[a] = z[i, a]
        for a in range(3):
            di[a] = d[i, a]
        for j in range(n_sub):
            if with_law:
                _law(c, zi, y, u, di, start[i] and j == 0, rates, virtual, base)
                ss = 0.0
                for a in range(6):
                    ss += base[a] * base[a]
                if not flagged and not ss <= MAX_FORCE_SQ:  # NaN fails the comparison
                    flagged = True
                    for a in range(6):
                        base_out[i, a] = base[a]
            else:
                base[:] = 0.0
            for a in range(6):
                v = base[a] + r[i, a]
                u[a] = lim if v > lim else (-lim if v < -lim else v)
                # unilateral tyres: the road at which a lifted wheel's linear tyre carries
                # nothing (physics.tyre_contact.effective_road_m), from the wheel x[3 + a]
                v = road[i, 6 * j + a]
                if unilateral:
                    v = max(v, xs[N_BODY + a] - reach[i, a])
                zr[a] = v
            if j == n_sub - 1:
                break
            # x⁺ and the attitude reading: each input times its map row (contiguous columns)
            for a in range(s):
                xn[a] = 0.0
            for a in range(3):
                y[a] = 0.0
            for b in range(s):
                _axpy(wp, k, b, xs[b], xn, y, s)
            for b in range(6):
                _axpy(wp, k, ru + b, u[b], xn, y, s)
            for b in range(3):
                _axpy(wp, k, rw + b, w[i, b], xn, y, s)
            for b in range(6):
                _axpy(wp, k, rr + b, zr[b], xn, y, s)
            for a in range(s):
                xs[a] = xn[a]
        for a in range(9):
            z[i, a] = zi[a]
        for a in range(6):
            if not flagged:
                base_out[i, a] = base[a]
            if unilateral:
                fed[i, a] = zr[a]
        _last_step(wp, k, rows, xs, u, base, w[i], zr, tail[i], out[i])


@numba.njit(cache=True)
def run_loop(c: np.ndarray, z: np.ndarray, start: np.ndarray, d: np.ndarray,
             x: np.ndarray, meas: np.ndarray, r: np.ndarray, w: np.ndarray,
             road: np.ndarray, wp: np.ndarray, rows: np.ndarray, n_sub: int, lim: float,
             act0: int, tail: np.ndarray, base_out: np.ndarray, out: np.ndarray,
             with_law: bool, reach: np.ndarray, fed: np.ndarray) -> None:
    """Every truck i one control step: n_sub controller calls and plant steps.

    ``x`` (N, s) the plant state; ``meas`` (N, ·) the reading the first call reads
    (attitude, rates, applied forces from column ``act0``); ``r`` (N, 6) the residual [N];
    ``w`` (N, 3) the held jet input; ``road`` (N, 6·n_sub) the road at each plant step [m];
    ``tail`` (N, 7) [sig | 1] at the step's end; ``wp`` (K, n_in, n_out) the wide plant map
    of truck_env.core.fused (rows [x | u | base | w | road | sig | 1], ``rows`` = the first
    rows of u, w and road; columns [x⁺ | measurement | …]; K = 1 shared or K = N per
    truck); ``z`` (N, 9), ``start`` (N,) bool, ``d`` (N, 3) as :func:`_law` (``with_law``
    False: zero force, the passive suspension; ``c``, ``z``, ``d`` unused; a call whose forces
    are non-finite or beyond 1e30 N leaves them in ``base_out``, for the env's check). ``reach``
    (N, 6) the static tyre deflections δ0 [m] for unilateral tyres (each plant step fed the
    effective road, the last one's written to ``fed`` (N, 6)), or empty (bilateral). Writes
    each truck's output row (the map's row of the last plant step) to ``out`` and the last
    call's forces to ``base_out``; ``z`` is updated."""
    _run_range(0, x.shape[0], c, z, start, d, x, meas, r, w, road, wp, rows, n_sub, lim,
               act0, tail, base_out, out, with_law, reach, fed)


BLOCK = 256
"""Trucks per task of :func:`run_loop_parallel`."""
PARALLEL_FROM = 2 * BLOCK
"""Trucks from which callers take :func:`run_loop_parallel` (below, starting the threads
costs more than they save)."""


@numba.njit(cache=True, parallel=True)
def run_loop_parallel(c: np.ndarray, z: np.ndarray, start: np.ndarray, d: np.ndarray,
                      x: np.ndarray, meas: np.ndarray, r: np.ndarray, w: np.ndarray,
                      road: np.ndarray, wp: np.ndarray, rows: np.ndarray, n_sub: int,
                      lim: float, act0: int, tail: np.ndarray, base_out: np.ndarray,
                      out: np.ndarray, with_law: bool, reach: np.ndarray,
                      fed: np.ndarray) -> None:
    """:func:`run_loop` with blocks of :data:`BLOCK` trucks over numba's threads."""
    n = x.shape[0]
    for kb in numba.prange((n + BLOCK - 1) // BLOCK):
        _run_range(kb * BLOCK, min(n, (kb + 1) * BLOCK), c, z, start, d, x, meas, r, w,
                   road, wp, rows, n_sub, lim, act0, tail, base_out, out, with_law, reach,
                   fed)
