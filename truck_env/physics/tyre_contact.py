"""Tyre contact: bilateral (the paper's linear spring) or unilateral (a tyre carries no tension).

The paper's model (eq 1, Table 1) is a linear tyre spring: its load ``F0 − k_t (z_w − z_r)``
(``plant.tyre_forces_n``; F0 the static load) goes negative when the wheel rises more than the
static deflection ``δ0 = F0 / k_t`` above the road, i.e. the spring pulls the wheel down. A
real tyre then leaves the road. With ``tyre_contact="unilateral"`` the load is
``max(0, F0 − k_t (z_w − z_r))``.

The linear plant stays the integrator: the tyre acts on the wheel only through ``k_t z_r``
(``plant.input_matrices``), so a tyre with no load is the same plant on an *effective road*
``z_eff = max(z_r, z_w − δ0)`` (:func:`effective_road_m`), the height at which the linear tyre
carries exactly zero. It is taken at the start of each plant step and held over it (as the
road itself is); within the step the wheel feels ``k_t (z_w(0) − z_w(t))``, a spring anchored
where the step began, whose work on the wheel is never positive, so the scheme adds no energy
(``tests/test_tyre_contact.py`` checks :func:`contact_energy_j` step by step).
"""

from __future__ import annotations

import numpy as np

from .params import TruckParams
from .plant import N_BODY, N_DOF, mechanical_energy, static_equilibrium

TYRE_CONTACTS = ("bilateral", "unilateral")
"""``tyre_contact`` values: the paper's linear tyre, or one that leaves the road."""


def check_tyre_contact(value: object) -> str:
    """``value`` if it names a tyre contact model, else ValueError naming the allowed ones."""
    if not isinstance(value, str) or value not in TYRE_CONTACTS:
        raise ValueError(f"tyre_contact = {value!r}; allowed: {TYRE_CONTACTS}")
    return value


def static_deflection_m(params: TruckParams) -> np.ndarray:
    """δ0 (6,) [m]: each tyre's static deflection, F0 / k_t; a wheel higher than δ0 above the
    road has left it."""
    kt = np.asarray(params.vehicle.tyre_stiffness_n_per_m, dtype=float)
    return static_equilibrium(params).tyre_load_n / kt


def effective_road_m(wheel_m: np.ndarray, road_m: np.ndarray, reach_m: np.ndarray
                     ) -> np.ndarray:
    """The road the linear tyre must see for unilateral contact [m], (…, 6): the true road
    where the tyre is loaded, ``wheel − δ0`` (zero load) where the wheel is off the road.
    ``wheel_m`` are the wheel deviations from equilibrium, ``reach_m`` is δ0."""
    return np.maximum(road_m, wheel_m - reach_m)


def tyre_loads_n(static_n: np.ndarray, kt: np.ndarray, wheel_m: np.ndarray,
                 road_m: np.ndarray, unilateral: bool) -> np.ndarray:
    """Tyre loads (…, 6) [N], compressive positive: ``F0 − k_t (z_w − z_r)``, clipped at 0
    when ``unilateral`` (no tension)."""
    load = static_n - kt * (wheel_m - road_m)
    return np.maximum(load, 0.0) if unilateral else load


def contact_energy_j(params: TruckParams, x: np.ndarray, road_m: np.ndarray) -> np.ndarray:
    """Kinetic plus elastic energy about equilibrium with unilateral tyres [J], x (…, 18).

    ``plant.mechanical_energy`` holds each tyre's potential ½ k_t δ² with δ = z_w − z_r, which
    (with gravity's share) is the loaded tyre's; past δ0 an unloaded tyre stores nothing more,
    so the part ½ k_t (δ − δ0)² beyond it is taken off."""
    x = np.asarray(x, dtype=float)
    kt = np.asarray(params.vehicle.tyre_stiffness_n_per_m, dtype=float)
    delta = x[..., N_BODY:N_DOF] - np.asarray(road_m, dtype=float)
    beyond = np.maximum(delta - static_deflection_m(params), 0.0)
    return mechanical_energy(params, x, road_m) - 0.5 * np.sum(kt * beyond**2, axis=-1)


__all__ = ["TYRE_CONTACTS", "check_tyre_contact", "contact_energy_j",
           "effective_road_m", "static_deflection_m", "tyre_loads_n"]
