"""Road generators (truck_env.physics.roads): spectra, axle delays, seeding, shapes and
validation."""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy.signal import welch

from truck_env.physics.params import VehicleParams
from truck_env.physics.random_roads import (
    ISO8608_GD_N0_M3,
    ISO8608_N0_CPM,
    ISO8608Road,
    WhiteNoiseRoad,
)
from truck_env.physics.roads import (
    FlatRoad,
    SineRoad,
    TriangleBump,
    wheel_distances_m,
    wheel_road_heights_m,
)
from truck_env.scenarios import ROAD_KINDS, make_road

LEFT, RIGHT = [0, 2, 4], [1, 3, 5]


def _band_ratios(f: np.ndarray, psd: np.ndarray, target: Callable[[np.ndarray], np.ndarray],
                 edges: np.ndarray) -> np.ndarray:
    """Geometric mean of estimated/target PSD in each band [edges[i], edges[i+1])."""
    out = []
    for lo, hi in itertools.pairwise(edges):
        m = (f >= lo) & (f < hi)
        assert m.sum() >= 3, "band too narrow for the Welch resolution"
        out.append(np.exp(np.mean(np.log(psd[m] / target(f[m])))))
    return np.asarray(out)


# ----------------------------------------------------------------------------- ISO 8608


def test_iso8608_class_table_is_geometric_with_ratio_4() -> None:
    """ISO 8608 Table: Gd(n0) of classes A–H, each 4x the previous, A = 16e-6 m^3."""
    expected = {"A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6, "E": 4096e-6,
                "F": 16384e-6, "G": 65536e-6, "H": 262144e-6}
    assert expected.keys() == ISO8608_GD_N0_M3.keys()
    for k, v in expected.items():
        assert ISO8608_GD_N0_M3[k] == pytest.approx(v, rel=1e-12)
    road = ISO8608Road(roughness_class="D")
    assert road.psd_m3(ISO8608_N0_CPM) == pytest.approx(1024e-6, rel=1e-12)
    # waviness 2: a decade up in frequency is 100x down in PSD
    assert road.psd_m3(1.0) == pytest.approx(1024e-6 / 100, rel=1e-12)


@pytest.mark.parametrize("cls", ["B", "E"])
def test_iso8608_welch_psd_matches_class_psd(cls: str) -> None:
    """Welch PSD of generated tracks equals Gd(n0)(n/n0)^-2 within ±15 % in every 1/3-octave
    band over 0.05–2 cycle/m (4 seeds x 2 km, 200 m Hann segments; the observed spread is
    ≈5 %, a factor-2 amplitude or a 0.5 slope error would be >100 % off)."""
    psds = []
    for seed in range(4):
        road = ISO8608Road(roughness_class=cls, length_m=2000.0, seed=seed)
        x = road.grid_distance_m
        z = road.heights_m(x)  # public interface, at the grid points
        f, p = welch(z[:, 0], fs=1.0 / road.dx_m, nperseg=round(200.0 / road.dx_m))
        psds.append(p)
    edges = np.geomspace(0.05, 2.0, 17)
    ratios = _band_ratios(f, np.mean(psds, axis=0), road.psd_m3, edges)
    np.testing.assert_array_less(np.abs(ratios - 1.0), 0.15)


def test_iso8608_parseval_variance_equals_band_integral() -> None:
    """Parseval: the grid variance of a random-phase track is exactly sum Gd(n_k)·Δn over the
    synthesised lines, and the band spans 0.01–10 cycle/m."""
    road = ISO8608Road(roughness_class="C", length_m=500.0, seed=3)
    n_lines = road.line_frequencies_cpm
    assert n_lines[0] >= 0.01 and n_lines[0] < 0.01 + 2.0 / (road.n_points * road.dx_m)
    assert n_lines[-1] <= 10.0 and n_lines[-1] > 10.0 - 2.0 / (road.n_points * road.dx_m)
    expected_var = np.sum(road.psd_m3(n_lines)) / (road.n_points * road.dx_m)
    z = road.grid_heights_m
    np.testing.assert_allclose(np.mean(z**2, axis=0), expected_var, rtol=1e-9)
    np.testing.assert_allclose(np.mean(z, axis=0), 0.0, atol=1e-12)


