"""LQR with integral action on heave/pitch/roll, optionally with static jet feedforward.

Designed on the physics core's linear model (:func:`truck_env.physics.plant.state_space` at the
nominal pose), discretised exactly at the controller's step ``dt_s``, augmented with the
integrals of heave, pitch and roll (a constant jet moment would otherwise leave a steady
attitude error), and solved as a discrete LQR (Bryson weights, :class:`LQRGains`).

State estimate (no hidden simulator state is read): the wheels are not measured directly,
but the stroke sensors measure ``s = G·[Z, θ, φ] − z_w`` (plant ``stroke_map``), so with the
IMU's attitude and rates the full state follows algebraically::

    z_w = G·[Z, θ, φ] − s,        ż_w = G·[Ż, θ̇, φ̇] − ṡ

This reconstruction is exact for the sensors of :mod:`truck_env.physics.sensors` (noise-free); with
noisy sensors it is the static part of an observer and a Kalman filter would replace it.

Anti-windup: conditional integration, the integrators hold while a desired force exceeds the
actuator limit (otherwise, levelling the static jet offset at the start of an episode winds
them up and the roll overshoots by ~45 %).

Jet feedforward (``lqr_ff``): the actuator forces that hold the body at zero attitude in the
static solution under the measured generalised jet force w = F_l·arms(pose), i.e. the
minimum-norm U with ``−(Gᵀ + K_bw K_ww⁻¹) U = w`` (wheel rows of K q = EᵀU + P w solved for
z_w with q_body = 0). Integral action then only removes what the feedforward misses.
"""

from __future__ import annotations

from functools import partial

import numpy as np
from scipy.linalg import solve_discrete_are

from truck_env.physics.params import N_WHEELS, BoomParams, TruckParams
from truck_env.physics.plant import (
    N_BODY,
    N_DOF,
    N_STATE,
    discretise,
    hinge_kinematics,
    stiffness_matrix,
)
from truck_env.physics.sensors import (
    I_ACTUATOR,
    I_ATTITUDE,
    I_JET_FORCE,
    I_POSE,
    I_RATES,
    I_STROKE,
    I_STROKE_RATE,
    N_MEAS,
)
from truck_env.physics.spray import BoomPose, jet_lever_arms

from .base import Controller, PoseCache, matmul_rows
from .gains import LQRGains
from .loop_kernel import LAW_LQR, N_HELD, N_Z, lqr_constants, run_law_loop


def state_reconstruction(params: TruckParams) -> np.ndarray:
    """R (N_MEAS × 18): plant state x = meas @ R from attitude, rates, strokes, stroke rates."""
    g = hinge_kinematics(params)
    r = np.zeros((N_MEAS, N_STATE))
    att = np.arange(N_MEAS)[I_ATTITUDE]
    rates = np.arange(N_MEAS)[I_RATES]
    r[att, np.arange(N_BODY)] = 1.0
    r[rates, N_DOF + np.arange(N_BODY)] = 1.0
    # z_w = G q_b − stroke (and the same for rates)
    r[att, N_BODY:N_DOF] = g.T
    r[I_STROKE, N_BODY:N_DOF] = -np.eye(N_WHEELS)
    r[rates, N_DOF + N_BODY:] = g.T
    r[I_STROKE_RATE, N_DOF + N_BODY:] = -np.eye(N_WHEELS)
    return r


def lqr_gain(params: TruckParams, dt_s: float, gains: LQRGains) -> np.ndarray:
    """K (6 × 21) of the discrete LQR on [x (18), ∫[Z, θ, φ] dt (3)]: U = −K [x; ξ]."""
    plant = discretise(params, dt_s)
    n = N_STATE + N_BODY
    a = np.zeros((n, n))
    a[:N_STATE, :N_STATE] = plant.Ad
    a[N_STATE:, :N_BODY] = dt_s * np.eye(N_BODY)  # ξ⁺ = ξ + dt·y (forward Euler)
    a[N_STATE:, N_STATE:] = np.eye(N_BODY)
    b = np.zeros((n, N_WHEELS))
    b[:N_STATE] = plant.Bd[:, :N_WHEELS]
    scales = np.concatenate([gains.attitude_scale, [gains.wheel_scale_m] * N_WHEELS,
                             gains.rate_scale, [gains.wheel_rate_scale_m_s] * N_WHEELS,
                             gains.integral_scale])
    q = np.diag(1.0 / scales**2)
    r = np.eye(N_WHEELS) / gains.force_scale_n**2
    try:
        p = solve_discrete_are(a, b, q, r)
        k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ValueError(f"LQR design failed for the gains {gains} (the Riccati equation has "
                         f"no usable solution: {exc}); bring the scales closer together") from exc
    if not np.isfinite(k).all():
        raise ValueError(f"LQR design gave a non-finite gain for {gains}; bring the scales "
                         "closer together")
    return k


def jet_feedforward_map(params: TruckParams) -> np.ndarray:
    """N⁺ (6×3): actuator forces per unit generalised jet force that keep q_body = 0 statically."""
    k = stiffness_matrix(params)
    g = hinge_kinematics(params)
    k_bw, k_ww = k[:N_BODY, N_BODY:], k[N_BODY:, N_BODY:]
    n = -(g.T + k_bw @ np.linalg.inv(k_ww))
    return np.linalg.pinv(n)


