"""The linear 9-DOF mechanical plant: body heave/pitch/roll and six wheels (paper eqs 3–16).

Pure functions of :class:`~truck_env.physics.params.TruckParams`; no Gymnasium here.

Sign convention (one for everything, derived by virtual work; see ``docs/model.md``):
body frame x forward, y left, z up, origin at the chassis CG. Heave Z is up. Pitch θ is a
right-handed rotation about +y, i.e. **nose down positive**; roll φ about +x, i.e. **left side
up positive**. The suspension hinge of wheel i at (x_i, y_i) moves by
``z_bi = Z − x_i·θ + y_i·φ`` (eqs 9–14 corrected: errata 1, 3).

Generalised coordinates ``q = [Z, θ, φ, z_w1 … z_w6]`` are deviations from static equilibrium
under gravity, so gravity does not appear in the equations of motion; the state is
``x = [q, q̇]`` (18 states; errata 6).

    M q̈ + C q̇ + K q = Eᵀ U + R z_r + P w

* ``E = [G, −I]`` maps q to the suspension deflections ``z_b − z_w`` (stroke, extension
  positive); ``G`` is the 6×3 hinge kinematics.
* ``U``: actuator forces, pushing body up and wheel down (eq 8) [N].
* ``z_r``: road height under each wheel [m]; ``R = [0; diag(k_t)]``.
* ``w = [F_z, M_θ, M_φ]``: generalised jet force on the body [N, N·m, N·m] (eqs 16–21
  corrected: errata 7), from :mod:`truck_env.physics.spray`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.linalg import expm

from .params import GRAVITY_M_S2, N_WHEELS, TruckParams
from .validation import check_int

N_BODY = 3
N_DOF = N_BODY + N_WHEELS  # 9 generalised coordinates
N_STATE = 2 * N_DOF  # 18 states
N_JET = 3  # generalised jet force components
MAX_PLANT_STEPS = 200
"""Most plant steps folded into one map, and so per control step (the default is 10: 10 ms
over 1 ms): the fold's cost and memory, and the env's per-plant-step buffers, grow with it."""


def hinge_kinematics(params: TruckParams) -> np.ndarray:
    """G (6×3): hinge heights z_b = G·[Z, θ, φ] (eqs 9–14 corrected) [m per m, m per rad]."""
    v = params.vehicle
    x = np.asarray(v.wheel_x_m)
    y = np.asarray(v.wheel_y_m)
    return np.column_stack([np.ones(N_WHEELS), -x, y])


def stroke_map(params: TruckParams) -> np.ndarray:
    """E (6×9): suspension stroke z_b − z_w = E·q (extension positive)."""
    return np.hstack([hinge_kinematics(params), -np.eye(N_WHEELS)])


def body_inertias(params: TruckParams, luffing_rad: float | None = None,
                  rotation_rad: float | None = None) -> tuple[float, float, float]:
    """(m_b, I_θ, I_φ) of the sprung body [kg, kg·m², kg·m²] (eqs 6–7 corrected, errata 9).

    With ``inertia_model="parallel_axis"`` the boom's centre of mass at the given pose (default:
    the nominal pose) is added as a point mass m_a2 by the parallel-axis theorem.
    """
    v, b = params.vehicle, params.boom
    m_b = v.sprung_mass_kg
    if params.inertia_model == "table_total":
        return m_b, v.pitch_inertia_kgm2, v.roll_inertia_kgm2
    delta = b.luffing_rad if luffing_rad is None else luffing_rad
    gamma = b.rotation_rad if rotation_rad is None else rotation_rad
    s = b.boom_sign  # hinge at x = −s·d, boom along s·(cos γ, −sin γ) (spray.py)
    x = s * (-b.hinge_distance_m + b.boom_cg_distance_m * np.cos(delta) * np.cos(gamma))
    y = -s * b.boom_cg_distance_m * np.cos(delta) * np.sin(gamma)
    z = b.hinge_height_m + b.boom_cg_distance_m * np.sin(delta)
    i_theta = v.pitch_inertia_kgm2 + v.boom_mass_kg * (x * x + z * z)  # about y: x² + z²
    i_phi = v.roll_inertia_kgm2 + v.boom_mass_kg * (y * y + z * z)  # about x: y² + z²
    return m_b, float(i_theta), float(i_phi)


def mass_matrix(params: TruckParams, **pose: float) -> np.ndarray:
    """M (9×9), diagonal: m_b, I_θ, I_φ, m_w1…m_w6."""
    m_b, i_theta, i_phi = body_inertias(params, **pose)
    return np.diag([m_b, i_theta, i_phi, *params.vehicle.unsprung_mass_kg])


def stiffness_matrix(params: TruckParams) -> np.ndarray:
    """K (9×9) = Eᵀ diag(k_s) E + diag(0, k_t) from the potential energy (virtual work)."""
    v = params.vehicle
    e = stroke_map(params)
    k = e.T @ np.diag(v.suspension_stiffness_n_per_m) @ e
    k[N_BODY:, N_BODY:] += np.diag(v.tyre_stiffness_n_per_m)
    return k


def damping_matrix(params: TruckParams) -> np.ndarray:
    """C (9×9) = Eᵀ diag(c_s) E: each wheel's own damper (errata 4); tyres undamped."""
    e = stroke_map(params)
    return e.T @ np.diag(params.vehicle.suspension_damping_ns_per_m) @ e


