"""The single-truck (n_envs = 1) backend of the ADRC family: eqs 31, 33–35 on Python floats.

For one truck numpy loses to plain Python (a numpy call costs ~1 µs, a float operation
~30 ns). :func:`float_step` is the step written out once, per channel, on Python floats; its
constants (gains, the input and allocation matrices as left/right wheel-pair sums and
differences, the fal zone slopes) are one flat tuple made by :func:`float_constants` at
construction, so a controller holds only plain data and pickles.

It is :func:`baselines.adrc.adrc_step` (eq 33 ESO, eq 35 law) and
:func:`baselines.adrc.observer_start`, with fal(e, τ, δ) = e·max(|e|, δ)^(τ−1) (eq 34);
tests check it against the batched backend (≤ 1e-12) and pinned reference outputs.
"""

from __future__ import annotations

import struct

import numpy as np

from truck_env.sensors import I_ACTUATOR, I_ATTITUDE, I_RATES

_PACK6 = struct.Struct("6d").pack_into
"""Writes 6 floats into the (1, 6) output buffer in one call."""
_U0, _U1 = I_ACTUATOR.start, I_ACTUATOR.stop
_Y0, _Y1 = I_ATTITUDE.start, I_ATTITUDE.stop
_R0, _R1 = I_RATES.start, I_RATES.stop


def _pairs(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left/right wheel pairs (wheels 2k, 2k+1): a·u_2k + b·u_2k+1 = ½(a+b)·(u_2k + u_2k+1)
    + ½(a−b)·(u_2k − u_2k+1); for a symmetric truck one half is exactly zero."""
    return (m[..., 0::2] + m[..., 1::2]) / 2.0, (m[..., 0::2] - m[..., 1::2]) / 2.0


def float_constants(b: np.ndarray, t: np.ndarray, constants: list[tuple], h: float
                    ) -> tuple[float, ...]:
    """The flat constant tuple of :func:`float_step` for input matrix ``b`` (3×6), allocation
    ``t`` (6×3), step ``h`` [s] and per-channel ``constants`` (β1, β2, β3, β1', β2', τ, δ,
    α1, δ1, α2, δ2)."""
    b_sum, b_diff = _pairs(np.asarray(b, dtype=float))          # (3, 3) each
    t_sum, t_diff = _pairs(np.asarray(t, dtype=float).T)        # (3, 3): [channel, pair]
    out: list[float] = [float(h)]
    for i in range(3):
        out += [*b_sum[i].tolist(), *b_diff[i].tolist()]
    for b1, b2, b3, kp, kd, tau, dlt, a1, d1, a2, d2 in constants:
        # the law's fal(−z) = −fal(z) (fal is odd): −β' as gains; inside a fal's linear zone
        # the slope δ^p is precomputed (the same C pow as at run time, so the same bits)
        p, p1, p2 = tau - 1.0, a1 - 1.0, a2 - 1.0
        out += [float(b1), float(b2), float(h * b3), -float(kp), -float(kd),
                p, float(dlt), float(dlt) ** p, p1, float(d1), float(d1) ** p1,
                p2, float(d2), float(d2) ** p2]
    for k in range(3):
        out += [*t_sum[:, k].tolist(), *t_diff[:, k].tolist()]
    return tuple(out)


def _fal(e: float, p: float, delta: float, slope: float) -> float:
    """fal(e, τ, δ) = e·max(|e|, δ)^(τ−1) with p = τ − 1 and slope = δ^p (eq 34)."""
    if p == 0.0:
        return e
    a = -e if e < 0.0 else e
    return e * (a ** p if a > delta else slope)


def float_step(c: tuple, v: list, zf: list, d0: float, d1: float, d2: float, start: bool,
               out: np.ndarray) -> np.ndarray:
    """One call of the controller on the measurement row ``v`` (a list), with the known jet
    terms F_l·H per channel ``d0``, ``d1``, ``d2`` (0 without a jet model): writes the forces
    [N] into ``out`` (a C-contiguous float (1, 6) array) and updates the state list
    ``zf`` = [z1, z2, z3 of heave, the same of pitch, of roll] in place."""
    (bs00, bs01, bs02, bd00, bd01, bd02, bs10, bs11, bs12, bd10, bd11, bd12,
     bs20, bs21, bs22, bd20, bd21, bd22) = c[1:19]
    u0, u1, u2, u3, u4, u5 = v[_U0:_U1]
    y0, y1, y2 = v[_Y0:_Y1]
    p0, p1, p2 = u0 + u1, u2 + u3, u4 + u5
    q0, q1, q2 = u0 - u1, u2 - u3, u4 - u5
    # S_applied = B·U (eq 31)
    sa0 = bs00 * p0 + bs01 * p1 + bs02 * p2 + bd00 * q0 + bd01 * q1 + bd02 * q2
    sa1 = bs10 * p0 + bs11 * p1 + bs12 * p2 + bd10 * q0 + bd11 * q1 + bd12 * q2
    sa2 = bs20 * p0 + bs21 * p1 + bs22 * p2 + bd20 * q0 + bd21 * q1 + bd22 * q2
    if start:  # observer_start: z1 = y, z2 = rate, z3 + d = −S_applied
        r0, r1, r2 = v[_R0:_R1]
        zf[:] = (y0, r0, -(sa0 + d0), y1, r1, -(sa1 + d1), y2, r2, -(sa2 + d2))
    s0 = _channel(c, 19, zf, 0, y0, sa0, d0)
    s1 = _channel(c, 33, zf, 3, y1, sa1, d1)
    s2 = _channel(c, 47, zf, 6, y2, sa2, d2)
    # U = T·S per wheel pair: U_2k = P_k + Q_k, U_2k+1 = P_k − Q_k
    (ts00, ts01, ts02, td00, td01, td02, ts10, ts11, ts12, td10, td11, td12,
     ts20, ts21, ts22, td20, td21, td22) = c[61:79]
    pp0 = ts00 * s0 + ts01 * s1 + ts02 * s2
    qq0 = td00 * s0 + td01 * s1 + td02 * s2
    pp1 = ts10 * s0 + ts11 * s1 + ts12 * s2
    qq1 = td10 * s0 + td11 * s1 + td12 * s2
    pp2 = ts20 * s0 + ts21 * s1 + ts22 * s2
    qq2 = td20 * s0 + td21 * s1 + td22 * s2
    _PACK6(out, 0, pp0 + qq0, pp0 - qq0, pp1 + qq1, pp1 - qq1, pp2 + qq2, pp2 - qq2)
    return out


def _channel(c: tuple, k: int, zf: list, j: int, y: float, sa: float, d: float) -> float:
    """Eqs 33 and 35 for one channel (its constants c[k:k+14], its states zf[j:j+3]);
    returns the virtual control S [m/s², rad/s²]."""
    b1, b2, hb3, nkp, nkd, p, dlt, slope, p1, dl1, sl1, p2, dl2, sl2 = c[k:k + 14]
    h = c[0]
    z1, z2, z3 = zf[j], zf[j + 1], zf[j + 2]
    e = z1 - y
    fe = _fal(e, p, dlt, slope)
    z1 = z1 + h * (z2 - b1 * e)
    z2 = z2 + h * (z3 - b2 * fe + d + sa)
    z3 = z3 - hb3 * fe
    zf[j], zf[j + 1], zf[j + 2] = z1, z2, z3
    return nkp * _fal(z1, p1, dl1, sl1) + nkd * _fal(z2, p2, dl2, sl2) - (z3 + d)
