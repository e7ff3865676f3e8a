"""Discretisation of the linear plant (ZOH, folded steps; truck_env/physics/plant.py) and its
sensor model (truck_env/physics/sensors.py) against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl

from truck_env.physics import plant
from truck_env.physics.params import TruckParams
from truck_env.physics.sensors import (
    I_ACTUATOR,
    I_ATTITUDE,
    I_FLOW,
    I_JET_FORCE,
    I_POSE,
    I_RATES,
    I_STROKE,
    I_STROKE_RATE,
    I_VERT_ACC,
    MEAS_SCALE,
    N_MEAS,
    SensorModel,
)
from truck_env.physics.spray import BoomPose

# ------------------------------------------------------------------- discretisation


def _rk4(ss: plant.StateSpace, x: np.ndarray, inputs, t0: float, t1: float,
         n_sub: int) -> np.ndarray:
    """Classical RK4 from t0 to t1 with ``inputs(t)`` -> (15,) [U, z_r, w]."""
    h = (t1 - t0) / n_sub

    def f(t: float, y: np.ndarray) -> np.ndarray:
        return ss.A @ y + ss.B @ inputs(t)

    t = t0
    for _ in range(n_sub):
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    return x


def test_zoh_is_exact_for_piecewise_constant_inputs(params: TruckParams) -> None:
    """Exact discretisation: x⁺ = e^{A dt} x + ∫e^{As}ds B u equals a fine RK4 solution
    (h = dt/40, error O(h⁴) ≈ 1e-12) for inputs held constant over each plant step."""
    rng = np.random.default_rng(5)
    dp = plant.discretise(params)
    ss = plant.state_space(params)
    dt, n = dp.dt_s, 40
    inputs = np.hstack([rng.normal(0, 5e3, (n, 6)), rng.normal(0, 0.02, (n, 6)),
                        rng.normal(0, [2e3, 2e4, 2e4], (n, 3))])
    x_zoh = x_ref = rng.normal(0, 0.01, 18)
    for k in range(n):
        x_zoh = dp.step(x_zoh, inputs[k, :6], inputs[k, 6:12], inputs[k, 12:])
        x_ref = _rk4(ss, x_ref, lambda _t, u=inputs[k]: u, k * dt, (k + 1) * dt, 40)
        np.testing.assert_allclose(x_zoh, x_ref, rtol=0, atol=1e-9 * np.abs(x_ref).max())


def test_zoh_sampled_smooth_road_converges_first_order(params: TruckParams) -> None:
    """Convergence order 1: a sinusoidal road sampled at the start of each step (ZOH) has an
    O(dt) input error, so the state error against the exact forced solution
    x(t) = e^{At}(x₀ − x_p(0)) + x_p(t), x_p = Im[(iωI − A)⁻¹ B_r r̂ e^{iωt}] halves with dt."""
    ss = plant.state_space(params)
    omega = 2 * np.pi * 1.5  # [rad/s] road frequency seen by the wheels
    r_hat = 0.02 * np.exp(1j * np.array([0.0, 0.4, 1.1, 1.5, 2.2, 2.6]))  # [m], phases
    x_hat = np.linalg.solve(1j * omega * np.eye(18) - ss.A, ss.B_r @ r_hat)
    t_end = 1.0

    def exact(t: float) -> np.ndarray:
        return sl.expm(ss.A * t) @ (-np.imag(x_hat)) + np.imag(x_hat * np.exp(1j * omega * t))

    errors = []
    dts = (2e-3, 1e-3, 5e-4)
    for dt in dts:
        dp = plant.discretise(params, dt)
        x = np.zeros(18)
        for k in range(round(t_end / dt)):
            x = dp.step(x, np.zeros(6), np.imag(r_hat * np.exp(1j * omega * k * dt)),
                        np.zeros(3))
        errors.append(np.abs(x - exact(t_end)).max() / np.abs(exact(t_end)).max())
    orders = np.log2(np.asarray(errors[:-1]) / np.asarray(errors[1:]))
    assert np.all(np.abs(orders - 1.0) < 0.1), (errors, orders)
    assert errors[-1] < 0.02


def test_folded_plant_equals_n_single_steps(params: TruckParams) -> None:
    """Composition of linear maps: folded(n) with U and w held and the road sampled every
    plant step reproduces n single steps to machine precision (batched as well)."""
    rng = np.random.default_rng(6)
    dp = plant.discretise(params)
    n, batch = 10, 4
    x0 = rng.normal(0, 0.02, (batch, 18))
    u, w = rng.normal(0, 5e3, (batch, 6)), rng.normal(0, 1e4, (batch, 3))
    road = rng.normal(0, 0.02, (batch, n, 6))
    x = x0
    for k in range(n):
        x = dp.step(x, u, road[:, k], w)
    fp = dp.folded(n)
    xf = (x0 @ fp.phi.T + u @ fp.g_actuator.T + w @ fp.g_jet.T
          + road.reshape(batch, -1) @ fp.g_road.T)
    np.testing.assert_allclose(xf, x, rtol=0, atol=1e-13 * np.abs(x).max())
    fused = np.hstack([u, w, road.reshape(batch, -1)]) @ fp.g_all.T + x0 @ fp.phi.T
    np.testing.assert_allclose(fused, x, rtol=0, atol=1e-13 * np.abs(x).max())
    np.testing.assert_allclose(dp.folded(1).phi, dp.Ad, rtol=0, atol=0)


@pytest.mark.parametrize("bad", [0, -3, 2.0, "4", True, 10**298])
def test_folded_rejects_bad_step_count(params: TruckParams, bad: object) -> None:
    """Not an int, or outside [1, MAX_PLANT_STEPS]: a huge count used to loop for ever."""
    with pytest.raises((ValueError, TypeError), match="n_steps"):
        plant.discretise(params).folded(bad)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- sensors


def test_sensor_model_measures_the_state_it_claims(params: TruckParams) -> None:
    """Measurement contract: attitude and rates are the body states, strokes z_b − z_w with
    z_b = Z − x_i θ + y_i φ, stroke rates their derivative, vertical acceleration the Z̈ of the
    state equation (= central finite difference of the heave rate), tail passed through."""
    rng = np.random.default_rng(7)
    ss = plant.state_space(params)
    dp = plant.discretise(params)
    sm = SensorModel.from_params(params, ss)
    inputs = np.concatenate([rng.normal(0, 5e3, 6), rng.normal(0, 0.02, 6),
                             [-1.5e3, 1e4, 5e3]])
    xs = [rng.normal(0, 0.02, 18)]
    for _ in range(3):
        xs.append(dp.step(xs[-1], inputs[:6], inputs[6:12], inputs[12:]))
    pose = BoomPose(1.4, 0.1, 0.3, 0.7)
    y = sm.measure(xs[1], inputs, inputs[:6], 1234.0, 56.0, pose)
    assert y.shape == (N_MEAS,) == MEAS_SCALE.shape and np.all(MEAS_SCALE > 0)
    x = xs[1]
    v = params.vehicle
    z_b = x[0] - np.asarray(v.wheel_x_m) * x[1] + np.asarray(v.wheel_y_m) * x[2]
    zd_b = x[9] - np.asarray(v.wheel_x_m) * x[10] + np.asarray(v.wheel_y_m) * x[11]
    np.testing.assert_allclose(y[I_ATTITUDE], x[:3])
    np.testing.assert_allclose(y[I_RATES], x[9:12])
    np.testing.assert_allclose(y[I_STROKE], z_b - x[3:9], atol=1e-15)
    np.testing.assert_allclose(y[I_STROKE_RATE], zd_b - x[12:18], atol=1e-14)
    np.testing.assert_allclose(y[I_VERT_ACC], (ss.A @ x + ss.B @ inputs)[9], rtol=1e-12)
    fd_errors = []
    for dt in (4e-4, 2e-4):  # central difference of Ż about x, error O(dt²)
        fine = plant.discretise(params, dt)
        x_next = fine.step(x, inputs[:6], inputs[6:12], inputs[12:])
        x_prev = np.linalg.solve(fine.Ad, x - fine.Bd @ inputs)
        acc = sm.measure(x, inputs, inputs[:6], 0.0, 0.0, pose)[I_VERT_ACC]
        fd_errors.append(abs(acc - (x_next[9] - x_prev[9]) / (2 * dt)) / abs(acc))
    assert fd_errors[1] < 1e-3 and 3.5 < fd_errors[0] / fd_errors[1] < 4.5
    np.testing.assert_allclose(y[I_ACTUATOR], inputs[:6])
    assert (y[I_JET_FORCE], y[I_FLOW]) == (1234.0, 56.0)
    np.testing.assert_allclose(y[I_POSE], [1.4, 0.1, 0.3, 0.7])
    batch = sm.measure(np.stack(xs[:2]), np.stack([inputs] * 2), np.stack([inputs[:6]] * 2),
                       1234.0, 56.0, pose)
    np.testing.assert_allclose(batch[1], y)