def input_matrices(params: TruckParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Generalised-force maps (9×6, 9×6, 9×3) of actuator forces, road heights and jet force."""
    actuator = stroke_map(params).T
    road = np.zeros((N_DOF, N_WHEELS))
    road[N_BODY:, :] = np.diag(params.vehicle.tyre_stiffness_n_per_m)
    jet = np.zeros((N_DOF, N_JET))
    jet[:N_BODY, :] = np.eye(N_JET)
    return actuator, road, jet


@dataclass(frozen=True)
class StateSpace:
    """Continuous linear model ẋ = A x + B_u U + B_r z_r + B_w w (eq 16 corrected).

    State ``x = [Z, θ, φ, z_w1..6, Ż, θ̇, φ̇, ż_w1..6]`` (SI units, deviations from static
    equilibrium). Inputs: ``U`` actuator forces [N] (6), ``z_r`` road heights [m] (6), ``w``
    generalised jet force [N, N·m, N·m] (3).
    """

    A: np.ndarray
    B_u: np.ndarray
    B_r: np.ndarray
    B_w: np.ndarray

    @property
    def B(self) -> np.ndarray:
        """All inputs side by side: [B_u | B_r | B_w] (18×15; (..., 18, 15) for a stack)."""
        return np.concatenate([self.B_u, self.B_r, self.B_w], axis=-1)


def state_space(params: TruckParams, **pose: float) -> StateSpace:
    """Assemble the 18-state continuous model from M, C, K (pose only matters for
    ``inertia_model="parallel_axis"``)."""
    return assemble_state_space(np.diag(mass_matrix(params, **pose)), stiffness_matrix(params),
                                damping_matrix(params), *input_matrices(params))


def assemble_state_space(m_diag: np.ndarray, k: np.ndarray, c: np.ndarray, f_u: np.ndarray,
                         f_r: np.ndarray, f_w: np.ndarray) -> StateSpace:
    """The model of ``M q̈ + C q̇ + K q = f_u U + f_r z_r + f_w w`` for the diagonal of M,
    ``m_diag`` (..., 9) [kg, kg·m²]: leading axes give a stack of models that share K, C and
    the input maps (trucks that differ only in their masses), arrays (..., 18, ·)."""
    inv = 1.0 / np.asarray(m_diag, dtype=float)
    lead = inv.shape[:-1]
    rows = inv[..., None]  # M⁻¹ is diagonal: scaling the rows is exactly diag(1/m) @ ·
    a = np.zeros((*lead, N_STATE, N_STATE))
    a[..., :N_DOF, N_DOF:] = np.eye(N_DOF)
    a[..., N_DOF:, :N_DOF] = -rows * k
    a[..., N_DOF:, N_DOF:] = -rows * c

    def lift(f: np.ndarray) -> np.ndarray:
        out = np.zeros((*lead, N_STATE, f.shape[-1]))
        out[..., N_DOF:, :] = rows * f
        return out

    return StateSpace(A=a, B_u=lift(f_u), B_r=lift(f_r), B_w=lift(f_w))


def zoh(a: np.ndarray, b: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order hold of ``ẋ = A x + B u`` over ``dt_s`` [s] (Van Loan): (Ad, Bd).

    ``a`` (..., n, n), ``b`` (..., n, m): leading axes are a stack of models (scipy's expm
    takes each matrix of the stack in turn, so a stack gives what one call per model gives).
    """
    n, m = a.shape[-1], b.shape[-1]
    aug = np.zeros((*np.broadcast_shapes(a.shape[:-2], b.shape[:-2]), n + m, n + m))
    aug[..., :n, :n] = a
    aug[..., :n, n:] = b
    phi = expm(aug * dt_s)  # [[Ad, Bd], [0, I]]
    return phi[..., :n, :n], phi[..., :n, n:]


@dataclass(frozen=True)
class DiscretePlant:
    """Exact zero-order-hold discretisation over one plant step ``dt`` [s].

    ``x⁺ = Ad x + Bd [U, z_r, w]``: exact for inputs held constant over the step (the road is
    sampled at the start of each plant step). :meth:`folded` composes ``n`` such steps into one
    map, exact as well, for a control step of ``n`` plant steps.
    """

    Ad: np.ndarray
    Bd: np.ndarray
    dt_s: float

    @classmethod
    def from_state_space(cls, ss: StateSpace, dt_s: float) -> DiscretePlant:
        ad, bd = zoh(ss.A, ss.B, dt_s)
        return cls(Ad=ad, Bd=bd, dt_s=dt_s)

    def step(self, x: np.ndarray, actuator_n: np.ndarray, road_m: np.ndarray,
             jet_w: np.ndarray) -> np.ndarray:
        """Advance one plant step; works on a single state (18,) or a batch (N, 18)."""
        u = np.concatenate([actuator_n, road_m, jet_w], axis=-1)
        return x @ self.Ad.T + u @ self.Bd.T

    def folded(self, n_steps: int) -> FoldedPlant:
        """Compose ``n_steps`` plant steps with U and w held, the road sampled every step."""
        check_fold_steps(n_steps)
        bu, br, bw = (self.Bd[:, :N_WHEELS], self.Bd[:, N_WHEELS:2 * N_WHEELS],
                      self.Bd[:, 2 * N_WHEELS:])
        powers = [np.eye(self.Ad.shape[0])]
        for _ in range(n_steps):
            powers.append(self.Ad @ powers[-1])
        # x_n = A^n x0 + Σ_j A^(n-1-j) (Bu U + Bw w + Br r_j)
        acc = sum(powers[:n_steps])
        g_road = np.hstack([powers[n_steps - 1 - j] @ br for j in range(n_steps)])
        return FoldedPlant(phi=powers[n_steps], g_actuator=acc @ bu, g_jet=acc @ bw,
                           g_road=g_road, n_steps=n_steps)


@dataclass(frozen=True)
class FoldedPlant:
    """``n_steps`` plant steps in one exact map (actuator force and jet held, road per step).

    ``x⁺ = phi x + g_actuator U + g_jet w + g_road · vec(z_r[0..n-1])`` where the road samples
    are ordered step-major: ``z_r`` of shape (n_steps, 6) flattened row by row.
    """

    phi: np.ndarray
    g_actuator: np.ndarray
    g_jet: np.ndarray
    g_road: np.ndarray
    n_steps: int

    @cached_property
    def g_all(self) -> np.ndarray:
        """[g_actuator | g_jet | g_road] for one fused product."""
        return np.hstack([self.g_actuator, self.g_jet, self.g_road])


def check_fold_steps(n_steps: int) -> None:
    """n_steps of a fold: an int in [1, MAX_PLANT_STEPS] (the fold's cost and memory grow
    with it; a huge count would never return)."""
    check_int("", "n_steps", n_steps, 1, MAX_PLANT_STEPS)


def discretise(params: TruckParams, dt_s: float | None = None, **pose: float) -> DiscretePlant:
    """Exact discrete plant at ``dt_s`` (default ``params.sim.plant_dt_s``)."""
    dt = params.sim.plant_dt_s if dt_s is None else dt_s
    return DiscretePlant.from_state_space(state_space(params, **pose), dt)


@dataclass(frozen=True)
class StaticEquilibrium:
    """Static solution under gravity on a flat road, measured from the unloaded springs.

    ``q`` are the displacements [m, rad] from the spring-free-length configuration;
    loads are compressive-positive forces [N].
    """

    q: np.ndarray
    suspension_load_n: np.ndarray
    tyre_load_n: np.ndarray


def gravity_forces(params: TruckParams) -> np.ndarray:
    """Generalised gravity forces on q [N, N·m, N·m, N…] (sprung CG at the chassis CG)."""
    v = params.vehicle
    g = np.zeros(N_DOF)
    g[0] = -v.sprung_mass_kg * GRAVITY_M_S2
    g[N_BODY:] = -np.asarray(v.unsprung_mass_kg) * GRAVITY_M_S2
    return g


def static_equilibrium(params: TruckParams, gravity_n: np.ndarray | None = None
                       ) -> StaticEquilibrium:
    """Solve K q = f_gravity; report the spring loads that carry the weight.

    ``gravity_n`` (..., 9): generalised gravity forces [N, N·m, N·m, N…] of a stack of trucks
    that share ``params``' springs and geometry (e.g. mass-scaled ones); default
    :func:`gravity_forces` of ``params``. The results then have the same leading axes.
    """
    g = gravity_forces(params) if gravity_n is None else np.asarray(gravity_n, dtype=float)
    q = np.linalg.solve(stiffness_matrix(params), g[..., None])[..., 0]
    v = params.vehicle
    stroke = (stroke_map(params) @ q[..., None])[..., 0]  # extension positive
    susp = -np.asarray(v.suspension_stiffness_n_per_m) * stroke  # compression = -stroke
    tyre = -np.asarray(v.tyre_stiffness_n_per_m) * q[..., N_BODY:]
    return StaticEquilibrium(q=q, suspension_load_n=susp, tyre_load_n=tyre)


def mechanical_energy(params: TruckParams, x: np.ndarray, road_m: np.ndarray | None = None,
                      **pose: float) -> np.ndarray:
    """Kinetic plus elastic energy about equilibrium [J]; x (…, 18), road (…, 6) [m]."""
    x = np.asarray(x, dtype=float)
    q, qd = x[..., :N_DOF], x[..., N_DOF:]
    m = np.diag(mass_matrix(params, **pose))
    kinetic = 0.5 * np.sum(m * qd * qd, axis=-1)
    v = params.vehicle
    stroke = q @ stroke_map(params).T
    tyre = q[..., N_BODY:] - (0.0 if road_m is None else np.asarray(road_m))
    elastic = 0.5 * (np.sum(np.asarray(v.suspension_stiffness_n_per_m) * stroke**2, axis=-1)
                     + np.sum(np.asarray(v.tyre_stiffness_n_per_m) * tyre**2, axis=-1))
    return kinetic + elastic


def tyre_forces_n(params: TruckParams, x: np.ndarray, road_m: np.ndarray) -> np.ndarray:
    """Total tyre load per wheel (static + dynamic), compressive positive [N].

    Negative means the wheel has left the road (the linear tyre would pull it down).
    """
    static = static_equilibrium(params).tyre_load_n
    kt = np.asarray(params.vehicle.tyre_stiffness_n_per_m)
    return static - kt * (np.asarray(x)[..., N_BODY:N_DOF] - np.asarray(road_m))
