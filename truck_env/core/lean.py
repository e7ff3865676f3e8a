"""The core's large-N evaluation: a narrow product, the derived outputs in one compiled pass.

At small N the per-call overhead dominates and one wide fused product
(:mod:`truck_env.core.fused`) that also yields the tyre loads, reward features and limit margins is
fastest. At large N the arithmetic dominates: most of those columns are copies or simple
affine functions of others, so the core multiplies only by the ``[x⁺ | linear measurement]``
columns of the same map and fills in the rest here with the same formulas (equal to the wide
product up to floating-point rounding; a test checks it), one compiled loop over the trucks
(numba: the numpy version's ~25 passes over strided columns cost ~1.5–2.2 ms at N = 4096, the
loop 0.36–0.38 ms alone and up to ~1 ms inside a step, whose other arrays evict its inputs).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..physics.params import N_WHEELS
from ..physics.plant import N_BODY
from ..physics.sensors import I_ROLL, I_STROKE, N_LINEAR
from .fused import Layout, OutputSpec
from .parts import run_split

_STROKE0 = I_STROKE.start

LEAN_MIN_ENVS = 128
"""From this many trucks on the core uses the narrow product (measured crossover, 2 cores)."""


def narrow_maps(w_control: np.ndarray, w_plant: np.ndarray, lay_p: Layout, n_ctrl_rows: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """The [x⁺ | linear meas] columns of a control and a plant map (one truck's or a stack)
    and the rows they depend on: the control map's first ``n_ctrl_rows`` (the pass-through
    rows [sig | 1 | sig | 1] at the end of its input are zero there), the plant map's
    [x | u | w | road] (its [base] and [sig | 1] rows are zero there). Exact: the dropped
    rows are checked to be zero."""
    width = lay_p.s + N_LINEAR
    ctrl = w_control[..., :width]
    assert not ctrl[..., n_ctrl_rows:, :].any(), "narrow control map uses pass-through rows"
    plant = w_plant[..., :width]
    keep = np.r_[0:lay_p.base_in.start, lay_p.w.start:lay_p.road(0).stop]
    assert not np.delete(plant, keep, axis=-2).any(), "narrow plant map uses pass-through"
    return (np.ascontiguousarray(ctrl[..., :n_ctrl_rows, :]),
            np.ascontiguousarray(plant[..., keep, :]))


PRODUCT_ROWS = 64
"""Rows per whole block of :func:`narrow_product`'s parts: a multiple of OpenBLAS's row
unrolling, so that its edge rows (other kernels) are the same rows as in one product (a
split at row 4095 or 333 changed bits, at 1000 or 2048 not; measured)."""


def narrow_product(x: np.ndarray, a: np.ndarray, ext: np.ndarray, w: np.ndarray
                   ) -> np.ndarray:
    """``[x | a | ext] @ w`` (N, ·) for every truck, ``w`` one map shared by the trucks: in
    parts of whole blocks over threads (:func:`_product`; numpy's ``concatenate`` and
    ``matmul`` ran on one core: at N = 4096, 111 inputs, 1.29 ms in one part, 0.92 in two).
    The parts give the bits of one part; numba's BLAS is scipy's OpenBLAS, numpy's its own,
    equal here with the env's one BLAS thread, elsewhere perhaps not in the last bits."""
    n = x.shape[0]
    inp = np.empty((n, x.shape[1] + a.shape[1] + ext.shape[1]))
    out = np.empty((n, w.shape[1]))
    run_split(_product, n, x, np.asarray(a, dtype=float), ext, w, inp, out,
              block=PRODUCT_ROWS)
    return out


@numba.njit(cache=True, nogil=True)
def _product(i0: int, i1: int, x: np.ndarray, a: np.ndarray, ext: np.ndarray, w: np.ndarray,
             inp: np.ndarray, out: np.ndarray) -> None:
    """Rows i0 … i1−1 of :func:`narrow_product`: ``inp`` = [x | a | ext], then one BLAS
    product (parts start at multiples of :data:`PRODUCT_ROWS`)."""
    s, na = x.shape[1], a.shape[1]
    for i in range(i0, i1):
        for c in range(s):
            inp[i, c] = x[i, c]
        for c in range(na):
            inp[i, s + c] = a[i, c]
        for c in range(ext.shape[1]):
            inp[i, s + na + c] = ext[i, c]
    np.dot(inp[i0:i1], w, out[i0:i1])


