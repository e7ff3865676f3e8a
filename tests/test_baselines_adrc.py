"""ADRC family: allocation (eq 29, errata 20), ESO convergence (eq 33), model assistance."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import tuned

import baselines
from baselines.adrc import allocation_matrix, design_inertias, input_matrix
from baselines.closed_loop import paper_random_case, simulate
from truck_env.physics.params import TruckParams
from truck_env.physics.plant import body_inertias, state_space
from truck_env.physics.profiles import StepFlow
from truck_env.physics.sensors import I_ACTUATOR, I_ATTITUDE, I_JET_FORCE, I_POSE, N_MEAS
from truck_env.physics.spray import BoomPose, jet_acceleration_gain, jet_reaction_force_n

DT_S = 1e-3


# ----------------------------------------------------------------------------- allocation


def test_input_matrix_is_eq29_corrected(params: TruckParams) -> None:
    """B of eq 29 (errata 5): rows 1/m_b, (−a, −a, b, b, c, c)/I_θ, ±(l/2)/I_φ."""
    v = params.vehicle
    m, i_th, i_ph = body_inertias(params)
    a, b, c, half = v.front_axle_m, v.middle_axle_m, v.rear_axle_m, v.track_m / 2
    printed = np.array([np.full(6, 1 / m), np.array([-a, -a, b, b, c, c]) / i_th,
                        half * np.array([1, -1, 1, -1, 1, -1]) / i_ph])
    np.testing.assert_allclose(input_matrix(params), printed, rtol=1e-14)


def test_allocation_is_right_inverse(params: TruckParams) -> None:
    """B·T = I₃ for the plant and the conventional design model."""
    for design in ("plant", "conventional"):
        b = input_matrix(params, design)
        np.testing.assert_allclose(b @ allocation_matrix(b), np.eye(3), atol=1e-12)


def test_pure_roll_command_has_no_net_force_or_pitch_moment(params: TruckParams) -> None:
    """Allocated U for S = (0, 0, 1): ΣU = 0 and Σ x_i U_i = 0, only a roll moment."""
    b = input_matrix(params)
    u = allocation_matrix(b) @ np.array([0.0, 0.0, 1.0])
    x = np.asarray(params.vehicle.wheel_x_m)
    y = np.asarray(params.vehicle.wheel_y_m)
    scale = np.abs(u).max()
    assert abs(u.sum()) < 1e-12 * scale
    assert abs(x @ u) < 1e-12 * scale
    assert y @ u == pytest.approx(body_inertias(params)[2])  # I_φ · 1 rad/s²


def test_conventional_model_omits_boom_mass(params: TruckParams) -> None:
    m_conv, ith, iph = design_inertias(params, "conventional")
    assert m_conv == params.vehicle.chassis_mass_kg
    assert m_conv < body_inertias(params)[0]
    assert (ith, iph) == (params.vehicle.pitch_inertia_kgm2, params.vehicle.roll_inertia_kgm2)


def test_jet_gain_uses_spray_geometry(params: TruckParams) -> None:
    """The MADRC's H equals spray.jet_acceleration_gain at the design inertias."""
    ctrl = baselines.make_controller("madrc", params, DT_S, 2)
    pose = np.array([[1.4, 0.1, 0.3, 0.7], [1.48, 0.0, 0.35, 0.78]])
    expected = jet_acceleration_gain(params, BoomPose(*pose.T), inertias=ctrl.inertias)
    np.testing.assert_allclose(ctrl._jet_gain(pose), expected)


# ------------------------------------------------------------------------------- observer


def _double_integrator_run(name: str, params: TruckParams, disturbance, n_steps: int):
    """Three decoupled double integrators ÿ = d(t) + B·U closed by controller ``name``.

    Returns times, the true d and the controller's total-disturbance estimate z3.
    """
    ctrl = baselines.make_controller(name, params, DT_S, **tuned(name))
    b = ctrl.B
    y, yd = np.zeros(3), np.zeros(3)
    u_app = np.zeros(6)
    meas = np.zeros((1, N_MEAS))
    meas[0, I_POSE] = [1.48, 0.0, 0.35, 0.78]
    d_log, z3_log = np.empty((n_steps, 3)), np.empty((n_steps, 3))
    for k in range(n_steps):
        meas[0, I_ATTITUDE] = y
        meas[0, I_ACTUATOR] = u_app
        u_app = ctrl.compute(meas)[0]
        d = disturbance(k * DT_S)
        acc = d + b @ u_app
        y = y + DT_S * yd + 0.5 * DT_S**2 * acc  # exact for acc held over the step
        yd = yd + DT_S * acc
        d_log[k], z3_log[k] = d, ctrl.get_state()[0, 6:]
    return DT_S * np.arange(n_steps), d_log, z3_log


@pytest.mark.parametrize("name", ["adrc", "ladrc"])
def test_eso_converges_to_constant_disturbance(name: str, params: TruckParams) -> None:
    """ESO (eq 33): z3 → d for a constant d [m/s², rad/s²] on ÿ = d + S (within 3 s at the
    tuned ω_o = 60 rad/s)."""
    d0 = np.array([0.4, -0.2, 0.3])
    _, _, z3 = _double_integrator_run(name, params, lambda t: d0, 3000)
    np.testing.assert_allclose(z3[-1], d0, rtol=1e-6)


