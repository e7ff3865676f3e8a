"""Closed-loop simulation of a controller on the bare physics core, and its linearisation.

Drives :func:`truck_env.physics.plant.discretise` directly (no Gymnasium): the reference against
which the env's base-controller path is checked, and the tool of the tests and the tune script.

Timing at plant step k (plant dt): the controller, called every ``n_hold`` plant steps,
sees ``meas_k`` = the state x_k, the vertical acceleration and the *applied* actuator force of
the last plant step, the jet force and pose acting over the coming step; its desired force is
saturated at ±``force_limit_n`` and held for ``n_hold`` plant steps.

Road preview (the env's interface): a controller with the attribute
``preview_distances_m`` (ascending distances ahead of the front axle, ≥ 0 [m]) is called as
``compute(meas, preview)`` with ``preview`` (n, 1 + 2P) = [speed [m/s], left-track heights at
the P distances, right-track heights] [m], for the front-axle position at which plant step k
samples its road (distance 0 = the front wheels' road input of the coming step); give the
road with ``preview=RoadPreview(...)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from truck_env.physics.params import N_WHEELS, TruckParams
from truck_env.physics.plant import (
    N_STATE,
    discretise,
    input_matrices,
    state_space,
    stiffness_matrix,
)
from truck_env.physics.roads import Road, wheel_road_heights_m
from truck_env.physics.sensors import (
    I_ACTUATOR,
    I_FLOW,
    I_JET_FORCE,
    I_POSE,
    N_LINEAR,
    N_MEAS,
    SensorModel,
)
from truck_env.physics.spray import LPS_PER_M3S, BoomPose, jet_lever_arms

from .base import Controller
from .registry import make_controller

DEFAULT_FORCE_LIMIT_N = 25_000.0
"""Actuator limit per wheel [N]; the env's default (truck_env.physics.actuator)."""


@dataclass(frozen=True)
class RoadPreview:
    """The road ahead for a previewing controller: profile, constant speed [m/s], front-axle
    distance at step 0 [m] (the same that give ``road_m``, see :func:`road_under_wheels`)."""

    road: Road
    speed_m_s: float
    start_m: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_m_s) and self.speed_m_s >= 0.0):
            raise ValueError(f"RoadPreview.speed_m_s = {self.speed_m_s!r} is outside the "
                             "allowed range [0, inf) m/s")
        if not math.isfinite(self.start_m):
            raise ValueError(f"RoadPreview.start_m = {self.start_m!r} must be finite [m]")

    def samples(self, distances_m: tuple[float, ...], n_steps: int, dt_s: float
                ) -> np.ndarray:
        """(n_steps, 1 + 2P): [speed, left heights, right heights] at every plant step."""
        d = np.asarray(distances_m, dtype=float)
        if d.ndim != 1 or d.size == 0 or np.any(d < 0) or np.any(np.diff(d) <= 0):
            raise ValueError(f"preview_distances_m = {distances_m!r} must be ascending "
                             "distances >= 0 m")
        front = self.start_m + self.speed_m_s * dt_s * np.arange(n_steps)
        h = np.asarray(self.road.heights_m(front[:, None] + d))  # (T, P, 2)
        return np.concatenate([np.full((n_steps, 1), self.speed_m_s), h[..., 0], h[..., 1]],
                              axis=1)


@dataclass(frozen=True)
class ClosedLoopResult:
    """Time histories, always with a truck axis n (= controller.n_envs).

    ``x`` (T+1, n, 18) plant states from t = 0; ``force_desired_n`` / ``force_applied_n``
    (T, n, 6) per plant step; ``meas`` (T, n, N_MEAS) the measurement at each plant step.
    """

    time_s: np.ndarray
    x: np.ndarray
    meas: np.ndarray
    force_desired_n: np.ndarray
    force_applied_n: np.ndarray
    controller_state: np.ndarray | None = None
    """(T, n, n_state) the controller's state after each plant step, if recorded."""

    @property
    def attitude(self) -> np.ndarray:
        """(T+1, n, 3) heave [m], pitch [rad], roll [rad]."""
        return self.x[:, :, :3]


