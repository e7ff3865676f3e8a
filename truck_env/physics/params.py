"""Parameters of the truck, boom and monitor, water and simulation (paper Table 1, Table 4).

Every parameter set is a frozen dataclass validated on construction; quantities derived from
them are properties, never stored copies. Units are in the field names (``_kg``, ``_m``,
``_deg``, ``_n_per_m`` ...). Angles are stored in degrees as the paper prints them and exposed
in radians by ``*_rad`` properties.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, ClassVar

import numpy as np

from .validation import _check_range, _set_range

GRAVITY_M_S2 = 9.81
"""Standard gravity used for static loads [m/s^2]."""

N_WHEELS = 6
WHEEL_NAMES = (
    "front_left", "front_right", "middle_left", "middle_right", "rear_left", "rear_right",
)
"""Wheel order used everywhere: odd paper index (1, 3, 5) = left, even (2, 4, 6) = right."""

MIN_SAMPLES_PER_HOP_PERIOD = 20
"""The plant step must resolve the wheel-hop period with at least this many samples, so that a
road held constant over one plant step (zero-order hold) is a faithful input."""


def _check_positive(owner: str, name: str, value: Any) -> float:
    return _check_range(owner, name, value, 0.0, math.inf, lo_open=True, hi_open=True)


def _per_wheel(owner: str, name: str, value: Any, lo: float, hi: float) -> tuple[float, ...]:
    """Validate a per-wheel tuple of 6 numbers in [lo, hi]."""
    if isinstance(value, str | bytes) or not isinstance(value, tuple | list | np.ndarray):
        raise TypeError(f"{owner}.{name} must be a sequence of {N_WHEELS} numbers, got "
                        f"{value!r} of type {type(value).__name__}")
    values = list(value)
    if len(values) != N_WHEELS:
        raise ValueError(f"{owner}.{name} has {len(values)} entries; exactly {N_WHEELS} required")
    return tuple(_check_range(owner, f"{name}[{i}]", v, lo, hi) for i, v in enumerate(values))


def _six(value: float) -> tuple[float, ...]:
    return (value,) * N_WHEELS


@dataclass(frozen=True)
class VehicleParams:
    """Sprung body, six wheels and their suspensions (paper Table 1, errata 10–11).

    Wheel order is :data:`WHEEL_NAMES`. The sprung mass is one rigid body whose centre of
    gravity is the chassis centre of gravity (the paper's assumption); the inertias are the
    totals of Table 1 (pitch 78,593 kg·m², roll 26,506 kg·m², errata 10).
    """

    chassis_mass_kg: float = 25_649.0
    """m_a1: chassis part of the sprung mass [kg]."""
    boom_mass_kg: float = 4_249.0
    """m_a2: boom part of the sprung mass [kg]."""
    unsprung_mass_kg: tuple[float, ...] = field(default=_six(650.0))
    """m_wi: unsprung mass per wheel [kg]."""
    suspension_stiffness_n_per_m: tuple[float, ...] = field(default=_six(130_000.0))
    """k_si: suspension spring rate per wheel [N/m]."""
    suspension_damping_ns_per_m: tuple[float, ...] = field(default=_six(38_500.0))
    """c_si: suspension damping per wheel [N·s/m] (Table 1 prints N/m, errata 10)."""
    tyre_stiffness_n_per_m: tuple[float, ...] = field(default=_six(1.9e6))
    """k_ti: tyre radial stiffness per wheel [N/m]."""
    pitch_inertia_kgm2: float = 78_593.0
    """I_θ: pitch inertia of the sprung body about its CG [kg·m²] (Table 1, errata 10)."""
    roll_inertia_kgm2: float = 26_506.0
    """I_φ: roll inertia of the sprung body about its CG [kg·m²] (Table 1, errata 10)."""
    track_m: float = 2.15
    """l: wheel track, left to right wheel centre [m]."""
    front_axle_m: float = 3.65
    """a: front axle ahead of the chassis CG [m]."""
    middle_axle_m: float = 1.05
    """b: middle axle behind the chassis CG [m]."""
    rear_axle_m: float = 2.70
    """c: rear axle behind the chassis CG [m]."""
    stroke_limit_m: float = 0.15
    """Suspension travel to the bump/rebound stop either side of static equilibrium [m]. Not in
    the paper (assumption): ±150 mm, 300 mm total, the upper end of heavy-vehicle
    hydro-pneumatic struts; a steady 120 L/s jet alone already extends the front-left strut
    by 0.101 m, and the paper's passive truck is simulated without reaching a stop."""

    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "chassis_mass_kg": (1e3, 1e6), "boom_mass_kg": (1.0, 1e5),
        "pitch_inertia_kgm2": (1e2, 1e8), "roll_inertia_kgm2": (1e2, 1e8),
        "track_m": (0.5, 5.0), "front_axle_m": (0.1, 20.0), "middle_axle_m": (0.1, 20.0),
        "rear_axle_m": (0.1, 20.0), "stroke_limit_m": (1e-3, 2.0),
    }
    """Allowed range of each scalar field [its unit]: road vehicles from a 1 t van to a 1,000 t
    crane carrier (mass), inertias to match, tracks and axle distances of road vehicles,
    struts of 1 mm to 2 m travel; the Table 1 truck is well inside."""
    WHEEL_RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "unsprung_mass_kg": (10.0, 1e4), "suspension_stiffness_n_per_m": (1e3, 1e8),
        "suspension_damping_ns_per_m": (1e2, 1e7), "tyre_stiffness_n_per_m": (1e4, 1e9),
    }
    """Allowed range of each per-wheel entry [its unit] (wheel 10 kg – 10 t, springs and
    tyres from car to mining truck); the plant step must still resolve the wheel hop
    (``TruckParams``)."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name, (lo, hi) in self.WHEEL_RANGES.items():
            object.__setattr__(self, name, _per_wheel(owner, name, getattr(self, name), lo, hi))
        for name, (lo, hi) in self.RANGES.items():
            _set_range(self, name, lo, hi)
        # Axle order front > middle > rear along x is what makes a, b, c meaningful.
        if not self.rear_axle_m > self.middle_axle_m:
            raise ValueError(f"{owner}.rear_axle_m = {self.rear_axle_m!r} must be larger than "
                             f"{owner}.middle_axle_m = {self.middle_axle_m!r} (the rear axle "
                             "is behind the middle one)")

    @property
    def sprung_mass_kg(self) -> float:
        """m_b = m_a1 + m_a2 [kg]."""
        return self.chassis_mass_kg + self.boom_mass_kg

    @property
    def total_mass_kg(self) -> float:
        """Sprung plus unsprung mass [kg]."""
        return self.sprung_mass_kg + sum(self.unsprung_mass_kg)

    @property
    def wheel_x_m(self) -> tuple[float, ...]:
        """Longitudinal position of each wheel relative to the CG, forward positive [m]."""
        a, b, c = self.front_axle_m, self.middle_axle_m, self.rear_axle_m
        return (a, a, -b, -b, -c, -c)

    @property
    def wheel_y_m(self) -> tuple[float, ...]:
        """Lateral position of each wheel relative to the CG, left positive [m]."""
        h = 0.5 * self.track_m
        return (h, -h) * 3

    @property
    def wheelbase_12_m(self) -> float:
        """Front-to-middle axle distance a + b [m] (Table 4: 4,700 mm)."""
        return self.front_axle_m + self.middle_axle_m

    @property
    def wheelbase_23_m(self) -> float:
        """Middle-to-rear axle distance c - b [m] (Table 4: 1,650 mm)."""
        return self.rear_axle_m - self.middle_axle_m

    @property
    def wheel_hop_frequency_hz(self) -> float:
        """Highest uncoupled wheel-hop frequency sqrt((k_s + k_t)/m_w)/(2π) [Hz]."""
        return max(
            math.sqrt((ks + kt) / mw) / (2.0 * math.pi)
            for ks, kt, mw in zip(self.suspension_stiffness_n_per_m,
                                  self.tyre_stiffness_n_per_m, self.unsprung_mass_kg,
                                  strict=True)
        )


JET_GEOMETRIES = ("paper", "rear_hinge")
"""Where the boom stands on the chassis (``BoomParams.geometry``):

