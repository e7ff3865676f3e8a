"""Physics laws of the linear plant (truck_env/physics/plant.py, paper eqs 3–16): matrices, statics,
modes, symmetry, linearity and energy (discretisation and sensors: test_plant_discretisation.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sl
from hypothesis import given, settings
from hypothesis import strategies as st

from truck_env.physics import plant
from truck_env.physics.params import GRAVITY_M_S2, TruckParams, VehicleParams
from truck_env.physics.spray import BoomPose, jet_generalised_force

MIRROR = np.array([1, 0, 3, 2, 5, 4])  # wheel index left <-> right
ROLL_DOFS = [2, 11]  # φ and φ̇ in the 18-state vector


def _vehicle(**changes: float) -> TruckParams:
    return TruckParams(vehicle=replace(VehicleParams(), **changes))


positive = st.floats(0.5, 2.0)


@st.composite
def random_params(draw: st.DrawFn) -> TruckParams:
    """Per-wheel values scaled by 0.5–2 about Table 1, geometry perturbed."""
    base = VehicleParams()

    def six(values: tuple[float, ...]) -> tuple[float, ...]:
        return tuple(v * draw(positive) for v in values)

    middle = draw(st.floats(0.3, 2.0))
    vehicle = replace(
        base, unsprung_mass_kg=six(base.unsprung_mass_kg),
        suspension_stiffness_n_per_m=six(base.suspension_stiffness_n_per_m),
        suspension_damping_ns_per_m=six(base.suspension_damping_ns_per_m),
        tyre_stiffness_n_per_m=tuple(v * draw(st.floats(0.5, 1.0))
                                     for v in base.tyre_stiffness_n_per_m),
        pitch_inertia_kgm2=base.pitch_inertia_kgm2 * draw(positive),
        roll_inertia_kgm2=base.roll_inertia_kgm2 * draw(positive),
        track_m=draw(st.floats(1.5, 2.6)), front_axle_m=draw(st.floats(2.0, 5.0)),
        middle_axle_m=middle, rear_axle_m=middle + draw(st.floats(0.8, 2.5)))
    return TruckParams(vehicle=vehicle, inertia_model=draw(st.sampled_from(
        ["table_total", "parallel_axis"])))


# ------------------------------------------------------------------ matrices (virtual work)


def _check_mck(p: TruckParams) -> None:
    m, k, c = plant.mass_matrix(p), plant.stiffness_matrix(p), plant.damping_matrix(p)
    assert np.array_equal(m, np.diag(np.diag(m))) and np.all(np.diag(m) > 0)
    np.testing.assert_allclose(k, k.T, rtol=0, atol=1e-9 * np.abs(k).max())
    np.testing.assert_allclose(c, c.T, rtol=0, atol=1e-9 * np.abs(c).max())
    assert np.linalg.eigvalsh(k).min() > 0  # positive definite: every mode has a spring
    assert np.linalg.eigvalsh(c).min() > -1e-9 * np.abs(c).max()  # dampers dissipate


def test_mck_symmetric_k_positive_definite_m_positive_diagonal(params: TruckParams) -> None:
    """Reciprocity (virtual work from a potential and a Rayleigh function): K = Kᵀ, C = Cᵀ,
    K ≻ 0 with the tyres grounding every mode; M diagonal with the CG at the origin."""
    _check_mck(params)


@settings(max_examples=40, deadline=None)
@given(random_params())
def test_mck_laws_hold_for_random_vehicles(p: TruckParams) -> None:
    """Same laws for random per-wheel values and geometry, and the plant is asymptotically
    stable (no mode escapes the suspension dampers)."""
    _check_mck(p)
    assert np.linalg.eigvals(plant.state_space(p).A).real.max() < 0


def test_printed_paper_equations_are_asymmetric_and_unstable(params, printed_paper_model) -> None:
    """Eqs 3–5, 9–14 as printed violate reciprocity (K ≠ Kᵀ), have negative roll stiffness
    −(3/2)·l·k_s (errata 2, 3) and hence an unstable eigenvalue of the linear plant."""
    pm = printed_paper_model(params)
    k, ks, track = pm["K"], params.vehicle.suspension_stiffness_n_per_m[0], params.vehicle.track_m
    assert np.abs(k - k.T).max() > 0.1 * np.abs(k).max()
    assert k[2, 2] == pytest.approx(-1.5 * track * ks)
    assert np.linalg.eigvalsh(0.5 * (k + k.T)).min() < 0
    assert np.linalg.eigvals(pm["A"]).real.max() > 0.5  # [1/s]: diverges within seconds
    # per-wheel damping (errata 4): with c_s3 ≠ c_s2 the printed damping is not symmetric
    v = params.vehicle
    uneven = replace(params, vehicle=replace(v, suspension_damping_ns_per_m=(
        30e3, 35e3, 40e3, 45e3, 50e3, 55e3)))
    c = printed_paper_model(uneven)["C"]
    assert np.abs(c - c.T).max() > 1e3


def test_printed_paper_with_errata_1_to_4_is_the_implemented_model(params,
                                                                   printed_paper_model) -> None:
    """Virtual work: correcting eqs 9–14 (errata 1, 3) and eq 5 (errata 2) makes the moment
    arms the transpose of the kinematics, and the result is exactly plant.stiffness_matrix."""
    pm = printed_paper_model(params)
    v = params.vehicle
    g = pm["G_kin"].copy()
    g[2:4, 1], g[4:6, 1] = v.middle_axle_m, v.rear_axle_m  # errata 1: +b θ, +c θ
    g[:, 2] *= -1.0  # errata 3: left wheels +(l/2)φ
    arms = pm["A_mom"].copy()
    arms[2] *= v.track_m  # errata 2: arm l/2, not ½
    np.testing.assert_array_equal(arms, g.T)
    np.testing.assert_allclose(g, plant.hinge_kinematics(params), rtol=0, atol=1e-15)
    ks = np.diag(v.suspension_stiffness_n_per_m)
    k = np.zeros((9, 9))
    k[:3, :3], k[:3, 3:], k[3:, :3] = arms @ ks @ g, -arms @ ks, -ks @ g
    k[3:, 3:] = pm["K"][3:, 3:]
    np.testing.assert_allclose(k, plant.stiffness_matrix(params), rtol=1e-14, atol=1e-6)
    # errata 1 alone (roll still wrong) does not cure the instability
    only1 = pm["K"].copy()
    only1[:3, :3] = pm["A_mom"] @ ks @ np.column_stack([g[:, :2], pm["G_kin"][:, 2]])
    assert np.linalg.eigvals(np.linalg.solve(pm["M"], only1)).real.min() < 0


def test_input_matrices_follow_eq8_and_jet_enters_body_only(params: TruckParams) -> None:
    """Eq 8: U pushes the hinge up (arms Gᵀ) and the wheel down; road through k_t; the jet's
    generalised force acts on (Z, θ, φ) divided by (m_b, I_θ, I_φ) (errata 7)."""
    f_u, f_r, f_w = plant.input_matrices(params)
    np.testing.assert_array_equal(f_w[:3], np.eye(3))
    np.testing.assert_array_equal(f_u[:3], plant.hinge_kinematics(params).T)
    np.testing.assert_array_equal(f_u[3:], -np.eye(6))
    np.testing.assert_array_equal(f_r[3:], np.diag(params.vehicle.tyre_stiffness_n_per_m))
    ss = plant.state_space(params)
    m_b, i_t, i_p = plant.body_inertias(params)
    np.testing.assert_allclose(ss.B_w[9:12], np.diag([1 / m_b, 1 / i_t, 1 / i_p]))
    assert not ss.B_w[:9].any() and not ss.B_w[12:].any()
    assert ss.B.shape == (18, 15)


# --------------------------------------------------------------------------- statics


def test_static_equilibrium_loads_and_moments_balance(params: TruckParams) -> None:
    """Statics: tyre loads carry the total weight, suspension loads the sprung weight, their
    moments about the CG vanish, and each tyre carries its strut plus its wheel."""
    eq = plant.static_equilibrium(params)
    v = params.vehicle
    x, y = np.asarray(v.wheel_x_m), np.asarray(v.wheel_y_m)
    weight = v.total_mass_kg * GRAVITY_M_S2
    assert eq.tyre_load_n.sum() == pytest.approx(weight, rel=1e-12)
    assert eq.suspension_load_n.sum() == pytest.approx(v.sprung_mass_kg * GRAVITY_M_S2,
                                                       rel=1e-12)
    assert abs(x @ eq.suspension_load_n) < 1e-9 * weight  # pitch moment about the CG
    assert abs(y @ eq.suspension_load_n) < 1e-9 * weight  # roll moment about the CG
    np.testing.assert_allclose(eq.tyre_load_n - eq.suspension_load_n,
                               np.asarray(v.unsprung_mass_kg) * GRAVITY_M_S2, rtol=1e-12)
    assert np.all(eq.suspension_load_n > 0) and abs(eq.q[2]) < 1e-15  # symmetric: no roll
    np.testing.assert_allclose(plant.tyre_forces_n(params, np.zeros(18), np.zeros(6)),
                               eq.tyre_load_n)


def test_uniform_road_lift_moves_truck_rigidly(params: TruckParams) -> None:
    """Steady state of A x + B_r z_r = 0 for z_r = h·1: Z = h, θ = φ = 0, all z_w = h, no
    stroke and no velocity (a rigid translation stores no elastic energy)."""
    ss = plant.state_space(params)
    h = 0.037  # [m]
    x = np.linalg.solve(ss.A, -ss.B_r @ np.full(6, h))
    expected = np.zeros(18)
    expected[0], expected[3:9] = h, h
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(plant.stroke_map(params) @ x[:9], 0.0, atol=1e-14)
    assert plant.mechanical_energy(params, x, np.full(6, h)) == pytest.approx(0.0, abs=1e-20)


# ---------------------------------------------------------------- natural frequencies


def _two_dof_quartic(j: float, s: float, m: float, k: float, c: float, kt: float) -> list:
    """Characteristic quartic of body coordinate q (inertia J) on n struts with Σ arm² = S and
    wheel coordinate w (all wheels w·arm_i):  J q̈ + S[c(q̇−ẇ) + k(q−w)] = 0,
    m ẅ + c(ẇ−q̇) + k(w−q) + k_t w = 0.  det of [[J s²+S(cs+k), −S(cs+k)],
    [−(cs+k), m s²+cs+k+k_t]] expanded by hand (the S c² s² and S k² terms cancel)."""
    return [j * m, j * c + s * c * m, j * (k + kt) + s * k * m, s * c * kt, s * k * kt]


def _closest_rel(values: np.ndarray, targets: np.ndarray) -> float:
    return max(float(np.min(np.abs(values - t)) / abs(t)) for t in targets)


def _mode_errors(p: TruckParams, j: float, s: float) -> tuple[float, float]:
    """Relative distance of the 2-DOF damped roots to eig(A), undamped to eig(K, M)."""
    v = p.vehicle
    m, k, c, kt = (v.unsprung_mass_kg[0], v.suspension_stiffness_n_per_m[0],
                   v.suspension_damping_ns_per_m[0], v.tyre_stiffness_n_per_m[0])
    eig_a = np.linalg.eigvals(plant.state_space(p).A)
    omega = np.sqrt(sl.eigh(plant.stiffness_matrix(p), plant.mass_matrix(p), eigvals_only=True))
    damped = np.roots(_two_dof_quartic(j, s, m, k, c, kt))
    undamped = np.abs(np.roots(_two_dof_quartic(j, s, m, k, 0.0, kt)))  # s = ±iω
    return _closest_rel(eig_a, damped), _closest_rel(omega, undamped)


def test_wheel_hop_closed_form_is_exact_eigenvalue(params: TruckParams) -> None:
    """Wheel hop with the body at rest (the 3 wheel patterns orthogonal to Gᵀ): ω = √((k_s+k_t)
    /m_w), ζ = c_s/(2√((k_s+k_t)m_w)); s = −ζω ± iω√(1−ζ²), each 3 times in eig(A)."""
    v = params.vehicle
    m, k, c, kt = (v.unsprung_mass_kg[0], v.suspension_stiffness_n_per_m[0],
                   v.suspension_damping_ns_per_m[0], v.tyre_stiffness_n_per_m[0])
    omega = np.sqrt((k + kt) / m)
    zeta = c / (2 * np.sqrt((k + kt) * m))
    s = complex(-zeta * omega, omega * np.sqrt(1 - zeta**2))
    eig_a = np.linalg.eigvals(plant.state_space(params).A)
    assert np.sum(np.abs(eig_a - s) < 1e-9 * omega) == 3
    assert np.sum(np.abs(eig_a - s.conjugate()) < 1e-9 * omega) == 3
    w2 = sl.eigh(plant.stiffness_matrix(params), plant.mass_matrix(params), eigvals_only=True)
    assert np.sum(np.abs(np.sqrt(w2) - omega) < 1e-9 * omega) == 3
    assert omega / (2 * np.pi) == pytest.approx(v.wheel_hop_frequency_hz)


def test_roll_two_dof_model_is_exact_for_default_truck(params: TruckParams) -> None:
    """Roll: φ with every wheel at ±u (left +, right −) is an invariant subspace for any a, b,
    c; J = I_φ, S = 6(l/2)²; its undamped and damped roots are eigenvalues of the 18-state A."""
    v = params.vehicle
    damped, undamped = _mode_errors(params, v.roll_inertia_kgm2, 6 * (0.5 * v.track_m) ** 2)
    assert damped < 1e-9 and undamped < 1e-9


def test_bounce_and_pitch_two_dof_models_exact_when_decoupled() -> None:
    """Heave–pitch decouple when Σ k_s x_i = 2k_s(a − b − c) = 0: then bounce (J = m_b, S = 6)
    and pitch (J = I_θ, S = 2(a² + b² + c²), wheels at −x_i·v) are exact eigenvalues of A."""
    p = _vehicle(front_axle_m=3.75)  # a = b + c = 1.05 + 2.70
    v = p.vehicle
    for j, s in ((v.sprung_mass_kg, 6.0), (v.pitch_inertia_kgm2, 2 * sum(
            x * x for x in (v.front_axle_m, v.middle_axle_m, v.rear_axle_m)))):
        damped, undamped = _mode_errors(p, j, s)
        assert damped < 1e-9 and undamped < 1e-9


def test_bounce_and_pitch_coupling_of_default_truck_is_small(params: TruckParams) -> None:
    """Table 1 has a − b − c = −0.10 m: the decoupled bounce/pitch roots are off the coupled
    eigenvalues by 1e-5 … 3e-4 (relative), documented in docs/model.md."""
    v = params.vehicle
    s_pitch = 2 * sum(x * x for x in (v.front_axle_m, v.middle_axle_m, v.rear_axle_m))
    for j, s in ((v.sprung_mass_kg, 6.0), (v.pitch_inertia_kgm2, s_pitch)):
        damped, undamped = _mode_errors(params, j, s)
        assert 1e-6 < damped < 5e-4 and 1e-6 < undamped < 5e-4


# --------------------------------------------------------------- symmetry and linearity


def _simulate(p: TruckParams, x0: np.ndarray, u: np.ndarray, road: np.ndarray,
              jet: np.ndarray) -> np.ndarray:
    """Trajectory (n+1, 18) under per-step inputs (n, ·) with the exact ZOH plant."""
    dp = plant.discretise(p)
    xs = [x0]
    for k in range(len(road)):
        xs.append(dp.step(xs[-1], u[k], road[k], jet[k]))
    return np.asarray(xs)


def _in_plane_jet(p: TruckParams, n: int, rng: np.random.Generator) -> np.ndarray:
    """Jet at γ = 0, β = 90° (horizontal part longitudinal), random force history [N]."""
    pose = BoomPose(p.boom.luffing_rad, 0.0, p.boom.jet_elevation_rad, np.pi / 2)
    return jet_generalised_force(rng.uniform(0, 4000, n), p.boom, pose)


def test_symmetric_road_and_in_plane_jet_give_zero_roll(params: TruckParams) -> None:
    """Mirror symmetry: left = right road and a jet in the x–z plane excite no roll."""
    rng = np.random.default_rng(1)
    n = 400
    road = np.repeat(rng.normal(0, 0.02, (n, 3)), 2, axis=1)
    jet = _in_plane_jet(params, n, rng)
    assert np.abs(jet[:, 2]).max() < 1e-12 * np.abs(jet[:, 1]).max()
    xs = _simulate(params, np.zeros(18), np.zeros((n, 6)), road, jet)
    assert np.abs(xs[:, 1]).max() > 1e-4  # pitch is excited
    assert np.abs(xs[:, ROLL_DOFS]).max() < 1e-12 * np.abs(xs).max()
    np.testing.assert_allclose(xs[:, 3:9:2], xs[:, 4:9:2], atol=1e-12 * np.abs(xs).max())


def test_mirrored_road_gives_mirrored_response(params: TruckParams) -> None:
    """Mirror symmetry: swapping left and right road negates roll, keeps heave and pitch and
    swaps the wheels."""
    rng = np.random.default_rng(2)
    n = 400
    road = rng.normal(0, 0.02, (n, 6))
    jet = _in_plane_jet(params, n, rng)
    zero_u = np.zeros((n, 6))
    xs = _simulate(params, np.zeros(18), zero_u, road, jet)
    xm = _simulate(params, np.zeros(18), zero_u, road[:, MIRROR], jet)
    tol = 1e-11 * np.abs(xs).max()
    assert np.abs(xs[:, 2]).max() > 1e-4  # roll is excited
    for body in (0, 1, 9, 10):
        np.testing.assert_allclose(xm[:, body], xs[:, body], atol=tol)
    for body in ROLL_DOFS:
        np.testing.assert_allclose(xm[:, body], -xs[:, body], atol=tol)
    np.testing.assert_allclose(xm[:, 3 + MIRROR], xs[:, 3:9], atol=tol)


def test_passive_response_is_linear_and_superposes(params: TruckParams) -> None:
    """Superposition: response(a·road₁ + b·jet₂ from a·x₁) = a·response(road₁, x₁) +
    b·response(jet₂); doubling the input doubles the response."""
    rng = np.random.default_rng(3)
    n = 300
    road, jet = rng.normal(0, 0.02, (n, 6)), _in_plane_jet(params, n, rng)
    x1 = rng.normal(0, 0.01, 18)
    z6, z3 = np.zeros((n, 6)), np.zeros((n, 3))
    r_road = _simulate(params, x1, z6, road, z3)
    r_jet = _simulate(params, np.zeros(18), z6, z6, jet)
    both = _simulate(params, 2.5 * x1, z6, 2.5 * road, -0.7 * jet)
    tol = 1e-12 * np.abs(both).max()
    np.testing.assert_allclose(both, 2.5 * r_road - 0.7 * r_jet, rtol=0, atol=tol)
    batch = plant.discretise(params).step(np.stack([x1, 2 * x1]), z6[:2], z6[:2], z3[:2])
    np.testing.assert_allclose(batch[1], 2 * batch[0], rtol=1e-14)


# --------------------------------------------------------------------------- energy


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_passive_free_decay_energy_never_increases(seed: int) -> None:
    """Energy balance dE/dt = −q̇ᵀ C q̇ ≤ 0: along the exact discrete trajectory from a random
    state with zero inputs, E never increases, and E₀ − E_N equals the damper work."""
    p = TruckParams()
    rng = np.random.default_rng(seed)
    x0 = np.concatenate([rng.normal(0, 0.02, 9), rng.normal(0, 0.2, 9)])
    n = 1500
    xs = _simulate(p, x0, np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 3)))
    e = plant.mechanical_energy(p, xs)
    assert np.all(np.diff(e) <= 1e-12 * e[0])
    qd = xs[:, 9:]
    power = np.einsum("ti,ij,tj->t", qd, plant.damping_matrix(p), qd)
    work = np.sum(0.5 * (power[1:] + power[:-1])) * p.sim.plant_dt_s  # trapezoid
    assert e[0] - e[-1] == pytest.approx(work, rel=2e-3)


def test_mechanical_energy_is_the_quadratic_form(params: TruckParams) -> None:
    """E = ½ q̇ᵀ M q̇ + ½ qᵀ K q on a flat road (K from virtual work, same potential)."""
    x = np.random.default_rng(4).normal(0, 0.05, (5, 18))
    q, qd = x[:, :9], x[:, 9:]
    m, k = plant.mass_matrix(params), plant.stiffness_matrix(params)
    expected = 0.5 * np.einsum("ti,ij,tj->t", qd, m, qd) + 0.5 * np.einsum("ti,ij,tj->t", q, k, q)
    np.testing.assert_allclose(plant.mechanical_energy(params, x), expected, rtol=1e-12)
