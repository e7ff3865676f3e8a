"""ADRC family (paper Section 3, eqs 29–35): ADRC, MADRC, the conventional-model ADRC, LADRC.

Per channel i ∈ (heave, pitch, roll), with the virtual control S = B·U (eq 31) an
acceleration [m/s², rad/s²] so that the compensation factor b_i1 of eqs 33/35 is 1:

* ESO (eq 33, errata 18; forward Euler at the call period h = dt_s)::

      e  = z1 − y
      z1 ← z1 + h (z2 − β1 e)
      z2 ← z2 + h (z3 − β2 fal(e, τ, δ) + F_l H_i + S_applied,i)
      z3 ← z3 − h β3 fal(e, τ, δ)

  ``S_applied = B · U_applied`` uses the *measured* actuator forces of the last step (after the
  env's saturation and lag), so the observer never attributes a saturated force to the
  disturbance. It is the input over the step that ends at this call (a one-step-delayed
  input; z3 absorbs the difference).
* Control law (eq 35, errata 19), reference v = 0 (Section 3: no tracking differentiator)::

      S_i = β1' fal(−z1, α1, δ1) + β2' fal(−z2, α2, δ2) − (z3 + F_l H_i)

* Allocation (errata 20): U = T S with T = Bᵀ(BBᵀ)⁻¹, B of eq 29 built from the plant's hinge
  kinematics G and body inertias: B = diag(1/m, 1/I_θ, 1/I_φ) Gᵀ.

Variants: ``madrc`` feeds the known jet term F_l·H (H from :func:`truck_env.spray.
jet_acceleration_gain` at the measured pose and the design inertias) into the ESO and the law;
``adrc`` does not (the jet is part of the estimated disturbance); ``conventional`` is the ADRC
designed on the suspension model of the literature without the boom and the spray system; the
``l…`` variants use linear fal (bandwidth-parameterised LADRC).

One implementation of the step, :func:`adrc_step`, serves two backends: numpy arrays of shape
(3, n_envs) (channel, truck) for batches and Python floats per channel for ``n_envs == 1``
(numpy on 3-element arrays is several times slower than plain Python); a test checks that
both give the same forces.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from truck_env.params import TruckParams
from truck_env.plant import body_inertias, hinge_kinematics
from truck_env.sensors import I_ACTUATOR, I_ATTITUDE, I_JET_FORCE, I_POSE, I_RATES, N_MEAS
from truck_env.spray import BoomPose, jet_acceleration_gain

from .base import Controller, PoseCache
from .fal import fal, fal_float
from .gains import LinearADRCGains, NonlinearADRCGains

DESIGN_MODELS = ("plant", "conventional")


def design_inertias(params: TruckParams, design: str = "plant") -> tuple[float, float, float]:
    """(mass, I_θ, I_φ) the controller is designed on [kg, kg·m², kg·m²].

    ``"plant"``: the physics core's sprung body (m_b = m_a1 + m_a2 and its inertias at the
    nominal pose). ``"conventional"``: the suspension model without the boom — chassis mass
    m_a1 instead of m_b, and the Table 1 inertia fields without the boom's parallel-axis terms
    (with ``inertia_model="table_total"`` these fields are the paper's equivalent totals, so
    only the heave channel differs).
    """
    if design == "plant":
        return body_inertias(params)
    if design == "conventional":
        v = params.vehicle
        return v.chassis_mass_kg, v.pitch_inertia_kgm2, v.roll_inertia_kgm2
    raise ValueError(f"design = {design!r}; allowed: {DESIGN_MODELS}")


def input_matrix(params: TruckParams, design: str = "plant") -> np.ndarray:
    """B (3×6) of eq 29: body accelerations per newton of each actuator (errata 5, 20)."""
    inertias = np.asarray(design_inertias(params, design))
    return hinge_kinematics(params).T / inertias[:, None]


def allocation_matrix(b: np.ndarray) -> np.ndarray:
    """T = Bᵀ(BBᵀ)⁻¹ (6×3), the right pseudo-inverse of B (errata 20): B·T = I₃."""
    return b.T @ np.linalg.inv(b @ b.T)


FalFn = Callable[[Any, float, Any], Any]


def adrc_step(z1: Any, z2: Any, z3: Any, y: Any, s_applied: Any, d_known: Any, h: float,
              k: tuple, fal_fn: FalFn) -> tuple[Any, Any, Any, Any]:
    """One ESO step (eq 33) and the control law (eq 35) for floats or arrays alike.

    ``k`` = (β1, β2, β3, β1', β2', τ, δ, α1, δ1, α2, δ2) per channel (exponents scalar).
    Returns the updated (z1, z2, z3) and the virtual control S [m/s², rad/s²].
    """
    b1, b2, b3, kp, kd, tau, dlt, a1, d1, a2, d2 = k
    e = z1 - y
    fe = fal_fn(e, tau, dlt)
    z1 = z1 + h * (z2 - b1 * e)
    z2 = z2 + h * (z3 - b2 * fe + d_known + s_applied)
    z3 = z3 - h * b3 * fe
    s = kp * fal_fn(-z1, a1, d1) + kd * fal_fn(-z2, a2, d2) - (z3 + d_known)
    return z1, z2, z3, s


def observer_start(y: Any, rate: Any, s_applied: Any, d_known: Any) -> tuple[Any, Any, Any]:
    """ESO state on the first call after a reset: z1 = y, z2 = measured rate, and the total
    disturbance z3 + F_l·H = −S_applied that makes ÿ = 0 (the env starts every episode at
    rest in the static equilibrium). Avoids the observer's peaking on a non-zero initial
    attitude (e.g. the ≈3.7° static roll under the full jet), floats or arrays alike."""
    return y, rate, -(s_applied + d_known)


def _channel_constants(g: LinearADRCGains) -> tuple:
    """The per-channel constants of :func:`adrc_step`: (3,) arrays and scalar exponents."""
    if isinstance(g, NonlinearADRCGains):
        tau, dlt = g.eso_fal_exponent, np.asarray(g.eso_fal_delta)
        a1, d1 = g.position_fal_exponent, np.asarray(g.position_fal_delta)
        a2, d2 = g.rate_fal_exponent, np.asarray(g.rate_fal_delta)
    else:  # linear fal: exponent 1, any zone (fal(e, 1, δ) = e)
        tau = a1 = a2 = 1.0
        dlt = d1 = d2 = np.ones(3)
    return (g.beta1, g.beta2, g.beta3, g.kp, g.kd, tau, dlt, a1, d1, a2, d2)


def _check_observer_stable(g: LinearADRCGains, dt_s: float) -> None:
    """Reject bandwidths for which the Euler ESO (linear zone) is unstable at this step."""
    for i, w in enumerate(g.observer_bandwidth_rad_s):
        b1, b2, b3 = 3 * w, 3 * w * w, w ** 3
        a = np.array([[1 - dt_s * b1, dt_s, 0.0], [-dt_s * b2, 1.0, dt_s], [-dt_s * b3, 0, 1]])
        if np.max(np.abs(np.linalg.eigvals(a))) >= 1.0:
            raise ValueError(
                f"observer_bandwidth_rad_s[{i}] = {w!r} makes the Euler ESO unstable at "
                f"dt_s = {dt_s!r} (need roughly ω_o·dt_s < 1.5); lower it or the step")


class ADRCController(Controller):
    """Per-channel (M)ADRC with pseudo-inverse allocation; see the module docstring."""

    n_state = 9  # state layout [z1 (heave, pitch, roll), z2 (…), z3 (…)]

    def __init__(self, params: TruckParams, dt_s: float, n_envs: int = 1, *,
                 gains: LinearADRCGains, jet_model: bool, design: str = "plant",
                 name: str = "adrc") -> None:
        super().__init__(params, dt_s, n_envs)
        if not isinstance(gains, LinearADRCGains):
            raise TypeError(f"gains must be LinearADRCGains or NonlinearADRCGains, "
                            f"got {type(gains).__name__}")
        _check_observer_stable(gains, self.dt_s)
        self.name = name
        self.gains = gains
        self.jet_model = bool(jet_model)
        self.design = design
        self.inertias = design_inertias(params, design)
        self.B = input_matrix(params, design)
        self.T = allocation_matrix(self.B)
        k = _channel_constants(gains)
        # Batched layout (channel, truck): per-channel constants as (3, 1) columns, so that
        # numpy's inner loops run over the trucks. Per-channel floats for n_envs == 1.
        self._k = tuple(c if np.ndim(c) == 0 else np.asarray(c, float)[:, None] for c in k)
        self._k_ch = [tuple(float(np.broadcast_to(c, 3)[i]) for c in k) for i in range(3)]
        # meas -> [y (3), S_applied (3), rates (3), F_l, pose (4)] in one product and one
        # conversion to floats (n_envs == 1 path).
        w = np.zeros((N_MEAS, 14))
        w[I_ATTITUDE, :3] = np.eye(3)
        w[I_ACTUATOR, 3:6] = self.B.T
        w[I_RATES, 6:9] = np.eye(3)
        w[I_JET_FORCE, 9] = 1.0
        w[I_POSE, 10:] = np.eye(4)
        self._w = w
        self._bt = np.ascontiguousarray(self.B.T)  # U (…, 6) @ Bᵀ -> S (…, 3)
        self._tt = np.ascontiguousarray(self.T.T)  # S (…, 3) @ Tᵀ -> U (…, 6)
        self._pose_key: Any = None
        self._h: Any = None
        self._h_batch = PoseCache(lambda pose: jet_acceleration_gain(
            params, BoomPose(*pose.T), inertias=self.inertias))
        self._fast = self.n_envs == 1
        self.reset()

    # ----------------------------------------------------------------- known jet term (eq 30)
    def _jet_gain(self, pose: np.ndarray) -> np.ndarray:
        """H (n_envs, 3) at the measured poses (n_envs, 4), cached while they do not change."""
        return self._h_batch(pose)

    def _jet_gain_floats(self, pose: list[float]) -> list[float]:
        """H (3 floats) at one measured pose (4 floats), cached while it does not change."""
        if pose != self._pose_key:
            self._pose_key = pose
            self._h = jet_acceleration_gain(self.params, BoomPose(*pose),
                                            inertias=self.inertias).tolist()
        return self._h

    # ------------------------------------------------------------------------------ interface
    def reset(self, mask: np.ndarray | None = None) -> None:
        """Zero the states (all trucks or where ``mask``); the next :meth:`compute` starts the
        observer from that measurement (:func:`observer_start`)."""
        m = self._check_mask(mask)
        if self._fast:
            if m is None or m[0]:
                self._zf = [[0.0] * 3 for _ in range(3)]  # [z1, z2, z3] lists per channel
                self._start_pending = True
            return
        if m is None:
            self._z = np.zeros((3, 3, self.n_envs))  # (z1/z2/z3, channel, truck)
            self._pending = np.ones(self.n_envs, dtype=bool)
        else:
            self._z[:, :, m] = 0.0
            self._pending |= m
        self._start_pending = True

    def get_state(self) -> np.ndarray:
        if self._fast:
            return np.asarray(self._zf, dtype=float).T.reshape(1, 9)
        return self._z.transpose(2, 0, 1).reshape(self.n_envs, 9).copy()

    def set_state(self, state: np.ndarray) -> None:
        """Set the states explicitly (no observer start from the next measurement)."""
        s = self._check_state(state)
        self._start_pending = False
        if self._fast:
            self._zf = s.reshape(3, 3).T.tolist()
        else:
            self._z = s.reshape(self.n_envs, 3, 3).transpose(1, 2, 0).copy()
            self._pending[:] = False

    def compute(self, meas: np.ndarray) -> np.ndarray:
        """Desired forces (n_envs, 6) [N] from the measurement (n_envs, N_MEAS)."""
        self._check_meas(meas)
        if self._fast:
            return self._compute_one(meas[0])
        y = meas[:, I_ATTITUDE].T
        s_applied = (meas[:, I_ACTUATOR] @ self._bt).T
        if self.jet_model:
            d_known = (meas[:, I_JET_FORCE, None] * self._jet_gain(meas[:, I_POSE])).T
        else:
            d_known = 0.0
        z = self._z
        if self._start_pending:
            m = self._pending
            start = observer_start(y[:, m], meas[m][:, I_RATES].T, s_applied[:, m],
                                   d_known[:, m] if self.jet_model else 0.0)
            for j in range(3):
                z[j][:, m] = start[j]
            m[:] = False
            self._start_pending = False
        z[0], z[1], z[2], s = adrc_step(z[0], z[1], z[2], y, s_applied, d_known,
                                        self.dt_s, self._k, fal)
        return s.T @ self._tt

    def _compute_one(self, v: np.ndarray) -> np.ndarray:
        """The same step on Python floats, one channel at a time (n_envs == 1)."""
        ys = (v @ self._w).tolist()
        if self.jet_model:
            f_l = ys[9]
            hh = self._jet_gain_floats(ys[10:])
            d = (f_l * hh[0], f_l * hh[1], f_l * hh[2])
        else:
            d = (0.0, 0.0, 0.0)
        h, zf, kc = self.dt_s, self._zf, self._k_ch
        if self._start_pending:
            for i in range(3):
                zf[i] = list(observer_start(ys[i], ys[6 + i], ys[3 + i], d[i]))
            self._start_pending = False
        s = [0.0, 0.0, 0.0]
        for i in range(3):
            z = zf[i]
            z[0], z[1], z[2], s[i] = adrc_step(z[0], z[1], z[2], ys[i], ys[3 + i], d[i], h,
                                               kc[i], fal_float)
        return np.dot(s, self._tt)[None, :]
