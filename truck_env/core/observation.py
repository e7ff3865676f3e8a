"""The env's observation: the normalised measurement vector plus optional extras.

Layout (float32), in order:

1. ``meas / MEAS_SCALE`` (31): Contract 1 (:mod:`truck_env.physics.sensors`), names, units
   and scales in ``sensors.MEASUREMENTS``: the *measured* values (with the env's sensor errors,
   :mod:`truck_env.physics.sensor_errors`) at the last plant instant of the control step — the
   very reading the base controller gets first in the next control step.
2. ``include_base_force``: the base controller's desired forces / force_limit_n (6).
3. ``preview_distances_m`` (P distances ahead of the front axle [m]): road heights of the left
   then the right track there, / ``preview_scale_m`` (2P).

The batched core assembles it (:mod:`truck_env.core.sim`); its bounds, the Gymnasium ``Box``, are
the env layer's (:func:`truck_env.spaces.observation_space`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.params import N_WHEELS
from ..physics.sensors import MEAS_SCALE, N_MEAS
from ..physics.validation import _check_range, _set_range, check_bool

DEFAULT_PREVIEW_SCALE_M = 0.05
"""Normalisation of previewed road heights [m]."""
MAX_PREVIEW_M = 100.0
"""Farthest preview distance [m] (the random roads are generated that far ahead)."""
MAX_PREVIEWS = 64
"""Most preview distances (each adds 2 observation entries and a road lookup per step)."""


@dataclass(frozen=True)
class ObservationConfig:
    """Which extras the observation carries."""

    include_base_force: bool = False
    preview_distances_m: tuple[float, ...] = ()
    """Distances ahead of the front axle [m], each in [0, :data:`MAX_PREVIEW_M`], at most
    :data:`MAX_PREVIEWS` of them."""
    preview_scale_m: float = DEFAULT_PREVIEW_SCALE_M
    """Normalisation of previewed heights [m], in [1e-4, 10]."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_bool(owner, "include_base_force", self.include_base_force)
        object.__setattr__(self, "include_base_force", bool(self.include_base_force))
        d = self.preview_distances_m
        if isinstance(d, str | bytes) or not isinstance(d, tuple | list | np.ndarray):
            raise TypeError(f"{owner}.preview_distances_m must be a sequence of distances [m], "
                            f"got {d!r} of type {type(d).__name__}")
        if len(d) > MAX_PREVIEWS:
            raise ValueError(f"{owner}.preview_distances_m has {len(d)} entries; allowed at "
                             f"most {MAX_PREVIEWS}")
        d = tuple(_check_range(owner, f"preview_distances_m[{i}]", v, 0.0, MAX_PREVIEW_M)
                  for i, v in enumerate(d))
        object.__setattr__(self, "preview_distances_m", d)
        _set_range(self, "preview_scale_m", 1e-4, 10.0)

    @property
    def n_preview(self) -> int:
        return len(self.preview_distances_m)

    @property
    def size(self) -> int:
        return N_MEAS + (N_WHEELS if self.include_base_force else 0) + 2 * self.n_preview


INV_MEAS_SCALE = 1.0 / MEAS_SCALE