def test_iso8608_gd_override_scales_heights_by_sqrt() -> None:
    """Amplitude ∝ sqrt(Gd): the same seed with 4x Gd gives exactly 2x the heights."""
    c = ISO8608Road(roughness_class="C", seed=5).grid_heights_m
    d = ISO8608Road(gd_n0_m3=4 * ISO8608_GD_N0_M3["C"], seed=5).grid_heights_m
    np.testing.assert_allclose(d, 2.0 * c, rtol=1e-12, atol=1e-15)


# --------------------------------------------------------------------------- white noise


def test_white_noise_psd_matches_first_order_filter() -> None:
    """Filtered white noise: Welch PSD equals Gd(n0)·n0²/(n² + n00²) within ±15 % in bands from
    0.004 cycle/m (flat part, below n00 = 0.011) to 2 cycle/m (the n^-2 part): 2 seeds x 2
    tracks x 20 km, 1 km segments. A pure n^-2 spectrum would be 8x off in the lowest band."""
    psds = []
    for seed in (0, 1):
        road = WhiteNoiseRoad(length_m=20_000.0, dx_m=0.05, seed=seed)
        f, p = welch(road.grid_heights_m, fs=1.0 / road.dx_m,
                     nperseg=round(1000.0 / road.dx_m), axis=0)
        psds.append(p.mean(axis=1))
    edges = np.geomspace(0.004, 2.0, 10)
    ratios = _band_ratios(f, np.mean(psds, axis=0), road.psd_m3, edges)
    np.testing.assert_array_less(np.abs(ratios - 1.0), 0.15)
    pure_slope = ISO8608_GD_N0_M3["C"] * (0.005 / ISO8608_N0_CPM) ** -2
    assert pure_slope / road.psd_m3(0.005) > 5.0  # the shape test above can tell them apart


def test_white_noise_stationary_rms_is_ou_variance() -> None:
    """Ornstein–Uhlenbeck variance σ² = π·Gd(n0)·n0²/(2·n00): the rms of 40 km of track
    (2 tracks x 20 km, ≈1400 correlation lengths) is within 5 % of σ; ``rms_m`` sets σ."""
    road = WhiteNoiseRoad(roughness_class="C", length_m=20_000.0, dx_m=0.05, seed=4)
    sigma = math.sqrt(math.pi * 256e-6 * 0.1**2 / (2 * 0.011))
    assert road.rms_effective_m == pytest.approx(sigma, rel=1e-12)
    assert np.sqrt(np.mean(road.grid_heights_m**2)) == pytest.approx(sigma, rel=0.05)
    by_rms = WhiteNoiseRoad(rms_m=0.01, length_m=20_000.0, dx_m=0.05, seed=4)
    assert by_rms.rms_effective_m == pytest.approx(0.01, rel=1e-12)
    assert np.sqrt(np.mean(by_rms.grid_heights_m**2)) == pytest.approx(0.01, rel=0.05)


# ------------------------------------------------------------------------------ axle delays

_DYADIC_VEHICLE = VehicleParams(front_axle_m=3.625, middle_axle_m=1.125, rear_axle_m=2.75)
"""Axle distances that are short binary fractions, so that t − (a+b)/v is exact in floats."""

_ALL_ROADS = [
    FlatRoad(), SineRoad(), TriangleBump(side="both", start_m=4.0),
    TriangleBump(side="right", start_m=1.0, length_m=0.3), ISO8608Road(seed=7),
    WhiteNoiseRoad(seed=8, tracks="correlated", correlation=0.5),
]


