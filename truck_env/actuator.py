"""Hydraulic suspension actuators: force limit, residual scaling and the servo's first-order lag.

The env's action a ∈ [-1, 1]^6 (or one entry per axle pair, :data:`ACTION_LAYOUTS`) is scaled
to a force command in newtons:

* without a base controller: ``U_cmd = force_limit_n · a``;
* with a base controller: ``U_cmd = sat(U_base + residual_scale · force_limit_n · a)``,

where ``sat`` clips at ±``force_limit_n``. The applied force follows the command either at once
(``lag_s = 0``) or through a first-order lag ``τ U̇ = U_cmd − U`` (the hydraulic servo's
bandwidth 1/(2πτ)), folded exactly into the plant as 6 extra states (24-state plant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import N_WHEELS, _check_range
from .plant import N_STATE, StateSpace

ACTION_LAYOUTS = ("wheels", "axle_pairs")
"""How the action maps to the 6 struts: ``"wheels"`` one entry per strut (6, the default);
``"axle_pairs"`` one entry per axle (3: front, middle, rear) applied equally to its left and
right strut. The pairs cannot roll the truck: on a left-right symmetric truck (boom on the
centre line) the roll response is exactly the base controller's, whatever the action."""


def n_action(layout: str) -> int:
    """Action entries of a layout (6 or 3); ValueError names the allowed layouts."""
    if layout not in ACTION_LAYOUTS:
        raise ValueError(f"action_layout = {layout!r}; allowed: {ACTION_LAYOUTS}")
    return N_WHEELS if layout == "wheels" else N_WHEELS // 2


def per_wheel(action: np.ndarray, layout: str) -> np.ndarray:
    """The (…, 6) per-strut action of a (…, n_action(layout)) action (a copy for pairs)."""
    return action if layout == "wheels" else np.repeat(action, 2, axis=-1)


DEFAULT_FORCE_LIMIT_N = 25_000.0
"""Actuator force limit per wheel [N]: about half the ≈49 kN static suspension load per wheel of
the Table 1 truck (plant.static_equilibrium), so the actuator can lift or pull down each corner
substantially without being able to carry the truck on its own."""

DEFAULT_RESIDUAL_SCALE = 0.2
"""Residual authority on top of a base controller, as a fraction of the force limit: ±5 kN at
the default limit, enough to correct a baseline, too little to override it by accident."""


@dataclass(frozen=True)
class ActuatorParams:
    """Actuator model shared by all six struts."""

    force_limit_n: float = DEFAULT_FORCE_LIMIT_N
    """Saturation of the commanded force, ±force_limit_n per wheel [N]; also the action scale."""
    lag_s: float = 0.0
    """Time constant τ of the servo's first-order lag [s]; 0 = the force follows at once."""
    residual_scale: float = DEFAULT_RESIDUAL_SCALE
    """With a base controller: action 1 adds residual_scale·force_limit_n [N] to its force."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _check_range(owner, "force_limit_n", self.force_limit_n, 0.0, 1e6, lo_open=True)
        _check_range(owner, "lag_s", self.lag_s, 0.0, 1.0)
        _check_range(owner, "residual_scale", self.residual_scale, 0.0, 10.0, lo_open=True)

    @property
    def has_lag(self) -> bool:
        return self.lag_s > 0.0

    @property
    def bandwidth_hz(self) -> float:
        """Servo bandwidth 1/(2πτ) [Hz] (inf without lag)."""
        return math.inf if not self.has_lag else 1.0 / (2.0 * math.pi * self.lag_s)


def with_lag(ss: StateSpace, lag_s: float) -> StateSpace:
    """24-state model ``[x, U]`` with ``τ U̇ = U_cmd − U``; its actuator input is ``U_cmd``.

    The plant sees the lagged force ``U`` (the last 6 states): exact, no approximation beyond
    the linear servo model.
    """
    if not lag_s > 0.0:
        raise ValueError(f"with_lag: lag_s = {lag_s!r} must be > 0")
    n = N_STATE + N_WHEELS
    a = np.zeros((n, n))
    a[:N_STATE, :N_STATE] = ss.A
    a[:N_STATE, N_STATE:] = ss.B_u
    a[N_STATE:, N_STATE:] = -np.eye(N_WHEELS) / lag_s
    b_u = np.zeros((n, N_WHEELS))
    b_u[N_STATE:, :] = np.eye(N_WHEELS) / lag_s

    def pad(b: np.ndarray) -> np.ndarray:
        return np.vstack([b, np.zeros((N_WHEELS, b.shape[1]))])

    return StateSpace(A=a, B_u=b_u, B_r=pad(ss.B_r), B_w=pad(ss.B_w))
