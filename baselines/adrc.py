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

Variants: ``madrc`` feeds the known jet term F_l·H (H from :func:`truck_env.physics.spray.
jet_acceleration_gain` at the measured pose and the design inertias) into the ESO and the law;
``adrc`` does not (the jet is part of the estimated disturbance); ``conventional`` is the ADRC
designed on the suspension model of the literature without the boom and the spray system; the
``l…`` variants use linear fal (bandwidth-parameterised LADRC).

:func:`adrc_step` states the step once, for floats or arrays alike. The controller runs it
through two backends written out for speed: in-place numpy on preallocated (3, n_envs)
(channel, truck) buffers for batches (``_compute_batch``: ~30 element-wise passes and two
small single-threaded matrix products per call), and for ``n_envs == 1`` plain Python floats
(:mod:`baselines.adrc_floats`, one function with the controller's constants as a tuple;
numpy on 3-element arrays is several times slower than plain Python). In the env the family
runs whole control steps through a third, compiled backend: the float step's operations
with fal's square-root exponents as the numpy backend's (:mod:`baselines.loop_kernel`,
Contract 2's ``run_linear_loop``). Tests check the backends against each other (≤ 1e-12; the
compiled law against the float step in ``tests/test_loop_kernels.py``), against
:func:`adrc_step` itself, and against pinned outputs of the plain :func:`adrc_step`
implementation they replaced
(``tests/test_baselines_regression.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from truck_env.core.sensor_chain import LoopSensors
from truck_env.physics.params import N_WHEELS, TruckParams
from truck_env.physics.plant import body_inertias, hinge_kinematics
from truck_env.physics.sensors import I_ACTUATOR, I_ATTITUDE, I_JET_FORCE, I_POSE, I_RATES
from truck_env.physics.spray import (
    BoomPose,
    boom_floats,
    jet_acceleration_gain_floats,
    jet_lever_arm_parts,
)

from .adrc_floats import N_FLOAT_CONSTANTS, float_constants, float_step
from .base import Controller, PoseCache, matmul_rows
from .fal import fal
from .gains import LinearADRCGains, NonlinearADRCGains
from .loop_kernel import LAW_ADRC, N_HELD, N_Z, NO_GEO, run_law_loop, states_to_rows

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


def _jet_gain_rows(params: TruckParams, inertias: tuple[float, float, float],
                   pose: np.ndarray) -> np.ndarray:
    """H (3, n_envs) C-contiguous at the poses (n_envs, 4) [rad] (a module function, not a
    lambda, so that the controller pickles)."""
    h = np.empty((3, pose.shape[0]))
    for k, arm in enumerate(jet_lever_arm_parts(params.boom, BoomPose(*pose.T))):
        np.divide(arm, inertias[k], out=h[k])  # jet_acceleration_gain's arms / inertias
    return h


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
        self._fast = self.n_envs == 1
        self._pose_key: Any = None
        self._h: Any = None
        self._kernel_consts: np.ndarray | None = None  # run_linear_loop's, made at first use
        self._loop_geo = np.array([*boom_floats(params.boom), *self.inertias])  # _jet_terms
        self._loop_work: tuple[np.ndarray, ...] = ()
        if self._fast:
            self._init_floats()
        else:
            self._init_arrays(k)
        self.reset()

    def _float_constants(self) -> tuple[tuple[float, ...], ...]:
        """:func:`baselines.adrc_floats.float_constants` for these gains (the float backend's
        and, flattened, the compiled loop's)."""
        k = _channel_constants(self.gains)
        ch = [tuple(float(np.broadcast_to(c, 3)[i]) for c in k) for i in range(3)]
        return float_constants(self.B, self.T, ch, self.dt_s)

    def _init_floats(self) -> None:
        """The float backend (:mod:`baselines.adrc_floats`): its constants for these gains."""
        self._consts = self._float_constants()
        self._out = np.zeros((1, N_WHEELS))  # returned by every call (see compute)

    def _init_arrays(self, k: tuple) -> None:
        """Constants and work buffers of the batched backend, all (3, n_envs) C-contiguous:
        a full-size constant costs half the time of a (3, 1) column broadcast in numpy."""
        n = self.n_envs
        b1, b2, b3, kp, kd, tau, dlt, a1, d1, a2, d2 = k

        def full(c: Any) -> np.ndarray:
            return np.ascontiguousarray(np.broadcast_to(np.asarray(c, float)[:, None], (3, n)))

        # h·β3 as (h·β3)·fal like adrc_step's ``h * b3 * fe``
        self._kb = {"b1": full(b1), "b2": full(b2), "hb3": self.dt_s * full(b3),
                    "kp": full(kp), "kd": full(kd), "dlt": full(dlt), "d1": full(d1),
                    "d2": full(d2)}
        self._expo = (tau, a1, a2)
        self._work = np.empty((5, 3, n))  # y, S_applied, d_known, two temporaries
        self._bt = np.ascontiguousarray(self.B.T)  # U (…, 6) @ Bᵀ -> S (…, 3)
        self._neg_tt = -np.ascontiguousarray(self.T.T)  # (−S) (…, 3) @ (−Tᵀ) -> U (…, 6)
        self._h_batch = PoseCache(partial(_jet_gain_rows, self.params, self.inertias))

    # ----------------------------------------------------------------- known jet term (eq 30)
    def _jet_gain(self, pose: np.ndarray) -> np.ndarray:
        """H (n_envs, 3) at the measured poses (n_envs, 4), cached while they do not change."""
        if self._fast:
            return np.array([self._jet_gain_floats(np.asarray(pose[0], float).tolist())])
        return self._h_batch(pose).T

    def _jet_gain_floats(self, pose: list[float]) -> list[float]:
        """H (3 floats) at one measured pose (4 floats), cached while it does not change."""
        if pose != self._pose_key:
            self._pose_key = pose
            self._h = jet_acceleration_gain_floats(self.params, pose, self.inertias)
        return self._h

    # ------------------------------------------------- compiled closed loop (Contract 2, opt.)
    loop_reads_sensors = True
    """Contract 2: ``run_linear_loop`` takes ``sensing`` (the law reads the sensor chain's
    readings inside the loop)."""

    def run_linear_loop(self, plant_map: np.ndarray, rows: np.ndarray, meas: np.ndarray,
                        x: np.ndarray, residual: np.ndarray, w: np.ndarray, road: np.ndarray,
                        n_sub: int, limit_n: float, tail: np.ndarray, out: np.ndarray,
                        reach: np.ndarray, fed: np.ndarray,
                        sensing: LoopSensors | None = None) -> np.ndarray:
        """A whole control step, the n calls and the n plant steps, in one compiled loop
        (:func:`baselines.loop_kernel.run_law_loop`, whose docstring gives the arguments):
        writes each truck's output row into ``out``; returns the last call's forces [N] (the
        same array from every call, overwritten by the next)."""
        n = self.n_envs
        if self._kernel_consts is None:
            self._kernel_consts = np.concatenate(
                [np.asarray(p, dtype=float) for p in self._float_constants()])
            if self._kernel_consts.size != N_FLOAT_CONSTANTS:  # the layout the loop indexes
                raise ValueError(f"{self.name}: {self._kernel_consts.size} float constants, "
                                 f"the compiled loop reads {N_FLOAT_CONSTANTS}")
            # its state, start flags, jet terms and forces, reused by every call
            self._loop_work = (np.zeros((n, N_Z)), np.zeros(n, dtype=bool),
                               np.zeros((n, N_HELD)), np.zeros((n, N_WHEELS)))
        z, start, d, base = self._loop_work
        if self._fast:  # the float backend's state and, for MADRC, F_l·H on floats
            z[0] = self._zf
            start[0] = self._start_pending
            if self.jet_model and sensing is None:  # (with sensors: at each reading, in the loop)
                h = self._jet_gain_floats(meas[0, I_POSE].tolist())
                f_l = float(meas[0, I_JET_FORCE])
                d[0, :3] = (f_l * h[0], f_l * h[1], f_l * h[2])
        else:
            states_to_rows(self._z, z)  # channel-major rows
            np.logical_and(self._pending, self._start_pending, out=start)
            self._pending[:] = False
            if self.jet_model and sensing is None:  # F_l·H (eq 30), held over the step
                np.multiply(self._h_batch(meas[:, I_POSE]).T, meas[:, I_JET_FORCE, None],
                            out=d[:, :3])
        self._start_pending = False
        geo = self._loop_geo if self.jet_model and sensing is not None else NO_GEO
        run_law_loop(LAW_ADRC, self._kernel_consts, z, start, d, x, meas, residual, w, road,
                     plant_map, rows, n_sub, float(limit_n), I_ACTUATOR.start, tail, base, out,
                     reach, fed, sensing, geo)
        if self._fast:
            self._zf = z[0].tolist()
        else:
            self._z[...] = z.reshape(n, 3, 3).transpose(2, 1, 0)
        return base

    # ------------------------------------------------------------------------------ interface
    def reset(self, mask: np.ndarray | None = None) -> None:
        """Zero the states (all trucks or where ``mask``); the next :meth:`compute` starts the
        observer from that measurement (:func:`observer_start`)."""
        m = self._check_mask(mask)
        if self._fast:
            if m is None or m[0]:
                self._zf = [0.0] * 9  # [z1, z2, z3] of heave, the same of pitch, of roll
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
            return np.asarray(self._zf, dtype=float).reshape(3, 3).T.reshape(1, 9)
        return self._z.transpose(2, 0, 1).reshape(self.n_envs, 9).copy()

    def set_state(self, state: np.ndarray) -> None:
        """Set the states explicitly (no observer start from the next measurement)."""
        s = self._check_state(state)
        self._start_pending = False
        if self._fast:
            self._zf = s.reshape(3, 3).T.ravel().tolist()
        else:
            self._z = s.reshape(self.n_envs, 3, 3).transpose(1, 2, 0).copy()
            self._pending[:] = False

    def compute(self, meas: np.ndarray) -> np.ndarray:
        """Desired forces (n_envs, 6) [N] from the measurement (n_envs, N_MEAS).

        A new array for n_envs > 1. For n_envs == 1 the same (1, 6) array is returned by
        every call and overwritten by the next one (~0.7 µs of the ~5 µs call): copy it to
        keep it (``truck_env.core.sim`` and :mod:`baselines.closed_loop` consume it at once).
        """
        if getattr(meas, "shape", None) != self._meas_shape:
            self._check_meas(meas)
        if not self._fast:
            return self._compute_batch(meas)
        # the float backend (:mod:`baselines.adrc_floats`): one tolist, then the float step
        v = meas.tolist()[0]
        start = self._start_pending
        self._start_pending = False
        if self.jet_model:  # F_l·H (eq 30)
            pose = v[I_POSE]
            if pose != self._pose_key:
                self._jet_gain_floats(pose)
            f_l, hh = v[I_JET_FORCE], self._h
            return float_step(self._consts, v, self._zf, f_l * hh[0], f_l * hh[1],
                              f_l * hh[2], start, self._out)
        return float_step(self._consts, v, self._zf, 0.0, 0.0, 0.0, start, self._out)

    def _compute_batch(self, meas: np.ndarray) -> np.ndarray:
        """:func:`adrc_step` in place on the (3, n_envs) buffers (same operation order)."""
        y, s_app, d, e, f = self._work
        np.copyto(y, meas[:, I_ATTITUDE].T)
        matmul_rows(meas[:, I_ACTUATOR], self._bt, out=s_app.T)  # S_applied = B·U (eq 31)
        if self.jet_model:  # F_l·H (eq 30)
            np.multiply(self._h_batch(meas[:, I_POSE]), meas[:, I_JET_FORCE], out=d)
        z1, z2, z3 = self._z
        if self._start_pending:
            m = self._pending
            start = observer_start(y[:, m], meas[m][:, I_RATES].T, s_app[:, m],
                                   d[:, m] if self.jet_model else 0.0)
            for j in range(3):
                self._z[j][:, m] = start[j]
            m[:] = False
            self._start_pending = False
        c, h = self._kb, self.dt_s
        tau, a1, a2 = self._expo
        # ESO (eq 33)
        np.subtract(z1, y, out=e)
        fe = fal(e, tau, c["dlt"], out=f)
        np.multiply(c["b1"], e, out=e)            # z1 ← z1 + h (z2 − β1 e)
        np.subtract(z2, e, out=e)
        e *= h
        z1 += e
        np.multiply(c["b2"], fe, out=e)           # z2 ← z2 + h (z3 − β2 fal + d + S)
        np.subtract(z3, e, out=e)
        if self.jet_model:
            e += d
        e += s_app
        e *= h
        z2 += e
        fe *= c["hb3"]                            # z3 ← z3 − h β3 fal
        z3 -= fe
        # control law (eq 35) as −S = β1' fal(z1) + β2' fal(z2) + (z3 + d): fal is odd, so
        # this is −S exactly, and U = (−S)ᵀ·(−Tᵀ) is the allocation (errata 20)
        neg_s = fal(z1, a1, c["d1"], out=e)
        neg_s *= c["kp"]
        if a2 == 1.0:
            np.multiply(c["kd"], z2, out=f)
        else:
            fal(z2, a2, c["d2"], out=f)
            f *= c["kd"]
        neg_s += f
        if self.jet_model:
            np.add(z3, d, out=f)
            neg_s += f
        else:
            neg_s += z3
        return matmul_rows(neg_s.T, self._neg_tt)