@pytest.mark.parametrize("road", _ALL_ROADS, ids=lambda r: type(r).__name__)
def test_axle_delay_middle_and_rear_see_exactly_what_front_saw(road) -> None:
    """Axle delays: at speed v, the middle (rear) wheels at time t have exactly the height the
    front wheels had at t − (a+b)/v (t − (a+c)/v); times and geometry are binary fractions so
    the distances coincide exactly and the heights must be bit-identical."""
    v_m_s, dt_s = 2.0, 2.0**-10
    veh = _DYADIC_VEHICLE
    delay_mid_s = (veh.front_axle_m + veh.middle_axle_m) / v_m_s
    delay_rear_s = (veh.front_axle_m + veh.rear_axle_m) / v_m_s
    t_s = 4.0 + dt_s * np.arange(4096)
    z = wheel_road_heights_m(road, veh, v_m_s * t_s)
    z_mid_delay = wheel_road_heights_m(road, veh, v_m_s * (t_s - delay_mid_s))
    z_rear_delay = wheel_road_heights_m(road, veh, v_m_s * (t_s - delay_rear_s))
    np.testing.assert_array_equal(z[:, 2:4], z_mid_delay[:, 0:2])
    np.testing.assert_array_equal(z[:, 4:6], z_rear_delay[:, 0:2])
    # the road does not depend on the time step: a 4x coarser sampling hits the same values
    np.testing.assert_array_equal(z[::4], wheel_road_heights_m(road, veh, v_m_s * t_s[::4]))


def test_wheel_distances_follow_axle_geometry_and_track_mapping() -> None:
    """Wheel distances: front at d, middle at d − (a+b), rear at d − (a+c) (Table 1 geometry);
    left wheels 0, 2, 4 read the left track, right wheels 1, 3, 5 the right track."""
    veh = VehicleParams()
    d = np.array([[10.0, 20.0], [30.0, 40.0]])
    w = wheel_distances_m(veh, d)
    assert w.shape == (2, 2, 6)
    ab, ac = veh.front_axle_m + veh.middle_axle_m, veh.front_axle_m + veh.rear_axle_m
    np.testing.assert_array_equal(w[..., 0], d)
    np.testing.assert_array_equal(w[..., 1], d)
    np.testing.assert_allclose(w[..., 2:4], (d - ab)[..., None] * np.ones(2), rtol=1e-15)
    np.testing.assert_allclose(w[..., 4:6], (d - ac)[..., None] * np.ones(2), rtol=1e-15)
    road = ISO8608Road(seed=1, tracks="independent")
    h = wheel_road_heights_m(road, veh, d)
    both = road.heights_m(w)  # (..., 6, 2)
    np.testing.assert_array_equal(h[..., LEFT], both[..., LEFT, 0])
    np.testing.assert_array_equal(h[..., RIGHT], both[..., RIGHT, 1])
    left_bump = TriangleBump(side="left", start_m=9.0, length_m=2.0)
    h = wheel_road_heights_m(left_bump, veh, np.array([10.0]))
    assert h[0, 0] == pytest.approx(0.05) and np.all(h[0, RIGHT] == 0.0)


def test_default_lead_in_puts_rear_wheels_on_the_road_at_start() -> None:
    """Coverage: with the front axle at 0 the Table 1 rear axle (−6.35 m) is on the road."""
    for road in (ISO8608Road(), WhiteNoiseRoad()):
        h = wheel_road_heights_m(road, VehicleParams(), np.array([0.0]))
        assert h.shape == (1, 6) and np.all(np.isfinite(h))


# ------------------------------------------------------------------------- seeds and tracks


