"""The batched core's refills: precomputed road, jet, pose and preview inputs.

Functions of a :class:`truck_env.core.sim.TruckSim` (its buffers ``ext_buf``, ``prev_buf``), split
from :mod:`truck_env.core.sim` to keep that module about stepping; the
batched arithmetic itself is in :mod:`truck_env.core.refill`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..physics.params import N_WHEELS
from ..physics.plant import N_JET
from .parts import run_split
from .refill import JetPlan, jet_signals, preview_heights, road_heights, scatter_signals

if TYPE_CHECKING:
    from .sim import TruckSim


def signals(sim: TruckSim, idx: np.ndarray, t_s: np.ndarray, everyone: bool = False
            ) -> np.ndarray:
    """(len(idx), m, 9) [F_jet, flow, δ, γ, α, β, w (3)] at control times t_s.
    ``everyone``: idx is all trucks; their JetPlan is kept until the next reset."""
    plan = None
    if everyone:
        if sim._jet_plan is None:
            sim._jet_plan = JetPlan(sim.specs, sim._arms, idx)
        plan = sim._jet_plan
    return jet_signals(sim.specs, sim._arms, idx, t_s, sim.params.boom,
                       sim.params.water.density_kg_m3, plan)


def preview(sim: TruckSim, idx: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """(len(idx), m, 2P) road heights ahead of the front axle at t_s: left P, right P."""
    d = np.asarray(sim.obs_config.preview_distances_m)
    s = sim.start_m[idx, None] + sim.speed[idx, None] * t_s
    return preview_heights(sim.bank, [sp.road if sp is not None else None
                                       for sp in sim.specs], idx, s[..., None] + d)


def fill_many(sim: TruckSim, idx: np.ndarray, slot0: int, k_start: np.ndarray) -> None:
    """Precompute trucks' inputs for steps k_start, k_start+1, … into slots slot0 … K−1
    (all trucks together: see :mod:`truck_env.core.refill`)."""
    m = sim.k_chunk - slot0
    if m <= 0 or len(idx) == 0:
        return
    ks = np.minimum(k_start[:, None] + np.arange(m), sim.n_steps[idx, None] - 1)
    t_ctrl = ks * sim.control_dt  # past an episode's end: clamped, never used
    # signals at the start (k) and the end (k+1) of each step
    ks_sig = np.minimum(k_start[:, None] + np.arange(m + 1), sim.n_steps[idx, None])
    everyone = len(idx) == sim.n and bool((idx == np.arange(sim.n)).all())  # a slice
    sig_all = signals(sim, idx, ks_sig * sim.control_dt, everyone)  # (I, m + 1, 9)
    ext = sim.ext_buf[slot0:]
    run_split(scatter_signals, len(idx), sig_all, idx, ext, sim._col_now)
    fill_road(sim, idx, t_ctrl, ext, everyone)
    if sim.prev_buf is not None:
        sim.prev_buf[slot0:, idx] = preview(sim, idx, t_ctrl + sim.control_dt
                                                   ).transpose(1, 0, 2)
    if sim.one is not None:
        sim.one.prefold(sim, slot0)


def fill_road(sim: TruckSim, idx: np.ndarray, t_ctrl: np.ndarray, ext: np.ndarray,
              everyone: bool) -> None:
    """Road under the wheels at every plant step of control times t_ctrl (I, m) into the
    road columns of ``ext`` (m, N, ·): gridded roads by the bank's uniform-grid path,
    the others by their profiles (refill.road_heights)."""
    n, (n_i, m) = sim.n_sub, t_ctrl.shape
    cols = slice(N_JET, N_JET + N_WHEELS * sim.n_road)
    if sim.road_linear:  # the boundaries k and k+1 of each step: 2 "sub-steps" of T
        n, dt = 2, sim.control_dt
    else:
        dt = sim.dt
    grid = sim._gridded[idx]
    g = np.flatnonzero(grid)
    if g.size:
        ig = idx[g]
        front0 = (sim.start_m[ig, None] + sim.speed[ig, None] * t_ctrl[g]).T  # (m, G)
        step = sim.speed[ig] * dt
        if everyone and g.size == n_i:
            sim.bank.plant_grid(ig, front0, step, n, sim._offsets, ext[:, :, cols])
        else:
            tmp = np.empty((m, g.size, n * N_WHEELS))
            sim.bank.plant_grid(ig, front0, step, n, sim._offsets, tmp)
            ext[:, ig, cols] = tmp
    other = np.flatnonzero(~grid)
    if other.size:
        io = idx[other]
        t_plant = t_ctrl[other, :, None] + dt * np.arange(n)
        s = sim.start_m[io, None, None] + sim.speed[io, None, None] * t_plant
        roads = [sp.road if sp is not None else None for sp in sim.specs]
        road = road_heights(sim.bank, roads, io, sim.params.vehicle, s,
                            np.zeros(io.size, dtype=bool))  # (O, m, n, 6)
        ext[:, io, cols] = road.reshape(io.size, m, -1).transpose(1, 0, 2)


__all__ = ["fill_many", "fill_road", "preview", "signals"]
