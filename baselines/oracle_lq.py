"""``oracle_lq``: the clairvoyant, force-limited optimum of the attitude cost — a reference
bound, **not** a causal controller (it reads the whole episode's future road and jet).

For one episode it knows the road heights under the six wheels at every plant step and the
generalised jet force of every control step (both as the env samples them, from the episode
spec: :func:`episode_inputs`) and the initial state, and it solves, on the exact discrete
plant, the problem of :mod:`baselines.oracle_cost` (solver: :mod:`baselines.oracle_solver`):

    minimise  Φ = J + λ·F      over force sequences with |U_i| ≤ force limit (25 kN)

J = Σ_c RMS_c / P_c over heave, pitch, roll at the control-step ends (the samples of the env's
``info`` that every metric of ``experiments`` uses), P_c the passive RMS of the same episode
(or given denominators), F the force RMS over every plant step and strut [kN], λ the force
price (:class:`OracleLQGains`). That problem is convex, so its solution is *the* point of the
J-against-F front with slope −λ; sweeping λ traces the front.

**Why this quadratic cost.** J is a sum of RMS, not of squares; the oracle solves LQ problems
whose weights are reweighted until they are Φ's own at the solution, q_c = 1/(2 P_c ρ_c) per
mean square and r = λ/(2F) (:mod:`baselines.oracle_cost`). At that fixed point the LQ
optimum *is* the minimiser of J + λF, not an approximation of it (checked by the gradient of
Φ, ``OracleSolution.kkt_residual``, and by perturbations in the tests).

**What is a bound.** Let J*(F) be the least J of any force sequence within the limit whose
plant-rate force RMS is at most F (the front), on the same episode from the same initial state
over the same horizon, on the linear plant without actuator lag (checked at ``attach``).
(i) Each oracle point (F_λ, J_λ) is attained, so J_λ ≥ J*(F_λ) always; it *equals* J*(F_λ)
only if the iteration has converged to Φ's minimiser — only then is it a lower bound for
other controllers. (ii) Then every controller x within the limit has J_x ≥ J*(F_x) and
J_x + λF_x ≥ J_λ + λF_λ for every λ (the law the tests check). (iii) Between traced prices
the chord is above J* and the tangents J_λ − λ(F − F_λ) below it
(``experiments.oracle_front``). (iv) The env reports the force at the control-step ends
only; for the oracle on ``paper_random`` that is 0.4 % below its plant-rate RMS at MADRC's
force and up to 3 % off at the largest forces (the saturated start), for the causal
controllers < 0.1 % (``experiments.pareto``): bounds quoted in the env's metrics hold to
that sampling difference. (v) J* is for the
denominators given: the per-seed passive RMS (the agent bar's J); for the tables' J from means
plan with the mean passive RMS as ``denominators``.

**In the pipeline** (Contract 2, run as the env's ``base_controller`` at the plant rate):
:meth:`OracleLQController.attach` gives it the env's :class:`truck_env.core.sim.TruckSim`; at
every ``reset(mask)`` it plans the reset trucks' episodes from ``sim.specs`` and then replays
the plan, ``U_m = U*_m − K_m (x_m − x*_m)`` with the state reconstructed exactly from the
measurements (:func:`baselines.lqr.state_reconstruction`); the correction is zero to rounding
on the exact model. Planning time per 10 s episode: ``OraclePlan.solution.solve_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from truck_env.core.spec import EpisodeSpec, scaled_params
from truck_env.physics.params import N_WHEELS, TruckParams
from truck_env.physics.plant import N_STATE, discretise
from truck_env.physics.roads import wheel_road_heights_m
from truck_env.physics.spray import jet_lever_arms, jet_reaction_force_n

from .base import Controller
from .closed_loop import static_state
from .gains import _Gains, _scalar
from .lqr import state_reconstruction
from .oracle_cost import OracleSolution, solve_oracle
from .oracle_solver import simulate_open_loop

N_BODY = 3


@dataclass(frozen=True)
class OracleLQGains(_Gains):
    """The oracle's one tuning choice, where on the J-against-F front it sits, and its solver
    tolerance."""

    force_price_per_kn: float = 0.02
    """λ [1/kN]: the oracle minimises J + λ·F (F the force RMS [kN]); at the optimum the
    front's slope is dJ/dF = −λ."""
    max_iterations: int = 200
    """Reweighting (and active-set) iterations at most [-]."""
    tolerance: float = 1e-6
    """The iteration stops when the RMS values its weights come from match those of their
    solution to this relative error [-] (the weights are then Φ's own to that precision)."""

    def __post_init__(self) -> None:
        o = type(self).__name__
        object.__setattr__(self, "force_price_per_kn",
                           _scalar(o, "force_price_per_kn", self.force_price_per_kn, 0.0, 1e6))
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, int) \
                or not 1 <= self.max_iterations <= 100_000:
            raise ValueError(f"{o}.max_iterations = {self.max_iterations!r} is outside the "
                             "allowed range [1, 100000] (an int)")
        object.__setattr__(self, "tolerance",
                           _scalar(o, "tolerance", self.tolerance, 0.0, 1e-2))


