"""A compiled control step (numba), the candidate kernel of issue 15, for measurement.

One call advances N trucks one control step of n plant steps: at every plant step the MADRC
law of :mod:`baselines.adrc_floats` (eqs 31, 33–35, with its fal; same operation order),
the residual added and saturated, and the exact ZOH plant step ``x⁺ = Ad x + Bd [U, z_r, w]``
(``adt``, ``bdt``: Adᵀ and Bdᵀ, C-contiguous); at the end the numpy core's output row
(:mod:`truck_env.core.fused`: state, measurement, tyre loads, road, base force, reward
features, limit margins) and the reward terms. Without a base controller the action is the
force. The road under the wheels at every plant step is the env's precomputed chunk
(:mod:`truck_env.core.refill`): read from 150 MB of per-truck grids inside the step, its
cache misses cost 3x the rest of the step at N = 4096 (measured; the refill reads each
truck's cells for a whole chunk at once).

Two loops over the same per-truck arithmetic: :data:`steps_serial`, one truck after another
(N = 1: no thread start), and :data:`steps_blocked`, blocks of :data:`BLOCK` trucks over
numba's threads with the plant step over the block's trucks in the innermost loop.

Scope of the prototype (what :mod:`experiments.bench_kernel` checks against the env): the
default configuration (no servo lag, exact sensors, bilateral tyres, a pose held over the
control step, the observer already started). It is a measurement, not a path of the env:
the env does not import it.
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError as exc:  # pragma: no cover - depends on the optional extra
    raise ImportError("experiments.kernel_proto needs numba: pip install -e '.[jit]'") from exc

from truck_env.physics.sensors import I_ROLL, I_STROKE

_STROKE0 = I_STROKE.start
"""First stroke entry of the measurement (a compile-time constant of the kernel)."""
_OPTS = {"cache": False, "fastmath": False, "error_model": "numpy"}


@numba.njit(inline="always", **_OPTS)
def _madrc(c: np.ndarray, z: np.ndarray, y0: float, y1: float, y2: float,
           u: np.ndarray, d: np.ndarray, out: np.ndarray) -> None:
    """One MADRC call (baselines.adrc_floats.float_step, same operation order): state ``z``
    (9: z1, z2, z3 per channel heave, pitch, roll) updated in place, forces [N] into ``out``.
    ``c``: the 81 constants of float_constants flattened; ``u`` applied forces [N]; ``d`` the
    known jet terms F_l·H (3)."""
    p0, p1, p2 = u[0] + u[1], u[2] + u[3], u[4] + u[5]
    q0, q1, q2 = u[0] - u[1], u[2] - u[3], u[4] - u[5]
    s = np.empty(3)
    ys = (y0, y1, y2)
    for ch in range(3):
        b = 6 * ch
        sa = (c[b] * p0 + c[b + 1] * p1 + c[b + 2] * p2 + c[b + 3] * q0 + c[b + 4] * q1
              + c[b + 5] * q2)
        k = 18 + 15 * ch
        h, b1, b2, hb3, nkp, nkd = c[k], c[k + 1], c[k + 2], c[k + 3], c[k + 4], c[k + 5]
        p, dlt, slope = c[k + 6], c[k + 7], c[k + 8]
        pa, da, sla, pb, db, slb = c[k + 9], c[k + 10], c[k + 11], c[k + 12], c[k + 13], \
            c[k + 14]
        z1, z2, z3 = z[3 * ch], z[3 * ch + 1], z[3 * ch + 2]
        e = z1 - ys[ch]
        a = abs(e)
        fe = e if p == 0.0 else e * (a ** p if a > dlt else slope)
        z1 = z1 + h * (z2 - b1 * e)
        z2 = z2 + h * (z3 - b2 * fe + d[ch] + sa)
        z3 = z3 - hb3 * fe
        a = abs(z1)
        f1 = z1 if pa == 0.0 else z1 * (a ** pa if a > da else sla)
        a = abs(z2)
        f2 = z2 if pb == 0.0 else z2 * (a ** pb if a > db else slb)
        s[ch] = nkp * f1 + nkd * f2 - (z3 + d[ch])
        z[3 * ch], z[3 * ch + 1], z[3 * ch + 2] = z1, z2, z3
    t = 63
    for k in range(3):
        pp = c[t + 6 * k] * s[0] + c[t + 6 * k + 1] * s[1] + c[t + 6 * k + 2] * s[2]
        qq = c[t + 6 * k + 3] * s[0] + c[t + 6 * k + 4] * s[1] + c[t + 6 * k + 5] * s[2]
        out[2 * k] = pp + qq
        out[2 * k + 1] = pp - qq


@numba.njit(**_OPTS)
def _truck(i: int, with_base: bool, x0: np.ndarray, z0: np.ndarray, u0: np.ndarray,
           r: np.ndarray, w: np.ndarray, d: np.ndarray, sig: np.ndarray, road_in: np.ndarray,
           adt: np.ndarray,
           bdt: np.ndarray, cm: np.ndarray, dm: np.ndarray, consts: np.ndarray,
           out_spec: np.ndarray, static: np.ndarray, kt: np.ndarray, agg: np.ndarray,
           n_sub: int, lim: float, out: np.ndarray, z_out: np.ndarray,
           terms: np.ndarray) -> None:
    """Truck i: n_sub plant steps, then its output row and reward terms."""
    s = adt.shape[0]
    x = x0[i].copy()
    xn = np.empty(s)
    z = z0[i].copy()
    u = u0[i].copy()
    base = np.zeros(6)
    road = np.empty(6)
    inp = np.empty(15)
    for j in range(n_sub):
        if with_base:
            _madrc(consts, z, x[0], x[1], x[2], u, d[i], base)
        for m in range(6):
            v = base[m] + r[i, m]
            u[m] = min(max(v, -lim), lim)
            road[m] = road_in[i, 6 * j + m]
        inp[:6] = u
        inp[6:12] = road
        inp[12:] = w[i]
        # x⁺ = Adᵀ-rows times x, then Bdᵀ-rows times the inputs: column sweeps (axpy) over
        # contiguous rows, which LLVM vectorises; a dot product per state would not be
        xn[:] = 0.0
        for b in range(s):
            xb = x[b]
            for a in range(s):
                xn[a] += adt[b, a] * xb
        for b in range(15):
            ib = inp[b]
            for a in range(s):
                xn[a] += bdt[b, a] * ib
        x[:] = xn
    _row(x, inp, u, base, road, sig[i], cm, dm, out_spec, static[i], kt, agg, out[i],
         terms[i])
    z_out[i] = z


@numba.njit(**_OPTS)
def _block(i0: int, i1: int, with_base: bool, x0: np.ndarray, z0: np.ndarray,
           u0: np.ndarray, r: np.ndarray, w: np.ndarray, d: np.ndarray, sig: np.ndarray,
           road_in: np.ndarray, adt: np.ndarray, bdt: np.ndarray, cm: np.ndarray, dm: np.ndarray,
           consts: np.ndarray, out_spec: np.ndarray, static: np.ndarray, kt: np.ndarray,
           agg: np.ndarray, n_sub: int, lim: float, out: np.ndarray, z_out: np.ndarray,
           terms: np.ndarray) -> None:
    """Trucks i0 … i1−1 as :func:`_truck`, with the plant step over the block's trucks in
    the innermost loop (structure of arrays): one coefficient times a contiguous row of
    trucks, which vectorises the way a batched matrix product does."""
    s, nb = adt.shape[0], i1 - i0
    x = np.empty((s, nb))
    xn = np.empty((s, nb))
    inp = np.empty((15, nb))
    z = z0[i0:i1].copy()
    u = u0[i0:i1].copy()
    base = np.zeros((nb, 6))
    road = np.empty((nb, 6))
    for c in range(nb):
        x[:, c] = x0[i0 + c]
    for j in range(n_sub):
        for c in range(nb):
            i = i0 + c
            if with_base:
                _madrc(consts, z[c], x[0, c], x[1, c], x[2, c], u[c], d[i], base[c])
            for m in range(6):
                u[c, m] = min(max(base[c, m] + r[i, m], -lim), lim)
                road[c, m] = road_in[i, 6 * j + m]
                inp[m, c] = u[c, m]
                inp[6 + m, c] = road[c, m]
            for m in range(3):
                inp[12 + m, c] = w[i, m]
        for a in range(s):
            row = xn[a]
            row[:] = 0.0
            for b in range(s):
                cf = adt[b, a]
                xb = x[b]
                for c in range(nb):
                    row[c] += cf * xb[c]
            for b in range(15):
                cf = bdt[b, a]
                ib = inp[b]
                for c in range(nb):
                    row[c] += cf * ib[c]
        x, xn = xn, x
    for c in range(nb):
        i = i0 + c
        _row(x[:, c].copy(), inp[:, c].copy(), u[c], base[c], road[c], sig[i], cm, dm,
             out_spec, static[i], kt, agg, out[i], terms[i])
        z_out[i] = z[c]


@numba.njit(**_OPTS)
def _row(x: np.ndarray, inp: np.ndarray, u: np.ndarray, base: np.ndarray, road: np.ndarray,
         sig: np.ndarray, cm: np.ndarray, dm: np.ndarray, spec: np.ndarray,
         static: np.ndarray, kt: np.ndarray, agg: np.ndarray, row: np.ndarray,
         terms: np.ndarray) -> None:
    """The output row of truck_env.core.fused.Layout (no lag): [x⁺ | meas | tyre | road |
    base | feat | margin], as lean.LeanCompleter.complete; ``spec`` = [1/heave_ref,
    1/pitch_ref, 1/roll_ref, 1/force_limit, 1/stroke_limit, stop, roll_max, min load, load
    transfer ratio]."""
    s = x.shape[0]
    n_lin = cm.shape[0]
    row[:s] = x
    for a in range(n_lin):
        acc = 0.0
        for b in range(s):
            acc += cm[a, b] * x[b]
        for b in range(15):
            acc += dm[a, b] * inp[b]
        row[s + a] = acc
    m0 = s + n_lin
    row[m0:m0 + 6] = u
    row[m0 + 6:m0 + 12] = sig
    t0 = m0 + 12
    for m in range(6):  # tyre load static − k_t (z_w − z_r); z_w is x[3 + m]
        row[t0 + m] = static[m] - kt[m] * (x[3 + m] - road[m])
    row[t0 + 6:t0 + 12] = road
    row[t0 + 12:t0 + 18] = base
    f0 = t0 + 18
    stroke0 = s + _STROKE0
    for a in range(3):
        row[f0 + a] = x[a] * spec[a]
    for m in range(6):
        row[f0 + 3 + m] = u[m] * spec[3]
        row[f0 + 9 + m] = row[stroke0 + m] * spec[4]
    g0 = f0 + 15
    stop, roll_max, min_load, ratio = spec[5], spec[6], spec[7], spec[8]
    left = 0.0
    right = 0.0
    for m in range(6):
        st = row[stroke0 + m]
        row[g0 + m] = st - stop
        row[g0 + 6 + m] = -stop - st
        row[g0 + 12 + m] = min_load - row[t0 + m]
        if m % 2 == 0:
            left += row[t0 + m]
        else:
            right += row[t0 + m]
    roll = row[s + I_ROLL]
    row[g0 + 18] = roll - roll_max
    row[g0 + 19] = -roll - roll_max
    total = ratio * (left + right)
    row[g0 + 20] = (left - right) - total
    row[g0 + 21] = (right - left) - total
    for k in range(agg.shape[1]):
        acc = 0.0
        for a in range(agg.shape[0]):
            fa = row[f0 + a]
            acc += fa * fa * agg[a, k]
        terms[k] = acc


def _steps(with_base: bool, x0: np.ndarray, z0: np.ndarray, u0: np.ndarray, r: np.ndarray,
           w: np.ndarray, d: np.ndarray, sig: np.ndarray, road_in: np.ndarray,
           adt: np.ndarray,
           bdt: np.ndarray, cm: np.ndarray, dm: np.ndarray, consts: np.ndarray,
           spec: np.ndarray, static: np.ndarray, kt: np.ndarray, agg: np.ndarray,
           n_sub: int, lim: float, out: np.ndarray, z_out: np.ndarray,
           terms: np.ndarray) -> None:
    """All trucks one control step (arguments as :func:`_truck`, per truck along axis 0)."""
    for i in numba.prange(x0.shape[0]):
        _truck(i, with_base, x0, z0, u0, r, w, d, sig, road_in, adt, bdt,
               cm, dm, consts, spec, static, kt, agg, n_sub, lim, out, z_out, terms)


BLOCK = 64
"""Trucks per block of :func:`_steps_blocked`."""


def _steps_blocked(with_base: bool, x0: np.ndarray, z0: np.ndarray, u0: np.ndarray,
                   r: np.ndarray, w: np.ndarray, d: np.ndarray, sig: np.ndarray,
                   road_in: np.ndarray, adt: np.ndarray, bdt: np.ndarray, cm: np.ndarray,
                   dm: np.ndarray, consts: np.ndarray, spec: np.ndarray,
                   static: np.ndarray, kt: np.ndarray, agg: np.ndarray, n_sub: int,
                   lim: float, out: np.ndarray, z_out: np.ndarray,
                   terms: np.ndarray) -> None:
    """All trucks one control step in blocks of BLOCK trucks (:func:`_block`)."""
    n = x0.shape[0]
    for kb in numba.prange((n + BLOCK - 1) // BLOCK):
        i0 = kb * BLOCK
        _block(i0, min(n, i0 + BLOCK), with_base, x0, z0, u0, r, w, d, sig, road_in, adt,
               bdt, cm, dm, consts, spec, static, kt, agg, n_sub, lim, out, z_out, terms)


steps_serial = numba.njit(**_OPTS)(_steps)
"""The control step, trucks one after another (N = 1: no thread start)."""
steps_blocked = numba.njit(parallel=True, **_OPTS)(_steps_blocked)
"""The control step in blocks of trucks over numba's threads."""


def _road_chunk(c: np.ndarray, pat: np.ndarray, base_idx: np.ndarray, data: np.ndarray,
                out: np.ndarray) -> None:
    """The chunk's road inputs, as refill.RoadBank.plant_grid computes them (same
    operations, so the same bits): ``out[k, i, q]`` = the grid of truck i linearly
    interpolated at fractional index ``c[k, i] + pat[i, q]``; ``base_idx[i, q]`` the flat
    index of sample q's track start in ``data``. A truck's steps one after another: its
    few grid cells stay in cache."""
    m, n = c.shape
    nq = pat.shape[1]
    for i in numba.prange(n):
        for k in range(m):
            ck = c[k, i]
            for q in range(nq):
                u = ck + pat[i, q]
                j = int(u)  # u >= 0: truncation = floor
                f = u - j
                p = base_idx[i, q] + j
                out[k, i, q] = data[p] * (1.0 - f) + f * data[p + 1]


road_chunk = numba.njit(parallel=True, **_OPTS)(_road_chunk)
"""The chunk's road under the wheels for all trucks, over numba's threads."""
