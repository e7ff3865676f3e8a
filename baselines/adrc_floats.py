"""The single-truck (n_envs = 1) backend of the ADRC family: eqs 31, 33–35 on Python floats.

For one truck numpy loses to plain Python (a numpy call costs ~1 µs, a float operation
~30 ns), and in CPython a loop over the three channels with per-channel constant tuples
spends more on the loop and the unpacking than on the arithmetic. So the step is written
out once per controller from the template below, per channel, with the gains as float
literals (``repr`` round-trips them exactly), zero matrix entries dropped, left/right wheel
pairs combined (a symmetric truck halves the products of B·U and T·S), linear fal (τ = 1)
reduced to the identity and the forces packed straight into the output buffer. It is
compiled once, at construction (the technique :mod:`dataclasses` uses for ``__init__``);
``step.source`` holds the code that runs.

The template is :func:`baselines.adrc.adrc_step` (eq 33 ESO, eq 35 law) and
:func:`baselines.adrc.observer_start`, with fal(e, τ, δ) = e·max(|e|, δ)^(τ−1) (eq 34);
tests check it against the batched backend (≤ 1e-12) and pinned reference outputs.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

import numpy as np

from truck_env.sensors import I_ACTUATOR, I_ATTITUDE, I_RATES

FloatStep = Callable[[list, list, float, float, float, bool, np.ndarray], np.ndarray]
"""step(meas_row, z, d0, d1, d2, start, out) -> out: writes the forces [N] into ``out``
(a C-contiguous float (1, 6) array) and updates the state list z = [z1, z2, z3 of heave,
the same of pitch, of roll] in place."""

_CHANNEL = """\
    e = z1_{i} - y{i}
{fal_eso}
    z1_{i} = z1_{i} + ({h!r}) * (z2_{i} - ({b1!r}) * e)
    z2_{i} = z2_{i} + ({h!r}) * (z3_{i} - ({b2!r}) * fe{plus_d} + sa{i})
    z3_{i} = z3_{i} - ({hb3!r}) * fe
{fal_pos}
{fal_rate}
    s{i} = ({nkp!r}) * f1 + ({nkd!r}) * f2 - (z3_{i}{plus_d})
"""
"""Eqs 33, 35 for channel i; the law's fal(−z) = −fal(z) (fal is odd) with −β' as gains."""


def _fal(out: str, arg: str, p: float, delta: float) -> str:
    """Source of ``out = fal(arg)``: arg·max(|arg|, δ)^p with p = τ − 1 (eq 34); inside the
    linear zone the slope δ^p is a literal (the same C ``pow`` as at run time, so the same
    bits), which saves the ~0.1 µs power in the common small-error case."""
    if p == 0.0:
        return f"    {out} = {arg}"
    return (f"    a = -{arg} if {arg} < 0.0 else {arg}\n"
            f"    {out} = {arg} * (a ** ({p!r}) if a > ({delta!r}) else ({delta ** p!r}))")


def _lincomb(coeffs: list[float], names: list[str]) -> str:
    """Source of Σ c·name: exact zeros dropped, equal coefficients factored (c·(a + b))."""
    groups: dict[float, list[str]] = {}
    for c, n in zip(map(float, coeffs), names, strict=True):
        if c != 0.0:
            groups.setdefault(c, []).append(n)
    terms = [f"({c!r}) * {ns[0]}" if len(ns) == 1 else f"({c!r}) * ({' + '.join(ns)})"
             for c, ns in groups.items()]
    return " + ".join(terms) or "0.0"


def _pairs(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left/right wheel pairs (wheels 2k, 2k+1): a·u_2k + b·u_2k+1 = ½(a+b)·(u_2k + u_2k+1)
    + ½(a−b)·(u_2k − u_2k+1); for a symmetric truck one half is exactly zero."""
    return (m[..., 0::2] + m[..., 1::2]) / 2.0, (m[..., 0::2] - m[..., 1::2]) / 2.0


def compile_float_step(b: np.ndarray, t: np.ndarray, constants: list[tuple], h: float,
                       jet_model: bool) -> FloatStep:
    """Build the float step for input matrix ``b`` (3×6), allocation ``t`` (6×3), step ``h``
    [s] and per-channel ``constants`` (β1, β2, β3, β1', β2', τ, δ, α1, δ1, α2, δ2)."""
    state = ", ".join(f"z1_{i}, z2_{i}, z3_{i}" for i in range(3))
    d = [f" + d{i}" if jet_model else "" for i in range(3)]
    lines = ["def step(v, zf, d0, d1, d2, start, out):",
             f"    u0, u1, u2, u3, u4, u5 = v[{I_ACTUATOR.start}:{I_ACTUATOR.stop}]",
             f"    y0, y1, y2 = v[{I_ATTITUDE.start}:{I_ATTITUDE.stop}]",
             "    p0, p1, p2 = u0 + u1, u2 + u3, u4 + u5",
             "    q0, q1, q2 = u0 - u1, u2 - u3, u4 - u5"]
    b_sum, b_diff = _pairs(b)
    pq = ["p0", "p1", "p2", "q0", "q1", "q2"]
    for i in range(3):  # S_applied = B·U (eq 31)
        lines.append(f"    sa{i} = {_lincomb([*b_sum[i].tolist(), *b_diff[i].tolist()], pq)}")
    lines += ["    if start:  # observer_start: z1 = y, z2 = rate, z3 + d = −S_applied",
              f"        r0, r1, r2 = v[{I_RATES.start}:{I_RATES.stop}]"]
    lines += [f"        z1_{i}, z2_{i}, z3_{i} = y{i}, r{i}, -(sa{i}{d[i]})" for i in range(3)]
    lines += ["    else:", f"        {state} = zf"]
    for i, (b1, b2, b3, kp, kd, tau, dlt, a1, d1, a2, d2) in enumerate(constants):
        lines.append(_CHANNEL.format(
            i=i, h=h, b1=b1, b2=b2, hb3=h * b3, nkp=-kp, nkd=-kd, plus_d=d[i],
            fal_eso=_fal("fe", "e", tau - 1.0, dlt), fal_pos=_fal("f1", f"z1_{i}", a1 - 1.0, d1),
            fal_rate=_fal("f2", f"z2_{i}", a2 - 1.0, d2)))
    lines.append(f"    zf[:] = ({state})")
    t_sum, t_diff = _pairs(t.T)  # U_2k = P_k + Q_k, U_2k+1 = P_k − Q_k  (U = T·S)
    forces, seen = [], {}
    for k in range(3):
        parts = []
        for name, m in ((f"pp{k}", t_sum[:, k]), (f"qq{k}", t_diff[:, k])):
            expr = _lincomb(m.tolist(), ["s0", "s1", "s2"])
            if expr not in seen:  # the same combination for several pairs: computed once
                seen[expr] = name
                lines.append(f"    {name} = {expr}")
            parts.append(seen[expr])
        forces += [f"{parts[0]} + {parts[1]}", f"{parts[0]} - {parts[1]}"]
    lines.append(f"    _pack6(out, 0, {', '.join(forces)})")
    lines.append("    return out")
    source = "\n".join(lines)
    namespace = {"_pack6": struct.Struct("6d").pack_into}
    exec(compile(source, "<baselines.adrc_floats step>", "exec"), namespace)
    step = namespace["step"]
    step.source = source  # for reading and debugging: the code that runs
    return step  # type: ignore[no-any-return]
