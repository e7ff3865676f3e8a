"""The oracle's cost: the minimum of J + λ·F over force-limited sequences, by reweighted LQ.

J = Σ_c RMS_c / P_c (P_c the passive RMS) is a sum of norms of affine functions of the force
sequence, hence convex, and so is the force RMS F. The oracle minimises Φ = J + λ·F (λ the
force price [1/kN]) over |u| ≤ ū: a convex problem whose minimiser is the point of the
J-against-F Pareto front where its slope is −λ. It is solved by majorisation-minimisation
(iteratively reweighted least squares): with ρ ≤ (ρ²/ρ̄ + ρ̄)/2 at the current RMS ρ̄, each
iteration is the quadratic problem of :func:`baselines.oracle_solver.solve_box_lq` with
q_c = 1/(2 P_c ρ̄_c n_samples), r = λ/(2 F̄ n_strut-steps) — the weights that make the LQ
stationarity condition that of Φ once ρ̄, F̄ are those of the solution. The reweighting is
accelerated (Anderson) and safeguarded (the lowest-Φ feasible iterate is kept); the result
carries the gradient of Φ as a certificate (:attr:`OracleSolution.kkt_residual`). The
attitude RMS are over the sampled states x_every, x_2every, …; F over every plant step.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from .oracle_solver import (
    N_BODY,
    LQSolution,
    cost_gradient,
    simulate_open_loop,
    solve_box_lq,
    update_active,
)

N_TO_KN = 1e-3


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


def _zero_if_optimal(a: np.ndarray, b: np.ndarray, d: np.ndarray, x0: np.ndarray,
                     den: np.ndarray, price: float, every: int, sizes: tuple[int, int]
                     ) -> OracleSolution | None:
    """The zero-force solution if it minimises Φ, else None. F is a norm, not smooth at 0:
    u = 0 is optimal iff ‖∇J(0)‖ ≤ λ/√(strut-steps) (the subgradient condition), i.e. when
    the price exceeds the front's slope at zero force (there reweighting would crawl
    towards F → 0 and its force weight diverge)."""
    t_steps, nu = d.shape[0], b.shape[1]
    u = np.zeros((t_steps, nu))
    x = simulate_open_loop(a, b, d, x0, u)
    rms, _, j, phi = episode_cost(x, u, den, price, every)
    if np.any(rms > 0):
        if np.any(rms == 0):  # a norm at its kink: leave it to the iteration
            return None
        grad = cost_gradient(a, b, x, u, 1.0 / (den * rms * sizes[0]), 0.0, every)
        if float(np.sqrt(np.sum(grad * grad))) * math.sqrt(sizes[1]) > price:
            return None
    return OracleSolution(u=u, x=x, k_phases=np.zeros((every, nu, a.shape[0])),
                          active=np.zeros((t_steps, nu), dtype=np.int8), rms=rms,
                          force_rms_n=0.0, cost_j=j, phi=phi, iterations=0,
                          kkt_residual=0.0, sign_violations=0, solve_s=0.0)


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
    zero = _zero_if_optimal(a, b, d, x0, den, price, every, sizes)
    if zero is not None:
        return replace(zero, solve_s=time.perf_counter() - t0)
    # floors: a zero disturbance gives ρ = F = 0 (and then u = 0 whatever the weights);
    # ceilings: keep an extrapolated iterate finite
    floor = np.log(np.r_[1e-12 * den, 1e-9 * u_max])
    ceiling = np.log(np.r_[1e3 * den, 10.0 * u_max])
    if warm is not None and warm.u.shape == (d.shape[0], nu) and \
            warm.force_rms_n > 1e-6 * u_max:  # (not from the zero-force corner)
        y = np.log(np.r_[warm.rms, warm.force_rms_n])
        act = warm.active.copy()
    else:
        y = np.log(np.r_[den, 0.1 * u_max])
        act = np.zeros((d.shape[0], nu), dtype=np.int8)
    y = np.clip(y, floor, ceiling)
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
        y = np.clip(_anderson(ys, gs), floor, ceiling)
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