@dataclass(frozen=True)
class EpisodeInputs:
    """One episode's known inputs at the plant rate, as the env samples them (sim.py's time
    grid): road under the wheels ``road_m`` (T, 6) [m] at t = kT + j·dt, generalised jet force
    ``jet_w`` (T, 3) [N, N·m, N·m] sampled at t = kT and held over the control step, the
    initial state ``x0`` (18,) (rest in the static equilibrium on the first road sample under
    the first jet force), ``every`` plant steps per control step, the strut limit [N], and
    the jet reaction force ``jet_force_n`` (T,) [N] behind ``jet_w`` (None if not known)."""

    params: TruckParams
    road_m: np.ndarray
    jet_w: np.ndarray
    x0: np.ndarray
    every: int
    force_limit_n: float
    jet_force_n: np.ndarray | None = None

    @property
    def n_steps(self) -> int:
        """Plant steps T."""
        return int(self.road_m.shape[0])

    def disturbance(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A_d, B_u, d (T, 18)) of the exact discrete plant, d_m = B_r z_r[m] + B_w w[m]."""
        plant = discretise(self.params)
        bd = plant.Bd
        d = (self.road_m @ bd[:, N_WHEELS:2 * N_WHEELS].T
             + self.jet_w @ bd[:, 2 * N_WHEELS:].T)
        return plant.Ad, bd[:, :N_WHEELS], d


def episode_inputs(spec: EpisodeSpec, params: TruckParams, control_dt_s: float,
                   force_limit_n: float) -> EpisodeInputs:
    """The inputs of the episode ``spec`` as the env samples them (road on the plant grid,
    flow, pose and jet on the control grid), with its sprung-mass scale applied."""
    from truck_env.core.steps import plant_steps_per_control

    params = scaled_params(params, spec.sprung_mass_scale)
    dt = params.sim.plant_dt_s
    n_sub = plant_steps_per_control(control_dt_s, dt)
    n_ctrl = max(1, math.floor(spec.duration_s / (n_sub * dt) + 1e-9))  # as sim.reset_trucks
    t_ctrl = n_sub * dt * np.arange(n_ctrl)
    t_plant = (t_ctrl[:, None] + dt * np.arange(n_sub)).reshape(-1)
    road = wheel_road_heights_m(spec.road, params.vehicle,
                                spec.start_distance_m + spec.speed_m_s * t_plant)
    flow = spec.flow_scale * np.asarray(spec.flow(t_ctrl), dtype=float)
    force = np.asarray(jet_reaction_force_n(flow, params.boom.outlet_area_m2,
                                            params.water.density_kg_m3), dtype=float)
    arms = np.broadcast_to(jet_lever_arms(params.boom, spec.pose(t_ctrl)), (n_ctrl, N_BODY))
    jet = np.repeat(force[:, None] * arms, n_sub, axis=0)
    return EpisodeInputs(params, road, jet, static_state(params, road[0], jet[0]), n_sub,
                         float(force_limit_n), np.repeat(force, n_sub))


def passive_rms(inputs: EpisodeInputs) -> np.ndarray:
    """RMS of heave [m], pitch and roll [rad] of the passive truck over the control-step ends
    (what the env's info gives for ``base_controller="passive"``)."""
    a, b, d = inputs.disturbance()
    xs = simulate_open_loop(a, b, d, inputs.x0, np.zeros((inputs.n_steps, N_WHEELS)))
    return np.sqrt(np.mean(xs[inputs.every::inputs.every, :N_BODY] ** 2, axis=0))


@dataclass(frozen=True)
class OraclePlan:
    """The optimal episode: forces (T, 6) [N] and states (T+1, 18), the replay gains by phase
    (every, 6, 18), the denominators P_c used, and the solver's record."""

    u_n: np.ndarray
    x: np.ndarray
    k_phases: np.ndarray
    every: int
    denominators: np.ndarray
    solution: OracleSolution


def plan_episode(inputs: EpisodeInputs, gains: OracleLQGains,
                 denominators: np.ndarray | None = None,
                 warm: OraclePlan | None = None) -> OraclePlan:
    """Solve the oracle problem on one episode. ``denominators`` P_c (3,) [m, rad, rad]:
    default the passive RMS of this episode (:func:`passive_rms`)."""
    den = passive_rms(inputs) if denominators is None else np.asarray(denominators, float)
    a, b, d = inputs.disturbance()
    sol = solve_oracle(a, b, d, inputs.x0, den, gains.force_price_per_kn,
                       inputs.force_limit_n, every=inputs.every,
                       max_iterations=gains.max_iterations, tolerance=gains.tolerance,
                       warm=None if warm is None else warm.solution)
    return OraclePlan(sol.u, sol.x, sol.k_phases, inputs.every, den, sol)


class OracleLQController(Controller):
    """Contract 2 replay of per-truck oracle plans (planned at reset when attached to a sim).

    ``denominators``: None (each episode's own passive RMS, the per-seed J of
    ``agents.evaluate``), or (3,) / (n_envs, 3) fixed values [m, rad, rad]. After the end of
    a plan the forces are zero."""

    name = "oracle_lq"

    def __init__(self, params: TruckParams, dt_s: float, n_envs: int = 1, *,
                 gains: OracleLQGains | None = None,
                 denominators: np.ndarray | None = None) -> None:
        super().__init__(params, dt_s, n_envs)
        if not math.isclose(self.dt_s, params.sim.plant_dt_s, rel_tol=1e-9):
            raise ValueError(f"oracle_lq: dt_s = {dt_s!r} must be the plant step "
                             f"{params.sim.plant_dt_s!r} s (it replays plant-rate plans)")
        self.gains = OracleLQGains() if gains is None else gains
        if not isinstance(self.gains, OracleLQGains):
            raise TypeError(f"gains must be OracleLQGains, got {type(gains).__name__}")
        self._den = None if denominators is None else np.broadcast_to(
            np.asarray(denominators, dtype=float), (self.n_envs, N_BODY)).copy()
        self._recon = state_reconstruction(params)
        self._sim: Any = None
        self.plans: list[OraclePlan | None] = [None] * self.n_envs
        self._specs: list[EpisodeSpec | None] = [None] * self.n_envs
        self._step = np.zeros(self.n_envs, dtype=np.int64)
        self._u = np.zeros((self.n_envs, 1, N_WHEELS))
        self._x = np.zeros((self.n_envs, 1, N_STATE))
        self._k = np.zeros((self.n_envs, 1, N_WHEELS, N_STATE))
        self._len = np.zeros(self.n_envs, dtype=np.int64)
        self._every = 1

    def set_gains(self, gains: OracleLQGains) -> None:
        """A new force price for the next plans (the current plans warm-start them)."""
        if not isinstance(gains, OracleLQGains):
            raise TypeError(f"gains must be OracleLQGains, got {type(gains).__name__}")
        self.gains = gains

    def attach(self, sim: Any) -> None:
        """Plan from ``sim.specs`` at every reset from now on (sim: truck_env.core.sim.TruckSim)."""
        if sim.n != self.n_envs:
            raise ValueError(f"oracle_lq built for {self.n_envs} trucks, sim has {sim.n}")
        if sim.actuator.lag_s != 0.0:
            raise ValueError(f"oracle_lq: actuator lag_s = {sim.actuator.lag_s!r} s is not "
                             "modelled; allowed: 0.0")
        if sim.road_sampling != "plant":
            raise ValueError(f"oracle_lq: road_sampling = {sim.road_sampling!r}; allowed: "
                             "'plant'")
        if not math.isclose(sim.dt, self.dt_s, rel_tol=1e-9):
            raise ValueError(f"oracle_lq: sim plant step {sim.dt!r} s != dt_s {self.dt_s!r}")
        self._sim = sim

    def set_plan(self, i: int, plan: OraclePlan) -> None:
        """Replay ``plan`` on truck ``i`` from now (its step counter is set to 0)."""
        if not any(p is not None for p in self.plans):
            self._every = plan.every
        elif plan.every != self._every:
            raise ValueError(f"oracle_lq: plan with every = {plan.every} plant steps per "
                             f"control step; the other trucks' plans have {self._every}")
        t = plan.u_n.shape[0]
        if t > self._u.shape[1] or self._k.shape[1] != self._every:
            grow, keep = max(t, self._u.shape[1]), self._u.shape[1]
            u, x = np.zeros((self.n_envs, grow, N_WHEELS)), np.zeros((self.n_envs, grow,
                                                                      N_STATE))
            u[:, :keep], x[:, :keep] = self._u, self._x
            k = np.zeros((self.n_envs, self._every, N_WHEELS, N_STATE))
            if self._k.shape[1] == self._every:
                k[:] = self._k
            self._u, self._x, self._k = u, x, k
        self.plans[i] = plan
        self._u[i, :t] = plan.u_n
        self._x[i, :t] = plan.x[:t]
        self._k[i] = plan.k_phases
        self._len[i] = t
        self._step[i] = 0

    def reset(self, mask: np.ndarray | None = None) -> None:
        m = self._check_mask(mask)
        idx = np.arange(self.n_envs) if m is None else np.flatnonzero(m)
        self._step[idx] = 0
        if self._sim is None:
            return
        cfg_lim = float(self._sim.lim)
        for i in idx.tolist():
            spec = self._sim.specs[i]
            if spec is None:
                continue
            inputs = episode_inputs(spec, self.params, self._sim.control_dt, cfg_lim)
            old = self.plans[i] if spec == self._specs[i] else None
            den = None if self._den is None else self._den[i]
            self.set_plan(i, plan_episode(inputs, self.gains, den, warm=old))
            self._specs[i] = spec

    def compute(self, meas: np.ndarray) -> np.ndarray:
        """The plan's forces at each truck's step, corrected by the replay gain (n_envs, 6)."""
        self._check_meas(meas)
        x = meas @ self._recon
        rows = np.arange(self.n_envs)
        m = np.minimum(self._step, self._u.shape[1] - 1)
        dx = x - self._x[rows, m]
        u = self._u[rows, m] - np.einsum("nij,nj->ni", self._k[rows, m % self._every], dx)
        u[self._step >= self._len] = 0.0
        self._step += 1
        return u
