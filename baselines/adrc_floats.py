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

from truck_env.physics.sensors import I_ACTUATOR, I_ATTITUDE, I_RATES

N_PAIR_TERMS = 18
"""Constants of a 3×6 matrix as wheel-pair sums and differences (B first, T last)."""
N_CHANNEL_TERMS = 15
"""Constants per channel (h, β1, β2, h·β3, −β1', −β2', and the three fal's p, δ, δ^p)."""
N_FLOAT_CONSTANTS = 2 * N_PAIR_TERMS + 3 * N_CHANNEL_TERMS
"""All of :func:`float_constants`, flattened (the compiled loop's ``c``, 81)."""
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
                    ) -> tuple[tuple[float, ...], ...]:
    """The constants of :func:`float_step` for input matrix ``b`` (3×6), allocation ``t``
    (6×3), step ``h`` [s] and per-channel ``constants`` (β1, β2, β3, β1', β2', τ, δ, α1, δ1,
    α2, δ2): (B as pair sums and differences (18), heave, pitch, roll (15 each), T as pair
    sums and differences (18))."""
    b_sum, b_diff = _pairs(np.asarray(b, dtype=float))          # (3, 3): [channel, pair]
    t_sum, t_diff = _pairs(np.asarray(t, dtype=float).T)        # (3, 3): [channel, pair]
    b_part = tuple(x for i in range(3) for x in (*b_sum[i].tolist(), *b_diff[i].tolist()))
    channels = []
    for b1, b2, b3, kp, kd, tau, dlt, a1, d1, a2, d2 in constants:
        # the law's fal(−z) = −fal(z) (fal is odd): −β' as gains; inside a fal's linear zone
        # the slope δ^p is precomputed (the same C pow as at run time, so the same bits)
        p, p1, p2 = tau - 1.0, a1 - 1.0, a2 - 1.0
        channels.append((float(h), float(b1), float(b2), float(h * b3), -float(kp),
                         -float(kd), p, float(dlt), float(dlt) ** p, p1, float(d1),
                         float(d1) ** p1, p2, float(d2), float(d2) ** p2))
    t_part = tuple(x for k in range(3) for x in (*t_sum[:, k].tolist(), *t_diff[:, k].tolist()))
    return (b_part, *channels, t_part)


def float_step(c: tuple, v: list, zf: list, d0: float, d1: float, d2: float, start: bool,
               out: np.ndarray) -> np.ndarray:
    """One call of the controller on the measurement row ``v`` (a list), with the known jet
    terms F_l·H per channel ``d0``, ``d1``, ``d2`` (0 without a jet model): writes the forces
    [N] into ``out`` (a C-contiguous float (1, 6) array) and updates the state list
    ``zf`` = [z1, z2, z3 of heave, the same of pitch, of roll] in place.

    Eqs 33 (ESO) and 35 (law) per channel are written out three times rather than looped or
    called: at ~5 µs a call, a function call or a loop per channel would cost a fifth more.
    fal(e) = e·max(|e|, δ)^p (p = τ − 1, eq 34) is inlined the same way: the identity for
    p = 0, else the power outside the linear zone and the precomputed slope inside it.
    """
    b_part, ch0, ch1, ch2, t_part = c
    (bs00, bs01, bs02, bd00, bd01, bd02, bs10, bs11, bs12, bd10, bd11, bd12,
     bs20, bs21, bs22, bd20, bd21, bd22) = b_part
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
    z10, z20, z30, z11, z21, z31, z12, z22, z32 = zf

    # heave
    h, b1, b2, hb3, nkp, nkd, p, dlt, slope, pa, da, sla, pb, db, slb = ch0
    e = z10 - y0
    a = -e if e < 0.0 else e
    fe = e if p == 0.0 else e * (a ** p if a > dlt else slope)
    z10 = z10 + h * (z20 - b1 * e)
    z20 = z20 + h * (z30 - b2 * fe + d0 + sa0)
    z30 = z30 - hb3 * fe
    a = -z10 if z10 < 0.0 else z10
    f1 = z10 if pa == 0.0 else z10 * (a ** pa if a > da else sla)
    a = -z20 if z20 < 0.0 else z20
    f2 = z20 if pb == 0.0 else z20 * (a ** pb if a > db else slb)
    s0 = nkp * f1 + nkd * f2 - (z30 + d0)

    # pitch
    h, b1, b2, hb3, nkp, nkd, p, dlt, slope, pa, da, sla, pb, db, slb = ch1
    e = z11 - y1
    a = -e if e < 0.0 else e
    fe = e if p == 0.0 else e * (a ** p if a > dlt else slope)
    z11 = z11 + h * (z21 - b1 * e)
    z21 = z21 + h * (z31 - b2 * fe + d1 + sa1)
    z31 = z31 - hb3 * fe
    a = -z11 if z11 < 0.0 else z11
    f1 = z11 if pa == 0.0 else z11 * (a ** pa if a > da else sla)
    a = -z21 if z21 < 0.0 else z21
    f2 = z21 if pb == 0.0 else z21 * (a ** pb if a > db else slb)
    s1 = nkp * f1 + nkd * f2 - (z31 + d1)

    # roll
    h, b1, b2, hb3, nkp, nkd, p, dlt, slope, pa, da, sla, pb, db, slb = ch2
    e = z12 - y2
    a = -e if e < 0.0 else e
    fe = e if p == 0.0 else e * (a ** p if a > dlt else slope)
    z12 = z12 + h * (z22 - b1 * e)
    z22 = z22 + h * (z32 - b2 * fe + d2 + sa2)
    z32 = z32 - hb3 * fe
    a = -z12 if z12 < 0.0 else z12
    f1 = z12 if pa == 0.0 else z12 * (a ** pa if a > da else sla)
    a = -z22 if z22 < 0.0 else z22
    f2 = z22 if pb == 0.0 else z22 * (a ** pb if a > db else slb)
    s2 = nkp * f1 + nkd * f2 - (z32 + d2)

    zf[:] = (z10, z20, z30, z11, z21, z31, z12, z22, z32)
    # U = T·S per wheel pair: U_2k = P_k + Q_k, U_2k+1 = P_k − Q_k
    (ts00, ts01, ts02, td00, td01, td02, ts10, ts11, ts12, td10, td11, td12,
     ts20, ts21, ts22, td20, td21, td22) = t_part
    pp0 = ts00 * s0 + ts01 * s1 + ts02 * s2
    qq0 = td00 * s0 + td01 * s1 + td02 * s2
    pp1 = ts10 * s0 + ts11 * s1 + ts12 * s2
    qq1 = td10 * s0 + td11 * s1 + td12 * s2
    pp2 = ts20 * s0 + ts21 * s1 + ts22 * s2
    qq2 = td20 * s0 + td21 * s1 + td22 * s2
    _PACK6(out, 0, pp0 + qq0, pp0 - qq0, pp1 + qq1, pp1 - qq1, pp2 + qq2, pp2 - qq2)
    return out
