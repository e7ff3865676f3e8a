"""Resets of :class:`truck_env.core.sim.TruckSim`: new episodes for some of its trucks.

A reset loops over the resetting trucks only: it installs the episodes, their maps (own ones
where the masses or the servo lag differ from the nominal truck, built for a chunk of trucks
in one stacked call), puts the trucks at rest in the static equilibrium for the road under
their wheels and the initial jet, starts their sensor chains, writes their first
observations and refills their precomputed inputs (:mod:`truck_env.core.sim_fill`).
"""

from __future__ import annotations

import math
from itertools import compress
from typing import TYPE_CHECKING

import numpy as np

from ..physics.params import N_WHEELS, BoomParams
from ..physics.profiles import AngleProfile, HoldAngle, PoseSchedule
from ..physics.roads import wheel_road_heights_m
from ..physics.sensors import MEAS_SCALE, N_MEAS
from ..physics.spray import BoomPose, jet_lever_arms
from .fused import N_SIG
from .refill import is_gridded
from .reward import REWARD_TERMS
from .spec import EpisodeSpec

if TYPE_CHECKING:
    from .sim import TruckSim


def reset_trucks(sim: TruckSim, idx: np.ndarray, specs: list[EpisodeSpec]) -> None:
    """Start new episodes for trucks ``idx`` (loops over the resetting trucks only), at
    rest in the static equilibrium for the road under the wheels and the initial jet."""
    idx = np.asarray(idx, dtype=np.intp)
    lags = [lag_of(sim, sp) for sp in specs]
    own = np.array([sp.sprung_mass_scale != 1.0 or lag != sim.actuator.lag_s
                    for sp, lag in zip(specs, lags, strict=True)], dtype=bool)
    if own.any():
        sim._make_per_truck()
    sim._jet_plan = None  # the episodes change
    poses = [sp.pose for sp in specs]
    held = [all(isinstance(a, HoldAngle) for a in _angles(p)) for p in poses]
    arms = iter(_held_arms(sim.params.boom, list(compress(poses, held))))
    for i, spec, h in zip(idx, specs, held, strict=True):
        sim.specs[i] = spec
        sim.k0[i] = sim.t
        sim.n_steps[i] = max(1, math.floor(spec.duration_s / sim.control_dt + 1e-9))
        sim._arms[i] = next(arms) if h else None
        sim._gridded[i] = is_gridded(spec.road)
        if sim._gridded[i]:
            sim.bank.set(i, spec.road)
        sim.start_m[i], sim.speed[i] = spec.start_distance_m, spec.speed_m_s
    out = sim.out.copy()  # the previous outputs may still be referenced by an info
    out[idx] = _first_outputs(sim, idx, specs, lags, own)
    for i, spec in zip(idx, specs, strict=True):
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


BUILD_CHUNK = 64
"""Trucks whose own maps are built in one stacked call (fused.PlantMaps.build_many): enough
to share the calls' overhead (measured at N = 256: ~4x faster per truck than one call each,
about flat from 32 trucks on), few enough that the stacks stay small (~0.2 MB of maps a
truck, whatever N)."""


def _first_outputs(sim: TruckSim, idx: np.ndarray, specs: list[EpisodeSpec],
                   lags: list[float], own: np.ndarray) -> np.ndarray:
    """(len(idx), n_out) outputs of trucks ``idx`` at rest in the static equilibrium for the
    road under their wheels and their initial jet; installs each truck's maps (the nominal
    ones, or its own where ``own``, built BUILD_CHUNK trucks at a time) on the way."""
    lay = sim.lay_r
    road0 = np.array([wheel_road_heights_m(sp.road, sim.params.vehicle,
                                           np.array([sp.start_distance_m]))[0]
                      for sp in specs]).reshape(-1, N_WHEELS)
    sig0 = sim._signals(idx, np.zeros((len(idx), 1)))[:, 0]  # (I, 9): [sig (6) | w (3)]
    jet = sig0[:, N_SIG:]
    rows = np.zeros((len(idx), lay.n_in))
    rows[:, lay.ext] = np.hstack([jet, road0, sig0[:, :N_SIG], np.ones((len(idx), 1))])
    out = np.empty((len(idx), lay.n_out))
    for start in range(0, len(idx), BUILD_CHUNK):
        part = np.arange(start, min(start + BUILD_CHUNK, len(idx)))
        for group, mine in ((part[~own[part]], False), (part[own[part]], True)):
            if not group.size:
                continue
            maps = sim.nominal if not mine else sim._build(
                [specs[j].sprung_mass_scale for j in group], [lags[j] for j in group])
            if sim.per_truck:
                w_ctrl, sim._w_plant[idx[group]] = sim._narrow(maps)
                if sim.controller is None:  # read only on that path (TruckSim._make_per_truck)
                    sim._w_ctrl[idx[group]] = w_ctrl
                sim.static_tyre[idx[group]] = sim._static(maps)
            rows[group, :sim.s] = maps.initial_state(road0[group], jet[group])
            # one product per truck, as in a reset of that truck alone
            out[group] = (rows[group, None, :] @ maps.w_reset)[:, 0]
    return out


def _angles(pose: PoseSchedule) -> tuple[AngleProfile, ...]:
    return pose.luffing, pose.rotation, pose.jet_elevation, pose.jet_azimuth


def _held_arms(boom: BoomParams, poses: list[PoseSchedule]) -> np.ndarray:
    """(len(poses), 3) jet lever arms [1, m, m] of held poses (spray.jet_lever_arms): one
    array operation for all trucks (one call per truck was ~7 % of a reset)."""
    angles = np.array([[a.value_rad for a in _angles(p)] for p in poses]).reshape(-1, 4)
    return jet_lever_arms(boom, BoomPose(*angles.T))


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
