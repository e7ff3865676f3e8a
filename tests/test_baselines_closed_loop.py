"""Closed loop on the physics core: steady jet, the paper's road cases, linear stability."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import tuned

import baselines
from baselines.closed_loop import bump_case, linearise, paper_random_case, simulate
from truck_env.physics.params import TruckParams
from truck_env.physics.plant import discretise, input_matrices, state_space, stiffness_matrix
from truck_env.physics.spray import BoomPose, jet_lever_arms, jet_reaction_force_n

DT_S = 1e-3
MEASUREMENT_ONLY = tuple(n for n in baselines.CONTROLLERS
                         if n not in baselines.PREVIEW_CONTROLLERS)
"""Controllers that run on the measurements alone (preview-LQR has tests of its own)."""
ACTIVE = tuple(n for n in MEASUREMENT_ONLY if n != "passive")
ZERO_ERROR = ("adrc", "madrc", "conventional", "ladrc", "lmadrc", "lqr", "lqr_ff")


def _constant_jet_run(name: str, params: TruckParams, duration_s: float = 15.0):
    n = round(duration_s / DT_S)
    force = jet_reaction_force_n(120.0, params.boom.outlet_area_m2)  # ≈4.6 kN at 120 L/s
    ctrl = baselines.make_controller(name, params, DT_S, **tuned(name))
    # from rest without the jet: the pump is switched on at t = 0
    return simulate(ctrl, params, np.zeros((n, 6)), np.full(n, force), x0=np.zeros(18)), force


def _static_jet_attitude(params: TruckParams, force_n: float) -> np.ndarray:
    """Passive static solution K q = P w (Hooke's law of the 9-DOF springs) → [Z, θ, φ]."""
    w = force_n * jet_lever_arms(params.boom, BoomPose.nominal(params.boom))
    q = np.linalg.solve(stiffness_matrix(params), input_matrices(params)[2] @ w)
    return q[:3]


def test_passive_settles_at_static_solution(params: TruckParams) -> None:
    res, force = _constant_jet_run("passive", params)
    static = _static_jet_attitude(params, force)
    assert abs(np.degrees(static[2])) > 0.5  # the jet's roll moment is substantial
    np.testing.assert_allclose(res.attitude[-1, 0], static, rtol=1e-6)


@pytest.mark.parametrize("name", ZERO_ERROR)
def test_constant_jet_attitude_error_goes_to_zero(name: str, params: TruckParams) -> None:
    """Integral-like disturbance rejection (ESO z3, LQR integrator): zero steady error (to
    1e-5 within 15 s at the tuned bandwidths; any stable gains reach it, later)."""
    res, force = _constant_jet_run(name, params)
    static = np.abs(_static_jet_attitude(params, force))
    final = np.abs(res.attitude[-1, 0])
    assert np.all(final < 1e-5 * static), final / static
    assert np.abs(res.force_desired_n).max() < 25_000.0  # reached without saturating


WARMUP_S = 4.0
"""Bump case: the truck stands spraying this long before the drive (levelling), not scored."""


def _metrics(res, skip_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    att = res.attitude[round(skip_s / DT_S):, 0]
    return np.sqrt(np.mean(att**2, axis=0)), att.max(axis=0) - att.min(axis=0)


@pytest.fixture(scope="module")
def road_case_metrics() -> dict:
    """Paper's random road with the sinusoidal jet (from rest, jet 0 at t = 0), and the
    one-sided bump crossed while spraying 60 L/s steadily (after a warm-up), with the tuned
    ADRC bandwidths (conftest.tuned): the paper-fitted ones (ω_c ≈ 2.5 rad/s) are still
    levelling the steady jet's roll when the 4 s warm-up ends; the paper's own cases with the
    fitted gains are covered by tests/test_reproduce.py."""
    p = TruckParams()
    cases = {"random": (paper_random_case(p), 0.0),
             "bump": (bump_case(p, warmup_s=WARMUP_S), WARMUP_S)}
    out = {}
    for case, ((road, jet), skip) in cases.items():
        for name in MEASUREMENT_ONLY:
            ctrl = baselines.make_controller(name, p, DT_S, **tuned(name))
            out[case, name] = _metrics(simulate(ctrl, p, road, jet), skip)
    return out


@pytest.mark.parametrize("case", ["random", "bump"])
@pytest.mark.parametrize("name", ACTIVE)
def test_active_controllers_beat_passive(case: str, name: str, road_case_metrics) -> None:
    """RMS and peak-to-peak of heave, pitch and roll all below the passive suspension."""
    rms_p, pp_p = road_case_metrics[case, "passive"]
    rms, pp = road_case_metrics[case, name]
    assert np.all(rms < rms_p), (rms, rms_p)
    assert np.all(pp < pp_p), (pp, pp_p)


@pytest.mark.parametrize("case", ["random", "bump"])
def test_madrc_at_least_as_good_as_adrc(case: str, road_case_metrics) -> None:
    """RMS never worse; peak-to-peak within 1 %: the heave extreme is set by the road, and
    ADRC's small jet-correlated heave error can shift it either way (±1 % over road seeds)."""
    rms_a, pp_a = road_case_metrics[case, "adrc"]
    rms_m, pp_m = road_case_metrics[case, "madrc"]
    assert np.all(rms_m <= rms_a * (1 + 1e-9)), (rms_m, rms_a)
    assert np.all(pp_m <= pp_a * 1.01), (pp_m, pp_a)


def test_madrc_clearly_better_than_adrc_under_spray(road_case_metrics) -> None:
    """On the spraying random-road case the known jet term lowers pitch and roll RMS."""
    rms_a, _ = road_case_metrics["random", "adrc"]
    rms_m, _ = road_case_metrics["random", "madrc"]
    assert np.all(rms_m[1:] < 0.9 * rms_a[1:]), (rms_m, rms_a)


@pytest.mark.parametrize("name", MEASUREMENT_ONLY)
@pytest.mark.parametrize("dt_s", [1e-3, 1e-2])
def test_linearised_closed_loop_is_stable(name: str, dt_s: float, params: TruckParams) -> None:
    """Nominal gains: every eigenvalue of the discrete closed loop inside the unit circle."""
    lin = linearise(name, params, dt_s)
    assert lin.stable, (lin.spectral_radius, lin.least_damped_pole)
    assert lin.least_damping > 0.05


def test_passive_linearisation_is_the_plant(params: TruckParams) -> None:
    """With zero force the closed loop is the plant: its poles are eig(Ad) (plus the six
    force-delay states at 0), and their continuous equivalents are eig(A)."""
    lin = linearise("passive", params, DT_S)
    assert lin.eigenvalues.shape == (18 + 0 + 6,)
    def nearest_gap(a: np.ndarray, b: np.ndarray) -> float:
        """Largest distance from an element of a to the nearest of b (multiset match)."""
        return float(np.max(np.min(np.abs(a[:, None] - b[None, :]), axis=1)))

    lam = lin.eigenvalues[np.abs(lin.eigenvalues) > 1e-9]
    lam_plant = np.linalg.eigvals(discretise(params).Ad)
    assert nearest_gap(lam, lam_plant) < 1e-9 and nearest_gap(lam_plant, lam) < 1e-9
    poles_plant = np.linalg.eigvals(state_space(params).A)
    assert nearest_gap(lin.poles, poles_plant) < 1e-6 * np.abs(poles_plant).max()
    assert linearise("ladrc", params, DT_S).eigenvalues.shape == (18 + 9 + 6,)


@pytest.mark.parametrize("name", ["lqr", "lqr_ff"])
def test_lqr_anti_windup_limits_overshoot(name: str, params: TruckParams) -> None:
    """Levelling the static roll under the full jet saturates the actuators; conditional
    integration keeps the roll overshoot small (without it: ≈45 %)."""
    n = 5000
    jet = np.full(n, jet_reaction_force_n(120.0, params.boom.outlet_area_m2))
    road = np.zeros((n, 6))
    overshoot = {}
    for aw in (25_000.0, 1e12):
        ctrl = baselines.make_controller(name, params, DT_S, anti_windup_limit_n=aw)
        res = simulate(ctrl, params, road, jet)  # starts at the passive static offset
        roll = res.attitude[:, 0, 2]
        assert np.abs(res.force_desired_n).max() > 25_000.0  # it does saturate
        side = np.sign(roll[0])  # the static roll under the jet, either geometry
        overshoot[aw] = -(side * roll).min() / abs(roll[0])
    assert overshoot[25_000.0] < 0.1 < overshoot[1e12], overshoot