@pytest.mark.parametrize("cls", [ISO8608Road, WhiteNoiseRoad])
def test_same_seed_same_road_different_seed_different(cls) -> None:
    """Determinism: equal parameters and seed give identical roads; another seed does not; the
    left track does not depend on the track mode."""
    a = cls(seed=11).grid_heights_m
    np.testing.assert_array_equal(a, cls(seed=11).grid_heights_m)
    b = cls(seed=12).grid_heights_m
    assert np.max(np.abs(a - b)) > 1e-3
    ident = cls(seed=11, tracks="identical").grid_heights_m
    corr = cls(seed=11, tracks="correlated", correlation=0.3).grid_heights_m
    np.testing.assert_array_equal(ident[:, 0], a[:, 0])
    np.testing.assert_array_equal(corr[:, 0], a[:, 0])
    np.testing.assert_array_equal(ident[:, 1], ident[:, 0])


@pytest.mark.parametrize("cls", [ISO8608Road, WhiteNoiseRoad])
@pytest.mark.parametrize("rho", [0.0, 0.6, 0.9])
def test_correlated_tracks_have_requested_correlation(cls, rho: float) -> None:
    """right = ρ·left + sqrt(1−ρ²)·independent: the left/right correlation coefficient,
    averaged over 20 seeds of 2 km, is ρ within ±0.04 (per-road spread ≈0.05, so the mean's
    standard error is ≈0.011); the right track's rms matches the left's within 10 %."""
    corr, rms_ratio = [], []
    for seed in range(20):
        kw = {"tracks": "correlated", "correlation": rho} if rho else {}
        z = cls(length_m=2000.0, seed=seed, **kw).grid_heights_m
        corr.append(np.corrcoef(z[:, 0], z[:, 1])[0, 1])
        rms_ratio.append(np.std(z[:, 1]) / np.std(z[:, 0]))
    assert np.mean(corr) == pytest.approx(rho, abs=0.04)
    assert np.mean(rms_ratio) == pytest.approx(1.0, abs=0.10)


def test_grid_is_cached_and_read_only_and_interpolated_linearly() -> None:
    """Cache: the grid is generated once and cannot be modified; between grid points the
    heights are the linear interpolation of the neighbours."""
    road = ISO8608Road(seed=2)
    g = road.grid_heights_m
    assert np.shares_memory(road.grid_heights_m, g)  # same cached buffer, not regenerated
    with pytest.raises(ValueError):
        g[0, 0] = 1.0
    x = road.grid_distance_m
    mid = road.heights_m(0.5 * (x[:-1] + x[1:]))
    np.testing.assert_allclose(mid, 0.5 * (g[:-1] + g[1:]), rtol=1e-9, atol=1e-15)
    quarter = road.heights_m(x[:-1] + 0.25 * road.dx_m)
    np.testing.assert_allclose(quarter, 0.75 * g[:-1] + 0.25 * g[1:], rtol=1e-9, atol=1e-15)
    assert road.heights_m(1.0).shape == (2,)
    assert road.heights_m(np.zeros((3, 6))).shape == (3, 6, 2)


@pytest.mark.parametrize("cls", [ISO8608Road, WhiteNoiseRoad])
def test_distance_outside_generated_road_raises(cls) -> None:
    """Range: distances outside [−lead_in_m, end of grid] raise and name the range; the ends
    themselves are valid; NaN raises."""
    road = cls(length_m=50.0, lead_in_m=8.0)
    lo, hi = road.distance_range_m
    assert lo == -8.0 and hi >= 50.0
    road.heights_m(np.array([lo, hi]))
    for bad in (lo - 0.01, hi + 0.01, math.nan):
        with pytest.raises(ValueError, match="outside the generated road"):
            road.heights_m(np.array([0.0, bad]))
    for analytic in (FlatRoad(), SineRoad(), TriangleBump()):
        with pytest.raises(ValueError, match="finite"):
            analytic.heights_m(np.array([math.inf]))


# ------------------------------------------------------------------------ deterministic roads


