"""Hydraulic suspension actuators: force limit, residual scaling and the servo's first-order lag.

The env's action a ∈ [-1, 1]^6 (per strut, :func:`truck_env.spaces.per_wheel`) is scaled to a
force command in newtons:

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

from .params import N_WHEELS
from .plant import N_STATE, StateSpace
from .validation import _check_range, _set_range


def check_lag(owner: str, name: str, value: object) -> float:
    """A servo lag [s]: 0 or in [MIN_LAG_S, MAX_LAG_S] (ValueError / TypeError naming it)."""
    v = _check_range(owner, name, value, 0.0, MAX_LAG_S)
    if 0.0 < v < MIN_LAG_S:
        raise ValueError(f"{owner}.{name} = {value!r} s is outside the allowed values: 0 (no "
                         f"lag) or [{MIN_LAG_S}, {MAX_LAG_S}] s")
    return v


DEFAULT_FORCE_LIMIT_N = 25_000.0
"""Actuator force limit per wheel [N]: about half the ≈49 kN static suspension load per wheel of
the Table 1 truck (plant.static_equilibrium), so the actuator can lift or pull down each corner
substantially without being able to carry the truck on its own."""

DEFAULT_RESIDUAL_SCALE = 0.2
"""Residual authority on top of a base controller, as a fraction of the force limit: ±5 kN at
the default limit, enough to correct a baseline, too little to override it by accident."""


FORCE_LIMIT_RANGE_N = (100.0, 1e6)
"""Allowed force limit per strut [N]: below 100 N an actuator does nothing to a 30 t truck;
1 MN is ~20× the static load per wheel."""
MIN_LAG_S = 1e-5
"""Shortest non-zero servo lag [s] (16 kHz bandwidth, far beyond any hydraulic servo): below
it the exact discretisation of the 1/τ pole loses accuracy (measured: the plant map moves by
3e-9 relative at τ = 1e-12 s and turns NaN at 1e-100 s); use 0 for an instant servo."""
MAX_LAG_S = 1.0
"""Longest servo lag [s] (bandwidth 0.16 Hz, below the body modes)."""


@dataclass(frozen=True)
class ActuatorParams:
    """Actuator model shared by all six struts."""

    force_limit_n: float = DEFAULT_FORCE_LIMIT_N
    """Saturation of the commanded force, ±force_limit_n per wheel [N], in
    :data:`FORCE_LIMIT_RANGE_N`; also the action scale."""
    lag_s: float = 0.0
    """Time constant τ of the servo's first-order lag [s]: 0 (the force follows at once) or in
    [:data:`MIN_LAG_S`, :data:`MAX_LAG_S`]."""
    residual_scale: float = DEFAULT_RESIDUAL_SCALE
    """With a base controller: action 1 adds residual_scale·force_limit_n [N] to its force;
    a fraction of the limit, in (0, 1]."""

    def __post_init__(self) -> None:
        _set_range(self, "force_limit_n", *FORCE_LIMIT_RANGE_N)
        check_lag(type(self).__name__, "lag_s", self.lag_s)
        object.__setattr__(self, "lag_s", float(self.lag_s))
        _set_range(self, "residual_scale", 0.0, 1.0, lo_open=True)

    @property
    def has_lag(self) -> bool:
        return self.lag_s > 0.0

    @property
    def bandwidth_hz(self) -> float:
        """Servo bandwidth 1/(2πτ) [Hz] (inf without lag)."""
        return math.inf if not self.has_lag else 1.0 / (2.0 * math.pi * self.lag_s)


def with_lag(ss: StateSpace, lag_s: float | np.ndarray) -> StateSpace:
    """24-state model ``[x, U]`` with ``τ U̇ = U_cmd − U``; its actuator input is ``U_cmd``.

    The plant sees the lagged force ``U`` (the last 6 states): exact, no approximation beyond
    the linear servo model. For a stack of models (arrays (..., 18, ·)) ``lag_s`` may be an
    array of the stack's leading shape, one lag [s] per model.
    """
    tau = np.asarray(lag_s, dtype=float)
    if not np.all(tau > 0.0):
        raise ValueError(f"with_lag: lag_s = {lag_s!r} must be > 0")
    tau = tau[..., None, None]
    lead = ss.A.shape[:-2]
    n = N_STATE + N_WHEELS
    a = np.zeros((*lead, n, n))
    a[..., :N_STATE, :N_STATE] = ss.A
    a[..., :N_STATE, N_STATE:] = ss.B_u
    a[..., N_STATE:, N_STATE:] = -np.eye(N_WHEELS) / tau
    b_u = np.zeros((*lead, n, N_WHEELS))
    b_u[..., N_STATE:, :] = np.eye(N_WHEELS) / tau

    def pad(b: np.ndarray) -> np.ndarray:
        return np.concatenate([b, np.zeros((*lead, N_WHEELS, b.shape[-1]))], axis=-2)

    return StateSpace(A=a, B_u=b_u, B_r=pad(ss.B_r), B_w=pad(ss.B_w))