def _feedforward(boom: BoomParams, ff_t: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Feedforward forces per newton of jet force (n_envs, 6) [N/N] at the poses (n_envs, 4)
    [rad] (a module function, not a lambda, so that the controller pickles)."""
    return jet_lever_arms(boom, BoomPose(*pose.T)) @ ff_t


class LQRController(Controller):
    """Discrete LQR with integral action, state from the sensors; optional jet feedforward."""

    n_state = N_BODY  # the three attitude integrals

    def __init__(self, params: TruckParams, dt_s: float, n_envs: int = 1, *,
                 gains: LQRGains, feedforward: bool = False, name: str = "lqr") -> None:
        super().__init__(params, dt_s, n_envs)
        if not isinstance(gains, LQRGains):
            raise TypeError(f"gains must be LQRGains, got {type(gains).__name__}")
        self.name = name
        self.gains = gains
        self.feedforward = bool(feedforward)
        self.K = lqr_gain(params, self.dt_s, gains)
        self._kx_meas = -(state_reconstruction(params) @ self.K[:, :N_STATE].T)  # 31 × 6
        # only the measurements the state reconstruction uses (attitude … stroke rates): the
        # product is ~40 % cheaper without the zero rows of actuator forces, jet and pose
        used = np.flatnonzero(np.any(self._kx_meas != 0.0, axis=1))
        self._cols = slice(int(used[0]), int(used[-1]) + 1)
        self._kx_used = np.ascontiguousarray(self._kx_meas[self._cols])
        self._kxi = -self.K[:, N_STATE:].T.copy()  # 3 × 6
        self._ff = PoseCache(partial(_feedforward, params.boom, jet_feedforward_map(params).T))
        self._loop: tuple[np.ndarray, ...] = ()  # run_linear_loop's constants and buffers
        self.reset()

    def reset(self, mask: np.ndarray | None = None) -> None:
        m = self._check_mask(mask)
        if m is None:
            self._xi = np.zeros((self.n_envs, N_BODY))
        else:
            self._xi[m] = 0.0

    def get_state(self) -> np.ndarray:
        return self._xi.copy()

    def set_state(self, state: np.ndarray) -> None:
        self._xi = self._check_state(state).copy()

    # ------------------------------------------------- compiled closed loop (Contract 2, opt.)
    def run_linear_loop(self, plant_map: np.ndarray, rows: np.ndarray, meas: np.ndarray,
                        x: np.ndarray, residual: np.ndarray, w: np.ndarray, road: np.ndarray,
                        n_sub: int, limit_n: float, tail: np.ndarray, out: np.ndarray,
                        reach: np.ndarray, fed: np.ndarray) -> np.ndarray:
        """A whole control step, the n calls and the n plant steps, in one compiled loop
        (:func:`baselines.loop_kernel.run_law_loop` with LAW_LQR): the feedback on the plant
        state, which the sensors reconstruct exactly (:func:`state_reconstruction`), so the
        forces equal :meth:`compute`'s to rounding; the jet feedforward at the step's
        measured pose and jet force, held over it as in the measurement. Writes each truck's
        output row into ``out``; returns the last call's forces [N] (overwritten by the next
        call)."""
        n = self.n_envs
        if not self._loop:  # constants and buffers: law states, start flags, U_ff, forces
            c = lqr_constants(self.dt_s, self.gains.anti_windup_limit_n,
                              -self.K[:, :N_STATE], -self.K[:, N_STATE:])
            self._loop = (c, np.zeros((n, N_Z)), np.zeros(n, dtype=bool),
                          np.zeros((n, N_HELD)), np.zeros((n, N_WHEELS)))
        c, z, start, ff, base = self._loop
        z[:, :N_BODY] = self._xi
        if self.feedforward:
            np.multiply(meas[:, I_JET_FORCE, None], self._ff(meas[:, I_POSE]), out=ff)
        run_law_loop(LAW_LQR, c, z, start, ff, x, meas, residual, w, road, plant_map, rows,
                     n_sub, float(limit_n), I_ACTUATOR.start, tail, base, out, reach, fed)
        self._xi[:] = z[:, :N_BODY]
        return base

    def compute(self, meas: np.ndarray) -> np.ndarray:
        """Desired forces (n_envs, 6) [N]: U = −K [x̂; ξ] (+ U_ff), then ξ ← ξ + dt·y.

        Conditional integration (anti-windup): a truck's integrators hold while any of its
        desired forces exceeds ``gains.anti_windup_limit_n`` (the actuator limit).
        """
        self._check_meas(meas)
        # row blocks keep OpenBLAS single-threaded (see baselines.base.matmul_rows)
        if self.n_envs == 1:
            u = meas @ self._kx_meas + self._xi @ self._kxi
        else:
            u = matmul_rows(meas[:, self._cols], self._kx_used)
            u += matmul_rows(self._xi, self._kxi)
        if self.feedforward:
            u += meas[:, I_JET_FORCE, None] * self._ff(meas[:, I_POSE])
        lim = self.gains.anti_windup_limit_n
        if self.n_envs == 1:  # same test on floats: numpy reductions cost µs on 6 numbers
            ul = u[0].tolist()
            if max(ul) <= lim and min(ul) >= -lim:
                self._xi += self.dt_s * meas[:, I_ATTITUDE]
            return u
        step = np.multiply(meas[:, I_ATTITUDE], self.dt_s)
        # per-truck test only if some force is beyond the limit: a row-wise max over 6
        # columns costs ~10× a whole-array max
        if u.max() > lim or u.min() < -lim:
            step[np.abs(u).max(axis=1) > lim] = 0.0
        self._xi += step
        return u