def test_sine_road_amplitude_wavelength_phase_and_flat_start() -> None:
    """Sine road: peak = amplitude, period = wavelength, right = left shifted by phase/(2π)·λ,
    flat (0) before start_m."""
    road = SineRoad(amplitude_m=0.03, wavelength_m=4.0, phase_rad=1.0, start_m=10.0)
    x = np.linspace(10.0, 30.0, 20_001)
    z = road.heights_m(x)
    assert np.max(z[:, 0]) == pytest.approx(0.03, rel=1e-6)
    assert np.min(z[:, 1]) == pytest.approx(-0.03, rel=1e-6)
    np.testing.assert_allclose(road.heights_m(x + 4.0), z, atol=1e-12)
    shift = 1.0 / (2 * math.pi) * 4.0
    np.testing.assert_allclose(road.heights_m(x + shift)[:, 0], z[:, 1], atol=1e-12)
    assert np.all(road.heights_m(np.linspace(-20.0, 9.999, 100)) == 0.0)
    assert road.heights_m(10.0 + 1.0)[0] == pytest.approx(0.03)  # quarter wave after start
    np.testing.assert_allclose(FlatRoad().heights_m(x), 0.0)
    assert SineRoad(start_m=None).heights_m(-1.25)[0] == pytest.approx(-0.02)


@pytest.mark.parametrize("side, on", [("left", (1, 0)), ("right", (0, 1)), ("both", (1, 1))])
def test_triangle_bump_height_length_side(side: str, on: tuple[int, int]) -> None:
    """Triangle obstacle: apex height at start + length/2, linear flanks, zero outside
    [start, start + length], only under the selected side(s)."""
    bump = TriangleBump(height_m=0.08, length_m=0.6, start_m=3.0, side=side)
    on_arr = np.array(on, float)
    np.testing.assert_allclose(bump.heights_m(3.3), 0.08 * on_arr, rtol=1e-12)
    np.testing.assert_allclose(bump.heights_m(3.15), 0.04 * on_arr, rtol=1e-9)
    np.testing.assert_allclose(bump.heights_m(3.45), 0.04 * on_arr, rtol=1e-9)
    x = np.linspace(0.0, 6.0, 60_001)
    z = bump.heights_m(x)
    support = x[z.max(axis=1) > 0]
    assert support.min() == pytest.approx(3.0, abs=2e-4)
    assert support.max() == pytest.approx(3.6, abs=2e-4)
    assert np.all(z[(x <= 3.0) | (x >= 3.6)] == 0.0)
    assert np.all(z[:, on_arr == 0] == 0.0)
    assert np.all(z >= 0.0) and z.max() == pytest.approx(0.08, rel=1e-6)


# ------------------------------------------------------------------------------- validation

