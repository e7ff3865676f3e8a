"""Parameter validation, presets and derived values (truck_env/physics/params.py, Tables 1 and
4)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from truck_env.physics import plant
from truck_env.physics.params import (
    MIN_SAMPLES_PER_HOP_PERIOD,
    BoomParams,
    SimulationParams,
    TruckParams,
    VehicleParams,
    WaterParams,
    jp32g_test_vehicle,
    table1_params,
)


def _range_cases() -> list[tuple]:
    """(class, field, bad value, range printed in the message) for every ranged field: just
    below and above its range, NaN and inf."""
    out = []
    for cls in (VehicleParams, BoomParams):
        for name, (lo, hi) in cls.RANGES.items():
            below = lo - max(abs(lo), 1.0) * 0.5
            for bad in (below, hi * 2.0 + 1.0, math.nan, math.inf):
                out.append((cls, name, bad, f"[{lo}, {hi}]"))
    out += [(WaterParams, "density_kg_m3", 100.0, "[500.0, 2000.0]"),
            (SimulationParams, "plant_dt_s", 0.0, "[1e-05, 0.01]"),
            (SimulationParams, "plant_dt_s", 1e-300, "[1e-05, 0.01]"),
            (SimulationParams, "plant_dt_s", 0.02, "[1e-05, 0.01]")]
    return out


@pytest.mark.parametrize(("cls", "name", "bad", "allowed"), _range_cases())
def test_scalar_validation_names_field_value_and_range(cls, name, bad, allowed) -> None:
    """Every out-of-range field is rejected with ``Class.field = value ... range``."""
    with pytest.raises(ValueError) as info:
        cls(**{name: bad})
    msg = str(info.value)
    assert f"{cls.__name__}.{name} = {bad!r}" in msg
    assert f"allowed range {allowed}" in msg


@pytest.mark.parametrize("bad", [True, "2.0", None, 1 + 0j, [2.0]])
@pytest.mark.parametrize(("cls", "name"), [(VehicleParams, "track_m"),
                                           (BoomParams, "luffing_deg"),
                                           (WaterParams, "density_kg_m3"),
                                           (SimulationParams, "plant_dt_s")])
def test_a_number_must_be_a_real_number(cls, name, bad) -> None:
    """Bools, numeric strings, None, complex numbers and lists are refused, not coerced."""
    with pytest.raises(TypeError, match=rf"{cls.__name__}\.{name} must be a real number"):
        cls(**{name: bad})


def test_ints_and_numpy_numbers_are_stored_as_floats() -> None:
    v = VehicleParams(chassis_mass_kg=25_649, track_m=np.float32(2.0))
    assert type(v.chassis_mass_kg) is float and type(v.track_m) is float


def test_axle_order_and_boom_centre_of_mass_name_both_fields() -> None:
    with pytest.raises(ValueError, match=r"rear_axle_m = 1\.0 .*middle_axle_m = 1\.05"):
        VehicleParams(rear_axle_m=1.0)
    with pytest.raises(ValueError, match=r"boom_cg_distance_m = 8\.4 .*boom_length_m = 1\.0"):
        BoomParams(boom_length_m=1.0)


PER_WHEEL = ("unsprung_mass_kg", "suspension_stiffness_n_per_m", "suspension_damping_ns_per_m",
             "tyre_stiffness_n_per_m")


@pytest.mark.parametrize("name", PER_WHEEL)
def test_per_wheel_validation(name: str) -> None:
    """Per-wheel tuples: exactly 6 real entries in range; the bad index is named."""
    good = getattr(VehicleParams(), name)
    lo, hi = VehicleParams.WHEEL_RANGES[name]
    with pytest.raises(ValueError, match=rf"VehicleParams\.{name}\[3\] = -1\.0 .*\[{lo}, {hi}\]"):
        VehicleParams(**{name: (*good[:3], -1.0, *good[4:])})
    with pytest.raises(TypeError, match=rf"VehicleParams\.{name}\[0\] must be a real number"):
        VehicleParams(**{name: (True, *good[1:])})
    with pytest.raises(ValueError, match=rf"VehicleParams\.{name} has 5 entries"):
        VehicleParams(**{name: good[:5]})
    with pytest.raises(TypeError, match=rf"VehicleParams\.{name} must be a sequence"):
        VehicleParams(**{name: 650.0})
    stored = VehicleParams(**{name: list(good)})
    assert getattr(stored, name) == good and isinstance(getattr(stored, name), tuple)


def test_plant_step_too_large_for_wheel_hop_is_rejected() -> None:
    """Sampling: the plant step must resolve the wheel-hop period (~8.9 Hz) with at least
    MIN_SAMPLES_PER_HOP_PERIOD samples: dt ≤ 1/(20·8.894 Hz) = 5.62 ms."""
    hop_hz = VehicleParams().wheel_hop_frequency_hz
    max_dt = 1.0 / (MIN_SAMPLES_PER_HOP_PERIOD * hop_hz)
    assert max_dt == pytest.approx(5.62e-3, abs=1e-5)
    TruckParams(sim=SimulationParams(plant_dt_s=0.99 * max_dt))
    too_large = r"SimulationParams\.plant_dt_s = 0\.006 s .*wheel hop.*\(0, 0\.0056"
    with pytest.raises(ValueError, match=too_large):
        TruckParams(sim=SimulationParams(plant_dt_s=0.006))
    # a stiffer tyre raises the hop frequency and tightens the limit
    stiff = VehicleParams(tyre_stiffness_n_per_m=(8e6,) * 6)
    with pytest.raises(ValueError, match="plant_dt_s"):
        TruckParams(vehicle=stiff, sim=SimulationParams(plant_dt_s=3e-3))


def test_truck_params_rejects_bad_types_models_and_unknown_keys(params: TruckParams) -> None:
    with pytest.raises(ValueError, match=r"inertia_model = 'eq6'.*table_total"):
        TruckParams(inertia_model="eq6")
    with pytest.raises(TypeError, match=r"TruckParams\.vehicle must be a VehicleParams"):
        TruckParams(vehicle=BoomParams())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"no field\(s\) \['speed'\]"):
        params.with_changes(speed=3.0)
    with pytest.raises(TypeError):
        VehicleParams(mass_kg=1.0)  # type: ignore[call-arg]
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.vehicle.track_m = 2.0  # type: ignore[misc]
    changed = params.with_changes(inertia_model="parallel_axis")
    assert changed.inertia_model == "parallel_axis" and params.inertia_model == "table_total"
    with pytest.raises(ValueError, match="plant_dt_s"):
        params.with_changes(sim=SimulationParams(plant_dt_s=0.008))


def test_table1_preset_values() -> None:
    """Table 1 with errata 10–11: totals, pitch/roll inertias, N·s/m damping, A_e."""
    p = table1_params()
    v, b = p.vehicle, p.boom
    assert (v.chassis_mass_kg, v.boom_mass_kg, v.sprung_mass_kg) == (25_649.0, 4_249.0, 29_898.0)
    assert v.unsprung_mass_kg == (650.0,) * 6 and v.total_mass_kg == 29_898.0 + 6 * 650.0
    assert v.suspension_stiffness_n_per_m == (130_000.0,) * 6
    assert v.suspension_damping_ns_per_m == (38_500.0,) * 6
    assert v.tyre_stiffness_n_per_m == (1.9e6,) * 6
    assert (v.pitch_inertia_kgm2, v.roll_inertia_kgm2) == (78_593.0, 26_506.0)
    assert (v.track_m, v.front_axle_m, v.middle_axle_m, v.rear_axle_m) == (2.15, 3.65, 1.05, 2.70)
    assert (b.hinge_distance_m, b.boom_length_m, b.boom_cg_distance_m) == (3.12, 18.0, 8.4)
    assert (b.luffing_deg, b.rotation_deg, b.jet_elevation_deg, b.jet_azimuth_deg) == (
        85.0, 0.0, 20.0, 45.0)
    assert b.outlet_area_m2 == 3.11e-3 and p.water.density_kg_m3 == 1000.0
    assert p.inertia_model == "table_total"
    assert v.wheel_x_m == (3.65, 3.65, -1.05, -1.05, -2.70, -2.70)
    assert v.wheel_y_m == (1.075, -1.075) * 3  # odd (left) wheels at +l/2


def test_jp32g_preset_agrees_with_table4() -> None:
    """Table 4: wheelbases 4,700 and 1,650 mm, track 2,150 mm, weight 29,898 kg (= m_a1 + m_a2,
    errata 11); consistent with Table 1's a, b, c."""
    v = jp32g_test_vehicle().vehicle
    assert v.wheelbase_12_m == pytest.approx(4.70, abs=1e-12)
    assert v.wheelbase_23_m == pytest.approx(1.65, abs=1e-12)
    assert v.track_m == 2.15 and v.sprung_mass_kg == 29_898.0
    t1 = table1_params().vehicle
    for name in ("front_axle_m", "middle_axle_m", "rear_axle_m"):
        assert getattr(v, name) == pytest.approx(getattr(t1, name), abs=1e-12)


