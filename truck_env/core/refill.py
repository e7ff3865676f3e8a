"""Batched precomputation of the per-truck inputs (road under the wheels, jet, pose) in chunks.

Trucks are filled together, without a Python loop over them where it can be avoided:

* deterministic roads (flat, sine, bump) are grouped by equal road objects and sampled with
  one :func:`truck_env.physics.roads.wheel_road_heights_m` call per group;
* seeded gridded roads (white noise, ISO 8608), one per truck, are kept in a :class:`RoadBank`
  and interpolated for all trucks at once with exactly the arithmetic of their ``heights_m``
  (linear between grid points; a test checks the results are bit-identical);
* flow profiles are grouped by profile object (the randomised flow is a per-truck scale),
  held poses use per-truck lever arms computed once per episode, moving poses are grouped.

Only sensor noise (one generator per truck) needs a loop over the trucks being filled.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numba
import numpy as np

from ..physics.params import N_WHEELS, VehicleParams
from ..physics.plant import N_JET
from ..physics.roads import FlatRoad, wheel_distances_m, wheel_road_heights_m
from ..physics.spray import BoomPose, jet_lever_arms, jet_reaction_force_n
from .parts import run_split

BLOCK_SAMPLES = 65_536
"""Road samples interpolated per block (~0.5 MB per temporary: stays in cache)."""
_TRACK_OF_WHEEL = np.array([0, 1, 0, 1, 0, 1])
"""Left track (0) for wheels 0, 2, 4; right (1) for 1, 3, 5 (roads.WHEEL order)."""


def is_gridded(road: Any) -> bool:
    """Seeded random roads on a uniform grid (random_roads._GriddedRandomRoad and subclasses)."""
    return all(hasattr(road, a) for a in ("grid_heights_m", "distance_range_m", "dx_m",
                                          "n_points"))


class RoadBank:
    """The grids of the trucks' gridded roads, side by side, for batched interpolation."""

    def __init__(self, n_envs: int) -> None:
        self.n = n_envs
        self.tracks = np.zeros((n_envs, 2, 2))
        self.lo = np.zeros(n_envs)
        self.hi = np.zeros(n_envs)
        self.dx = np.ones(n_envs)
        self.npts = np.full(n_envs, 2, dtype=np.intp)

    def set(self, i: int, road: Any) -> None:
        grid = np.ascontiguousarray(np.asarray(road.grid_heights_m).T)  # (2, n_points)
        n = grid.shape[1]
        if n > self.tracks.shape[2]:  # grow the bank to the longest road
            bigger = np.zeros((self.n, 2, n))
            bigger[:, :, :self.tracks.shape[2]] = self.tracks
            self.tracks = bigger
        self.tracks[i, :, :n] = grid
        self.lo[i], self.hi[i] = road.distance_range_m
        self.dx[i], self.npts[i] = road.dx_m, road.n_points

    def heights(self, idx: np.ndarray, distance_m: np.ndarray, track: np.ndarray,
                vehicle: VehicleParams | None = None) -> np.ndarray:
        """Heights of trucks ``idx`` at distances (len(idx), ...) on ``track`` (broadcast to
        the distances: 0 left, 1 right), as their roads' ``heights_m`` computes them. With
        ``vehicle``, ``distance_m`` are front-axle distances and the result is the road under
        each wheel (roads.wheel_road_heights_m), shape (len(idx), ..., 6).

        Works through the trucks in blocks so that the temporaries stay in cache."""
        per_truck = max(1, distance_m[0].size) * (N_WHEELS if vehicle is not None else 1)
        block = max(1, BLOCK_SAMPLES // per_truck)
        shape = ((*distance_m.shape, N_WHEELS) if vehicle is not None
                 else np.broadcast_shapes(distance_m.shape, np.shape(track)))
        out = np.empty(shape)
        for a in range(0, len(idx), block):
            d = distance_m[a:a + block]
            if vehicle is not None:
                d = wheel_distances_m(vehicle, d)
            out[a:a + block] = self._heights(idx[a:a + block], d, track)
        return out

    def _heights(self, idx: np.ndarray, distance_m: np.ndarray, track: np.ndarray
                 ) -> np.ndarray:
        shape = (len(idx),) + (1,) * (distance_m.ndim - 1)
        lo, hi = self.lo[idx].reshape(shape), self.hi[idx].reshape(shape)
        if not (np.all(distance_m >= lo) and np.all(distance_m <= hi)):
            raise ValueError("road sampled outside its generated range; increase length_m or "
                             "lead_in_m of the scenario's road")
        u = (distance_m - lo) / self.dx[idx].reshape(shape)
        i = np.minimum(u.astype(np.intp), self.npts[idx].reshape(shape) - 2)
        f = u - i
        width = self.tracks.shape[2]
        flat = (idx.reshape(shape) * 2 + track) * width + i
        data = self.tracks.reshape(-1)
        return data.take(flat) * (1.0 - f) + data.take(flat + 1) * f

    def plant_grid(self, idx: np.ndarray, front0_m: np.ndarray, step_m: np.ndarray,
                   n_sub: int, offsets_m: np.ndarray, out: np.ndarray) -> None:
        """Road under the 6 wheels of trucks ``idx`` (all in the bank) at front-axle distances
        ``front0_m[k, i] + step_m[i]·j``, j < n_sub, into ``out`` (m, len(idx), n_sub·6),
        sample-major then wheel (the env's input layout).

        The uniform-grid fast path of :meth:`heights`: the fractional grid index is
        ``front/dx`` plus a per-truck pattern ``(offset_w − lo)/dx + j·step/dx`` computed once,
        so a sample costs one add instead of distances, offsets and a division; the range is
        checked at the first and last sample of each step (the index is linear in j). Equal
        to :meth:`heights` up to rounding of the index (~1e-16 relative; tests check 1e-12).
        The interpolation itself is compiled (:func:`_interpolate`)."""
        lo, dx = self.lo[idx], self.dx[idx]
        span = (self.hi[idx] - lo) / dx
        # per-truck pattern over (j, wheel), and the per-step part front/dx
        pat = ((offsets_m[None, None, :] - lo[:, None, None]) / dx[:, None, None]
               + (step_m / dx)[:, None, None] * np.arange(n_sub)[None, :, None]
               ).reshape(len(idx), n_sub * N_WHEELS)
        c = front0_m / dx[None, :]  # (m, I)
        lo_pat, hi_pat = pat.min(axis=1), pat.max(axis=1)
        if not (np.all(c + lo_pat >= 0.0) and np.all(c + hi_pat <= span)):
            raise ValueError("road sampled outside its generated range; increase length_m or "
                             "lead_in_m of the scenario's road")
        width = self.tracks.shape[2]
        base = np.tile(((idx[:, None] * 2 + _TRACK_OF_WHEEL[None]) * width).astype(np.int64),
                       (1, n_sub))  # (I, n·6): flat index of each sample's track start
        run_split(_interpolate, len(idx), np.ascontiguousarray(c), pat, base,
                  (self.npts[idx] - 2).astype(np.int64), self.tracks.reshape(-1), out)


@numba.njit(cache=True, nogil=True)
def _interpolate(i0: int, i1: int, c: np.ndarray, pat: np.ndarray, base: np.ndarray,
                 top: np.ndarray, data: np.ndarray, out: np.ndarray) -> None:
    """``out[k, i, q]`` for trucks i0 … i1−1: track ``data`` linear between grid points at
    the fractional index ``u = c[k, i] + pat[i, q]`` (cell ``min(floor u, top[i])`` from
    ``base[i, q]``), with the operations of :meth:`RoadBank.heights` (``h0·(1 − f) + f·h1``).
    A truck's steps one after another, so its few grid cells stay in cache (all trucks'
    grids, ~150 MB at N = 4096, do not): 5x numpy's blocked passes over temporaries
    (measured); trucks in parts over threads from parts.PARALLEL_FROM on."""
    m = c.shape[0]
    nq = pat.shape[1]
    for i in range(i0, i1):
        last = top[i]
        for k in range(m):
            ck = c[k, i]
            for q in range(nq):
                u = ck + pat[i, q]
                j = min(int(u), last)  # u >= 0: truncation = floor
                f = u - j
                p = base[i, q] + j
                out[k, i, q] = data[p] * (1.0 - f) + f * data[p + 1]


@numba.njit(cache=True, nogil=True)
def scatter_signals(r0: int, r1: int, sig: np.ndarray, idx: np.ndarray, ext: np.ndarray,
                    col_now: int) -> None:
    """Rows r0 … r1−1 of ``sig`` (I, m + 1, 9) [F_jet, flow, pose (4) | w (3)] at the
    control-step boundaries into the input slots ``ext`` (m, N, ·) of trucks ``idx``: w(k)
    into columns 0–2, sig(k) at ``col_now``, sig(k+1) before the last column. One pass per
    truck (3 strided numpy copies took 5x as long at N = 4096, measured)."""
    m, n_sig = ext.shape[0], sig.shape[2] - N_JET
    nxt = ext.shape[2] - 1 - n_sig
    for r in range(r0, r1):
        i = idx[r]
        for k in range(m):
            for a in range(N_JET):
                ext[k, i, a] = sig[r, k, n_sig + a]
            for a in range(n_sig):
                ext[k, i, col_now + a] = sig[r, k, a]
                ext[k, i, nxt + a] = sig[r, k + 1, a]


def road_heights(bank: RoadBank, roads: list[Any], idx: np.ndarray, vehicle: VehicleParams,
                 front_m: np.ndarray, gridded: np.ndarray | None = None) -> np.ndarray:
    """(len(idx), ..., 6) road under the wheels for front-axle distances (len(idx), ...).

    ``gridded`` (len(idx),) bool: which roads are in the bank (default: inspect them)."""
    if gridded is None:
        gridded = np.array([is_gridded(roads[i]) for i in idx], dtype=bool)
    if gridded.all():
        return bank.heights(idx, front_m, _TRACK_OF_WHEEL, vehicle)
    out = np.empty((*front_m.shape, N_WHEELS))
    if gridded.any():
        rows = np.flatnonzero(gridded)
        out[rows] = bank.heights(idx[rows], front_m[rows], _TRACK_OF_WHEEL, vehicle)
    groups: dict[Any, list[int]] = defaultdict(list)
    for r in np.flatnonzero(~gridded):
        groups[roads[idx[r]]].append(int(r))
    for road, rows in groups.items():
        if isinstance(road, FlatRoad):
            out[rows] = 0.0  # FlatRoad.heights_m is zero everywhere
        else:
            out[rows] = wheel_road_heights_m(road, vehicle, front_m[rows])
    return out



def preview_heights(bank: RoadBank, roads: list[Any], idx: np.ndarray,
                    points_m: np.ndarray) -> np.ndarray:
    """(len(idx), ..., 2P) left then right track heights at distances (len(idx), ..., P)."""
    out = np.empty((*points_m.shape, 2))
    gridded = np.array([is_gridded(roads[i]) for i in idx], dtype=bool)
    if gridded.any():
        rows = np.flatnonzero(gridded)
        d = points_m[rows][..., None]
        out[rows] = bank.heights(idx[rows], d, np.array([0, 1]))
    groups: dict[Any, list[int]] = defaultdict(list)
    for r in np.flatnonzero(~gridded):
        groups[roads[idx[r]]].append(int(r))
    for road, rows in groups.items():
        out[rows] = road.heights_m(points_m[rows])
    return np.concatenate([out[..., 0], out[..., 1]], axis=-1)


class JetPlan:
    """What :func:`jet_signals` needs from the trucks' episode specs, gathered once per set of
    episodes (Python loops over the trucks here, not at every refill)."""

    def __init__(self, specs: list[Any], arms: list[np.ndarray | None], idx: np.ndarray
                 ) -> None:
        flow_groups: dict[Any, list[int]] = defaultdict(list)
        for r, i in enumerate(idx):
            flow_groups[specs[i].flow].append(r)
        self.flow_groups = dict(flow_groups)
        self.scale = np.array([specs[i].flow_scale for i in idx])
        held = np.array([arms[i] is not None for i in idx], dtype=bool)
        self.held_rows = np.flatnonzero(held)
        sched = [specs[idx[r]].pose for r in self.held_rows]
        self.held_angles = np.array([[p.luffing.value_rad, p.rotation.value_rad,
                                      p.jet_elevation.value_rad, p.jet_azimuth.value_rad]
                                     for p in sched]).reshape(-1, 4)
        self.held_arms = np.array([arms[idx[r]] for r in self.held_rows]).reshape(-1, 3)
        pose_groups: dict[Any, list[int]] = defaultdict(list)
        for r in np.flatnonzero(~held):
            pose_groups[specs[idx[r]].pose].append(int(r))
        self.pose_groups = dict(pose_groups)


def jet_signals(specs: list[Any], arms: list[np.ndarray | None], idx: np.ndarray,
                t_s: np.ndarray, boom: Any, density_kg_m3: float,
                plan: JetPlan | None = None) -> np.ndarray:
    """(len(idx), m, 9) [F_jet, flow, δ, γ, α, β, w (3)] at control times t_s (len(idx), m).

    ``arms[i]``: truck i's constant lever arms when its pose is held, else None. ``plan``:
    a :class:`JetPlan` of the same ``specs, arms, idx`` (built here if None).
    """
    if plan is None:
        plan = JetPlan(specs, arms, idx)
    n, m = t_s.shape
    out = np.empty((n, m, 9))
    for flow, rows in plan.flow_groups.items():
        out[rows, :, 1] = np.asarray(flow(t_s[rows]), dtype=float)
    out[:, :, 1] *= plan.scale[:, None]
    out[:, :, 0] = jet_reaction_force_n(out[:, :, 1], boom.outlet_area_m2, density_kg_m3)
    if plan.held_rows.size:
        _held_pose(plan.held_rows, plan.held_angles, plan.held_arms, out)
    for sched, rows_p in plan.pose_groups.items():
        pose = sched(t_s[rows_p])
        for j, angle in enumerate((pose.luffing_rad, pose.rotation_rad,
                                   pose.jet_elevation_rad, pose.jet_azimuth_rad)):
            out[rows_p, :, 2 + j] = angle
        p = out[rows_p, :, 2:6]
        arms = jet_lever_arms(boom, BoomPose(p[..., 0], p[..., 1], p[..., 2], p[..., 3]))
        out[rows_p, :, 6:9] = arms * out[rows_p, :, 0:1]
    return out


@numba.njit(cache=True)
def _held_pose(rows: np.ndarray, angles: np.ndarray, arms: np.ndarray, out: np.ndarray
               ) -> None:
    """Rows ``rows`` of :func:`jet_signals`' ``out`` with a held pose: its angles (R, 4)
    [rad] at every time and the lever arms (R, 3) [m] times that time's jet force. One pass
    (numpy's broadcasts into the 3- and 4-wide slices cost ~9 ms at N = 4096, measured)."""
    for r in range(rows.shape[0]):
        i = rows[r]
        for k in range(out.shape[1]):
            for a in range(4):
                out[i, k, 2 + a] = angles[r, a]
            f = out[i, k, 0]
            for a in range(3):
                out[i, k, 6 + a] = arms[r, a] * f
