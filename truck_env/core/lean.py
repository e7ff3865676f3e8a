"""The core's large-N evaluation: a narrow product, the derived outputs by array operations.

At small N the per-call overhead dominates and one wide fused product
(:mod:`truck_env.core.fused`) that also yields the tyre loads, reward features and limit margins is
fastest. At large N the arithmetic dominates: most of those columns are copies or simple
affine functions of others, so the core multiplies only by the ``[x⁺ | linear measurement]``
columns of the same map and fills in the rest here with the same formulas (equal to the wide
product up to floating-point rounding; a test checks it).
"""

from __future__ import annotations

import math

import numpy as np

from ..physics.params import N_WHEELS
from ..physics.sensors import I_ROLL, I_STROKE, N_LINEAR
from .fused import Layout, OutputSpec

LEAN_MIN_ENVS = 128
"""From this many trucks on the core uses the narrow product (measured crossover, 2 cores)."""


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

    def complete(self, lean: np.ndarray, applied: np.ndarray, sig: np.ndarray,
                 road_last: np.ndarray, base: np.ndarray | None,
                 static_tyre: np.ndarray) -> np.ndarray:
        """(N, n_out) outputs; ``applied`` the applied forces [N], ``sig`` the pass-through
        signals, ``static_tyre`` (N, 6) or (6,) static tyre loads [N]."""
        lay, spec = self.lay, self.spec
        n = lean.shape[0]
        out = np.empty((n, lay.n_out))
        out[:, :self.width] = lean
        out[:, self.width:self.width + N_WHEELS] = applied
        out[:, self.width + N_WHEELS:lay.meas.stop] = sig
        tyre = out[:, lay.tyre]
        np.subtract(lean[:, 3:3 + N_WHEELS], road_last, out=tyre)  # z_w − z_r
        tyre *= -self.kt
        tyre += static_tyre
        out[:, lay.road_last] = road_last
        out[:, lay.base] = 0.0 if base is None else base
        meas = out[:, lay.meas]
        stroke = meas[:, I_STROKE]
        feat = out[:, lay.feat]
        feat[:, :3] = meas[:, :3]
        feat[:, 3:3 + N_WHEELS] = applied
        feat[:, 3 + N_WHEELS:] = stroke
        feat *= self.feat_scale
        lim = spec.limits
        stop, roll_max = spec.stop_limit_m, math.radians(lim.max_roll_deg)
        mg = out[:, lay.margin]
        w = N_WHEELS
        np.subtract(stroke, stop, out=mg[:, :w])
        np.subtract(-stop, stroke, out=mg[:, w:2 * w])
        np.subtract(lim.min_tyre_force_n, tyre, out=mg[:, 2 * w:3 * w])
        roll = meas[:, I_ROLL]
        mg[:, 3 * w] = roll - roll_max
        mg[:, 3 * w + 1] = -roll - roll_max
        left, right = tyre[:, 0::2].sum(axis=1), tyre[:, 1::2].sum(axis=1)
        total = lim.max_load_transfer_ratio * (left + right)
        mg[:, 3 * w + 2] = (left - right) - total
        mg[:, 3 * w + 3] = (right - left) - total
        return out
