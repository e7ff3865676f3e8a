"""Physical limits that end an episode (``terminated``) and their names in ``info``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.params import N_WHEELS
from ..physics.validation import _set_range

TERMINATIONS = ("", "bump_stop", "wheel_lift", "rollover")
"""info["termination"] values; index = the core's termination code (higher = more severe)."""


@dataclass(frozen=True)
class TerminationLimits:
    """Limits checked at the end of every control step.

    * ``bump_stop``: |stroke| > ``stroke_limit_m`` at any wheel;
    * ``wheel_lift``: a tyre load < ``min_tyre_force_n``;
    * ``rollover``: lateral load-transfer ratio |ΣF_left − ΣF_right| / ΣF ≥
      ``max_load_transfer_ratio`` or |roll| > ``max_roll_deg``.
    """

    max_roll_deg: float = 6.0
    """Rollover indicator by angle [deg], in (0, 90], conservative: pure body roll reaches the
    bump stops (±150 mm over the 1.075 m half-track) at ≈ 8°, and the small-angle linear model
    is already stretched well before that."""
    max_load_transfer_ratio: float = 1.0
    """Rollover indicator, in (0, 1] (1: one side fully unloaded)."""
    min_tyre_force_n: float = 0.0
    """A tyre load below this [N] means the wheel has left the road; in [-1e6, 1e6]."""
    stroke_limit_m: float | None = None
    """Bump-stop travel from static equilibrium [m], in [1e-3, 10]; None:
    ``vehicle.stroke_limit_m``."""
    enabled: tuple[str, ...] = TERMINATIONS[1:]
    """Causes that end an episode; ``()`` runs every episode to the time limit (e.g. to
    reproduce the paper's 10 s runs with the linear model whatever the strokes do)."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _set_range(self, "max_roll_deg", 0.0, 90.0, lo_open=True)
        _set_range(self, "max_load_transfer_ratio", 0.0, 1.0, lo_open=True)
        _set_range(self, "min_tyre_force_n", -1e6, 1e6)
        if isinstance(self.enabled, str) or not isinstance(self.enabled, tuple | list):
            raise TypeError(f"{owner}.enabled must be a tuple of cause names "
                            f"{TERMINATIONS[1:]}, got {self.enabled!r}")
        enabled = tuple(self.enabled)
        bad = [c for c in enabled if not isinstance(c, str) or c not in TERMINATIONS[1:]]
        if bad:
            raise ValueError(f"{owner}.enabled has unknown cause(s) {bad}; allowed: "
                             f"{TERMINATIONS[1:]}")
        object.__setattr__(self, "enabled", enabled)
        if self.stroke_limit_m is not None:
            _set_range(self, "stroke_limit_m", 1e-3, 10.0)


def codes_from_margins(margin: np.ndarray, enabled: np.ndarray, code: np.ndarray) -> None:
    """Termination codes into ``code`` (N,) from finite limit margins (N, 22) of
    :mod:`truck_env.core.fused` (< 0 inside the limits): 1 bump stop, 2 wheel lift,
    3 rollover (roll angle or load transfer), 0 none; only causes with ``enabled[c − 1]``."""
    w = N_WHEELS
    stop = (margin[:, :2 * w] > 0.0).any(axis=1)
    lift = (margin[:, 2 * w:3 * w] > 0.0).any(axis=1)
    roll = ((margin[:, 3 * w:3 * w + 2] > 0.0).any(axis=1)
            | (margin[:, 3 * w + 2:] >= 0.0).any(axis=1))
    code[:] = 0
    for c, hit in enumerate((stop, lift, roll), start=1):
        if enabled[c - 1]:
            code[hit] = c  # later = more severe: the most severe cause is reported
