"""Compiled pieces of a step, one output row at a time (numba).

At N = 1 a numpy call costs ~1 µs, more than its arithmetic: the single env's step
(:mod:`truck_env.core.sim_one`) runs the fold's product of one row with its precomputed
exogenous part, the reward terms with the limit check, and the observation's scaled reading
as one compiled call each. The batched step (:meth:`truck_env.core.sim.TruckSim.step`) runs
the last two over its rows in one pass (:func:`finish_rows`): numpy's strided passes over the
columns cost ~0.37 ms on one core at N = 4096, the pass 0.28 ms over two threads (0.45 on
one: the reading's divisions bound both). Both paths so give the same reward bits.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..physics.params import N_WHEELS


@numba.njit(cache=True)
def fold_row(x: np.ndarray, s: int, a: np.ndarray, w_xa: np.ndarray,
             pre: np.ndarray) -> np.ndarray:
    """``[x[:s] | a] @ w_xa + pre``: a fresh (n_cols,) row, the control map's outputs of one
    truck for the state ``x[:s]`` and the action ``a`` (6,), its exogenous part ``pre``
    (n_cols,) multiplied out in advance (:meth:`truck_env.core.sim_one.OneTruck.prefold`)."""
    n_cols = w_xa.shape[1]
    full = np.zeros(n_cols)
    for b in range(s):  # over a contiguous map row: vector instructions
        xb = x[b]
        for c in range(n_cols):
            full[c] += w_xa[b, c] * xb
    for b in range(N_WHEELS):
        ab = np.float64(a[b])
        for c in range(n_cols):
            full[c] += w_xa[s + b, c] * ab
    for c in range(n_cols):
        full[c] += pre[c]
    return full


@numba.njit(cache=True)
def fold_step(x: np.ndarray, s: int, a: np.ndarray, w_xa: np.ndarray, pre: np.ndarray,
              n_out: int, f0: int, neg_w: np.ndarray, m0: int, terms: np.ndarray,
              obs: np.ndarray) -> tuple[np.ndarray, float]:
    """The single env's folded step in one call: :func:`fold_row`'s row (n_out outputs, then
    the scaled reading the map folds in), :func:`row_terms` of its outputs into ``terms``,
    and the reading into ``obs`` (float32, its first entries); returns (row, top)."""
    full = fold_row(x, s, a, w_xa, pre)
    top = row_terms(full[:n_out], f0, neg_w, m0, terms)
    for c in range(full.shape[0] - n_out):
        obs[c] = full[n_out + c]
    return full, top


@numba.njit(cache=True)
def row_terms(row: np.ndarray, f0: int, neg_w: np.ndarray, m0: int,
              terms: np.ndarray) -> float:
    """The reward's terms of one output row into ``terms`` (6,) [heave, pitch, roll, effort,
    stroke | reward] (:mod:`truck_env.core.reward`: the squares of the 15 features, fused.N_FEAT,
    from column f0, the means over the struts, the reward = Σ ``neg_w`` · term); returns
    the largest limit margin, columns m0 to the row's end (< 0 while every limit holds; NaN
    if one is NaN)."""
    h, p, r = row[f0], row[f0 + 1], row[f0 + 2]
    effort, stroke = 0.0, 0.0
    for i in range(N_WHEELS):
        u, st = row[f0 + 3 + i], row[f0 + 3 + N_WHEELS + i]
        effort += u * u
        stroke += st * st
    terms[0], terms[1], terms[2] = h * h, p * p, r * r
    terms[3], terms[4] = effort / N_WHEELS, stroke / N_WHEELS
    n_terms = neg_w.shape[0]
    reward = 0.0
    for k in range(n_terms):
        reward += neg_w[k] * terms[k]
    terms[n_terms] = reward
    top = -np.inf
    for c in range(m0, row.shape[0]):
        v = row[c]
        if v != v:  # NaN: a non-finite state (the caller raises)
            return v
        top = max(top, v)
    return top


@numba.njit(cache=True)
def scaled_obs(row: np.ndarray, m0: int, meas_scale: np.ndarray, obs: np.ndarray,
               b0: int, lim: float) -> None:
    """The observation's reading and base force from one output row: ``obs[:n] = row[m0:m0+n]
    / meas_scale`` (n = len(meas_scale)) and, if ``obs`` is longer, the next 6 entries
    ``row[b0:b0+6] / lim`` (the base force over the force limit [N]); the batched path's
    divisions, the same bits."""
    n = meas_scale.shape[0]
    for a in range(n):
        obs[a] = row[m0 + a] / meas_scale[a]
    if obs.shape[0] > n:
        for a in range(N_WHEELS):
            obs[n + a] = row[b0 + a] / lim


@numba.njit(cache=True, nogil=True)
def finish_rows(i0: int, i1: int, out: np.ndarray, f0: int, neg_w: np.ndarray, m0: int,
                terms: np.ndarray, top: np.ndarray, meas0: int, meas_scale: np.ndarray,
                obs: np.ndarray, b0: int, lim: float) -> None:
    """The batched step's tail for trucks i0 … i1−1 (``truck_env.core.parts.run_split``):
    :func:`row_terms` of each output row into ``terms`` (N, 6) and its largest margin into
    ``top`` (N,), NaN where the reward is not finite; :func:`scaled_obs` of the row into
    ``obs`` (N, ·) unless ``obs`` has no columns (the reading comes from the sensors)."""
    n_terms = terms.shape[1]
    for i in range(i0, i1):
        row = out[i]
        t = row_terms(row, f0, neg_w, m0, terms[i])
        top[i] = t if math.isfinite(terms[i, n_terms - 1]) else np.nan
        if obs.shape[1] > 0:
            scaled_obs(row, meas0, meas_scale, obs[i], b0, lim)
