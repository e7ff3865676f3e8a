"""The env's observation: the normalised measurement vector plus optional extras.

Layout (float32), in order:

1. ``meas / MEAS_SCALE`` (31): Contract 1 (:mod:`truck_env.sensors`), names, units and scales in
   ``sensors.MEASUREMENTS``: the *measured* values (with the env's sensor errors,
   :mod:`truck_env.sensor_errors`) at the last plant instant of the control step — the very
   reading the base controller gets first in the next control step.
2. ``include_base_force``: the base controller's desired forces / force_limit_n (6).
3. ``preview_distances_m`` (P distances ahead of the front axle [m]): road heights of the left
   then the right track there, / ``preview_scale_m`` (2P).

Bounds are honest: ±inf where the physics does not bound a value; the applied actuator forces
lie in ±force_limit_n, jet force and flow are >= 0 (only with exact sensors).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from .params import N_WHEELS, _check_range
from .sensors import I_ACTUATOR, I_FLOW, I_JET_FORCE, MEAS_SCALE, N_MEAS

DEFAULT_PREVIEW_SCALE_M = 0.05
"""Normalisation of previewed road heights [m]."""


@dataclass(frozen=True)
class ObservationConfig:
    """Which extras the observation carries."""

    include_base_force: bool = False
    preview_distances_m: tuple[float, ...] = ()
    preview_scale_m: float = DEFAULT_PREVIEW_SCALE_M

    def __post_init__(self) -> None:
        owner = type(self).__name__
        d = tuple(float(v) for v in self.preview_distances_m)
        for i, v in enumerate(d):
            _check_range(owner, f"preview_distances_m[{i}]", v, 0.0, 100.0)
        object.__setattr__(self, "preview_distances_m", d)
        _check_range(owner, "preview_scale_m", self.preview_scale_m, 0.0, 10.0, lo_open=True)
        if not isinstance(self.include_base_force, bool):
            raise TypeError(f"{owner}.include_base_force must be a bool")

    @property
    def n_preview(self) -> int:
        return len(self.preview_distances_m)

    @property
    def size(self) -> int:
        return N_MEAS + (N_WHEELS if self.include_base_force else 0) + 2 * self.n_preview


def observation_space(config: ObservationConfig, force_limit_n: float,
                      exact_sensors: bool = True) -> spaces.Box:
    """The honest observation Box (module docstring): ±inf except, with exact sensors, the
    applied forces in ±force_limit_n / scale and jet force and flow >= 0."""
    low = np.full(config.size, -np.inf, dtype=np.float32)
    high = np.full(config.size, np.inf, dtype=np.float32)
    if exact_sensors:
        bound = np.float32(force_limit_n / MEAS_SCALE[I_ACTUATOR])
        low[I_ACTUATOR], high[I_ACTUATOR] = -bound, bound
        low[I_JET_FORCE] = 0.0
        low[I_FLOW] = 0.0
    return spaces.Box(low=low, high=high, dtype=np.float32)


INV_MEAS_SCALE = 1.0 / MEAS_SCALE
