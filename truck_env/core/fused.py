"""Fused linear maps of the batched core: plant, actuator lag, sensors, tyre loads, reward
features and limit checks in ONE matrix product per step (rows are trucks)::

    out = [x | u | (base) | w | z_r[0] … z_r[m−1] | sig | 1] @ W
    out = [x⁺ | meas (31) | tyre load (6) | road (6) | base force (6) | reward features (15)
           | limit margins (22)]

* ``x``: the 18-state plant (24 with the servo lag: the applied force is then a state);
  ``u``: the action (control map: scaled by the force limit inside W) or the force [N]
  (plant map); ``w``: generalised jet force, held; ``z_r[j]``: road under the wheels at plant
  step j; ``sig``: [jet force, flow, 4 pose angles], passed through to the measurement.
* Everything in ``out`` is linear (affine through the constant 1) in the inputs: the state
  and measurement by the exact ZOH plant folded over the step (:mod:`truck_env.physics.plant`), the
  tyre load ``static − k_t (z_w − z_r)`` (plant.tyre_forces_n), the features whose squares
  are the reward terms (:mod:`truck_env.core.reward`), and margins that are all < 0 while no
  physical limit is crossed (:mod:`truck_env.core.termination`).

Nothing here adds physics; it only composes the core's matrices.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..physics.actuator import with_lag
from ..physics.params import N_WHEELS, TruckParams
from ..physics.plant import (
    N_DOF,
    N_JET,
    N_STATE,
    StateSpace,
    assemble_state_space,
    check_fold_steps,
    damping_matrix,
    gravity_forces,
    input_matrices,
    mass_matrix,
    static_equilibrium,
    stiffness_matrix,
    zoh,
)
from ..physics.sensors import I_ROLL, I_STROKE, N_LINEAR, N_MEAS, SensorModel
from .reward import RewardWeights
from .spec import scaled_params
from .termination import TerminationLimits

N_SIG = 6
"""Measurement tail passed through: jet force [N], flow [L/s], δ, γ, α, β [rad]."""
N_FEAT = 3 + 2 * N_WHEELS
"""Reward features: Z/Z_ref, θ/θ_ref, φ/φ_ref, U_i/U_max (6), s_i/s_limit (6)."""
N_MARGIN = 4 * N_WHEELS - 2
"""Limit margins (< 0 inside the limits): ±stroke − limit (12), min load − load (6),
±roll − max roll (2), ±(ΣF_L − ΣF_R) − r·ΣF (2)."""
MARGIN_LIFT = slice(2 * N_WHEELS, 3 * N_WHEELS)
"""Margin columns min load − load."""
MARGIN_TRANSFER = slice(3 * N_WHEELS + 2, 4 * N_WHEELS - 2)
"""Margin columns ±(ΣF_L − ΣF_R) − r·ΣF."""
_LEFT = np.array([0, 2, 4])
_RIGHT = np.array([1, 3, 5])


def lagged_zoh(ss: StateSpace, lags_s: np.ndarray, dt_s: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Bd) (k, 24, ·) of the 24-state ZOH plants [x, U_applied] of a stack of k models
    with servo lags ``lags_s`` (k,) [s] (actuator.with_lag); for τ = 0 the exact limit: the
    plant sees the command over the step and U_applied⁺ = U_cmd."""
    n = N_STATE + N_WHEELS
    ad = np.zeros((len(lags_s), n, n))
    bd = np.zeros((len(lags_s), n, ss.B.shape[-1]))
    pos = lags_s > 0.0
    if pos.any():
        ss_pos = StateSpace(A=ss.A[pos], B_u=ss.B_u[pos], B_r=ss.B_r[pos], B_w=ss.B_w[pos])
        lag = with_lag(ss_pos, lags_s[pos])
        ad[pos], bd[pos] = zoh(lag.A, lag.B, dt_s)
    if not pos.all():
        zero = ~pos
        a0, b0 = zoh(ss.A[zero], ss.B[zero], dt_s)
        ad[zero, :N_STATE, :N_STATE] = a0
        bd[zero, :N_STATE] = b0
        bd[zero, N_STATE:, :N_WHEELS] = np.eye(N_WHEELS)
    return ad, bd


