"""A first-order low-pass on a policy's raw observation, held in ``predict``'s ``state``.

``y_k = y_{k-1} + α (x_k − y_{k-1})`` per control step, ``y = x`` at an episode's first step
(``state`` None, or ``episode_start`` true for that row). On white measurement noise it
divides the noise std by ``sqrt((2 − α)/α)`` (α = 0.3: ×0.42); a slow signal is delayed by
about ``(1 − α)/α`` control steps (α = 0.3: 2.3 steps, 23 ms at 100 Hz). Why: with realistic
sensors the truck's controlled motions are of the order of the noise (MADRC's pitch RMS on
the calibrated road, 0.006°, is below a MEMS AHRS's noise), and a residual that is a static
map of the sampled measurement passes every sample's noise to the struts (experiments/
robustness.py's ``noise_3x`` condition: force RMS ×1.5 MADRC's without the filter, ×1.09 with
it, J unchanged). The filter is part of the policy, not of the env: every other consumer of
the measurement reads it unfiltered, as Contract 1 says.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def check_alpha(value: Any, name: str = "obs_filter_alpha") -> float | None:
    """None (no filter) or a real number in (0, 1] (1 = no filtering)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) \
            or not math.isfinite(float(value)) or not 0.0 < float(value) <= 1.0:
        raise ValueError(f"{name} = {value!r}; allowed: None or a real number in (0, 1]")
    return float(value)


def low_pass(x: np.ndarray, state: Any, episode_start: Any, alpha: float) -> np.ndarray:
    """The filtered observation(s) for raw ``x`` (obs_dim,) or (n, obs_dim); also the new
    state. ``state`` is the previous output (or None); ``episode_start`` a bool or (n,)."""
    x = np.asarray(x, dtype=np.float64)
    if state is None:
        return x.copy()
    prev = np.asarray(state, dtype=np.float64)
    if prev.shape != x.shape:
        raise ValueError(f"observation filter: state of shape {prev.shape} for observations "
                         f"of shape {x.shape}; pass the state the previous predict returned, "
                         "or None at the start of episodes")
    y = prev + alpha * (x - prev)
    if episode_start is not None:
        start = np.asarray(episode_start, dtype=bool)
        if x.ndim == 1:
            if start.size != 1:
                raise ValueError(f"episode_start of shape {start.shape} for one observation")
            if bool(start.reshape(())):
                y = x.copy()
        else:
            if start.shape not in ((), (x.shape[0],)):
                raise ValueError(f"episode_start of shape {start.shape} for {x.shape[0]} "
                                 "observations")
            y[np.broadcast_to(start, (x.shape[0],))] = x[np.broadcast_to(start, (x.shape[0],))]
    return y
