"""The env's action and observation spaces, and how an action maps to the six struts.

Action: ``Box(-1, 1, (6,), float32)``, one entry per strut in wheel order, or with
``action_layout="axle_pairs"`` ``Box(-1, 1, (3,))``, one per axle applied to both its struts;
:func:`check_action` turns either into the (N, 6) per-strut action the core scales to forces
(:mod:`truck_env.physics.actuator`).

Observation: the layout of :class:`truck_env.core.observation.ObservationConfig`, with honest
bounds: ±inf where the physics does not bound a value; the applied actuator forces lie in
±force_limit_n, jet force and flow are >= 0 (only with exact sensors).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from .core.checks import as_real_array
from .core.observation import ObservationConfig
from .physics.params import N_WHEELS
from .physics.sensors import I_ACTUATOR, I_FLOW, I_JET_FORCE, MEAS_SCALE

ACTION_LAYOUTS = ("wheels", "axle_pairs")
"""How the action maps to the 6 struts: ``"wheels"`` one entry per strut (6, the default);
``"axle_pairs"`` one entry per axle (3: front, middle, rear) applied equally to its left and
right strut. The pairs cannot roll the truck: on a left-right symmetric truck (boom on the
centre line) the roll response is exactly the base controller's, whatever the action."""


def n_action(layout: str) -> int:
    """Action entries of a layout (6 or 3); ValueError names the allowed layouts."""
    if not isinstance(layout, str) or layout not in ACTION_LAYOUTS:
        raise ValueError(f"action_layout = {layout!r}; allowed: {ACTION_LAYOUTS}")
    return N_WHEELS if layout == "wheels" else N_WHEELS // 2


def per_wheel(action: np.ndarray, layout: str) -> np.ndarray:
    """The (…, 6) per-strut action of a (…, n_action(layout)) action (a copy for pairs)."""
    return action if layout == "wheels" else np.repeat(action, 2, axis=-1)


def action_space(layout: str) -> spaces.Box:
    """A new Box(-1, 1, (6,)) or, for ``"axle_pairs"``, Box(-1, 1, (3,))
    (:data:`ACTION_LAYOUTS`); new per env, so that seeding one env's action space leaves the
    others alone."""
    return spaces.Box(-1.0, 1.0, (n_action(layout),), dtype=np.float32)


def check_action(action: Any, n_envs: int | None = None, layout: str = "wheels"
                 ) -> tuple[np.ndarray, bool]:
    """(float64 (N, 6) per-strut action, whether any entry lies outside [-1, 1]); non-finite
    values or a wrong shape (for the layout) raise ValueError."""
    a = as_real_array("action", action)
    n = n_action(layout)
    want = (n,) if n_envs is None else (n_envs, n)
    if a.shape != want:
        raise ValueError(f"action has shape {a.shape}; expected {want}")
    biggest = float(np.abs(a).max())  # NaN propagates, inf stays inf
    if not math.isfinite(biggest):
        raise ValueError(f"action must be finite, got {action!r}")
    a = per_wheel(a, layout)
    return (a[None] if n_envs is None else a), biggest > 1.0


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


__all__ = ["ACTION_LAYOUTS", "action_space", "check_action", "n_action", "observation_space",
           "per_wheel"]