def fold(ad: np.ndarray, bd: np.ndarray, n_steps: int) -> tuple[np.ndarray, ...]:
    """Compose ``n_steps`` steps of ``x⁺ = Ad x + Bd [U, z_r, w]`` (any state size; leading
    axes of ``ad``, ``bd`` (..., S, ·) are a stack of plants).

    Returns (phi, g_u, g_w, g_r) with g_r (..., S, 6·n) step-major: the algebra of
    :meth:`truck_env.physics.plant.DiscretePlant.folded`, which is fixed to the 18-state plant.
    """
    check_fold_steps(n_steps)
    bu, br, bw = bd[..., :N_WHEELS], bd[..., N_WHEELS:2 * N_WHEELS], bd[..., 2 * N_WHEELS:]
    powers = [np.eye(ad.shape[-1])]
    for _ in range(n_steps):
        powers.append(ad @ powers[-1])
    acc = sum(powers[:n_steps])
    g_r = np.concatenate([powers[n_steps - 1 - j] @ br for j in range(n_steps)], axis=-1)
    return powers[n_steps], acc @ bu, acc @ bw, g_r


@dataclass(frozen=True)
class Layout:
    """Row (input) and column (output) positions of a fused map with ``n_road`` samples.

    Inputs ``[x | u | (base) | w | road | sig | 1]`` (``base``, the base controller's force,
    only in the plant map: passed through to the output); outputs
    ``[x⁺ | meas | tyre | road_last | base | feat | margin]``.
    """

    s: int
    n_road: int
    has_base: bool = False
    with_now: bool = False
    """Control map: the precomputed input also carries [sig at the step's start | 1] (7 rows
    the map ignores) ahead of [sig at its end | 1], for the plant-rate sub-steps."""

    @property
    def n_in(self) -> int:
        return self.ext.stop

    @property
    def u(self) -> slice:
        return slice(self.s, self.s + N_WHEELS)

    @property
    def base_in(self) -> slice:
        return slice(self.s + N_WHEELS, self.s + (2 if self.has_base else 1) * N_WHEELS)

    @property
    def ext(self) -> slice:
        """[w | road | sig | 1]: the precomputed part of the input."""
        start = self.base_in.stop
        extra = N_SIG + 1 if self.with_now else 0
        return slice(start, start + N_JET + N_WHEELS * self.n_road + extra + N_SIG + 1)

    def road(self, j: int) -> slice:
        start = self.ext.start + N_JET + N_WHEELS * j
        return slice(start, start + N_WHEELS)

    @property
    def w(self) -> slice:
        return slice(self.ext.start, self.ext.start + N_JET)

    @property
    def sig(self) -> slice:
        return slice(self.ext.stop - 1 - N_SIG, self.ext.stop - 1)

    # output columns
    @property
    def meas(self) -> slice:
        return slice(self.s, self.s + N_MEAS)

    def _after(self, start: int, size: int) -> slice:
        return slice(start, start + size)

    @property
    def tyre(self) -> slice:
        return self._after(self.meas.stop, N_WHEELS)

    @property
    def road_last(self) -> slice:
        return self._after(self.tyre.stop, N_WHEELS)

    @property
    def base(self) -> slice:
        return self._after(self.road_last.stop, N_WHEELS)

    @property
    def feat(self) -> slice:
        return self._after(self.base.stop, N_FEAT)

    @property
    def margin(self) -> slice:
        return self._after(self.feat.stop, N_MARGIN)

    @property
    def n_out(self) -> int:
        return self.margin.stop