def road_under_wheels(road: Road, params: TruckParams, speed_m_s: float, n_steps: int,
                      dt_s: float | None = None, start_m: float = 0.0) -> np.ndarray:
    """(n_steps, 6) road heights under the wheels [m] at constant speed from ``start_m``."""
    dt = params.sim.plant_dt_s if dt_s is None else dt_s
    dist = start_m + speed_m_s * dt * np.arange(n_steps)
    return wheel_road_heights_m(road, params.vehicle, dist)


def static_state(params: TruckParams, road_m: np.ndarray, jet_w: np.ndarray) -> np.ndarray:
    """Rest state (…, 18) solving K q = R z_r + P w (static equilibrium about gravity's)."""
    _, f_road, f_jet = input_matrices(params)
    rhs = np.asarray(road_m) @ f_road.T + np.asarray(jet_w) @ f_jet.T
    q = np.linalg.solve(stiffness_matrix(params), rhs[..., None])[..., 0]
    return np.concatenate([q, np.zeros_like(q)], axis=-1)


def simulate(controller: Controller, params: TruckParams, road_m: np.ndarray,
             jet_force_n: np.ndarray, pose: BoomPose | None = None,
             force_limit_n: float = DEFAULT_FORCE_LIMIT_N,
             x0: np.ndarray | None = None,
             record_controller_state: bool = False,
             preview: RoadPreview | None = None) -> ClosedLoopResult:
    """Run ``controller`` on the exact discrete plant at ``params.sim.plant_dt_s``.

    ``road_m`` (T, 6) or (T, n, 6) [m]; ``jet_force_n`` (T,) or (T, n) [N]; ``pose`` held
    (default: the nominal pose; fields may be (n,) arrays); ``x0`` (18,) or (n, 18), default
    at rest in the static equilibrium on the first road sample under the first jet force
    (as the env starts its episodes; pass zeros to switch a jet on at t = 0).
    The controller's ``dt_s`` must be a whole multiple of the plant step; it is reset first.
    ``preview``: the road ahead, required by (and only given to) a controller with
    ``preview_distances_m`` (module docstring).
    """
    dt = params.sim.plant_dt_s
    n = controller.n_envs
    ratio = controller.dt_s / dt
    n_hold = round(ratio)
    if n_hold < 1 or not math.isclose(ratio, n_hold, rel_tol=1e-9):
        raise ValueError(f"controller dt_s = {controller.dt_s!r} must be a whole multiple of "
                         f"the plant step {dt!r} s")
    road = np.asarray(road_m, dtype=float)
    if road.ndim not in (2, 3) or road.shape[-1] != N_WHEELS or (
            road.ndim == 3 and road.shape[1] != n):
        raise ValueError(f"road_m must have shape (T, 6) or (T, {n}, 6), got {road.shape}")
    road = np.broadcast_to(road[:, None, :] if road.ndim == 2 else road,
                           (road.shape[0], n, N_WHEELS))
    t_steps = road.shape[0]
    jet = np.asarray(jet_force_n, dtype=float)
    jet = np.broadcast_to(jet[:, None] if jet.ndim == 1 else jet, (t_steps, n))
    if np.any(jet < 0) or not np.all(np.isfinite(jet)):
        raise ValueError("jet_force_n must be finite and >= 0 N")
    if not (math.isfinite(force_limit_n) and force_limit_n > 0):
        raise ValueError(f"force_limit_n = {force_limit_n!r} must be finite and > 0 N")
    pose = BoomPose.nominal(params.boom) if pose is None else pose
    arms = np.broadcast_to(jet_lever_arms(params.boom, pose), (n, 3))
    w = jet[:, :, None] * arms  # (T, n, 3) generalised jet force
    flow = np.sqrt(jet * params.boom.outlet_area_m2 / params.water.density_kg_m3) * LPS_PER_M3S
    pose_vals = np.broadcast_to(np.stack(np.broadcast_arrays(
        pose.luffing_rad, pose.rotation_rad, pose.jet_elevation_rad, pose.jet_azimuth_rad),
        axis=-1), (n, 4))

    plant = discretise(params)
    sensors = SensorModel.from_params(params, state_space(params))
    ad_t, bd_t, c_t, d_t = plant.Ad.T, plant.Bd.T, sensors.C.T, sensors.D.T
    if x0 is None:
        x = static_state(params, road[0], w[0])
    else:
        x = np.broadcast_to(np.asarray(x0, dtype=float), (n, N_STATE)).copy()
    xs = np.empty((t_steps + 1, n, N_STATE))
    meas_log = np.empty((t_steps, n, N_MEAS))
    f_des = np.empty((t_steps, n, N_WHEELS))
    f_app = np.empty((t_steps, n, N_WHEELS))
    xs[0] = x
    c_log = np.empty((t_steps, n, controller.n_state)) if record_controller_state else None
    # the first measurement sees the first road and jet samples (the env's convention)
    inputs_prev = np.concatenate([np.zeros((n, N_WHEELS)), road[0], w[0]], axis=1)
    meas = np.zeros((n, N_MEAS))
    distances = getattr(controller, "preview_distances_m", None)
    ahead = None
    if distances is not None:
        if preview is None:
            raise ValueError(f"{getattr(controller, 'name', controller)} has "
                             "preview_distances_m: simulate needs preview=RoadPreview(...)")
        ahead = preview.samples(tuple(distances), t_steps, dt)
    controller.reset()
    u_des = np.zeros((n, N_WHEELS))
    for k in range(t_steps):
        meas[:, :N_LINEAR] = x @ c_t + inputs_prev @ d_t
        meas[:, I_ACTUATOR] = inputs_prev[:, :N_WHEELS]
        meas[:, I_JET_FORCE] = jet[k]
        meas[:, I_FLOW] = flow[k]
        meas[:, I_POSE] = pose_vals
        if k % n_hold == 0:
            u_des = (controller.compute(meas) if ahead is None else
                     controller.compute(meas, np.repeat(ahead[k:k + 1], n, axis=0)))
            u_app = np.clip(u_des, -force_limit_n, force_limit_n)
        inputs = np.concatenate([u_app, road[k], w[k]], axis=1)
        x = x @ ad_t + inputs @ bd_t
        xs[k + 1], meas_log[k], f_des[k], f_app[k] = x, meas, u_des, u_app
        inputs_prev = inputs
        if c_log is not None:
            c_log[k] = controller.get_state()
    return ClosedLoopResult(time_s=dt * np.arange(t_steps + 1), x=xs, meas=meas_log,
                            force_desired_n=f_des, force_applied_n=f_app,
                            controller_state=c_log)