class LeanCompleter:
    """Builds the full output row layout of :class:`truck_env.core.fused.Layout` from the narrow
    product ``[x⁺ | linear measurement]``."""

    def __init__(self, lay: Layout, spec: OutputSpec, kt: np.ndarray) -> None:
        self.lay, self.spec = lay, spec
        r = spec.reward
        self.kt = np.asarray(kt, dtype=float)
        self.feat_scale = np.concatenate([
            [1.0 / r.heave_ref_m, 1.0 / math.radians(r.pitch_ref_deg),
             1.0 / math.radians(r.roll_ref_deg)],
            np.full(N_WHEELS, 1.0 / spec.force_limit_n),
            np.full(N_WHEELS, 1.0 / spec.stroke_limit_m)])
        self.width = lay.s + N_LINEAR
        lim = spec.limits
        self.consts = np.array([spec.stop_limit_m, math.radians(lim.max_roll_deg),
                                lim.min_tyre_force_n, lim.max_load_transfer_ratio])
        self.cols = np.array([self.width, lay.meas.start, lay.tyre.start, lay.road_last.start,
                              lay.base.start, lay.feat.start, lay.margin.start],
                             dtype=np.int64)

    def complete(self, lean: np.ndarray, applied: np.ndarray, sig: np.ndarray,
                 road_last: np.ndarray, base: np.ndarray | None,
                 static_tyre: np.ndarray) -> np.ndarray:
        """(N, n_out) outputs; ``applied`` the applied forces [N], ``sig`` the pass-through
        signals, ``static_tyre`` (N, 6) or (6,) static tyre loads [N]; one compiled pass over
        the trucks (:func:`_complete`; in parts over threads from many trucks on)."""
        out = np.empty((lean.shape[0], self.lay.n_out))
        run_split(_complete, lean.shape[0], lean, applied, sig, road_last,
                  _NO_BASE if base is None else base, np.atleast_2d(static_tyre), self.kt,
                  self.feat_scale, self.consts, self.cols, out)
        return out


_NO_BASE = np.zeros((0, N_WHEELS))
"""``base`` of :func:`_complete` without a base controller (numba takes no None)."""


@numba.njit(cache=True, nogil=True)
def _complete(i0: int, i1: int, lean: np.ndarray, applied: np.ndarray, sig: np.ndarray,
              road_last: np.ndarray, base: np.ndarray, static_tyre: np.ndarray,
              kt: np.ndarray, feat_scale: np.ndarray, consts: np.ndarray, cols: np.ndarray,
              out: np.ndarray) -> None:
    """LeanCompleter.complete for trucks i0 … i1−1 (in parts over threads from
    parts.PARALLEL_FROM trucks on): ``cols`` = [width, meas, tyre, road_last,
    base, feat, margin] column starts in ``out``, ``consts`` = [stop [m], max roll [rad],
    min tyre force [N], max load transfer ratio]; ``base`` (0, 6) for zero, ``static_tyre``
    (1, 6) shared or (N, 6)."""
    width, c_meas, c_tyre, c_road, c_base, c_feat, c_mg = (cols[0], cols[1], cols[2],
                                                            cols[3], cols[4], cols[5], cols[6])
    stop, roll_max, min_tyre, ratio = consts[0], consts[1], consts[2], consts[3]
    n_sig = sig.shape[1]
    c_stroke = c_meas + _STROKE0
    w = N_WHEELS
    for i in range(i0, i1):
        o = out[i]
        for a in range(width):
            o[a] = lean[i, a]
        for a in range(w):
            o[width + a] = applied[i, a]
        for a in range(n_sig):
            o[width + w + a] = sig[i, a]
        k = i if static_tyre.shape[0] > 1 else 0
        left = 0.0
        right = 0.0
        for a in range(w):
            tyre = (lean[i, N_BODY + a] - road_last[i, a]) * -kt[a] + static_tyre[k, a]  # z_w−z_r
            o[c_tyre + a] = tyre
            o[c_road + a] = road_last[i, a]
            o[c_base + a] = base[i, a] if base.shape[0] > 0 else 0.0
            if a % 2 == 0:
                left += tyre
            else:
                right += tyre
        for a in range(3):
            o[c_feat + a] = o[c_meas + a] * feat_scale[a]
        for a in range(w):
            stroke = o[c_stroke + a]
            o[c_feat + 3 + a] = applied[i, a] * feat_scale[3 + a]
            o[c_feat + 3 + w + a] = stroke * feat_scale[3 + w + a]
            o[c_mg + a] = stroke - stop
            o[c_mg + w + a] = -stop - stroke
            o[c_mg + 2 * w + a] = min_tyre - o[c_tyre + a]
        roll = o[c_meas + I_ROLL]
        o[c_mg + 3 * w] = roll - roll_max
        o[c_mg + 3 * w + 1] = -roll - roll_max
        total = ratio * (left + right)
        o[c_mg + 3 * w + 2] = (left - right) - total
        o[c_mg + 3 * w + 3] = (right - left) - total
