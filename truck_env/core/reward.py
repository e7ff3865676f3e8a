"""Reward: the negative weighted sum of normalised attitude, effort and stroke terms.

``r = −Σ_k w_k · term_k`` with (per truck, per control step, evaluated at the end of the step)

* ``heave``  = (Z / Z_ref)²
* ``pitch``  = (θ / θ_ref)²
* ``roll``   = (φ / φ_ref)²
* ``effort`` = mean_i (U_i / U_max)²   (applied actuator force, U_max = force limit)
* ``stroke`` = mean_i (s_i / s_limit)²  (suspension stroke, s_limit = bump-stop travel)

The references are the passive truck's rms heave, pitch and roll on ``paper_random`` (seeds
0–5), so that it scores about −3 per step (each attitude term ≈ 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..physics.validation import _set_range

REWARD_TERMS = ("heave", "pitch", "roll", "effort", "stroke")
"""Names of the reward terms, in the order of :func:`reward_terms`'s columns."""


@dataclass(frozen=True)
class RewardWeights:
    """References (units in the names) and dimensionless weights of the reward terms."""

    heave_ref_m: float = 0.0025
    """Z_ref: 2.5 mm, the passive truck's rms heave on ``paper_random`` (Table 2: 2.64 mm);
    in [1e-6, 1] m (the references below in [1e-4, 90]°, the weights in [0, 1e6])."""
    pitch_ref_deg: float = 0.3
    """θ_ref: 0.3°, the passive rms pitch on ``paper_random`` in this model (the 0–120 L/s jet
    dominates it; Table 2 prints 0.077°)."""
    roll_ref_deg: float = 2.0
    """φ_ref: 2°, the passive rms roll on ``paper_random`` in this model (jet-dominated;
    Table 2 prints 0.477°)."""
    heave: float = 1.0
    pitch: float = 1.0
    roll: float = 1.0
    effort: float = 0.1
    """Small: effort is the means, attitude the end."""
    stroke: float = 0.1
    """Small: keeps the struts away from their stops without dominating."""

    def __post_init__(self) -> None:
        _set_range(self, "heave_ref_m", 1e-6, 1.0)  # 1 µm … 1 m
        for name in ("pitch_ref_deg", "roll_ref_deg"):
            _set_range(self, name, 1e-4, 90.0)  # 0.0001° … 90°
        for name in REWARD_TERMS:
            _set_range(self, name, 0.0, 1e6)

    @property
    def weights(self) -> np.ndarray:
        """(5,) weights in :data:`REWARD_TERMS` order."""
        return np.array([getattr(self, n) for n in REWARD_TERMS])

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


def reward_terms(weights: RewardWeights, heave_m: np.ndarray, pitch_rad: np.ndarray,
                 roll_rad: np.ndarray, actuator_n: np.ndarray, stroke_m: np.ndarray,
                 force_limit_n: float, stroke_limit_m: float) -> np.ndarray:
    """(N, 5) unweighted terms in :data:`REWARD_TERMS` order; inputs (N,) or (N, 6) SI."""
    out = np.empty((np.shape(heave_m)[0], len(REWARD_TERMS)))
    out[:, 0] = heave_m / weights.heave_ref_m
    out[:, 1] = pitch_rad / math.radians(weights.pitch_ref_deg)
    out[:, 2] = roll_rad / math.radians(weights.roll_ref_deg)
    out[:, :3] *= out[:, :3]
    u = actuator_n / force_limit_n
    out[:, 3] = np.einsum("ij,ij->i", u, u) / u.shape[1]
    s = stroke_m / stroke_limit_m
    out[:, 4] = np.einsum("ij,ij->i", s, s) / s.shape[1]
    return out
