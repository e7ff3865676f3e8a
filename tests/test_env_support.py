"""Helpers shared by the env tests: a tiny plant-rate controller and an independent reference
simulation written directly on the physics core (plant.discretise, SensorModel, roads, spray),
one plant step at a time, to check the env's fused maps against."""

from __future__ import annotations

from typing import Any

import numpy as np

from truck_env.physics.plant import N_BODY, N_DOF, N_STATE, discretise, state_space
from truck_env.physics.roads import wheel_road_heights_m
from truck_env.physics.sensors import I_ATTITUDE, I_STROKE, N_MEAS, SensorModel
from truck_env.physics.spray import jet_lever_arms, jet_reaction_force_n


class ProportionalController:
    """Contract 2 controller for tests: forces opposing stroke and attitude, batched."""

    def __init__(self, n_envs: int = 1, gain_n_per_m: float = 40_000.0,
                 attitude_gain_n: float = 2e5) -> None:
        self.n_envs = n_envs
        self.gain = gain_n_per_m
        self.att = attitude_gain_n
        self.calls = 0
        self.resets: list[np.ndarray | None] = []

    def reset(self, mask: np.ndarray | None = None) -> None:
        self.resets.append(None if mask is None else np.array(mask))

    def compute(self, meas: np.ndarray) -> np.ndarray:
        meas = np.asarray(meas)
        assert meas.shape == (self.n_envs, N_MEAS), meas.shape
        self.calls += 1
        heave = meas[:, I_ATTITUDE][:, :1]
        return -self.gain * meas[:, I_STROKE] - self.att * heave


class ZeroController(ProportionalController):
    """Always zero force: with residual_scale = 1 the env reduces to the no-base env."""

    def compute(self, meas: np.ndarray) -> np.ndarray:
        super().compute(meas)
        return np.zeros((self.n_envs, 6))


def reference_rollout(env: Any, actions: np.ndarray, controller: Any = None,
                      residual_scale: float = 0.2) -> dict[str, np.ndarray]:
    """Re-simulate the episode the (reset) single env is in, one plant step at a time.

    Uses only the physics core: ZOH plant (18 states, no lag), sensors, road under the
    wheels at every plant step, jet held over each control step. Returns per control step
    heave/pitch/roll and strokes.
    """
    sim = env.unwrapped.sim
    spec = sim.specs[0]
    params = sim.params
    dt, n_sub, lim = sim.dt, sim.n_sub, sim.lim
    plant = discretise(params)
    ss = state_space(params)
    sensor = SensorModel.from_params(params, ss)
    x = np.zeros(N_STATE)
    x[:N_DOF] = sim.x[0, :N_DOF]  # the env's equilibrium start (checked separately)
    meas = sim.meas[0].copy()
    b = params.boom
    out = {"attitude": [], "stroke": [], "actuator": []}
    for k, a in enumerate(actions):
        t0 = k * sim.control_dt
        flow = spec.flow_scale * float(spec.flow(np.array(t0)))
        force = float(jet_reaction_force_n(flow, b.outlet_area_m2, params.water.density_kg_m3))
        pose = spec.pose(np.array(t0))
        w = force * jet_lever_arms(b, pose)
        meas[-6:] = [force, flow, float(pose.luffing_rad), float(pose.rotation_rad),
                     float(pose.jet_elevation_rad), float(pose.jet_azimuth_rad)]
        a = np.clip(np.asarray(a, dtype=float), -1.0, 1.0)
        for j in range(n_sub):
            if controller is None:
                u = lim * a
            else:
                base = controller.compute(meas[None])[0]
                u = np.clip(base + residual_scale * lim * a, -lim, lim)
            s = spec.start_distance_m + spec.speed_m_s * (t0 + j * dt)
            road = wheel_road_heights_m(spec.road, params.vehicle, np.array(s))
            inputs = np.concatenate([u, road, w])
            x = plant.step(x, u, road, w)
            meas = sensor.measure(x, inputs, u, force, flow, pose)
        out["attitude"].append(x[:N_BODY].copy())
        out["stroke"].append(meas[I_STROKE].copy())
        out["actuator"].append(u.copy())
    return {k: np.array(v) for k, v in out.items()}
