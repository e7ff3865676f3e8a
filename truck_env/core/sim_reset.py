"""Resets of :class:`truck_env.core.sim.TruckSim`: new episodes for some of its trucks.

A reset loops over the resetting trucks only: it installs the episode (its own maps when the
masses or the servo lag differ from the nominal truck), puts the truck at rest in the static
equilibrium for the road under its wheels and the initial jet, starts its sensor chain, writes
its first observation and refills its precomputed inputs (:mod:`truck_env.core.sim_fill`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..physics.params import N_WHEELS
from ..physics.profiles import HoldAngle
from ..physics.roads import wheel_road_heights_m
from ..physics.sensors import MEAS_SCALE, N_MEAS
from ..physics.spray import jet_lever_arms
from .fused import N_SIG
from .refill import is_gridded
from .reward import REWARD_TERMS
from .spec import EpisodeSpec, scaled_params

if TYPE_CHECKING:
    from .sim import TruckSim


def reset_trucks(sim: TruckSim, idx: np.ndarray, specs: list[EpisodeSpec]) -> None:
    """Start new episodes for trucks ``idx`` (a loop over the resetting trucks only), at
    rest in the static equilibrium for the road under the wheels and the initial jet."""
    idx = np.asarray(idx, dtype=np.intp)
    lags = [lag_of(sim, sp) for sp in specs]
    if any(sp.sprung_mass_scale != 1.0 or lag != sim.actuator.lag_s
           for sp, lag in zip(specs, lags, strict=True)):
        sim._make_per_truck()
    sim._jet_plan = None  # the episodes change
    out = sim.out.copy()  # the previous outputs may still be referenced by an info
    lay = sim.lay_r
    for i, spec, lag in zip(idx, specs, lags, strict=True):
        sim.specs[i] = spec
        sim.k0[i] = sim.t
        sim.n_steps[i] = max(1, math.floor(spec.duration_s / sim.control_dt + 1e-9))
        maps = sim.nominal
        if sim.per_truck:
            if spec.sprung_mass_scale != 1.0 or lag != sim.actuator.lag_s:
                maps = sim._build(scaled_params(sim.params, spec.sprung_mass_scale), lag)
            sim._w_ctrl[i], sim._w_plant[i] = sim._narrow(maps)
            sim.static_tyre[i] = sim._static(maps)
        road0 = wheel_road_heights_m(spec.road, sim.params.vehicle,
                                     np.array([spec.start_distance_m]))
        sched = spec.pose
        held = all(isinstance(a, HoldAngle) for a in (
            sched.luffing, sched.rotation, sched.jet_elevation, sched.jet_azimuth))
        sim._arms[i] = jet_lever_arms(sim.params.boom, sched(np.zeros(()))) if held \
            else None
        sim._gridded[i] = is_gridded(spec.road)
        if sim._gridded[i]:
            sim.bank.set(i, spec.road)
        sim.start_m[i], sim.speed[i] = spec.start_distance_m, spec.speed_m_s
        sig0 = sim._signals(np.array([i]), np.zeros((1, 1)))[0]
        row = np.zeros((1, lay.n_in))
        row[:, :sim.s] = maps.initial_state(road0, sig0[:, N_SIG:])
        row[:, lay.ext] = np.hstack([sig0[:, N_SIG:], road0, sig0[:, :N_SIG], [[1.0]]])
        out[i] = (row @ maps.w_reset)[0]
        reading = out[i][sim.lay_c.meas]
        if sim.sensors is not None:
            reading = sim.seen[i] = sim.sensors.reset(
                i, np.random.default_rng(spec.noise_seed), reading, spec.sensor_noise_scale,
                spec.sensor_bias_scale, spec.sensor_delay_steps)
        elif spec.sensor_delay_steps:
            raise ValueError(f"episode asks for a sensor delay of {spec.sensor_delay_steps} "
                             "plant steps but the env has exact sensors: give the env "
                             "sensors= or a randomization with sensor_delay_steps")
        prev = None if sim.prev_buf is None else sim._preview(np.array([i]),
                                                              np.zeros((1, 1)))[0, 0]
        observe_one(sim, i, out[i], reading, prev)
    sim._fill_many(idx, sim.p, np.zeros(len(idx), dtype=np.int64))
    sim.out = out
    sim.terms[idx] = 0.0
    sim.code[idx] = 0
    sim._any_code = bool(sim.code.any())
    sim.n_clipped[idx] = 0
    if sim.controller is not None:
        mask = np.zeros(sim.n, dtype=bool)
        mask[idx] = True
        sim.controller.reset(mask=mask)
    if sim.one is not None:  # its Python copies of the clock, clip count, code, terms
        sim.one.k0, sim.one.n_clip, sim.one.code = sim.t, 0, 0
        sim._last_terms = [0.0] * (len(REWARD_TERMS) + 1)

def lag_of(sim: TruckSim, spec: EpisodeSpec) -> float:
    """The episode's servo lag [s] (its own draw or the env's), checked for the layout."""
    lag = sim.actuator.lag_s if spec.actuator_lag_s is None else spec.actuator_lag_s
    if lag != sim.actuator.lag_s and not sim.lagged:
        raise ValueError(f"episode asks for actuator_lag_s = {lag!r} but the env was built "
                         "without lag states: give the env actuator_lag_s > 0 or a "
                         "randomization with actuator_lag_s")
    return lag

def observe_one(sim: TruckSim, i: int, out_row: np.ndarray, reading: np.ndarray,
                 prev: np.ndarray | None) -> None:
    sim.obs[i, :N_MEAS] = reading / MEAS_SCALE
    if sim.obs_config.include_base_force:
        sim.obs[i, sim._col_base:sim._col_base + N_WHEELS] = 0.0
    if prev is not None:
        sim.obs[i, sim._col_prev:] = prev / sim.obs_config.preview_scale_m
