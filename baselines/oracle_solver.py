"""The oracle's numerical core: finite-horizon LQ with a known disturbance and bounded forces.

Plant (exact ZOH at the plant step, :func:`truck_env.physics.plant.discretise`), steps m = 0 … T−1::

    x_{m+1} = A x_m + B u_m + d_m,      d_m = B_r z_r[m] + B_w w[m]   (known in advance)
    |u_{m,i}| ≤ ū                                                      (the strut limit)

**The quadratic problem** (:func:`solve_box_lq`): minimise
``Σ_{j=1..T} x_jᵀ Q x_j + r Σ_m |u_m|²`` with Q = diag(q_heave, q_pitch, q_roll, 0, …). Without
active bounds this is the Riccati backward pass plus the backward pass of the known
disturbance (s_m = A_clᵀ (S d_m + s_{m+1})); the bounds are handled by a primal-dual active
set (Hintermüller, Ito & Kunisch 2002): fixed inputs at their bound enter the Riccati pass as
part of the disturbance, the multipliers come from the adjoint ν_j = Q x_j + Aᵀ ν_{j+1}.
The Riccati matrix converges within ~1–4 s of horizon; from then on (and away from active
bounds) the stationary gains are reused, which is exact to the detection tolerance. With
``every`` > 1 the state cost sits on x_j, j ≡ 0 (mod every) only (the env's control-step
samples) and the stationary solution is periodic with that period.

:mod:`baselines.oracle_cost` iterates these solves to the minimum of the attitude cost J.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

N_BODY = 3  # heave, pitch, roll: the first three states

STATIONARY_TOL = 1e-12
"""Relative max-abs change of the Riccati matrix below which it is taken as stationary."""


@dataclass(frozen=True)
class LQSolution:
    """One box-constrained LQ solve: forces u (T, 6) [N], states x (T+1, 18), the active set
    (T, 6) int8 (+1 at +ū, −1 at −ū, 0 free), half the cost gradient g = r u + Bᵀν (T, 6),
    and the stationary gains (every, 6, 18) of the periodic Riccati solution, by phase
    m mod every."""

    u: np.ndarray
    x: np.ndarray
    active: np.ndarray
    grad: np.ndarray
    k_phases: np.ndarray


def _spd_solve(g: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """g⁻¹ rhs for a symmetric positive definite g (LAPACK posv: ~4× cheaper per call than
    numpy's general solve on 6×6, which matters over thousands of Riccati steps)."""
    _, x, info = lapack.dposv(g, rhs)
    if info != 0:  # not positive definite to rounding: the general solver
        return np.linalg.solve(g, rhs)
    return x


@dataclass
class _Phases:
    """Per phase (step index mod ``every``) of the periodic stationary Riccati solution:
    S = Q_m + P_{m+1}, L = G⁻¹Bᵀ, A_cl, K and P_m."""

    s: list[np.ndarray]
    l: list[np.ndarray]
    acl: list[np.ndarray]
    k: list[np.ndarray]
    p: list[np.ndarray]


def _backward(a: np.ndarray, b: np.ndarray, d: np.ndarray, q: np.ndarray, r: float,
              active: np.ndarray, u_max: float, every: int
              ) -> tuple[dict[int, np.ndarray], np.ndarray, np.ndarray, _Phases | None]:
    """Riccati and disturbance backward passes with the state cost on x_j, j ≡ 0 (mod
    ``every``). Returns the gains K_m of the steps computed one by one ({m: (6, 18)}), the
    feedforward kff (T, 6) with u_m = −K_m x_m − kff_m (an input at a bound: zero gain row,
    kff = ∓ū), a (T,) bool of the steps that use the periodic stationary gains, and those."""
    n, nu = b.shape
    t_steps = d.shape[0]
    q_mat = np.zeros((n, n))
    q_mat[np.arange(N_BODY), np.arange(N_BODY)] = q
    r_eye = r * np.eye(nu)
    a_t, b_t = a.T.copy(), b.T.copy()
    weighted = ((np.arange(t_steps) + 1) % every == 0).tolist()  # x_{m+1} is a sample
    any_act = active.any(axis=1)
    # last step at or below m with an active bound (−1 if none): where a stationary stretch ends
    prev_active = np.maximum.accumulate(np.where(any_act, np.arange(t_steps), -1))
    any_act = any_act.tolist()
    gains: dict[int, np.ndarray] = {}
    kff = np.empty((t_steps, nu))
    on_stat = np.zeros(t_steps, dtype=bool)
    p, s = np.zeros((n, n)), np.zeros(n)
    ring: list[tuple[np.ndarray, ...] | None] = [None] * every  # last step of each phase
    stat: _Phases | None = None
    n_conv, stationary = 0, False
    m = t_steps - 1
    while m >= 0:
        if stationary and not any_act[m]:
            assert stat is not None
            lo = int(prev_active[m]) + 1
            steps = np.arange(lo, m + 1)
            phase = steps % every
            sd = np.empty((steps.size, n))
            for f in range(every):
                sel = phase == f
                sd[sel] = d[steps[sel]] @ stat.s[f].T
            acl_t = [stat.acl[f].T for f in range(every)]
            vs = np.empty_like(sd)
            for i in range(steps.size - 1, -1, -1):  # v_m = S d_m + s_{m+1}, s_m = A_clᵀ v_m
                v = vs[i] = sd[i] + s
                s = acl_t[phase[i]] @ v
            for f in range(every):
                sel = phase == f
                kff[steps[sel]] = vs[sel] @ stat.l[f].T
            on_stat[lo:m + 1] = True
            m = lo - 1
            continue
        if stationary:  # an active step after a stationary stretch: resume from P_{m+1}
            assert stat is not None
            p, stationary, n_conv = stat.p[(m + 1) % every], False, 0
        sm = p + q_mat if weighted[m] else p
        if not any_act[m]:  # all inputs free: the common step, kept lean
            v = sm @ d[m] + s
            sb = sm @ b
            sol = _spd_solve(r_eye + b_t @ sb, np.hstack([sb.T @ a, b_t]))
            k_full, l_full = sol[:, :n], sol[:, n:]
            kff[m] = l_full @ v
            acl = a - b @ k_full
        else:
            act = active[m]
            free = act == 0
            v = sm @ (d[m] + b[:, ~free] @ (u_max * act[~free])) + s
            k_full, l_full = np.zeros((nu, n)), np.zeros((nu, n))
            kff[m] = -u_max * act.astype(float)
            acl = a
            if free.any():
                bf = b[:, free]
                sb = sm @ bf
                sol = _spd_solve(r * np.eye(bf.shape[1]) + bf.T @ sb,
                                 np.hstack([sb.T @ a, bf.T]))
                k_full[free], l_full[free] = sol[:, :n], sol[:, n:]
                kff[m, free] = l_full[free] @ v
                acl = a - bf @ sol[:, :n]
        p_new = a_t @ (sm @ acl)
        p_new += p_new.T
        p_new *= 0.5
        s = acl.T @ v
        gains[m] = k_full
        f = m % every
        if any_act[m]:
            n_conv, ring[f] = 0, None
        else:
            # periodic convergence: P_m against P_{m+every} (or the known stationary P)
            ref = ring[f][4] if stat is None and ring[f] is not None else (
                stat.p[f] if stat is not None else None)
            scale = float(np.max(np.abs(p_new)))
            close = ref is not None and scale > 0 and float(
                np.max(np.abs(p_new - ref))) <= STATIONARY_TOL * scale
            n_conv = n_conv + 1 if close else 0
            ring[f] = (sm, l_full, acl, k_full, p_new)
            if n_conv >= every:
                if stat is None:
                    parts = [ring[g] for g in range(every)]
                    stat = _Phases(*([pt[i] for pt in parts] for i in range(5)))  # type: ignore[index]
                stationary = True
        p = p_new
        m -= 1
    return gains, kff, on_stat, stat


def _forward(a: np.ndarray, b: np.ndarray, d: np.ndarray, x0: np.ndarray,
             gains: dict[int, np.ndarray], kff: np.ndarray, on_stat: np.ndarray,
             stat: _Phases | None, every: int) -> tuple[np.ndarray, np.ndarray]:
    """x_{m+1} = (A − B K_m) x_m + (d_m − B kff_m); then u_m = −K_m x_m − kff_m."""
    t_steps = d.shape[0]
    acl: list[np.ndarray] = [a] * t_steps
    if stat is not None:
        for m in np.flatnonzero(on_stat).tolist():
            acl[m] = stat.acl[m % every]
    for m, k in gains.items():
        acl[m] = a - b @ k
    e = d - kff @ b.T
    xs = np.empty((t_steps + 1, a.shape[0]))
    x = xs[0] = x0
    for m in range(t_steps):
        x = xs[m + 1] = acl[m] @ x + e[m]
    us = -kff.copy()
    if stat is not None:
        steps = np.flatnonzero(on_stat)
        for f in range(every):
            sel = steps[steps % every == f]
            us[sel] -= xs[sel] @ stat.k[f].T
    for m, k in gains.items():
        us[m] -= k @ xs[m]
    return xs, us


def cost_gradient(a: np.ndarray, b: np.ndarray, xs: np.ndarray, us: np.ndarray,
                  q: np.ndarray, r: float, every: int = 1) -> np.ndarray:
    """Half the gradient of Σ_{j ≡ 0 mod every} x_jᵀQx_j + r Σ|u_m|² with respect to u
    (T, 6), by the adjoint ν_j = Q_j x_j + Aᵀ ν_{j+1} (ν_{T+1} = 0): g_m = r u_m + Bᵀ ν_{m+1}."""
    t_steps = us.shape[0]
    qx = np.zeros((t_steps, a.shape[0]))
    rows = np.arange(every - 1, t_steps, every)  # step m whose x_{m+1} is a sample
    qx[rows, :N_BODY] = q * xs[rows + 1, :N_BODY]
    nu_adj = np.empty_like(qx)
    v = np.zeros(a.shape[0])
    at = a.T
    for j in range(t_steps - 1, -1, -1):
        v = nu_adj[j] = qx[j] + at @ v
    return r * us + nu_adj @ b


def solve_box_lq(a: np.ndarray, b: np.ndarray, d: np.ndarray, x0: np.ndarray,
                 q: np.ndarray, r: float, u_max: float, active: np.ndarray | None = None,
                 every: int = 1) -> LQSolution:
    """One LQ solve with the inputs in ``active`` (T, 6) fixed at their bound (default none),
    the state cost on x_j for j ≡ 0 (mod ``every``)."""
    t_steps, nu = d.shape[0], b.shape[1]
    act = np.zeros((t_steps, nu), dtype=np.int8) if active is None else active
    gains, kff, on_stat, stat = _backward(a, b, d, q, r, act, u_max, every)
    xs, us = _forward(a, b, d, x0, gains, kff, on_stat, stat, every)
    if stat is not None:
        k_phases = np.stack(stat.k)
    else:  # horizon too short for the Riccati matrix to converge: the first steps' gains
        k_phases = np.stack([gains[min(m, t_steps - 1)] for m in range(every)])
    return LQSolution(u=us, x=xs, active=act, grad=cost_gradient(a, b, xs, us, q, r, every),
                      k_phases=k_phases)


def update_active(sol: LQSolution, u_max: float) -> np.ndarray:
    """Primal-dual active-set update: free inputs beyond a bound become active; active ones
    whose multiplier −g has the wrong sign (the cost would fall moving inwards) become free."""
    act, u, g = sol.active, sol.u, sol.grad
    new = np.zeros_like(act)
    new[(act == 0) & (u > u_max)] = 1
    new[(act == 0) & (u < -u_max)] = -1
    new[(act == 1) & (g <= 0.0)] = 1  # at +ū: optimal while increasing u would lower the cost
    new[(act == -1) & (g >= 0.0)] = -1
    return new


def simulate_open_loop(a: np.ndarray, b: np.ndarray, d: np.ndarray, x0: np.ndarray,
                       us: np.ndarray) -> np.ndarray:
    """States (T+1, 18) under the force sequence us (T, 6) [N]."""
    xs = np.empty((d.shape[0] + 1, a.shape[0]))
    x = xs[0] = x0
    drive = d + us @ b.T
    for m in range(d.shape[0]):
        x = xs[m + 1] = a @ x + drive[m]
    return xs
