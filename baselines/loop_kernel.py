"""A base controller in closed loop with the env's linear plant map, compiled (numba).

Contract 2's optional ``run_linear_loop`` (docs/architecture.md): the env hands over its
plant map of one plant step (the wide fused map of truck_env.core.fused, or from
LEAN_MIN_ENVS trucks on the narrow one) and the control step's inputs, and the controller
runs its n calls and the n plant steps in one compiled loop over the trucks, where the plain
interface costs n Python calls and n matrix products; the env gets each truck's output row
back. :func:`run_step` picks the loop: :func:`run_loop` (one truck after another) here, or
for many trucks that share one map the blocked loop of :mod:`baselines.loop_blocks` (the
same numbers). It serves the ADRC family (the law
:func:`baselines.loop_blocks._law_block`) and the passive suspension (zero force).

The law is :func:`baselines.adrc_floats.float_step` (eqs 31, 33–35 with fal; the same
constants and operation order; fal's square-root exponents as :func:`baselines.fal.fal`),
the observer start :func:`baselines.adrc.observer_start`. The readings are those of the
plain interface: the attitude as the map's measurement columns after each plant step, the
applied forces (no servo lag: the saturated command), the jet force and pose of the step's
start (held over the control step in the env's measurement), at a start the rates of the
reading it starts from.
"""

from __future__ import annotations

import numba
import numpy as np

from truck_env.core.checks import MAX_FORCE_SQ
from truck_env.physics.plant import N_BODY
from truck_env.physics.sensors import I_ATTITUDE, I_RATES

from .loop_blocks import _law_block, _start_block, run_blocks, run_blocks_parallel

_ATT = I_ATTITUDE.start
_RATE = I_RATES.start


@numba.njit(cache=True, inline="always")
def _axpy(wp: np.ndarray, k: int, row: int, v: float, xn: np.ndarray, y: np.ndarray,
          s: int) -> None:
    """xn += v·wp[k, row, :s] and y += v·wp[k, row, s + attitude] (one input's map row;
    indexed, not sliced: a view per row costs more than its arithmetic)."""
    for a in range(s):
        xn[a] += wp[k, row, a] * v
    for a in range(3):
        y[a, 0] += wp[k, row, s + _ATT + a] * v


@numba.njit(cache=True)
def _last_step(wp: np.ndarray, k: int, rows: np.ndarray, x: np.ndarray, u: np.ndarray,
               base: np.ndarray, w: np.ndarray, road: np.ndarray, tail: np.ndarray,
               out: np.ndarray) -> None:
    """out = [x | u | base | w | road | sig | 1] @ wp[k] (the plant map's whole row; the
    narrow map has no base and tail rows)."""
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
    # the law's arrays as columns of one truck (loop_blocks' layout, truck last)
    y = np.empty((3, 1))
    u = np.empty((6, 1))
    base = np.empty((6, 1))
    virtual = np.empty((3, 1))
    zi = np.empty((9, 1))
    di = np.empty((3, 1))
    zr = np.empty(6)
    for i in range(i0, i1):
        k = i if wp.shape[0] > 1 else 0
        flagged = False  # a call's forces non-finite or beyond 1e30 N (Contract 2's check)
        for a in range(s):
            xs[a] = x[i, a]
        for a in range(3):
            y[a, 0] = meas[i, _ATT + a]
        for a in range(6):
            u[a, 0] = meas[i, act0 + a]
        for a in range(9):
            zi[a, 0] = z[i, a]
        for a in range(3):
            di[a, 0] = d[i, a]
        if with_law and start[i]:  # observer_start: z1 = y, z2 = rate, z3 + d = −S_applied
            for ch in range(3):
                zi[3 * ch, 0] = y[ch, 0]
                zi[3 * ch + 1, 0] = meas[i, _RATE + ch]
            _start_block(c, zi, u, di, 0)
        for j in range(n_sub):
            if with_law:
                _law_block(1, c, zi, y, u, di, virtual, base)
                ss = 0.0
                for a in range(6):
                    ss += base[a, 0] * base[a, 0]
                if not flagged and not ss <= MAX_FORCE_SQ:  # NaN fails the comparison
                    flagged = True
                    for a in range(6):
                        base_out[i, a] = base[a, 0]
            else:
                base[:] = 0.0
            for a in range(6):
                v = base[a, 0] + r[i, a]
                u[a, 0] = lim if v > lim else (-lim if v < -lim else v)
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
                y[a, 0] = 0.0
            for b in range(s):
                _axpy(wp, k, b, xs[b], xn, y, s)
            for b in range(6):
                _axpy(wp, k, ru + b, u[b, 0], xn, y, s)
            for b in range(3):
                _axpy(wp, k, rw + b, w[i, b], xn, y, s)
            for b in range(6):
                _axpy(wp, k, rr + b, zr[b], xn, y, s)
            for a in range(s):
                xs[a] = xn[a]
        for a in range(9):
            z[i, a] = zi[a, 0]
        for a in range(6):
            if not flagged:
                base_out[i, a] = base[a, 0]
            if unilateral:
                fed[i, a] = zr[a]
        _last_step(wp, k, rows, xs, u[:, 0], base[:, 0], w[i], zr, tail[i], out[i])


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
    ``tail`` (N, 7) [sig | 1] at the step's end; ``wp`` (K, n_in, n_out) the plant map of
    truck_env.core.fused, wide (rows [x | u | base | w | road | sig | 1], columns
    [x⁺ | measurement | …]) or narrow (rows [x | u | w | road], columns [x⁺ | linear
    measurement]); ``rows`` = the first rows of u, w and road; K = 1 shared or K = N per
    truck); ``z`` (N, 9), ``start`` (N,) bool, ``d`` (N, 3) as loop_blocks._law_block (``with_law``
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


BLOCKS_FROM = 16
"""Trucks from which a shared map takes the blocked loop (loop_blocks; measured: at 8 trucks
the two are about even, at 64 the blocks 3x faster)."""


def run_step(c: np.ndarray, z: np.ndarray, start: np.ndarray, d: np.ndarray, x: np.ndarray,
             meas: np.ndarray, r: np.ndarray, w: np.ndarray, road: np.ndarray, wp: np.ndarray,
             rows: np.ndarray, n_sub: int, lim: float, act0: int, tail: np.ndarray,
             base_out: np.ndarray, out: np.ndarray, with_law: bool, reach: np.ndarray,
             fed: np.ndarray) -> None:
    """:func:`run_loop` (its arguments) by the fastest of the compiled loops for this many
    trucks and this map: blocks for a shared map from BLOCKS_FROM trucks on, threads from
    PARALLEL_FROM on (all give the same numbers)."""
    n = x.shape[0]
    if wp.shape[0] == 1 and n >= BLOCKS_FROM:
        kernel = run_blocks_parallel if n >= PARALLEL_FROM else run_blocks
    else:
        kernel = run_loop_parallel if n >= PARALLEL_FROM else run_loop
    kernel(c, z, start, d, x, meas, r, w, road, wp, rows, n_sub, lim, act0, tail, base_out,
           out, with_law, reach, fed)
