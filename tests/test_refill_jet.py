"""The jet's inputs precomputed per chunk (truck_env.core.refill.jet_signals) against the
spray law per truck: F = ρ q² / A (eq 4) of the scaled flow, w = F · lever arms at the pose
(eq 5; a held pose's constant arms as given), for trucks with a held pose and trucks whose
monitor moves, in any order."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import truck_env  # noqa: F401  (registers the env)
from truck_env.core.refill import jet_signals
from truck_env.physics.spray import jet_lever_arms, jet_reaction_force_n


def _sims() -> list:
    sims = []
    for scenario in ("paper_random", "monitor_sweep"):  # held poses, a moving monitor
        venv = gym.make_vec("FireTruckAttitude-v0", num_envs=3,
                            vectorization_mode="vector_entry_point", scenario=scenario)
        venv.reset(seed=11)
        sims.append(venv.unwrapped.sim)
    return sims


def test_jet_signals_follow_the_spray_law_for_held_and_moving_poses() -> None:
    held, moving = _sims()
    specs = [*held.specs, *moving.specs]
    assert all(a is not None for a in held._arms) and all(a is None for a in moving._arms)
    # each held truck's own arms (a row given another truck's would show)
    arms = [a * (1.0 + 0.25 * i) for i, a in enumerate(held._arms)] + list(moving._arms)
    idx = np.array([4, 0, 3, 2, 5])  # mixed, out of order, truck 1 left out
    t_s = np.linspace(0.0, 3.0, 7)[None, :] + 0.1 * np.arange(len(idx))[:, None]
    b, rho = held.params.boom, held.params.water.density_kg_m3
    got = jet_signals(specs, arms, idx, t_s, b, rho)
    assert got.shape == (len(idx), t_s.shape[1], 9)
    for r, i in enumerate(idx):
        spec = specs[i]
        flow = spec.flow_scale * np.asarray(spec.flow(t_s[r]), dtype=float)
        force = jet_reaction_force_n(flow, b.outlet_area_m2, rho)
        pose = spec.pose(t_s[r])
        angles = np.broadcast_to(np.stack([pose.luffing_rad, pose.rotation_rad,
                                           pose.jet_elevation_rad, pose.jet_azimuth_rad],
                                          axis=-1), (t_s.shape[1], 4))
        lever = np.broadcast_to(jet_lever_arms(b, pose) if arms[i] is None else arms[i],
                                (t_s.shape[1], 3))
        np.testing.assert_allclose(got[r, :, 0], force, rtol=1e-14)
        np.testing.assert_allclose(got[r, :, 1], flow, rtol=1e-14)
        np.testing.assert_allclose(got[r, :, 2:6], angles, rtol=1e-14)
        np.testing.assert_allclose(got[r, :, 6:9], force[:, None] * lever, rtol=1e-13,
                                   atol=1e-9)
