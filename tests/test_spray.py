"""Jet reaction force and its generalised forces (truck_env/physics/spray.py, paper eqs 2–5, 19–21,
30)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from truck_env.physics import spray
from truck_env.physics.params import BoomParams, TruckParams
from truck_env.physics.plant import body_inertias
from truck_env.physics.spray import BoomPose

# unit conversions, by definition (NIST SP 811)
M_PER_IN = 0.0254
N_PER_LBF = 4.4482216152605
PA_PER_PSI = N_PER_LBF / M_PER_IN**2

angles = st.floats(-math.pi, math.pi)
luffing = st.floats(0.0, math.pi / 2)
elevation = st.floats(-math.pi / 2, math.pi / 2)


# ----------------------------------------------------------------------- force (eq 2)


def test_jet_force_is_momentum_flux(params: TruckParams) -> None:
    """Eq 2 for a free jet (p_e = p_a, errata 12): F = ρ u² A_e = ρ Q²/A_e; 120 L/s -> 4.63 kN,
    while the L/min reading of Section 4 would give 1.29 N (errata 13)."""
    a_e, rho = params.boom.outlet_area_m2, params.water.density_kg_m3
    for q_lps in (0.0, 30.0, 120.0):
        q = q_lps / 1000.0
        u = spray.jet_velocity_m_s(q_lps, a_e)
        assert spray.jet_reaction_force_n(q_lps, a_e, rho) == pytest.approx(rho * u * u * a_e)
        assert spray.jet_reaction_force_n(q_lps, a_e, rho) == pytest.approx(rho * q * q / a_e)
    assert spray.jet_reaction_force_n(120.0, a_e) == pytest.approx(4630.2, abs=0.1)
    assert spray.jet_reaction_force_n(120.0 / 60.0, a_e) == pytest.approx(1.286, abs=1e-3)


def test_jet_force_quadratic_in_flow_and_vectorised(params: TruckParams) -> None:
    """Momentum flux ∝ Q²: doubling the flow quadruples the force; arrays map elementwise."""
    a_e = params.boom.outlet_area_m2
    q = np.array([0.0, 10.0, 45.0, 120.0])
    f = spray.jet_reaction_force_n(q, a_e)
    assert isinstance(f, np.ndarray) and f.shape == q.shape
    np.testing.assert_allclose(spray.jet_reaction_force_n(2 * q, a_e), 4 * f, rtol=1e-14)
    assert isinstance(spray.jet_reaction_force_n(60.0, a_e), float)


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf, [10.0, -0.1]])
def test_jet_force_rejects_negative_or_nonfinite_flow(bad: object) -> None:
    with pytest.raises(ValueError, match="flow_lps"):
        spray.jet_reaction_force_n(bad, 3.11e-3)  # type: ignore[arg-type]


@pytest.mark.parametrize("flow_lps", [30.0, 60.0, 120.0])
def test_jet_force_agrees_with_smooth_bore_nozzle_rule(params: TruckParams,
                                                       flow_lps: float) -> None:
    """Fire-service rule NR[lbf] = 1.57 d²[in] NP[psi] with NP = ρu²/2 (stagnation pressure of
    the jet) is F = 2·NP·πd²/4 = (π/2) d² NP: it matches ρQ²/A_e within 1.57/(π/2) − 1."""
    a_e, rho = params.boom.outlet_area_m2, params.water.density_kg_m3
    d_in = spray.outlet_diameter_m(a_e) / M_PER_IN
    assert math.pi * (d_in * M_PER_IN) ** 2 / 4 == pytest.approx(a_e)
    u = spray.jet_velocity_m_s(flow_lps, a_e)
    np_psi = 0.5 * rho * u * u / PA_PER_PSI
    rule_n = spray.nozzle_reaction_rule_lbf(d_in, np_psi) * N_PER_LBF
    model_n = spray.jet_reaction_force_n(flow_lps, a_e, rho)
    assert rule_n == pytest.approx(model_n, rel=1e-3)
    assert rule_n / model_n == pytest.approx(1.57 / (math.pi / 2), rel=1e-12)


# -------------------------------------------------------------- geometry (eqs 3–5, 30)


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


GEOMETRIES = ("paper", "rear_hinge")


def _independent_vectors(boom: BoomParams, pose: BoomPose) -> tuple[np.ndarray, np.ndarray]:
    """Nozzle r and reaction f/F_l built with rotation matrices, independently of spray.py.

    ``"rear_hinge"``: hinge at (−d, 0, h), boom = R_z(−γ)·(cosδ, 0, sinδ) (slew clockwise seen
    from above), water azimuth β + γ clockwise from +y, i.e. R_z(−(β+γ)) applied to
    (0, cosα, sinα). ``"paper"``: the same boom frame turned by π about z (hinge at (+d, 0, h),
    boom rearward at γ = 0)."""
    boom_dir = _rot_z(-pose.rotation_rad) @ np.array(
        [math.cos(pose.luffing_rad), 0.0, math.sin(pose.luffing_rad)])
    water = _rot_z(-(pose.jet_azimuth_rad + pose.rotation_rad)) @ np.array(
        [0.0, math.cos(pose.jet_elevation_rad), math.sin(pose.jet_elevation_rad)])
    turn = _rot_z(math.pi) if boom.geometry == "paper" else np.eye(3)
    r_boom = turn @ (np.array([-boom.hinge_distance_m, 0.0, 0.0])
                     + boom.boom_length_m * boom_dir)
    return r_boom + np.array([0.0, 0.0, boom.hinge_height_m]), -(turn @ water)


@pytest.mark.parametrize("geometry", GEOMETRIES)
@settings(max_examples=60, deadline=None)
@given(luffing, angles, elevation, angles, st.floats(-2.0, 2.0))
def test_lever_arms_are_virtual_work_of_r_cross_f(geometry, delta, gamma, alpha, beta,
                                                  height) -> None:
    """Virtual work of f at r under δZ, δθ (about +y), δφ (about +x): w = [f_z, (r×f)_y,
    (r×f)_x], checked against np.cross of independently built vectors, in both geometries."""
    boom = replace(BoomParams(geometry=geometry), hinge_height_m=height)
    pose = BoomPose(delta, gamma, alpha, beta)
    r, f = _independent_vectors(boom, pose)
    np.testing.assert_allclose(spray.nozzle_position_m(boom, pose), r, atol=1e-12)
    np.testing.assert_allclose(spray.reaction_direction(boom, pose), f, atol=1e-15)
    m = np.cross(r, f)
    np.testing.assert_allclose(spray.jet_lever_arms(boom, pose), [f[2], m[1], m[0]],
                               atol=1e-12)
    assert np.linalg.norm(f) == pytest.approx(1.0)


@pytest.mark.parametrize("geometry", GEOMETRIES)
def test_float_lever_arms_and_gain_are_the_array_ones(geometry: str) -> None:
    """The float forms a controller calls once per plant step (jet_lever_arms_floats,
    jet_acceleration_gain_floats: ``math``'s sin and cos) give the array functions' values
    to an ulp (numpy's SIMD sin/cos can differ from libm's by one on some CPUs; equal here),
    and a batch of poses the values of each pose alone, bit for bit."""
    params = replace(TruckParams(), boom=BoomParams(geometry=geometry))
    poses = np.random.default_rng(4).uniform(-3.0, 3.0, (500, 4))
    arms = spray.jet_lever_arms(params.boom, BoomPose(*poses.T))
    inertias = body_inertias(params)
    gain = spray.jet_acceleration_gain(params, BoomPose(*poses.T), inertias)
    for p, a, h in zip(poses.tolist(), arms, gain, strict=True):
        np.testing.assert_allclose(spray.jet_lever_arms_floats(params.boom, *p), a,
                                   rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(spray.jet_acceleration_gain_floats(params, p, inertias), h,
                                   rtol=1e-15, atol=1e-19)
        assert spray.jet_lever_arms(params.boom, BoomPose(*p)).tolist() == a.tolist()


@pytest.mark.parametrize("geometry", GEOMETRIES)
@settings(max_examples=40, deadline=None)
@given(luffing, angles, elevation, angles)
def test_monitor_turns_with_the_boom(geometry, delta, gamma, alpha, beta) -> None:
    """Rigid mounting: the angle between the boom's and the jet's horizontal directions does
    not depend on the slew γ (β is the monitor's azimuth relative to the boom)."""
    boom = BoomParams(geometry=geometry)

    def relative_angle(g: float) -> float:
        pose = BoomPose(0.3, g, alpha, beta)  # δ = 0.3 rad: the boom has a horizontal part
        r = spray.nozzle_position_m(boom, pose) - spray.hinge_position_m(boom)
        f = -spray.reaction_direction(boom, pose)
        return math.atan2(r[0] * f[1] - r[1] * f[0], r[0] * f[0] + r[1] * f[1])

    if math.cos(alpha) > 1e-3:
        diff = relative_angle(gamma) - relative_angle(0.0)
        assert math.remainder(diff, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def _paper_eq4_eq5(boom: BoomParams, pose: BoomPose) -> tuple[float, float, float]:
    """Jet terms of eqs 3, 4, 5 per newton, as printed except errata 15 (stray s dropped,
    sin δ -> cos δ in the lateral arm)."""
    a, b, d, g = pose.jet_elevation_rad, pose.jet_azimuth_rad, pose.luffing_rad, pose.rotation_rad
    big_b, dist = boom.boom_length_m, boom.hinge_distance_m
    heave = -math.sin(a)
    pitch = (math.cos(a) * math.sin(b + g) * math.sin(d) * big_b
             + math.sin(a) * (dist - big_b * math.cos(d) * math.cos(g)))
    roll = -(math.cos(a) * math.cos(b + g) * big_b * math.sin(d)
             - big_b * math.sin(a) * math.cos(d) * math.sin(g))
    return heave, pitch, roll


@settings(max_examples=60, deadline=None)
@given(luffing, angles, elevation, angles)
def test_default_geometry_gives_eqs_3_to_5(delta, gamma, alpha, beta) -> None:
    """The default geometry ("paper") is the one eqs 3–5 imply: heave equals eq 3, pitch eq 4
    and roll eq 5 (errata 15 applied) for any pose, except the sign of eq 5's γ term, whose
    printed sign would turn the jet against the boom (docs/model.md, departure 18); at γ = 0
    (Table 1) exactly eqs 3–5. The "rear_hinge" option negates pitch and roll."""
    pose = BoomPose(delta, gamma, alpha, beta)
    heave, pitch, roll = _paper_eq4_eq5(BoomParams(), pose)
    lateral = BoomParams().boom_length_m * math.sin(alpha) * math.cos(delta) * math.sin(gamma)
    assert BoomParams().geometry == "paper"
    np.testing.assert_allclose(spray.jet_lever_arms(BoomParams(), pose),
                               [heave, pitch, roll - 2 * lateral], atol=1e-12)
    np.testing.assert_allclose(spray.jet_lever_arms(BoomParams(geometry="rear_hinge"), pose),
                               [heave, -pitch, -roll + 2 * lateral], atol=1e-12)
    flat = BoomPose(delta, 0.0, alpha, beta)
    np.testing.assert_allclose(spray.jet_lever_arms(BoomParams(), flat),
                               _paper_eq4_eq5(BoomParams(), flat), atol=1e-12)


def test_table1_pose_jet_force_per_newton() -> None:
    """Issue 12's figures: per newton of jet force at the Table 1 pose, eqs 3–5 give
    (F_z, M_θ, M_φ) = (−sin 20°, cos20° sin45° · 18 sin85° + sin20° (3.12 − 18 cos85°),
    −cos20° cos45° · 18 sin85°) = (−0.342, +12.445 m, −11.915 m); "rear_hinge" the opposite
    moments."""
    a, be, d = math.radians(20.0), math.radians(45.0), math.radians(85.0)
    expected = np.array([-math.sin(a),
                         math.cos(a) * math.sin(be) * 18.0 * math.sin(d)
                         + math.sin(a) * (3.12 - 18.0 * math.cos(d)),
                         -math.cos(a) * math.cos(be) * 18.0 * math.sin(d)])
    np.testing.assert_allclose(expected, [-0.342, 12.445, -11.915], atol=5e-4)
    paper = BoomParams()
    np.testing.assert_allclose(spray.jet_lever_arms(paper, BoomPose.nominal(paper)), expected,
                               rtol=1e-12)
    rear = BoomParams(geometry="rear_hinge")
    np.testing.assert_allclose(spray.jet_lever_arms(rear, BoomPose.nominal(rear)),
                               expected * [1.0, -1.0, -1.0], rtol=1e-12)


def test_rear_hinge_is_the_paper_boom_turned_by_180_degrees() -> None:
    """The two geometries differ by turning the boom frame (hinge, boom, monitor) by π about
    z: the nozzle's x and y and the reaction's horizontal part change sign. The axles do not
    turn with it, which is why the choice changes the physics."""
    pose = BoomPose(1.2, 0.4, 0.35, 0.8)
    paper, rear = BoomParams(), BoomParams(geometry="rear_hinge")
    turn = _rot_z(math.pi)
    np.testing.assert_allclose(spray.nozzle_position_m(paper, pose),
                               turn @ spray.nozzle_position_m(rear, pose), atol=1e-12)
    np.testing.assert_allclose(spray.reaction_direction(paper, pose),
                               turn @ spray.reaction_direction(rear, pose), atol=1e-15)
    np.testing.assert_allclose(spray.hinge_position_m(paper), [3.12, 0.0, 0.0])
    np.testing.assert_allclose(spray.hinge_position_m(rear), [-3.12, 0.0, 0.0])


def test_geometry_is_validated() -> None:
    with pytest.raises(ValueError, match=r"BoomParams\.geometry = 'front'"):
        BoomParams(geometry="front")


def test_eq30_h_is_eq4_eq5_at_gamma_zero_over_inertias(params: TruckParams) -> None:
    """Eq 30 (H = jet acceleration per newton) is eqs 3–5 at γ = 0 divided by (m_b, I_θ, I_φ):
    [−sin α/m_b, (cos α sin β sin δ B + sin α (d − B cos δ))/I_θ, −cos α cos β sin δ B/I_φ]
    (eq 20's w₂ lacks the arm (d − B cos δ), errata 16)."""
    b = params.boom
    pose = BoomPose.nominal(b)
    assert b.rotation_deg == 0.0 and b.geometry == "paper"
    a, be, d = b.jet_elevation_rad, b.jet_azimuth_rad, b.luffing_rad
    m_b, i_t, i_p = body_inertias(params)
    expected = np.array([
        -math.sin(a) / m_b,
        (math.cos(a) * math.sin(be) * math.sin(d) * b.boom_length_m
         + math.sin(a) * (b.hinge_distance_m - b.boom_length_m * math.cos(d))) / i_t,
        -math.cos(a) * math.cos(be) * math.sin(d) * b.boom_length_m / i_p])
    np.testing.assert_allclose(spray.jet_acceleration_gain(params, pose), expected, rtol=1e-12)
    pa = params.with_changes(inertia_model="parallel_axis")
    np.testing.assert_allclose(spray.jet_acceleration_gain(pa, pose),
                               spray.jet_lever_arms(b, pose) / np.asarray(body_inertias(pa)))


def test_generalised_force_scales_arms_and_broadcasts(params: TruckParams) -> None:
    """w = F_l · arms, for one pose or one pose per sample (time series / batch of trucks)."""
    b = params.boom
    n = 5
    pose = BoomPose(np.linspace(0.2, 1.5, n), np.linspace(-1, 1, n), np.full(n, 0.3),
                    np.linspace(0, 3, n))
    force = np.linspace(0, 4000, n)
    w = spray.jet_generalised_force(force, b, pose)
    assert w.shape == (n, 3)
    for i in range(n):
        single = BoomPose(*(float(np.asarray(v)[i]) for v in (
            pose.luffing_rad, pose.rotation_rad, pose.jet_elevation_rad, pose.jet_azimuth_rad)))
        np.testing.assert_allclose(w[i], force[i] * spray.jet_lever_arms(b, single),
                                   atol=1e-9)
    w0 = spray.jet_generalised_force(1000.0, b, BoomPose.nominal(b))
    assert w0.shape == (3,) and w0[0] == pytest.approx(-1000.0 * math.sin(b.jet_elevation_rad))


def test_nominal_pose_converts_degrees(params: TruckParams) -> None:
    pose = BoomPose.nominal(params.boom)
    assert pose.luffing_rad == pytest.approx(math.radians(85.0))
    assert pose.jet_elevation_rad == pytest.approx(math.radians(20.0))
    assert pose.jet_azimuth_rad == pytest.approx(math.radians(45.0))
    assert pose.rotation_rad == 0.0


@pytest.mark.parametrize(("geometry", "heave_mm"), [("paper", -2.533), ("rear_hinge", -1.806)])
def test_steady_heave_under_full_jet_depends_on_the_geometry(geometry: str,
                                                             heave_mm: float) -> None:
    """Static balance K q = P w under a steady 120 L/s jet at the Table 1 pose: the pitch
    moment's sign moves the heave through K_Zθ = 2k(b + c − a) ≠ 0 (a − b − c = −0.10 m), so
    the two geometries sink the body by different amounts (issue 12: −2.533 against −1.806 mm)
    while the roll is the same up to sign."""
    from truck_env.physics.plant import N_BODY, N_DOF, stiffness_matrix

    params = TruckParams(boom=BoomParams(geometry=geometry))
    b = params.boom
    w = spray.jet_generalised_force(spray.jet_reaction_force_n(120.0, b.outlet_area_m2), b,
                                    BoomPose.nominal(b))
    p_w = np.zeros((N_DOF, N_BODY))
    p_w[:N_BODY] = np.eye(N_BODY)
    q = np.linalg.solve(stiffness_matrix(params), p_w @ w)
    assert q[0] * 1e3 == pytest.approx(heave_mm, abs=5e-4)
    sign = 1.0 if geometry == "rear_hinge" else -1.0
    assert math.degrees(q[2]) == pytest.approx(sign * 3.7469, abs=1e-3)