# ------------------------------------------------------------------------- linearisation


@dataclass(frozen=True)
class LinearAnalysis:
    """Poles of the linearised closed loop (plant + controller, no saturation).

    ``eigenvalues`` of the discrete map at ``dt_s``; ``poles`` their continuous equivalents
    s = ln(λ)/dt [1/s] (eigenvalues at 0, from pure delays, are dropped).
    """

    eigenvalues: np.ndarray
    poles: np.ndarray
    dt_s: float

    @property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(self.eigenvalues)))

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    @property
    def slowest_pole(self) -> complex:
        """The pole with the largest real part (longest time constant) [1/s]."""
        return complex(self.poles[np.argmax(self.poles.real)])

    @property
    def damping(self) -> np.ndarray:
        """ζ = −Re s / |s| of every pole."""
        return -self.poles.real / np.abs(self.poles)

    @property
    def least_damping(self) -> float:
        return float(np.min(self.damping))

    @property
    def least_damped_pole(self) -> complex:
        return complex(self.poles[np.argmin(self.damping)])


def linearise(name: str, params: TruckParams, dt_s: float, **gains: Any) -> LinearAnalysis:
    """Closed-loop map of controller ``name`` on the plant discretised at ``dt_s``.

    State [x (18), controller state, last applied force (6)]. Built by perturbing each state
    by ε in its own truck of one batched controller; exact for the linear controllers and for
    the fal-based ones inside their linear zones (ε = 1e-9 ≪ every δ).
    """
    probe = make_controller(name, params, dt_s, 1, **gains)
    n_c = probe.n_state
    n = N_STATE + n_c + N_WHEELS
    eps = 1e-9
    ctrl = make_controller(name, params, dt_s, n + 1, **gains)
    plant = discretise(params, dt_s)
    sensors = SensorModel.from_params(params, state_space(params))
    xi = np.zeros((n + 1, n))
    xi[1:] = eps * np.eye(n)
    x, c, u_prev = xi[:, :N_STATE], xi[:, N_STATE:N_STATE + n_c], xi[:, N_STATE + n_c:]
    inputs_prev = np.concatenate([u_prev, np.zeros((n + 1, N_WHEELS + 3))], axis=1)
    meas = np.zeros((n + 1, N_MEAS))
    meas[:, :N_LINEAR] = x @ sensors.C.T + inputs_prev @ sensors.D.T
    meas[:, I_ACTUATOR] = u_prev
    pose = BoomPose.nominal(params.boom)
    meas[:, I_POSE] = [pose.luffing_rad, pose.rotation_rad, pose.jet_elevation_rad,
                            pose.jet_azimuth_rad]
    ctrl.set_state(c)
    u = ctrl.compute(meas)
    out = np.concatenate([x @ plant.Ad.T + u @ plant.Bd[:, :N_WHEELS].T, ctrl.get_state(), u],
                         axis=1)
    a_cl = ((out[1:] - out[0]) / eps).T
    lam = np.linalg.eigvals(a_cl)
    nz = lam[np.abs(lam) > 1e-9]
    return LinearAnalysis(eigenvalues=lam, poles=np.log(nz.astype(complex)) / dt_s,
                          dt_s=float(dt_s))


