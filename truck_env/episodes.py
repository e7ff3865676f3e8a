"""Domain randomisation and the concrete episode: what one reset draws.

:func:`sample_episode` turns a :class:`truck_env.scenarios.Scenario`, with the env's seeded
generator and an optional :class:`DomainRandomization`, into a concrete :class:`EpisodeSpec`
(:mod:`truck_env.core.spec`: the road object with its seed, the speed, the profiles, the mass scale,
the actuator lag and the sensor error scales). Everything random is drawn from that one
generator, in a fixed documented order, so a seed fixes the episode.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .core.spec import EpisodeSpec
from .physics.actuator import MIN_LAG_S, check_lag
from .physics.params import TruckParams
from .physics.profiles import ConstantFlow, FlowProfile, HoldAngle, PoseSchedule
from .physics.random_roads import ISO8608_GD_N0_M3
from .physics.sensor_errors import MAX_DELAY_STEPS
from .physics.validation import _check_range
from .scenarios import (
    KMH_PER_M_S,
    RANDOM_ROAD_KINDS,
    ROAD_MARGIN_M,
    SEED_HIGH,
    Scenario,
    coerce_dataclass,
    make_road,
)

Range = tuple[float, float] | None


def _check_interval(owner: str, name: str, value: Any, lo: float, hi: float) -> Range:
    """None or a (low, high) pair of real numbers with lo <= low <= high <= hi."""
    if value is None:
        return None
    if isinstance(value, str | bytes) or not isinstance(value, tuple | list) or len(value) != 2:
        raise TypeError(f"{owner}.{name} must be None or a (low, high) pair of numbers in "
                        f"[{lo}, {hi}], got {value!r}")
    a = _check_range(owner, f"{name}[0]", value[0], lo, hi)
    b = _check_range(owner, f"{name}[1]", value[1], a, hi)
    return (a, b)


@dataclass(frozen=True)
class DomainRandomization:
    """Ranges drawn uniformly at every reset; ``None`` keeps the scenario's value.

    Draw order (fixed, so a seed fixes the episode): speed, road class, road seed (drawn for
    every random road unless ``road_seed`` is given), max flow, luffing, rotation, jet
    elevation, jet azimuth, sprung-mass scale, noise seed, then (only where set) actuator lag,
    sensor noise scale, sensor bias scale, sensor delay — so adding them leaves the earlier
    draws, and the episodes of a seed without them, unchanged.

    Each range is a (low, high) pair of real numbers with low <= high inside: speed [0, 120]
    km/h, max flow [0, 500] L/s, luffing [0, 90]°, rotation and azimuth [-180, 180]°, jet
    elevation [-90, 90]°, sprung-mass scale [0.5, 2], and the limits of the fields below.
    """

    speed_kmh: Range = (3.0, 20.0)
    road_classes: tuple[str, ...] | None = ("A", "B", "C")
    """ISO 8608 classes drawn uniformly; the road becomes ``road_kind`` of that class."""
    road_kind: str = "iso8608"
    """Random road used with ``road_classes``: "iso8608" or "white_noise"."""
    max_flow_lps: Range = (0.0, 120.0)
    """The scenario's flow profile is scaled to this maximum [L/s] (profiles are linear in it)."""
    luffing_deg: Range = (60.0, 85.0)
    rotation_deg: Range = (-90.0, 90.0)
    jet_elevation_deg: Range = (0.0, 45.0)
    jet_azimuth_deg: Range = (-90.0, 90.0)
    sprung_mass_scale: Range = (0.9, 1.1)
    """Chassis and boom masses and the body inertias scaled together (e.g. payload, tank)."""
    actuator_lag_s: Range = None
    """Servo first-order time constant [s], in [0, 0.2], each end 0 or at least
    ``actuator.MIN_LAG_S``; replaces the env's ``actuator_lag_s`` (truck_env.physics.actuator). A
    draw below ``MIN_LAG_S`` (only from a range starting at 0; probability MIN_LAG_S/high) is
    taken as 0, the instant servo it cannot be told apart from."""
    sensor_noise_scale: Range = None
    """Factor on the env's sensor noise stds (``sensors``), in [0, 10]."""
    sensor_bias_scale: Range = None
    """Factor on the env's sensor bias stds, in [0, 10]."""
    sensor_delay_steps: tuple[int, int] | None = None
    """Sensor delay [plant steps], an integer drawn uniformly from [low, high] inclusive."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name, lo, hi in (("speed_kmh", 0.0, 120.0), ("max_flow_lps", 0.0, 500.0),
                             ("luffing_deg", 0.0, 90.0), ("rotation_deg", -180.0, 180.0),
                             ("jet_elevation_deg", -90.0, 90.0),
                             ("jet_azimuth_deg", -180.0, 180.0),
                             ("sprung_mass_scale", 0.5, 2.0), ("actuator_lag_s", 0.0, 0.2),
                             ("sensor_noise_scale", 0.0, 10.0),
                             ("sensor_bias_scale", 0.0, 10.0)):
            object.__setattr__(self, name, _check_interval(owner, name, getattr(self, name),
                                                           lo, hi))
        if self.actuator_lag_s is not None:
            for i, v in enumerate(self.actuator_lag_s):
                check_lag(owner, f"actuator_lag_s[{i}]", v)
        d = self.sensor_delay_steps
        if d is not None:
            ok = (isinstance(d, tuple | list) and len(d) == 2
                  and all(isinstance(v, int) and not isinstance(v, bool) for v in d))
            if not ok:
                raise TypeError(f"{owner}.sensor_delay_steps must be None or a (low, high) "
                                f"pair of ints, got {d!r}")
            _check_range(owner, "sensor_delay_steps[0]", d[0], 0, MAX_DELAY_STEPS)
            _check_range(owner, "sensor_delay_steps[1]", d[1], d[0], MAX_DELAY_STEPS)
            object.__setattr__(self, "sensor_delay_steps", (int(d[0]), int(d[1])))
        if self.road_classes is not None:
            if isinstance(self.road_classes, str) or not isinstance(self.road_classes,
                                                                    tuple | list):
                raise TypeError(f"{owner}.road_classes must be None or a tuple of ISO 8608 "
                                f"classes {tuple(ISO8608_GD_N0_M3)}, got {self.road_classes!r}")
            classes = tuple(self.road_classes)
            bad = [c for c in classes if not isinstance(c, str) or c not in ISO8608_GD_N0_M3]
            if bad or not classes:
                raise ValueError(f"{owner}.road_classes = {self.road_classes!r}; allowed: a "
                                 f"non-empty tuple of {tuple(ISO8608_GD_N0_M3)}")
            object.__setattr__(self, "road_classes", classes)
        if not isinstance(self.road_kind, str) or self.road_kind not in RANDOM_ROAD_KINDS:
            raise ValueError(f"{owner}.road_kind = {self.road_kind!r}; allowed: "
                             f"{RANDOM_ROAD_KINDS}")

    @classmethod
    def from_any(cls, value: DomainRandomization | Mapping[str, Any] | None
                 ) -> DomainRandomization | None:
        """Accept an instance, a dict of its fields (unknown keys raise) or None."""
        return None if value is None else coerce_dataclass(cls, value, "randomization")


def _max_flow(flow: FlowProfile) -> float:
    return float(flow.flow_lps if isinstance(flow, ConstantFlow) else flow.max_flow_lps)


def sample_episode(scenario: Scenario, params: TruckParams, rng: np.random.Generator,
                   randomization: DomainRandomization | None = None,
                   road_seed: int | None = None, lookahead_m: float = 0.0) -> EpisodeSpec:
    """Draw one episode from ``rng`` (order in :class:`DomainRandomization`)."""
    dr = randomization
    speed_kmh = scenario.speed_kmh
    road_kind, road_kwargs = scenario.road_kind, scenario.road_kwargs_dict
    if dr is not None and dr.speed_kmh is not None:
        speed_kmh = float(rng.uniform(*dr.speed_kmh))
    if dr is not None and dr.road_classes is not None:
        road_kind = dr.road_kind
        road_kwargs = {"roughness_class": dr.road_classes[int(rng.integers(len(
            dr.road_classes)))]}
    speed_m_s = speed_kmh / KMH_PER_M_S
    seed = None
    if road_kind in RANDOM_ROAD_KINDS:
        seed = int(rng.integers(SEED_HIGH)) if road_seed is None else int(road_seed)
        reach = scenario.start_distance_m + speed_m_s * scenario.duration_s + lookahead_m
        road_kwargs = {**road_kwargs, "seed": seed,
                       "length_m": max(reach, 0.0) + ROAD_MARGIN_M}
    road = make_road(road_kind, **road_kwargs)
    flow, scale = scenario.flow, 1.0
    if dr is not None and dr.max_flow_lps is not None:
        target = float(rng.uniform(*dr.max_flow_lps))
        base = _max_flow(flow)
        if base > 0.0:
            scale = target / base
        else:
            flow = ConstantFlow(target)
    b = params.boom
    pose = scenario.pose or PoseSchedule.hold(b.luffing_rad, b.rotation_rad,
                                              b.jet_elevation_rad, b.jet_azimuth_rad)
    angles = {}
    for name in ("luffing", "rotation", "jet_elevation", "jet_azimuth"):
        rng_deg = None if dr is None else getattr(dr, f"{name}_deg")
        if rng_deg is not None:
            angles[name] = HoldAngle(math.radians(float(rng.uniform(*rng_deg))))
    if angles:
        pose = replace(pose, **angles)
    mass_scale = 1.0
    if dr is not None and dr.sprung_mass_scale is not None:
        mass_scale = float(rng.uniform(*dr.sprung_mass_scale))
    noise_seed = int(rng.integers(SEED_HIGH))
    extra: dict[str, Any] = {}
    if dr is not None:
        if dr.actuator_lag_s is not None:
            lag = float(rng.uniform(*dr.actuator_lag_s))
            extra["actuator_lag_s"] = 0.0 if lag < MIN_LAG_S else lag  # see the field's doc
        for name in ("sensor_noise_scale", "sensor_bias_scale"):
            if getattr(dr, name) is not None:
                extra[name] = float(rng.uniform(*getattr(dr, name)))
        if dr.sensor_delay_steps is not None:
            lo, hi = dr.sensor_delay_steps
            extra["sensor_delay_steps"] = int(rng.integers(lo, hi + 1))
    return EpisodeSpec(scenario.name, road, seed, speed_m_s, scenario.start_distance_m, flow,
                       scale, pose, scenario.duration_s, mass_scale, noise_seed, **extra)