@pytest.mark.parametrize("name", ["adrc", "ladrc"])
def test_eso_tracks_sinusoidal_disturbance(name: str, params: TruckParams) -> None:
    """A 2 rad/s sinusoid is tracked with an error far below its amplitude (ω ≪ ω_o at the
    tuned ω_o = 60 rad/s)."""
    amp = np.array([0.4, 0.2, 0.3])
    t, d, z3 = _double_integrator_run(name, params, lambda t: amp * np.sin(2.0 * t), 6000)
    late = t > 2.0
    err_rms = np.sqrt(np.mean((z3[late] - d[late]) ** 2, axis=0))
    assert np.all(err_rms < 0.15 * amp / np.sqrt(2)), err_rms


def test_madrc_estimates_jet_disturbance_better_than_adrc(params: TruckParams) -> None:
    """Pump switched on: the known F_l·H term makes MADRC's disturbance estimate better."""
    n = 4000
    t = DT_S * np.arange(n)
    jet = np.asarray(jet_reaction_force_n(StepFlow(on_s=0.5, ramp_s=0.1)(t),
                                          params.boom.outlet_area_m2))
    road = np.zeros((n, 6))
    ss = state_space(params)
    errors = {}
    for name in ("adrc", "madrc"):
        ctrl = baselines.make_controller(name, params, DT_S)
        res = simulate(ctrl, params, road, jet, record_controller_state=True)
        assert np.abs(res.force_desired_n).max() < 25_000.0  # linear actuator range
        x = res.x[:-1, 0]
        w_acc = jet[:, None] * jet_acceleration_gain(params, BoomPose.nominal(params.boom))
        # total disturbance of eq 32: f_i + F_l·H_i = ÿ − S (with S = B·U_applied)
        total = x @ ss.A[9:12].T + w_acc
        z3 = res.controller_state[:, 0, 6:]
        estimate = z3 + (w_acc if name == "madrc" else 0.0)
        errors[name] = np.sqrt(np.mean((estimate - total)[t > 0.4] ** 2, axis=0))
    assert np.all(errors["madrc"] < 0.7 * errors["adrc"]), errors


def test_madrc_equals_adrc_without_jet(params: TruckParams) -> None:
    """With F_l = 0 the model-assisted terms vanish: identical forces (single and batched)."""
    road, _ = paper_random_case(params, duration_s=2.0)
    zero = np.zeros(road.shape[0])
    for n_envs in (1, 2):
        out = {}
        for name in ("adrc", "madrc"):
            ctrl = baselines.make_controller(name, params, DT_S, n_envs)
            out[name] = simulate(ctrl, params, road, zero).force_desired_n
        np.testing.assert_array_equal(out["adrc"], out["madrc"])
        assert np.abs(out["adrc"]).max() > 100.0  # the road does make it act


def test_nonlinear_adrc_equals_linear_inside_fal_zones(params: TruckParams) -> None:
    """With every error inside its fal zone, the gain matching makes NADRC ≡ LADRC."""
    big = dict(eso_fal_delta=1.0, position_fal_delta=1.0, rate_fal_delta=1.0)
    road, _ = paper_random_case(params, duration_s=1.0)
    zero = np.zeros(road.shape[0])
    f_n = simulate(baselines.make_controller("adrc", params, DT_S, **big), params, road,
                   zero).force_desired_n
    f_l = simulate(baselines.make_controller("ladrc", params, DT_S), params, road,
                   zero).force_desired_n
    np.testing.assert_allclose(f_n, f_l, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("name", ["adrc", "madrc", "ladrc", "conventional"])
def test_observer_starts_from_first_measurement(name: str, params: TruckParams) -> None:
    """After reset the ESO starts at z1 = y, z2 = rate, z3 + F_l·H = −S_applied (at rest)."""
    ctrl = baselines.make_controller(name, params, DT_S, 2)
    meas = np.zeros((2, N_MEAS))
    meas[:, I_POSE] = [1.48, 0.0, 0.35, 0.78]
    meas[:, I_JET_FORCE] = 4600.0
    meas[0, I_ATTITUDE] = [0.002, -0.01, 0.06]  # e.g. the static offset under the jet
    ctrl.compute(meas)
    z = ctrl.get_state()
    h = jet_acceleration_gain(params, BoomPose(1.48, 0.0, 0.35, 0.78), inertias=ctrl.inertias)
    z3_expected = -4600.0 * h if ctrl.jet_model else np.zeros(3)
    np.testing.assert_allclose(z[0, :3], meas[0, I_ATTITUDE], rtol=1e-12)
    np.testing.assert_allclose(z[:, 3:6], 0.0, atol=1e-12)
    np.testing.assert_allclose(z[:, 6:], np.tile(z3_expected, (2, 1)), rtol=1e-12, atol=1e-15)
    single = baselines.make_controller(name, params, DT_S, 1)
    single.compute(meas[:1])
    np.testing.assert_allclose(single.get_state(), z[:1], rtol=1e-12, atol=1e-15)