# ------------------------------------------------------------------ test / tuning cases


def paper_random_case(params: TruckParams, duration_s: float = 10.0, seed: int = 0,
                      roughness_class: str = "A") -> tuple[np.ndarray, np.ndarray]:
    """Road (T, 6) [m] and jet force (T,) [N] of the paper's random-road case (Table 2).

    As the env's ``paper_random`` scenario: white-noise road
    (:class:`truck_env.physics.random_roads.WhiteNoiseRoad`, ISO class A, the env's choice that
    reproduces Table 2's passive heave; the paper gives no amplitude) at 10 km/h for 10 s,
    sinusoidal flow 0–120 L/s (Fig. 5a, errata 13; period 4 s).
    """
    from truck_env.physics.profiles import SinusoidalFlow
    from truck_env.physics.random_roads import WhiteNoiseRoad
    from truck_env.physics.spray import jet_reaction_force_n

    dt = params.sim.plant_dt_s
    n = round(duration_s / dt)
    t = dt * np.arange(n)
    road = road_under_wheels(WhiteNoiseRoad(seed=seed, roughness_class=roughness_class),
                             params, 10.0 / 3.6, n)
    jet = np.asarray(jet_reaction_force_n(SinusoidalFlow()(t), params.boom.outlet_area_m2,
                                          params.water.density_kg_m3))
    return road, jet


def bump_case(params: TruckParams, duration_s: float = 10.0, side: str = "left",
              flow_lps: float = 60.0, warmup_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Road (T, 6) [m] and jet force (T,) [N] of the obstacle test (Table 5, Fig. 12).

    As the env's ``bump_one_side``: :class:`truck_env.physics.roads.TriangleBump` (50 mm × 0.5 m,
    an assumption) 1 m ahead under one track, driven over at 3.2 km/h while spraying a
    steady ``flow_lps``. With ``warmup_s`` > 0 the truck first stands still, spraying, for
    that long (T covers warmup_s + duration_s), so that an active suspension has levelled
    the static jet offset before the drive; metrics should then skip the warm-up.
    """
    from truck_env.physics.roads import TriangleBump
    from truck_env.physics.spray import jet_reaction_force_n

    dt = params.sim.plant_dt_s
    n = round((duration_s + warmup_s) / dt)
    t = dt * np.arange(n)
    dist = 3.2 / 3.6 * np.maximum(t - warmup_s, 0.0)
    road = wheel_road_heights_m(TriangleBump(side=side, start_m=1.0), params.vehicle, dist)
    force = jet_reaction_force_n(flow_lps, params.boom.outlet_area_m2,
                                 params.water.density_kg_m3)
    return road, np.full(n, float(force))
