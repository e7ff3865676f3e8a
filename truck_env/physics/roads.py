"""Road profiles over distance and their sampling under the six wheels.

A road is a frozen, validated dataclass with ``heights_m(distance_m) -> (..., 2)``: the
[left, right] track heights [m] at distances [m] along the road. Nothing here knows about
time, speed or the plant step: the env computes the front axle's distance ``start + v·t`` and
:func:`wheel_road_heights_m` evaluates the *same* profile function at each wheel's delayed
distance, so the middle and rear wheels see exactly what the front wheel saw (axle delays
(a+b)/v and (a+c)/v; paper eqs 9–14 feed z_ri into the tyres).

Here: the deterministic roads (flat, sine, triangular bump) and the wheel sampling; the seeded
random roads (ISO 8608, filtered white noise) are in :mod:`truck_env.physics.random_roads`, the
kinds by name (``make_road``) in :mod:`truck_env.scenarios`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .params import N_WHEELS, VehicleParams
from .validation import _set_range

SIDES = ("left", "right", "both")
_LEFT_WHEELS = np.array([0, 1, 0, 1, 0, 1])
"""Track index per wheel in :data:`params.WHEEL_NAMES` order: 0 = left track, 1 = right."""


class Road(Protocol):
    """What the env needs from a road."""

    def heights_m(self, distance_m: np.ndarray) -> np.ndarray: ...


def _finite_distances(owner: str, distance_m: Any) -> np.ndarray:
    d = np.asarray(distance_m, dtype=float)
    if not np.all(np.isfinite(d)):
        raise ValueError(f"{owner}.heights_m: distance_m must be finite, got non-finite values")
    return d


def _check_choice(owner: str, name: str, value: Any, allowed: tuple[str, ...]) -> None:
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{owner}.{name} = {value!r}; allowed: {allowed}")


# ------------------------------------------------------------------------ deterministic roads


@dataclass(frozen=True)
class FlatRoad:
    """A perfectly flat road: both tracks at height 0 everywhere."""

    def heights_m(self, distance_m: np.ndarray) -> np.ndarray:
        d = _finite_distances(type(self).__name__, distance_m)
        return np.zeros((*d.shape, 2))


@dataclass(frozen=True)
class SineRoad:
    """Sinusoidal tracks (the paper's Fig. 7 road; its amplitude and wavelength are not given).

    z_left(x) = A·sin(2π(x − x_s)/λ), z_right(x) = A·sin(2π(x − x_s)/λ + phase_rad), with
    x_s = ``start_m``; for x < ``start_m`` both tracks are flat (0). ``start_m=None`` means
    the sine extends over all distances. Defaults (our choice): A = 20 mm, λ = 5 m (0.56 Hz
    at 10 km/h, below the 0.8 Hz body bounce), right track a quarter period ahead (π/2) so that
    heave, pitch and roll are all excited.
    """

    amplitude_m: float = 0.02
    wavelength_m: float = 5.0
    phase_rad: float = 0.5 * math.pi
    start_m: float | None = None

    def __post_init__(self) -> None:
        _set_range(self, "amplitude_m", 0.0, 0.5)
        _set_range(self, "wavelength_m", 0.1, 1e4)
        _set_range(self, "phase_rad", -2 * math.pi, 2 * math.pi)
        if self.start_m is not None:
            _set_range(self, "start_m", -1e6, 1e6)

    def heights_m(self, distance_m: np.ndarray) -> np.ndarray:
        d = _finite_distances(type(self).__name__, distance_m)
        x_s = 0.0 if self.start_m is None else float(self.start_m)
        arg = (2 * math.pi / self.wavelength_m) * (d - x_s)
        z = self.amplitude_m * np.sin(arg[..., None] + np.array([0.0, self.phase_rad]))
        if self.start_m is not None:
            z = np.where((d >= x_s)[..., None], z, 0.0)
        return z


@dataclass(frozen=True)
class TriangleBump:
    """A triangular obstacle (the paper's test, Fig. 12, driven over at 3.2 km/h).

    Symmetric triangle of base ``length_m`` along the road whose leading edge is at
    ``start_m`` and whose apex (``height_m``) is at ``start_m + length_m/2``; flat (0)
    elsewhere. ``side`` puts it under the left track, the right track, or both. The paper
    gives no dimensions: the defaults, 50 mm high and 0.5 m long (a 1:5 ramp, a common
    portable test obstacle / speed-bump size), are our assumption.
    """

    height_m: float = 0.05
    length_m: float = 0.5
    start_m: float = 2.0
    side: str = "left"

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _set_range(self, "height_m", 0.0, 0.5)
        _set_range(self, "length_m", 0.01, 20.0)
        _set_range(self, "start_m", -1e6, 1e6)
        _check_choice(owner, "side", self.side, SIDES)

    def heights_m(self, distance_m: np.ndarray) -> np.ndarray:
        d = _finite_distances(type(self).__name__, distance_m)
        u = (d - self.start_m) / self.length_m  # 0 at the leading edge, 1 at the trailing edge
        z = self.height_m * np.clip(1.0 - np.abs(2.0 * u - 1.0), 0.0, None)
        on = np.array([self.side in ("left", "both"), self.side in ("right", "both")], float)
        return z[..., None] * on


# ---------------------------------------------------------------------------------------- wheels


def wheel_distances_m(vehicle: VehicleParams, front_distance_m: np.ndarray) -> np.ndarray:
    """(..., 6) distance along the road of each wheel [m], :data:`params.WHEEL_NAMES` order.

    The front axle is at ``front_distance_m``, the middle axle (a+b) and the rear axle (a+c)
    behind it, so at speed v they trail the front wheels by (a+b)/v and (a+c)/v.
    """
    a = vehicle.front_axle_m
    offsets = np.array([x - a for x in vehicle.wheel_x_m])  # 0, 0, −(a+b), ..., −(a+c)
    return np.asarray(front_distance_m, dtype=float)[..., None] + offsets


def wheel_road_heights_m(road: Road, vehicle: VehicleParams,
                         front_distance_m: np.ndarray) -> np.ndarray:
    """(..., 6) road height under each wheel [m]: left track for wheels 0, 2, 4, right for
    1, 3, 5, each the road's profile evaluated at that wheel's distance."""
    h = road.heights_m(wheel_distances_m(vehicle, front_distance_m))  # (..., 6, 2)
    return h[..., np.arange(N_WHEELS), _LEFT_WHEELS]


__all__ = ["SIDES", "FlatRoad", "Road", "SineRoad", "TriangleBump", "wheel_distances_m",
           "wheel_road_heights_m"]
