"""Named driving-and-spraying scenarios and domain randomisation.

A :class:`Scenario` is a frozen description (road kind and parameters, speed, flow profile,
boom/monitor pose schedule, duration); :mod:`truck_env.episodes` turns one, with the env's
seeded generator and an optional domain randomisation, into a concrete episode.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

from .physics.calibration import calibration as calibration_values
from .physics.profiles import (
    MAX_FLOW_LPS,
    PERIOD_RANGE_S,
    ConstantFlow,
    FlowProfile,
    HoldAngle,
    PoseSchedule,
    RandomFlow,
    SinusoidalFlow,
    StepFlow,
    SweepAngle,
)
from .physics.random_roads import ISO8608_GD_N0_M3, ISO8608Road, WhiteNoiseRoad
from .physics.roads import FlatRoad, SineRoad, TriangleBump
from .physics.validation import _check_range, _set_range

RoadKind = FlatRoad | WhiteNoiseRoad | ISO8608Road | SineRoad | TriangleBump

ROAD_KINDS: dict[str, type] = {
    "flat": FlatRoad,
    "white_noise": WhiteNoiseRoad,
    "iso8608": ISO8608Road,
    "sine": SineRoad,
    "bump": TriangleBump,
}
"""Road kinds by name (a scenario's ``road_kind``; :func:`make_road`)."""


def make_road(kind: str, **kwargs: Any) -> RoadKind:
    """Build a road by kind name; unknown kinds or keyword arguments raise, naming them."""
    if kind not in ROAD_KINDS:
        raise ValueError(f"make_road: unknown road kind {kind!r}; allowed: {tuple(ROAD_KINDS)}")
    cls = ROAD_KINDS[kind]
    allowed = [f.name for f in fields(cls)]
    unknown = sorted(set(kwargs) - set(allowed))
    if unknown:
        raise TypeError(f"make_road({kind!r}): unknown argument(s) {unknown}; "
                        f"allowed: {allowed}")
    return cls(**kwargs)


RANDOM_ROAD_KINDS = ("white_noise", "iso8608")
"""Road kinds generated from a seed; the env sets their ``seed`` and ``length_m``."""
KMH_PER_M_S = 3.6
ROAD_MARGIN_M = 5.0
"""Random roads are generated this far beyond the last distance an episode can reach [m]."""
SEED_HIGH = 2**63 - 1
"""Road and noise seeds are drawn uniformly in [0, SEED_HIGH)."""
SPEED_RANGE_KMH = (0.0, 120.0)
"""Allowed driving speed [km/h] (a truck's top speed is ~100 km/h)."""
DURATION_RANGE_S = (0.01, 3600.0)
"""Allowed episode length [s]: at least one default control step, at most an hour."""

PAPER_ROAD_CLASS = "A"
"""Roughness class of the ``paper_random`` road before the calibration (``calibration=
"assumed"``): ISO 8608 class A, Gd(n0) = 16e-6 m³, rms elevation ≈ 4.8 mm."""


@dataclass(frozen=True)
class Scenario:
    """One driving-and-spraying situation.

    ``road_kwargs`` are passed to :func:`make_road`; for the random kinds
    (:data:`RANDOM_ROAD_KINDS`) the env adds ``seed`` and ``length_m``. ``pose=None`` holds
    the nominal pose of ``TruckParams.boom``. The front axle starts at ``start_distance_m``.
    """

    name: str
    road_kind: str = "flat"
    road_kwargs: tuple[tuple[str, Any], ...] = ()
    speed_kmh: float = 10.0
    flow: FlowProfile = field(default_factory=lambda: ConstantFlow(0.0))
    pose: PoseSchedule | None = None
    duration_s: float = 10.0
    start_distance_m: float = 0.0

    def __post_init__(self) -> None:
        owner = type(self).__name__
        if not isinstance(self.name, str):
            raise TypeError(f"{owner}.name must be a str, got {self.name!r}")
        if not isinstance(self.road_kind, str) or self.road_kind not in ROAD_KINDS:
            raise ValueError(f"{owner}.road_kind = {self.road_kind!r}; allowed: "
                             f"{tuple(ROAD_KINDS)}")
        kw = self.road_kwargs
        if not isinstance(kw, Mapping):
            try:
                kw = dict(kw)
            except (TypeError, ValueError) as exc:
                raise TypeError(f"{owner}.road_kwargs must be a dict or (name, value) pairs, "
                                f"got {self.road_kwargs!r}") from exc
        if not all(isinstance(k, str) for k in kw):
            raise TypeError(f"{owner}.road_kwargs: argument names must be strings, got "
                            f"{sorted(map(repr, kw))}")
        object.__setattr__(self, "road_kwargs", tuple(sorted(kw.items())))
        if self.is_random_road:
            taken = sorted({"seed", "length_m"} & set(self.road_kwargs_dict))
            if taken:
                raise ValueError(f"{owner}.road_kwargs must not set {taken}: the env draws "
                                 "the seed and sizes the road")
        make_road(self.road_kind, **self.road_kwargs_dict)  # validates the road arguments
        _set_range(self, "speed_kmh", *SPEED_RANGE_KMH)
        _set_range(self, "duration_s", *DURATION_RANGE_S)
        _set_range(self, "start_distance_m", -1e5, 1e5)
        if not isinstance(self.flow, ConstantFlow | SinusoidalFlow | StepFlow | RandomFlow):
            raise TypeError(f"{owner}.flow must be a truck_env.physics.profiles flow profile, got "
                            f"{type(self.flow).__name__}")
        if self.pose is not None and not isinstance(self.pose, PoseSchedule):
            raise TypeError(f"{owner}.pose must be a PoseSchedule or None, got "
                            f"{type(self.pose).__name__}")

    @property
    def road_kwargs_dict(self) -> dict[str, Any]:
        return dict(self.road_kwargs)

    @property
    def is_random_road(self) -> bool:
        return self.road_kind in RANDOM_ROAD_KINDS

    @property
    def speed_m_s(self) -> float:
        return self.speed_kmh / KMH_PER_M_S

    def with_changes(self, **changes: Any) -> Scenario:
        """Copy with fields replaced (validated again); unknown names raise."""
        _reject_unknown(f"Scenario {self.name!r}", changes, [f.name for f in fields(self)])
        return replace(self, **changes)


def _reject_unknown(owner: str, given: Mapping[str, Any], allowed: Any) -> None:
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise TypeError(f"{owner}: unknown argument(s) {unknown}; allowed: {sorted(allowed)}")


def coerce_dataclass(cls: type, value: Any, name: str) -> Any:
    """An instance of ``cls`` from an instance or a dict of its fields (unknown keys raise)."""
    if isinstance(value, cls):
        return value
    if isinstance(value, Mapping):
        _reject_unknown(name, value, [f.name for f in fields(cls)])
        return cls(**value)
    raise TypeError(f"{name} must be a {cls.__name__} or a dict of its fields, got "
                    f"{type(value).__name__}")


def _road_class(owner: str, road_class: Any) -> None:
    if not isinstance(road_class, str) or road_class not in ISO8608_GD_N0_M3:
        raise ValueError(f"{owner}: road_class = {road_class!r}; allowed: "
                         f"{tuple(ISO8608_GD_N0_M3)}")


def _paper_flow(max_flow_lps: float, period_s: float) -> SinusoidalFlow:
    """Fig. 5a: sinusoidal flow between 0 and the maximum (L/s, errata 13)."""
    return SinusoidalFlow(max_flow_lps=max_flow_lps, period_s=period_s)


def _num(owner: str, name: str, value: Any, lo: float, hi: float,
         optional: bool = False) -> float | None:
    """A factory's numeric argument, named ``owner.name`` in errors (None if ``optional``)."""
    if optional and value is None:
        return None
    return _check_range(owner, name, value, lo, hi)


def _spray(owner: str, max_flow_lps: Any, flow_period_s: Any) -> None:
    _num(owner, "max_flow_lps", max_flow_lps, 0.0, MAX_FLOW_LPS, optional=True)
    _num(owner, "flow_period_s", flow_period_s, *PERIOD_RANGE_S, optional=True)


def _common(owner: str, speed_kmh: Any, duration_s: Any) -> None:
    _num(owner, "speed_kmh", speed_kmh, *SPEED_RANGE_KMH)
    _num(owner, "duration_s", duration_s, *DURATION_RANGE_S)


def _pick(value: float | None, default: float) -> float:
    """A keyword's value, or the calibration's where the caller left it None."""
    return default if value is None else value


def paper_random(speed_kmh: float = 10.0, road_rms_m: float | None = None,
                 road_class: str | None = None, max_flow_lps: float | None = None,
                 flow_period_s: float | None = None, duration_s: float = 10.0,
                 calibration: str = "paper") -> Scenario:
    """Table 2: white-noise road (Fig. 4, random_roads.WhiteNoiseRoad) at 10 km/h with the
    sinusoidal spray (Fig. 5a), 10 s. Left None, the road's rms elevation, the spray maximum and
    period come from ``calibration`` (:mod:`truck_env.physics.calibration`: fitted to Table 2's
    passive column by default, ``"assumed"`` for the values before the fit: ISO class A,
    120 L/s, 4 s).
    ``road_class`` (an ISO 8608 class) replaces the rms elevation."""
    _common("paper_random", speed_kmh, duration_s)
    _spray("paper_random", max_flow_lps, flow_period_s)
    _num("paper_random", "road_rms_m", road_rms_m, 0.0, 0.5, optional=True)
    if road_class is not None:
        _road_class("paper_random", road_class)
    cal = calibration_values(calibration)
    if road_class is not None and road_rms_m is not None:
        raise ValueError(f"paper_random: give at most one of road_class = {road_class!r} and "
                         f"road_rms_m = {road_rms_m!r}")
    if road_class is None and road_rms_m is None and calibration == "assumed":
        road_class = PAPER_ROAD_CLASS
    road = ((("roughness_class", road_class),) if road_class is not None
            else (("rms_m", _pick(road_rms_m, cal.road_rms_m)),))
    return Scenario("paper_random", "white_noise", road, speed_kmh,
                    _paper_flow(_pick(max_flow_lps, cal.max_flow_lps),
                                _pick(flow_period_s, cal.flow_period_s)), None, duration_s)


def paper_sine(speed_kmh: float = 10.0, amplitude_m: float | None = None,
               wavelength_m: float | None = None, phase_rad: float = 0.5 * math.pi,
               max_flow_lps: float | None = None, flow_period_s: float | None = None,
               duration_s: float = 10.0, calibration: str = "paper") -> Scenario:
    """Table 3: sinusoidal road (Fig. 7), the right track a quarter period ahead
    (roads.SineRoad). The paper gives no amplitude or wavelength; left None they and the spray
    come from ``calibration`` (the amplitude and wavelength are a stated rule, not a fit:
    ``docs/model.md`` section 10)."""
    _common("paper_sine", speed_kmh, duration_s)
    _spray("paper_sine", max_flow_lps, flow_period_s)
    _num("paper_sine", "amplitude_m", amplitude_m, 0.0, 0.5, optional=True)
    _num("paper_sine", "wavelength_m", wavelength_m, 0.1, 1e4, optional=True)
    _num("paper_sine", "phase_rad", phase_rad, -2 * math.pi, 2 * math.pi)
    cal = calibration_values(calibration)
    kw = (("amplitude_m", _pick(amplitude_m, cal.sine_amplitude_m)),
          ("wavelength_m", _pick(wavelength_m, cal.sine_wavelength_m)),
          ("phase_rad", phase_rad))
    return Scenario("paper_sine", "sine", kw, speed_kmh,
                    _paper_flow(_pick(max_flow_lps, cal.max_flow_lps),
                                _pick(flow_period_s, cal.flow_period_s)), None, duration_s)


def _bump(name: str, side: str, speed_kmh: float, height_m: float | None,
          length_m: float | None, start_m: float, max_flow_lps: float | None,
          flow_period_s: float | None, duration_s: float, calibration: str) -> Scenario:
    _common(name, speed_kmh, duration_s)
    _spray(name, max_flow_lps, flow_period_s)
    _num(name, "height_m", height_m, 0.0, 0.5, optional=True)
    _num(name, "length_m", length_m, 0.01, 20.0, optional=True)
    _num(name, "start_m", start_m, -1e6, 1e6)
    cal = calibration_values(calibration)
    kw = (("height_m", _pick(height_m, cal.bump_height_m)),
          ("length_m", _pick(length_m, cal.bump_length_m)), ("start_m", start_m),
          ("side", side))
    return Scenario(name, "bump", kw, speed_kmh,
                    _paper_flow(_pick(max_flow_lps, cal.bump_max_flow_lps),
                                _pick(flow_period_s, cal.flow_period_s)), None, duration_s)


def bump_one_side(speed_kmh: float = 3.2, height_m: float | None = None,
                  length_m: float | None = None, start_m: float = 1.0,
                  max_flow_lps: float | None = None, flow_period_s: float | None = None,
                  duration_s: float = 10.0, calibration: str = "paper") -> Scenario:
    """Table 5, one side: triangular obstacle (Fig. 12, roads.TriangleBump) under the left
    wheels at 3.2 km/h while spraying. Left None, the obstacle's height and length and the
    spray (sinusoidal, 0 to its maximum) come from ``calibration`` (fitted to Table 5's passive
    rows by default; ``"assumed"``: 50 mm × 0.5 m, 0–60 L/s). The obstacle starts 1 m ahead so
    that the rear axle is over it by t ≈ 8.8 s."""
    return _bump("bump_one_side", "left", speed_kmh, height_m, length_m, start_m,
                 max_flow_lps, flow_period_s, duration_s, calibration)


def bump_two_sides(speed_kmh: float = 3.2, height_m: float | None = None,
                   length_m: float | None = None, start_m: float = 1.0,
                   max_flow_lps: float | None = None, flow_period_s: float | None = None,
                   duration_s: float = 10.0, calibration: str = "paper") -> Scenario:
    """Table 5, two sides: the same obstacle under both tracks, the same spray."""
    return _bump("bump_two_sides", "both", speed_kmh, height_m, length_m, start_m,
                 max_flow_lps, flow_period_s, duration_s, calibration)


def iso8608(road_class: str = "C", speed_kmh: float = 10.0, max_flow_lps: float | None = None,
            flow_period_s: float | None = None, duration_s: float = 10.0,
            calibration: str = "paper") -> Scenario:
    """ISO 8608 random road of a class A–H (random_roads.ISO8608Road) at a chosen speed, with the
    paper's spray (its maximum and period from ``calibration`` where left None)."""
    _common("iso8608", speed_kmh, duration_s)
    _spray("iso8608", max_flow_lps, flow_period_s)
    _road_class("iso8608", road_class)
    cal = calibration_values(calibration)
    return Scenario("iso8608", "iso8608", (("roughness_class", road_class),), speed_kmh,
                    _paper_flow(_pick(max_flow_lps, cal.max_flow_lps),
                                _pick(flow_period_s, cal.flow_period_s)), None, duration_s)


def monitor_sweep(speed_kmh: float = 5.0, flow_lps: float = 60.0, amplitude_deg: float = 90.0,
                  period_s: float = 8.0, luffing_deg: float = 85.0,
                  jet_elevation_deg: float = 20.0, jet_azimuth_deg: float = 45.0,
                  duration_s: float = 10.0) -> Scenario:
    """Boom slew sweep ±amplitude around forward while spraying, flat road: the jet's pitch
    and roll moments swing with the boom (a disturbance the paper holds fixed). 60 L/s: at
    120 L/s the nominal pose alone puts the passive front-left strut at its stop (0.101 m).
    Angles in BoomParams' ranges (luffing [0, 90]°, elevation ±90°, azimuth ±180°), the slew
    amplitude in [0, 180]°."""
    owner = "monitor_sweep"
    _common(owner, speed_kmh, duration_s)
    _num(owner, "flow_lps", flow_lps, 0.0, MAX_FLOW_LPS)
    _num(owner, "amplitude_deg", amplitude_deg, 0.0, 180.0)
    _num(owner, "period_s", period_s, *PERIOD_RANGE_S)
    _num(owner, "luffing_deg", luffing_deg, 0.0, 90.0)
    _num(owner, "jet_elevation_deg", jet_elevation_deg, -90.0, 90.0)
    _num(owner, "jet_azimuth_deg", jet_azimuth_deg, -180.0, 180.0)
    pose = PoseSchedule(HoldAngle(math.radians(luffing_deg)),
                        SweepAngle(0.0, math.radians(amplitude_deg), period_s),
                        HoldAngle(math.radians(jet_elevation_deg)),
                        HoldAngle(math.radians(jet_azimuth_deg)))
    return Scenario("monitor_sweep", "flat", (), speed_kmh, ConstantFlow(flow_lps), pose,
                    duration_s)


def flat_jet(speed_kmh: float = 10.0, flow_lps: float = 60.0,
             duration_s: float = 10.0) -> Scenario:
    """Flat road, constant 60 L/s jet at the nominal pose: a clean case for tests (at a
    constant 120 L/s the passive truck would rest against its front-left bump stop)."""
    _common("flat_jet", speed_kmh, duration_s)
    _num("flat_jet", "flow_lps", flow_lps, 0.0, MAX_FLOW_LPS)
    return Scenario("flat_jet", "flat", (), speed_kmh, ConstantFlow(flow_lps), None, duration_s)


SCENARIOS: dict[str, Callable[..., Scenario]] = {
    "paper_random": paper_random,
    "paper_sine": paper_sine,
    "bump_one_side": bump_one_side,
    "bump_two_sides": bump_two_sides,
    "iso8608": iso8608,
    "monitor_sweep": monitor_sweep,
    "flat_jet": flat_jet,
}
DEFAULT_SCENARIO = "paper_random"


def make_scenario(scenario: str | Scenario, **kwargs: Any) -> Scenario:
    """A scenario by name (with its factory's keyword arguments) or a Scenario as is."""
    if isinstance(scenario, Scenario):
        if kwargs:
            return scenario.with_changes(**kwargs)
        return scenario
    if not isinstance(scenario, str):
        raise TypeError(f"scenario must be a name {tuple(SCENARIOS)} or a Scenario, got "
                        f"{scenario!r} of type {type(scenario).__name__}")
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; allowed: {tuple(SCENARIOS)}")
    factory = SCENARIOS[scenario]
    allowed = factory.__code__.co_varnames[:factory.__code__.co_argcount]
    _reject_unknown(f"scenario {scenario!r}", kwargs, allowed)
    return factory(**kwargs)