@dataclass(frozen=True)
class OutputSpec:
    """What the derived outputs need: force limit, reward references, limits."""

    force_limit_n: float
    stroke_limit_m: float
    reward: RewardWeights
    limits: TerminationLimits

    @property
    def stop_limit_m(self) -> float:
        return self.stroke_limit_m if self.limits.stroke_limit_m is None else \
            self.limits.stroke_limit_m


ROAD_SAMPLINGS = ("plant", "control_linear")
"""How the road enters a control step: ``"plant"`` (default) sampled at every plant step;
``"control_linear"`` sampled at the control-step boundaries k and k+1 and linear in time in
between, folded exactly into the control map (2 samples per wheel instead of n)."""


def linear_road_fold(g_r: np.ndarray, n_sub: int) -> tuple[np.ndarray, tuple[float, float]]:
    """(..., S, 12) [G0 | G1] with z_r(j) = (1 − j/n) z_k + (j/n) z_{k+1} folded into g_r
    (..., S, 6n), and the weights of (z_k, z_{k+1}) in the last plant step's road input."""
    g0 = np.zeros((*g_r.shape[:-1], N_WHEELS))
    g1 = np.zeros_like(g0)
    for j in range(n_sub):
        blk = g_r[..., N_WHEELS * j:N_WHEELS * (j + 1)]
        g0 += (1.0 - j / n_sub) * blk
        g1 += (j / n_sub) * blk
    last = (n_sub - 1) / n_sub
    return np.concatenate([g0, g1], axis=-1), (1.0 - last, last)


def _t(a: np.ndarray) -> np.ndarray:
    """Transpose of the last two axes (of each matrix of a stack)."""
    return np.swapaxes(a, -1, -2)


def _fat(phi: np.ndarray, g_u: np.ndarray, g_w: np.ndarray, g_r: np.ndarray,
         c_meas: np.ndarray, d_meas: np.ndarray, u_scale: float, lagged: bool,
         static_tyre: np.ndarray, kt: np.ndarray, spec: OutputSpec,
         has_base: bool = False, with_now: bool = False,
         last_w: tuple[float, ...] | None = None) -> np.ndarray:
    """The fused maps (k, n_in, n_out) of k trucks: matrices (k, ·, ·) or shared (·, ·),
    static tyre loads (k, 6) [N]. ``last_w``: weight of each road sample in the last plant
    step's road input (default: the last sample alone)."""
    s, n_road = phi.shape[-1], g_r.shape[-1] // N_WHEELS
    lay = Layout(s, n_road, has_base, with_now)
    if last_w is None:
        last_w = (0.0,) * (n_road - 1) + (1.0,)
    rows = lay.n_in
    lead = np.broadcast_shapes(phi.shape[:-2], c_meas.shape[:-2], static_tyre.shape[:-1])

    def full(a: np.ndarray) -> np.ndarray:  # a map shared by the trucks, once per truck
        return np.broadcast_to(a, (*lead, *a.shape[-2:]))

    one = np.zeros((rows, 1))
    one[-1] = 1.0
    lin = np.zeros((*lead, rows, s + N_LINEAR))  # [x⁺ | linear measurement]
    lin[..., :s, :s] = _t(phi)
    lin[..., lay.u, :s] = u_scale * _t(g_u)
    lin[..., lay.w, :s] = _t(g_w)
    lin[..., lay.road(0).start:lay.road(n_road - 1).stop, :s] = _t(g_r)
    lin[..., s:] = lin[..., :s] @ _t(c_meas)
    # y sees the inputs held over the last plant step: U, w and the last road sample
    lin[..., lay.u, s:] += u_scale * _t(d_meas[..., :N_WHEELS])
    lin[..., lay.w, s:] += _t(d_meas[..., 2 * N_WHEELS:])
    for j, wj in enumerate(last_w):
        if wj:
            lin[..., lay.road(j), s:] += wj * _t(d_meas[..., N_WHEELS:2 * N_WHEELS])
    applied = np.zeros((*lead, rows, N_WHEELS))
    if lagged:
        applied[:] = lin[..., N_STATE:N_STATE + N_WHEELS]
    else:
        applied[..., lay.u, :] = u_scale * np.eye(N_WHEELS)
    sig = np.zeros((rows, N_SIG))
    sig[lay.sig] = np.eye(N_SIG)
    meas = np.concatenate([lin[..., s:], applied, full(sig)], axis=-1)
    tyre = one * static_tyre[..., None, :] - lin[..., 3:N_DOF] * kt
    road_last = np.zeros((rows, N_WHEELS))
    for j, wj in enumerate(last_w):
        if wj:
            tyre[..., lay.road(j), :] += wj * np.diag(kt)
            road_last[lay.road(j)] = wj * np.eye(N_WHEELS)
    base = np.zeros((rows, N_WHEELS))
    if has_base:
        base[lay.base_in] = np.eye(N_WHEELS)
    r = spec.reward
    feat = np.concatenate([lin[..., 0:1] / r.heave_ref_m,
                           lin[..., 1:2] / math.radians(r.pitch_ref_deg),
                           lin[..., 2:3] / math.radians(r.roll_ref_deg),
                           applied / spec.force_limit_n,
                           meas[..., I_STROKE] / spec.stroke_limit_m], axis=-1)
    lim = spec.limits
    stroke, stop = meas[..., I_STROKE], spec.stop_limit_m
    roll, roll_max = meas[..., I_ROLL:I_ROLL + 1], math.radians(lim.max_roll_deg)
    left = tyre[..., _LEFT].sum(-1, keepdims=True)
    right = tyre[..., _RIGHT].sum(-1, keepdims=True)
    ratio = lim.max_load_transfer_ratio
    margin = np.concatenate([stroke - stop * one, -stroke - stop * one,
                             lim.min_tyre_force_n * one - tyre,
                             roll - roll_max * one, -roll - roll_max * one,
                             (left - right) - ratio * (left + right),
                             (right - left) - ratio * (left + right)], axis=-1)
    return np.concatenate([lin[..., :s], meas, tyre, full(road_last), full(base), feat,
                           margin], axis=-1)