_BAD = [
    (SineRoad, {"amplitude_m": -0.1}, "amplitude_m", "-0.1", "[0.0, 0.5]"),
    (SineRoad, {"wavelength_m": 0.0}, "wavelength_m", "0.0", "[0.1, 10000.0]"),
    (SineRoad, {"phase_rad": 7.0}, "phase_rad", "7.0", "[-6.28"),
    (SineRoad, {"start_m": math.nan}, "start_m", "nan", "[-1000000.0, 1000000.0]"),
    (TriangleBump, {"height_m": 0.6}, "height_m", "0.6", "[0.0, 0.5]"),
    (TriangleBump, {"length_m": 0.0}, "length_m", "0.0", "[0.01, 20.0]"),
    (TriangleBump, {"start_m": math.inf}, "start_m", "inf", "[-1000000.0, 1000000.0]"),
    (TriangleBump, {"side": "middle"}, "side", "'middle'", "('left', 'right', 'both')"),
    (ISO8608Road, {"length_m": -1.0}, "length_m", "-1.0", "(0.0, 10000000.0]"),
    (ISO8608Road, {"dx_m": 0.0}, "dx_m", "0.0", "(0.0, 0.5]"),
    (ISO8608Road, {"dx_m": 0.1}, "max_frequency_cpm", "10.0", "(0.0, 5.0)"),
    (ISO8608Road, {"lead_in_m": -1.0}, "lead_in_m", "-1.0", "[0.0, 10000.0]"),
    (ISO8608Road, {"seed": -1}, "seed", "-1", "[0, 9223372036854775807]"),
    (ISO8608Road, {"tracks": "mirror"}, "tracks", "'mirror'", "('independent', 'identical'"),
    (ISO8608Road, {"tracks": "correlated", "correlation": 1.5}, "correlation", "1.5",
     "[0.0, 1.0]"),
    (ISO8608Road, {"correlation": 0.5}, "correlation", "0.5", "allowed: 0.0"),
    (ISO8608Road, {"roughness_class": "I"}, "roughness_class", "'I'", "('A', 'B'"),
    (ISO8608Road, {"gd_n0_m3": -1e-6}, "gd_n0_m3", "-1e-06", "[0.0, 1.0]"),
    (ISO8608Road, {"waviness": 5.0}, "waviness", "5.0", "[1.0, 4.0]"),
    (ISO8608Road, {"min_frequency_cpm": 20.0}, "min_frequency_cpm", "20.0", "(0.0, 10.0)"),
    (ISO8608Road, {"length_m": 1e6, "dx_m": 0.01}, "grid points", "100001001",
     "at most 50000000"),
    (WhiteNoiseRoad, {"dx_m": 0.1}, "dx_m", "0.1", "(0.0, 0.05]"),
    (WhiteNoiseRoad, {"rms_m": -0.01}, "rms_m", "-0.01", "[0.0, 1.0]"),
    (WhiteNoiseRoad, {"rms_m": 0.01, "gd_n0_m3": 1e-4}, "rms_m", "0.01", "at most one of"),
    (WhiteNoiseRoad, {"cutoff_frequency_cpm": 0.0}, "cutoff_frequency_cpm", "0.0",
     "(0.0, 1.0]"),
    (WhiteNoiseRoad, {"roughness_class": "c"}, "roughness_class", "'c'", "('A', 'B'"),
]


@pytest.mark.parametrize("cls, kwargs, name, value, allowed", _BAD,
                         ids=[f"{c.__name__}-{n}" for c, _, n, _, _ in _BAD])
def test_validation_error_names_field_value_and_range(cls, kwargs, name, value,
                                                      allowed) -> None:
    """Validation: every bad parameter raises a ValueError naming field, value and range."""
    with pytest.raises(ValueError) as err:
        cls(**kwargs)
    msg = str(err.value)
    assert name in msg and value in msg and allowed in msg, msg


def test_seed_must_be_integer() -> None:
    """Validation: a non-integer seed is a TypeError naming the field."""
    for bad in (1.5, True, "3"):
        with pytest.raises(TypeError, match="seed"):
            ISO8608Road(seed=bad)


def test_roads_are_frozen() -> None:
    """Parameters are immutable after validation."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        SineRoad().amplitude_m = 1.0  # type: ignore[misc]


def test_make_road_builds_each_kind_and_rejects_unknowns() -> None:
    """Factory: every kind builds its class with kwargs; unknown kind or kwarg names itself."""
    assert set(ROAD_KINDS) == {"flat", "white_noise", "iso8608", "sine", "bump"}
    assert isinstance(make_road("flat"), FlatRoad)
    assert make_road("white_noise", seed=3) == WhiteNoiseRoad(seed=3)
    assert make_road("iso8608", roughness_class="A") == ISO8608Road(roughness_class="A")
    assert make_road("sine", amplitude_m=0.01).amplitude_m == 0.01
    assert make_road("bump", side="both").side == "both"
    with pytest.raises(ValueError, match="'gravel'"):
        make_road("gravel")
    with pytest.raises(TypeError, match="'speed_m_s'"):
        make_road("iso8608", speed_m_s=2.0)
    with pytest.raises(TypeError, match="'seed'"):
        make_road("sine", seed=1)