def test_parallel_axis_inertia_by_hand(params: TruckParams) -> None:
    """Parallel-axis theorem (eqs 6–7 done right, errata 9): the boom's point mass m_a2 at
    (−d + B1 cosδ cosγ, −B1 cosδ sinγ, B1 sinδ) adds m_a2(x² + z²) to I_θ, m_a2(y² + z²) to I_φ.
    At δ = 85°, γ = 0: x = −3.12 + 8.4·0.08716 = −2.388 m, z = 8.368 m."""
    pa = params.with_changes(inertia_model="parallel_axis")
    x = -3.12 + 8.4 * math.cos(math.radians(85.0))
    z = 8.4 * math.sin(math.radians(85.0))
    assert x == pytest.approx(-2.3879, abs=1e-4) and z == pytest.approx(8.3680, abs=1e-4)
    m_b, i_t, i_p = plant.body_inertias(pa)
    assert m_b == 29_898.0
    assert i_t == pytest.approx(78_593.0 + 4_249.0 * (x * x + z * z), rel=1e-12)
    assert i_p == pytest.approx(26_506.0 + 4_249.0 * z * z, rel=1e-12)
    assert i_t == pytest.approx(400_353.0, abs=1.0) and i_p == pytest.approx(324_038.0, abs=1.0)
    # errata 9: the boom term alone exceeds the Table 1 "equivalent" roll inertia
    assert 4_249.0 * z * z > 26_506.0
    # slewed 90° and luffed flat: the boom lies along −y (right), 8.4 m from the hinge
    m_b, i_t, i_p = plant.body_inertias(pa, luffing_rad=0.0, rotation_rad=math.pi / 2)
    assert i_t == pytest.approx(78_593.0 + 4_249.0 * 3.12**2, rel=1e-12)
    assert i_p == pytest.approx(26_506.0 + 4_249.0 * 8.4**2, rel=1e-12)
    # the default reproduces the paper: Table 1 values are the totals, pose-independent
    assert plant.body_inertias(params, luffing_rad=0.0) == (29_898.0, 78_593.0, 26_506.0)
    np.testing.assert_allclose(np.diag(plant.mass_matrix(pa))[:3], plant.body_inertias(pa))


def test_angles_exposed_in_radians() -> None:
    b = BoomParams(luffing_deg=30.0, rotation_deg=-45.0, jet_elevation_deg=10.0,
                   jet_azimuth_deg=120.0)
    assert b.luffing_rad == pytest.approx(math.pi / 6)
    assert b.rotation_rad == pytest.approx(-math.pi / 4)
    assert b.jet_elevation_rad == pytest.approx(math.radians(10.0))
    assert b.jet_azimuth_rad == pytest.approx(2 * math.pi / 3)