* ``"paper"`` (default): the geometry the paper's eqs 3–5 imply — the boom hinge a distance d
  *ahead* of the chassis CG and the boom pointing *rearward* at slew γ = 0, the monitor's
  azimuth β measured from −y towards −x (the frame of the boom turned by 180° about z against
  ``"rear_hinge"``). Per newton of jet force at the Table 1 pose the generalised force is
  (F_z, M_θ, M_φ) = (−0.342, +12.445 m, −11.915 m), eqs 3–5 with Table 1.
* ``"rear_hinge"``: the hinge d *behind* the CG and the boom pointing forward at γ = 0 (the
  project's geometry before 2026-12-17): (−0.342, −12.445 m, +11.915 m). Not a change of frame:
  the axles are not fore-aft symmetric (a − b − c = −0.10 m couples heave and pitch), so
  turning the boom alone by 180° changes the truck's response.
"""


@dataclass(frozen=True)
class BoomParams:
    """Boom, fire monitor and outlet geometry at the operator's nominal pose (Table 1).

    Body frame: x forward, y left, z up, origin at the chassis CG. ``geometry`` (see
    :data:`JET_GEOMETRIES`) says where the hinge (turntable) sits — d ahead of the CG with the
    boom pointing rearward at rotation γ = 0 (``"paper"``, the default), or d behind it with
    the boom pointing forward (``"rear_hinge"``). The monitor's elevation α is measured from
    the horizontal (water leaves upwards for α > 0); its azimuth β (errata 14) is measured in
    the horizontal plane from the boom frame's lateral axis towards its longitudinal axis,
    added to γ. Both γ and β turn clockwise seen from above, so the monitor turns with the boom.
    """

    hinge_distance_m: float = 3.12
    """d: distance of the boom hinge from the chassis CG along x [m] (ahead of it for
    ``geometry="paper"``, behind it for ``"rear_hinge"``)."""
    hinge_height_m: float = 0.0
    """Hinge height above the chassis CG [m]; the paper neglects it (0)."""
    boom_length_m: float = 18.0
    """B: hinge to monitor [m]."""
    boom_cg_distance_m: float = 8.4
    """B1: hinge to boom centre of mass [m]."""
    luffing_deg: float = 85.0
    """δ: nominal boom luffing angle above horizontal [deg], in [0, 90]."""
    rotation_deg: float = 0.0
    """γ: nominal boom slew angle from forward, towards the right (clockwise seen from above,
    the sense of β) [deg], in [-180, 180]."""
    jet_elevation_deg: float = 20.0
    """α: nominal jet angle above horizontal [deg], in [-90, 90]."""
    jet_azimuth_deg: float = 45.0
    """β: nominal jet azimuth [deg], in [-180, 180] (errata 14)."""
    outlet_area_m2: float = 3.11e-3
    """A_e: monitor outlet area [m²] (Table 1 calls it s, errata 10)."""
    geometry: str = "paper"
    """Hinge position and boom direction, one of :data:`JET_GEOMETRIES`."""

    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "hinge_distance_m": (0.0, 20.0), "hinge_height_m": (-5.0, 5.0),
        "boom_length_m": (0.5, 100.0), "boom_cg_distance_m": (0.1, 100.0),
        "luffing_deg": (0.0, 90.0), "rotation_deg": (-180.0, 180.0),
        "jet_elevation_deg": (-90.0, 90.0), "jet_azimuth_deg": (-180.0, 180.0),
        "outlet_area_m2": (1e-5, 1.0),
    }
    """Allowed range of each field [its unit]: booms of aerial appliances up to 100 m, monitor
    outlets from 3.6 mm to 1.1 m diameter, the angles' full mechanical travel."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        if not isinstance(self.geometry, str) or self.geometry not in JET_GEOMETRIES:
            raise ValueError(f"{owner}.geometry = {self.geometry!r}; allowed: {JET_GEOMETRIES}")
        for name, (lo, hi) in self.RANGES.items():
            _set_range(self, name, lo, hi)
        if not self.boom_cg_distance_m <= self.boom_length_m:
            raise ValueError(f"{owner}.boom_cg_distance_m = {self.boom_cg_distance_m!r} must "
                             f"not exceed {owner}.boom_length_m = {self.boom_length_m!r} (the "
                             "centre of mass lies on the boom)")

    @property
    def boom_sign(self) -> float:
        """+1 where the boom points forward at γ = 0 (``"rear_hinge"``), −1 where it points
        rearward (``"paper"``): the hinge is at x = −sign·d, the boom frame turned by 180°."""
        return 1.0 if self.geometry == "rear_hinge" else -1.0

    @property
    def luffing_rad(self) -> float:
        return math.radians(self.luffing_deg)

    @property
    def rotation_rad(self) -> float:
        return math.radians(self.rotation_deg)

    @property
    def jet_elevation_rad(self) -> float:
        return math.radians(self.jet_elevation_deg)

    @property
    def jet_azimuth_rad(self) -> float:
        return math.radians(self.jet_azimuth_deg)


@dataclass(frozen=True)
class WaterParams:
    """Extinguishing agent."""

    density_kg_m3: float = 1000.0
    """ρ: water density [kg/m³]."""

    def __post_init__(self) -> None:
        _set_range(self, "density_kg_m3", 500.0, 2000.0)  # foams to heavy brines


@dataclass(frozen=True)
class SimulationParams:
    """Integration settings of the physics core."""

    plant_dt_s: float = 1e-3
    """Plant (physics) step [s], in [:data:`MIN_PLANT_DT_S`, 0.01]; the paper's ESO sampling
    step h is also 1 ms-class."""

    def __post_init__(self) -> None:
        _set_range(self, "plant_dt_s", MIN_PLANT_DT_S, 0.01)


MIN_PLANT_DT_S = 1e-5
"""Shortest plant step [s]: 10 µs resolves 5 kHz, 500× the Table 1 wheel hop (≈9.6 Hz); the
cost of building the maps grows with the number of plant steps per control step
(``truck_env.physics.plant.MAX_PLANT_STEPS`` bounds that too)."""


INERTIA_MODELS = ("table_total", "parallel_axis")


@dataclass(frozen=True)
class TruckParams:
    """Everything the physics core needs.

    ``inertia_model``:
      * ``"table_total"`` (default, reproduces the paper): Table 1 inertias are the totals.
      * ``"parallel_axis"``: Table 1 inertias are the chassis part I_θ1, I_φ1 and the boom is a
        point mass m_a2 at its centre of mass, added by the parallel-axis theorem (eqs 6–7 done
        right, errata 9). The CG of the sprung body stays at the chassis CG, as in the paper.
    """

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    boom: BoomParams = field(default_factory=BoomParams)
    water: WaterParams = field(default_factory=WaterParams)
    sim: SimulationParams = field(default_factory=SimulationParams)
    inertia_model: str = "table_total"

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for f, cls in (("vehicle", VehicleParams), ("boom", BoomParams), ("water", WaterParams),
                       ("sim", SimulationParams)):
            if not isinstance(getattr(self, f), cls):
                raise TypeError(f"{owner}.{f} must be a {cls.__name__}, "
                                f"got {type(getattr(self, f)).__name__}")
        if self.inertia_model not in INERTIA_MODELS:
            raise ValueError(f"{owner}.inertia_model = {self.inertia_model!r}; "
                             f"allowed: {INERTIA_MODELS}")
        hop_hz = self.vehicle.wheel_hop_frequency_hz
        max_dt = 1.0 / (MIN_SAMPLES_PER_HOP_PERIOD * hop_hz)
        if not self.sim.plant_dt_s <= max_dt:
            raise ValueError(
                f"SimulationParams.plant_dt_s = {self.sim.plant_dt_s!r} s is too long for the "
                f"wheel hop at {hop_hz:.4g} Hz (sqrt((k_s + k_t)/m_w)/(2π) of the vehicle's "
                "unsprung_mass_kg, suspension_stiffness_n_per_m and tyre_stiffness_n_per_m): "
                f"allowed (0, {max_dt:.4g}] s, {MIN_SAMPLES_PER_HOP_PERIOD} steps per period")

    def with_changes(self, **changes: Any) -> TruckParams:
        """Return a copy with top-level fields replaced (validated again)."""
        names = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise TypeError(f"TruckParams has no field(s) {unknown}; fields: {sorted(names)}")
        return replace(self, **changes)


def table1_params() -> TruckParams:
    """The paper's simulation vehicle (Table 1) with the errata applied."""
    return TruckParams()


def jp32g_test_vehicle() -> TruckParams:
    """The JP32G of the obstacle test (Table 4).

    Table 4 gives wheelbases (4,700 and 1,650 mm), track (2,150 mm) and weight (29,898 kg =
    m_a1 + m_a2, errata 11). The axle distances are rebuilt from the wheelbases with the CG
    position a of Table 1; the result agrees with Table 1, which a test checks.
    """
    base = VehicleParams()
    wheelbase_12_m, wheelbase_23_m, track_m = 4.700, 1.650, 2.150
    middle = wheelbase_12_m - base.front_axle_m
    vehicle = replace(base, track_m=track_m, middle_axle_m=middle,
                      rear_axle_m=middle + wheelbase_23_m)
    return TruckParams(vehicle=vehicle)
