"""The oracle's numerical core: finite-horizon LQ with a known disturbance and bounded forces,
iterated so that its optimum minimises the attitude cost J (a sum of RMS ratios).

Plant (exact ZOH at the plant step, :func:`truck_env.plant.discretise`), steps m = 0 … T−1::

    x_{m+1} = A x_m + B u_m + d_m,      d_m = B_r z_r[m] + B_w w[m]   (known in advance)
    |u_{m,i}| ≤ ū                                                      (the strut limit)

**The quadratic problem** (:func:`solve_box_lq`): minimise
``Σ_{j=1..T} x_jᵀ Q x_j + r Σ_m |u_m|²`` with Q = diag(q_heave, q_pitch, q_roll, 0, …). Without
active bounds this is the Riccati backward pass plus the backward pass of the known
disturbance (s_m = A_clᵀ (S d_m + s_{m+1})); the bounds are handled by a primal-dual active
set (Hintermüller, Ito & Kunisch 2002): fixed inputs at their bound enter the Riccati pass as
part of the disturbance, the multipliers come from the adjoint ν_j = Q x_j + Aᵀ ν_{j+1}.
The Riccati matrix converges within ~1–4 s of horizon; from then on (and away from active
bounds) the stationary gains are reused, which is exact to the detection tolerance.

**The cost J** (:func:`solve_oracle`): J = Σ_c RMS_c / P_c (P_c the passive RMS) is a sum of
norms of affine functions of the force sequence, hence convex, and so is the force RMS F.
The oracle minimises Φ = J + λ·F (λ the force price [1/kN]) over the box: a convex problem
whose minimiser is the point of the J-against-F Pareto front where its slope is −λ.
It is solved by majorisation-minimisation (iteratively reweighted least squares): with
ρ ≤ (ρ²/ρ̄ + ρ̄)/2 at the current RMS ρ̄, each iteration is the quadratic problem above with
q_c = 1/(2 P_c ρ̄_c), r = λ/(2 F̄·6) (per strut and step) — the weights that make the LQ
stationarity condition equal to that of Φ once ρ̄, F̄ are those of the solution. The result
carries the gradient of Φ as a certificate (:attr:`OracleSolution.kkt_residual`).
RMS here are over plant steps (x_1 … x_T; u_0 … u_{T−1}, all six struts).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

N_BODY = 3  # heave, pitch, roll: the first three states
N_TO_KN = 1e-3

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


@dataclass(frozen=True)
class OracleSolution:
    """The minimiser of Φ = J + λ F over bounded forces on one episode.

    ``rms``: heave, pitch, roll RMS over the sampled states [m, rad, rad]; ``force_rms_n`` over
    every plant step and strut. ``kkt_residual``: max |∂Φ/∂u| over the free inputs divided by
    the largest of its two terms, the force and the attitude part (0 at the exact optimum);
    ``sign_violations``: inputs at a bound whose
    multiplier has the wrong sign (0 at the optimum)."""

    u: np.ndarray
    x: np.ndarray
    k_phases: np.ndarray
    active: np.ndarray
    rms: np.ndarray
    force_rms_n: float
    cost_j: float
    phi: float
    iterations: int
    kkt_residual: float
    sign_violations: int
    solve_s: float

    @property
    def n_active(self) -> int:
        """Strut-steps at the force limit."""
        return int(np.count_nonzero(self.active))

    @property
    def peak_force_n(self) -> float:
        return float(np.max(np.abs(self.u)))


def episode_cost(xs: np.ndarray, us: np.ndarray, denominators: np.ndarray,
                 price_per_n: float, every: int = 1
                 ) -> tuple[np.ndarray, float, float, float]:
    """(RMS of heave, pitch, roll over x_every, x_2every, …, force RMS over all steps [N],
    J = Σ RMS/P, Φ = J + price·F)."""
    rms = np.sqrt(np.mean(xs[every::every, :N_BODY] ** 2, axis=0))
    f = float(np.sqrt(np.mean(us * us)))
    j = float(np.sum(rms / denominators))
    return rms, f, j, j + price_per_n * f


def simulate_open_loop(a: np.ndarray, b: np.ndarray, d: np.ndarray, x0: np.ndarray,
                       us: np.ndarray) -> np.ndarray:
    """States (T+1, 18) under the force sequence us (T, 6) [N]."""
    xs = np.empty((d.shape[0] + 1, a.shape[0]))
    x = xs[0] = x0
    drive = d + us @ b.T
    for m in range(d.shape[0]):
        x = xs[m + 1] = a @ x + drive[m]
    return xs


def _weights(den: np.ndarray, y: np.ndarray, price: float, n_samples: int, n_force: int
             ) -> tuple[np.ndarray, float]:
    """IRLS weights at the RMS values exp(y) = (ρ_heave, ρ_pitch, ρ_roll, F) on the sums
    Σ x_c² (over ``n_samples`` states) and Σ u² (over ``n_force`` strut-steps):
    q_c = 1/(2 P_c ρ_c n_samples), r = λ/(2 F n_force)."""
    rms = np.exp(y)
    q = 1.0 / (2.0 * den * rms[:N_BODY] * n_samples)
    return q, price / (2.0 * rms[N_BODY] * n_force)


def _log_rms(rms: np.ndarray, force_rms_n: float, floor: np.ndarray) -> np.ndarray:
    """log(ρ_heave, ρ_pitch, ρ_roll, F), floored (the reweighting's variables)."""
    return np.log(np.maximum(np.r_[rms, force_rms_n], np.exp(floor)))


ANDERSON_MEMORY = 3
"""Past iterates the Anderson acceleration of the reweighting combines."""


def _anderson(ys: list[np.ndarray], gs: list[np.ndarray]) -> np.ndarray:
    """Anderson (type II) step for the fixed point y = G(y) from the iterates ys and their
    images gs (Walker & Ni 2011): the plain step G(y) is slow (contraction ≈ 0.9 per
    iteration) where an RMS is elastic in its weight, e.g. roll under a high force price."""
    f = np.array([g - y for y, g in zip(ys, gs, strict=True)])
    if len(ys) < 2:
        return gs[-1]
    df, dg = np.diff(f, axis=0).T, np.diff(np.array(gs), axis=0).T
    gamma = np.linalg.lstsq(df, f[-1], rcond=None)[0]
    return gs[-1] - dg @ gamma


def solve_oracle(a: np.ndarray, b: np.ndarray, d: np.ndarray, x0: np.ndarray,
                 denominators: np.ndarray, force_price_per_kn: float, u_max: float, *,
                 every: int = 1, max_iterations: int = 200, tolerance: float = 1e-6,
                 warm: OracleSolution | None = None) -> OracleSolution:
    """Minimise Φ = Σ_c RMS_c/P_c + λ·F[kN] over forces |u| ≤ ``u_max`` [N] (module
    docstring), the attitude RMS over the states x_j with j ≡ 0 (mod ``every``).

    ``denominators`` P_c (3,) [m, rad, rad] > 0. Stops when the active set is unchanged and
    the RMS values the weights were built from match those of their solution to
    ``tolerance`` (relative); returns the iterate of lowest Φ. ``warm``: the solution of a
    neighbouring problem (same horizon) to start from."""
    t0 = time.perf_counter()
    den = np.asarray(denominators, dtype=float)
    if den.shape != (N_BODY,) or not np.all(np.isfinite(den)) or np.any(den <= 0):
        raise ValueError(f"denominators = {denominators!r} must be 3 finite numbers > 0 "
                         "(passive RMS of heave [m], pitch [rad], roll [rad])")
    if not (math.isfinite(force_price_per_kn) and force_price_per_kn > 0):
        raise ValueError(f"force_price_per_kn = {force_price_per_kn!r} is outside the allowed "
                         "range (0, inf) 1/kN")
    if not (math.isfinite(u_max) and u_max > 0):
        raise ValueError(f"u_max = {u_max!r} is outside the allowed range (0, inf) N")
    price = force_price_per_kn * N_TO_KN  # per N
    nu = b.shape[1]
    sizes = (d.shape[0] // every, d.shape[0] * nu)  # attitude samples, strut-steps
    if sizes[0] < 1:
        raise ValueError(f"every = {every!r} exceeds the horizon of {d.shape[0]} steps")
    # floors: a zero disturbance gives ρ = F = 0 (and then u = 0 whatever the weights)
    floor = np.log(np.r_[1e-12 * den, 1e-9 * u_max])
    if warm is not None and warm.u.shape == (d.shape[0], nu):
        y = np.log(np.r_[warm.rms, warm.force_rms_n])
        act = warm.active.copy()
    else:
        y = np.log(np.r_[den, 0.1 * u_max])
        act = np.zeros((d.shape[0], nu), dtype=np.int8)
    y = np.maximum(y, floor)
    ys: list[np.ndarray] = []
    gs: list[np.ndarray] = []
    best: tuple[float, LQSolution, np.ndarray, float, np.ndarray] | None = None
    for it in range(1, max_iterations + 1):  # noqa: B007  (reported below)
        q, r = _weights(den, y, price, *sizes)
        scale = float(q.max())  # the solution is invariant to a common scale
        sol = solve_box_lq(a, b, d, x0, q / scale, r / scale, u_max, act, every)
        rho, f_bar, j, phi = episode_cost(sol.x, sol.u, den, price, every)
        g = _log_rms(rho, f_bar, floor)
        new_act = update_active(sol, u_max)
        same = np.array_equal(new_act, act)
        feasible = float(np.max(np.abs(sol.u))) <= u_max * (1.0 + 1e-9)
        if feasible and (best is None or phi <= best[0]):
            best = (phi, sol, rho, f_bar, g)
        if same and np.max(np.abs(g - y)) <= tolerance:
            break
        if not same:  # a new active set changes the map: start the acceleration afresh
            act, ys, gs, y = new_act, [], [], g
            continue
        if best is None or phi > best[0]:  # uphill (or infeasible): plain step from the best
            if best is None:
                ys, gs, y = [], [], g
                continue
            ys, gs, y = [], [], best[4]
            continue
        ys, gs = [*ys, y][-ANDERSON_MEMORY - 1:], [*gs, g][-ANDERSON_MEMORY - 1:]
        y = np.maximum(_anderson(ys, gs), floor)
    if best is None:  # only reachable with max_iterations too small for one feasible iterate
        raise RuntimeError(f"solve_oracle: no iterate within the force limit after {it} "
                           "iterations; raise max_iterations")
    phi, sol, rho, f_bar, _ = best
    j = phi - price * f_bar
    # certificate: the gradient of Φ itself at the returned solution (its own RMS)
    q, r = _weights(den, _log_rms(rho, f_bar, floor), price, *sizes)
    grad = cost_gradient(a, b, sol.x, sol.u, q, r, every)
    size = max(float(np.max(np.abs(r * sol.u))), float(np.max(np.abs(grad - r * sol.u))))
    free = sol.active == 0
    kkt = float(np.max(np.abs(grad[free]), initial=0.0) / size) if size > 0 else 0.0
    wrong = int(np.count_nonzero((sol.active == 1) & (grad > 0))
                + np.count_nonzero((sol.active == -1) & (grad < 0)))
    return OracleSolution(u=sol.u, x=sol.x, k_phases=sol.k_phases, active=sol.active,
                          rms=rho, force_rms_n=f_bar, cost_j=j, phi=phi, iterations=it,
                          kkt_residual=kkt, sign_violations=wrong,
                          solve_s=time.perf_counter() - t0)
