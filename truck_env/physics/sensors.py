"""What the truck's sensors measure: the measurement vector shared by the env and controllers.

The layout below is the contract between :mod:`truck_env` (which produces it at every plant
step and normalises it into the observation) and :mod:`baselines` (whose controllers consume
it). All entries are SI. The body states are deviations from static equilibrium.

* IMU/INS (MTi-300 class AHRS, paper Section 5): heave, pitch, roll, their rates and the
  vertical acceleration at the CG. Heave is the INS's displacement estimate, modelled as exact.
* Suspension stroke sensors: stroke ``z_b − z_w`` per wheel and its rate (extension positive).
* Actuator force per wheel from the cylinder pressure transducers (p1i, p2i of Fig. 10): the
  force actually applied over the last plant step, after saturation and lag.
* Monitor: jet reaction force (from nozzle pressure), flow, and the four boom/monitor angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import N_WHEELS, TruckParams
from .plant import N_BODY, N_DOF, N_STATE, StateSpace, stroke_map
from .spray import BoomPose

MEASUREMENTS: tuple[tuple[str, str, float], ...] = (
    # (name, unit, normalisation scale: obs = value / scale)
    ("heave", "m", 0.05),
    ("pitch", "rad", 0.05),
    ("roll", "rad", 0.05),
    ("heave_rate", "m/s", 0.5),
    ("pitch_rate", "rad/s", 0.5),
    ("roll_rate", "rad/s", 0.5),
    ("vertical_acc", "m/s^2", 5.0),
    *((f"stroke_{i + 1}", "m", 0.1) for i in range(N_WHEELS)),
    *((f"stroke_rate_{i + 1}", "m/s", 1.0) for i in range(N_WHEELS)),
    *((f"actuator_force_{i + 1}", "N", 25_000.0) for i in range(N_WHEELS)),
    ("jet_force", "N", 5_000.0),
    ("flow", "L/s", 120.0),
    ("luffing", "rad", 1.0),
    ("rotation", "rad", 1.0),
    ("jet_elevation", "rad", 1.0),
    ("jet_azimuth", "rad", 1.0),
)
"""Name, unit and normalisation scale of each measurement component (scales are typical
magnitudes, so that the normalised observation is O(1); they are not bounds)."""

MEAS_NAMES = tuple(m[0] for m in MEASUREMENTS)
MEAS_SCALE = np.array([m[2] for m in MEASUREMENTS])
N_MEAS = len(MEASUREMENTS)


def _index(name: str) -> int:
    return MEAS_NAMES.index(name)


I_HEAVE, I_PITCH, I_ROLL = _index("heave"), _index("pitch"), _index("roll")
I_RATES = slice(_index("heave_rate"), _index("roll_rate") + 1)
I_ATTITUDE = slice(I_HEAVE, I_ROLL + 1)
I_VERT_ACC = _index("vertical_acc")
I_STROKE = slice(_index("stroke_1"), _index("stroke_6") + 1)
I_STROKE_RATE = slice(_index("stroke_rate_1"), _index("stroke_rate_6") + 1)
I_ACTUATOR = slice(_index("actuator_force_1"), _index("actuator_force_6") + 1)
I_JET_FORCE = _index("jet_force")
I_FLOW = _index("flow")
I_POSE = slice(_index("luffing"), _index("jet_azimuth") + 1)
N_LINEAR = I_ACTUATOR.start  # components that are a linear function of (x, inputs)


@dataclass(frozen=True)
class SensorModel:
    """Linear part of the measurement: ``y = C x + D [U, z_r, w]`` (first ``N_LINEAR``)."""

    C: np.ndarray
    D: np.ndarray

    @classmethod
    def from_params(cls, params: TruckParams, ss: StateSpace) -> SensorModel:
        """C, D of the model ``ss``; for a stack of models (arrays (..., 18, ·)) stacks of
        C and D (only the vertical acceleration depends on the masses)."""
        e = stroke_map(params)
        lead = ss.A.shape[:-2]
        c = np.zeros((*lead, N_LINEAR, N_STATE))
        d = np.zeros((*lead, N_LINEAR, ss.B.shape[-1]))
        c[..., I_ATTITUDE, :N_BODY] = np.eye(N_BODY)
        c[..., I_RATES, N_DOF:N_DOF + N_BODY] = np.eye(N_BODY)
        c[..., I_VERT_ACC, :] = ss.A[..., N_DOF, :]  # Z̈ row of the state equation
        d[..., I_VERT_ACC, :] = ss.B[..., N_DOF, :]
        c[..., I_STROKE, :N_DOF] = e
        c[..., I_STROKE_RATE, N_DOF:] = e
        return cls(C=c, D=d)

    def measure(self, x: np.ndarray, inputs: np.ndarray, actuator_n: np.ndarray,
                jet_force_n: np.ndarray | float, flow_lps: np.ndarray | float,
                pose: BoomPose) -> np.ndarray:
        """Full measurement (…, N_MEAS) from state (…, 18) and the inputs of the last step.

        ``inputs`` = [U, z_r, w] (…, 15) held over the last plant step; ``actuator_n`` the
        applied forces (…, 6).
        """
        lin = x @ self.C.T + inputs @ self.D.T
        shape = lin.shape[:-1]
        tail = [np.broadcast_to(np.asarray(v, dtype=float), shape)[..., None]
                for v in (jet_force_n, flow_lps, pose.luffing_rad, pose.rotation_rad,
                          pose.jet_elevation_rad, pose.jet_azimuth_rad)]
        return np.concatenate([lin, np.broadcast_to(actuator_n, (*shape, N_WHEELS)), *tail],
                              axis=-1)