@dataclass(frozen=True)
class PlantMaps:
    """Fused maps for one parameter set (see the module docstring), or for a stack of k
    trucks (:meth:`build_many`: a leading truck axis on w_control, w_plant, w_reset)."""

    w_control: np.ndarray
    """One control step of n plant steps, action input (scaled by the force limit)."""
    w_plant: np.ndarray
    """One plant step, force input [N] (base-controller mode)."""
    w_reset: np.ndarray
    """No time step: the outputs at the current state with held inputs (one road sample)."""
    equilibrium: np.ndarray
    """(9, 9) q = K⁻¹ [R | P] [z_r, w]: static equilibrium on a road with a jet."""
    n_states: int
    n_sub: int

    @classmethod
    def build(cls, params: TruckParams, n_sub: int, lag_s: float,
              spec: OutputSpec, road_sampling: str = "plant",
              lagged: bool | None = None) -> PlantMaps:
        """The maps of one truck: :meth:`build_many` with k = 1 and mass scale 1."""
        return cls.build_many(params, n_sub, spec, [1.0], [lag_s], road_sampling,
                              lagged).truck(0)

    @classmethod
    def build_many(cls, params: TruckParams, n_sub: int, spec: OutputSpec,
                   mass_scales: Sequence[float], lags_s: Sequence[float],
                   road_sampling: str = "plant", lagged: bool | None = None
                   ) -> PlantMaps:
        """The maps of k trucks, a stack (w_* of shape (k, ·, ·)) made by stacked products:
        truck j has ``params`` with its sprung masses scaled by ``mass_scales[j]``
        (spec.scaled_params, validated) and the servo lag ``lags_s[j]`` [s].

        What the masses do not change (K, C, the input maps, the equilibrium map) is computed
        once; the rest is the same arithmetic per truck as one build each. ``lagged``: the
        24-state layout with the applied force as a state (default: when a lag is > 0); with
        ``lag_s = 0`` it is the exact limit τ → 0 (the force follows the command within the
        plant step), so trucks of one batch may differ in lag.
        """
        if road_sampling not in ROAD_SAMPLINGS:
            raise ValueError(f"road_sampling = {road_sampling!r}; allowed: {ROAD_SAMPLINGS}")
        lags = np.asarray(lags_s, dtype=float).reshape(-1)
        scaled = [scaled_params(params, m) for m in mass_scales]
        if len(scaled) != len(lags) or not scaled:
            raise ValueError(f"build_many: {len(scaled)} mass scales and {len(lags)} lags; "
                             "expected the same number, at least one")
        dt = params.sim.plant_dt_s
        k = stiffness_matrix(params)
        f_u, f_r, f_w = input_matrices(params)
        ss = assemble_state_space(np.array([np.diag(mass_matrix(p)) for p in scaled]), k,
                                  damping_matrix(params), f_u, f_r, f_w)
        sensor = SensorModel.from_params(params, ss)
        c, d = sensor.C, sensor.D
        lagged = bool((lags > 0.0).any()) if lagged is None else lagged
        if lagged:
            ad, bd = lagged_zoh(ss, lags, dt)
            # the applied force is the lag state: it enters y through C, not through D
            c_meas = np.concatenate([c, d[..., :N_WHEELS]], axis=-1)
            d_meas = np.concatenate([np.zeros_like(d[..., :N_WHEELS]), d[..., N_WHEELS:]],
                                    axis=-1)
        else:
            ad, bd = zoh(ss.A, ss.B, dt)
            c_meas, d_meas = c, d
        folded = fold(ad, bd, n_sub)
        s = ad.shape[-1]
        one_step = (ad, bd[..., :N_WHEELS], bd[..., 2 * N_WHEELS:],
                    bd[..., N_WHEELS:2 * N_WHEELS])
        still = (np.eye(s), np.zeros((s, N_WHEELS)), np.zeros((s, N_JET)),
                 np.zeros((s, N_WHEELS)))
        gravity = np.array([gravity_forces(p) for p in scaled])
        static = static_equilibrium(params, gravity).tyre_load_n  # K is the same for all
        kt = np.asarray(params.vehicle.tyre_stiffness_n_per_m)
        common = (c_meas, d_meas)
        last_w = None
        if road_sampling == "control_linear":
            g_lin, last_w = linear_road_fold(folded[3], n_sub)
            folded = (*folded[:3], g_lin)
        w_control = _fat(*folded, *common, spec.force_limit_n, lagged, static, kt, spec,
                         with_now=True, last_w=last_w)
        w_plant = _fat(*one_step, *common, 1.0, lagged, static, kt, spec, has_base=True)
        w_reset = _fat(*still, *common, 1.0, lagged, static, kt, spec)
        equilibrium = np.linalg.solve(k, np.hstack([f_r, f_w]))
        return cls(w_control=w_control, w_plant=w_plant, w_reset=w_reset,
                   equilibrium=equilibrium, n_states=s, n_sub=n_sub)

    def truck(self, j: int) -> PlantMaps:
        """Truck j's maps of a stack (views)."""
        return replace(self, w_control=self.w_control[j], w_plant=self.w_plant[j],
                       w_reset=self.w_reset[j])

    def initial_state(self, road_m: np.ndarray, jet_w: np.ndarray) -> np.ndarray:
        """(N, S) rest at the static equilibrium for road heights (N, 6) [m] and jet (N, 3)
        [N, N·m, N·m] (the equilibrium map is the same for every truck of a stack)."""
        x = np.zeros((road_m.shape[0], self.n_states))
        # one product per row: a truck's start does not depend on who resets with it
        x[:, :N_DOF] = (np.hstack([road_m, jet_w])[:, None, :] @ self.equilibrium.T)[:, 0]
        return x
