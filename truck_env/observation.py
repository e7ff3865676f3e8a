"""The env's observation: the normalised measurement vector plus optional extras.

Layout (float32), in order:

1. ``meas / MEAS_SCALE`` (31): Contract 1 (:mod:`truck_env.sensors`), names, units and scales in
   ``sensors.MEASUREMENTS``; optional Gaussian noise with a per-component std in the
   measurement's SI unit is added before normalising (observation only: a base controller
   sees the noise-free measurement).
2. ``include_base_force``: the base controller's desired forces / force_limit_n (6).
3. ``preview_distances_m`` (P distances ahead of the front axle [m]): road heights of the left
   then the right track there, / ``preview_scale_m`` (2P).

Bounds are honest: ±inf where the physics does not bound a value; the applied actuator forces
lie in ±force_limit_n, jet force and flow are >= 0 (only without noise).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from .params import N_WHEELS, _check_range
from .sensors import I_ACTUATOR, I_FLOW, I_JET_FORCE, MEAS_NAMES, MEAS_SCALE, N_MEAS

DEFAULT_PREVIEW_SCALE_M = 0.05
"""Normalisation of previewed road heights [m]."""


@dataclass(frozen=True)
class ObservationConfig:
    """Which extras the observation carries and the sensor noise."""

    noise_std: tuple[float, ...] | None = None
    """Std of additive Gaussian noise per measurement component (SI units), or None."""
    include_base_force: bool = False
    preview_distances_m: tuple[float, ...] = ()
    preview_scale_m: float = DEFAULT_PREVIEW_SCALE_M

    def __post_init__(self) -> None:
        owner = type(self).__name__
        if self.noise_std is not None:
            std = _noise_tuple(self.noise_std)
            for i, s in enumerate(std):
                _check_range(owner, f"noise_std[{MEAS_NAMES[i]}]", s, 0.0, math.inf,
                             hi_open=True)
            object.__setattr__(self, "noise_std", std if any(std) else None)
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

    def space(self) -> spaces.Box:
        """The honest observation Box (see the module docstring)."""
        low = np.full(self.size, -np.inf, dtype=np.float32)
        high = np.full(self.size, np.inf, dtype=np.float32)
        if self.noise_std is None:
            # applied force is saturated at ±force_limit_n = ±MEAS_SCALE·(limit/scale): the
            # env scales by its own limit, so the bound is limit/scale, set by the env.
            low[I_JET_FORCE] = 0.0
            low[I_FLOW] = 0.0
        return spaces.Box(low=low, high=high, dtype=np.float32)


def _noise_tuple(value: float | Sequence[float] | Mapping[str, float]) -> tuple[float, ...]:
    """Normalise noise std given as a mapping {measurement name: std} or 31 numbers."""
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(MEAS_NAMES))
        if unknown:
            raise ValueError(f"ObservationConfig.noise_std: unknown measurement(s) {unknown}; "
                             f"allowed: {list(MEAS_NAMES)}")
        return tuple(float(value.get(n, 0.0)) for n in MEAS_NAMES)
    std = tuple(float(v) for v in value)
    if len(std) != N_MEAS:
        raise ValueError(f"ObservationConfig.noise_std has {len(std)} entries; exactly {N_MEAS} "
                         f"(one per measurement, sensors.MEAS_NAMES) or a name->std dict")
    return std


def observation_space(config: ObservationConfig, force_limit_n: float) -> spaces.Box:
    """Box with the actuator bounds ±force_limit_n / scale filled in (no noise only)."""
    box = config.space()
    if config.noise_std is None:
        low, high = box.low.copy(), box.high.copy()
        bound = np.float32(force_limit_n / MEAS_SCALE[I_ACTUATOR])
        low[I_ACTUATOR], high[I_ACTUATOR] = -bound, bound
        box = spaces.Box(low=low, high=high, dtype=np.float32)
    return box


INV_MEAS_SCALE = 1.0 / MEAS_SCALE
