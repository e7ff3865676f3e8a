"""preview_lqr: reduction to lqr_ff, the preview law, optimality on a fully previewed road."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import baselines
import truck_env  # noqa: F401  (registers the env)
from baselines.closed_loop import RoadPreview, road_under_wheels, simulate
from baselines.preview_lqr import PreviewLQRController, PreviewLQRGains, preview_gains
from truck_env.physics.params import TruckParams
from truck_env.physics.plant import N_BODY, N_STATE
from truck_env.physics.random_roads import WhiteNoiseRoad
from truck_env.physics.roads import FlatRoad, SineRoad, TriangleBump
from truck_env.physics.spray import jet_reaction_force_n

DT_S = 1e-3
SPEED_M_S = 10 / 3.6


def _jet(n: int) -> np.ndarray:
    """A varying jet, held over 10 ms steps (0 → 120 L/s and back in 2 s) [N]."""
    t = 0.01 * (np.arange(n) // 10)
    return np.asarray(jet_reaction_force_n(60.0 * (1 - np.cos(np.pi * t)), 3.11e-3))


def _run(ctrl, params, road, n, jet=None):
    return simulate(ctrl, params, road_under_wheels(road, params, SPEED_M_S, n),
                    _jet(n) if jet is None else jet, preview=RoadPreview(road, SPEED_M_S))


def test_zero_preview_is_lqr_ff_in_closed_loop(params: TruckParams) -> None:
    """No preview and no wheelbase preview: no preview requested, the forces are lqr_ff's."""
    road = WhiteNoiseRoad(seed=2)
    ctrl = baselines.make_controller("preview_lqr", params, DT_S, preview_length_m=0.0,
                                     wheelbase_preview=False)
    assert not hasattr(ctrl, "preview_distances_m")
    n = 3000
    got = _run(ctrl, params, road, n)
    want = _run(baselines.make_controller("lqr_ff", params, DT_S), params, road, n)
    scale = np.abs(want.force_desired_n).max()
    np.testing.assert_allclose(got.force_desired_n, want.force_desired_n, rtol=0,
                               atol=1e-12 * scale)


def test_zero_preview_is_lqr_ff_in_the_env() -> None:
    """The same through the env's base-controller path over a whole (short) episode."""
    params = TruckParams()
    kw = {"scenario": "paper_random", "scenario_kwargs": {"duration_s": 1.0},
          "termination": {"enabled": ()}}
    forces = []
    for ctrl in (PreviewLQRController(params, DT_S, gains=PreviewLQRGains(
            preview_length_m=0.0, wheelbase_preview=False)), "lqr_ff"):
        env = gym.make("FireTruckAttitude-v0", base_controller=ctrl, **kw)
        env.reset(seed=3)
        f, done = [], False
        while not done:
            _, _, term, trunc, info = env.step(np.zeros(6, dtype=np.float32))
            f.append(info["base_force_n"])
            done = term or trunc
        forces.append(np.asarray(f))
    np.testing.assert_allclose(forces[0], forces[1], rtol=0, atol=1e-9)


def test_previewing_a_flat_road_is_lqr_ff(params: TruckParams) -> None:
    """With the preview on but a flat road, the road feedforward is zero: the preview path's
    own LQR, jet feedforward and anti-windup give lqr_ff's forces."""
    ctrl = baselines.make_controller("preview_lqr", params, DT_S)
    assert ctrl.preview_distances_m[0] == 0.0 and ctrl.preview_distances_m[-1] == 2.0
    n = 2000
    got = _run(ctrl, params, FlatRoad(), n)
    want = _run(baselines.make_controller("lqr_ff", params, DT_S), params, FlatRoad(), n)
    np.testing.assert_allclose(got.force_desired_n, want.force_desired_n, rtol=1e-12,
                               atol=1e-9)


@pytest.mark.parametrize("wheelbase", [True, False])
def test_feedforward_is_the_preview_law(params: TruckParams, wheelbase: bool) -> None:
    """Once the register is full, u_ff = −Σ_j K_j r_{k+j} over the known road samples: the
    front wheels' next L/(v dt) steps and, with the wheelbase preview, every step of the
    middle and rear wheels (they reach only road the front axle has crossed or previewed)."""
    # 10 m/s: 1 cm per step, a whole number of steps to every axle (no interpolation between
    # register lags), and the rear axle is over previewed road after 0.8 s
    speed = 10.0
    gains = PreviewLQRGains(preview_length_m=1.5, wheelbase_preview=wheelbase)
    ctrl = PreviewLQRController(params, DT_S, gains=gains)
    road = SineRoad(amplitude_m=0.02, wavelength_m=7.0)
    kj, _ = preview_gains(params, DT_S, gains)
    n_j = kj.shape[0]
    k_check = (900, 1300)
    n = max(k_check) + 1
    ahead = RoadPreview(road, speed).samples(ctrl.preview_distances_m, n, DT_S)
    r = road_under_wheels(road, params, speed, n + n_j, dt_s=DT_S)
    v = params.vehicle
    offsets = np.array([v.front_axle_m - x for x in v.wheel_x_m])
    for k in range(n):
        u = ctrl.road_feedforward(ahead[k:k + 1])
        if k in k_check:
            want = np.zeros(6)
            for w in range(6):
                rho = speed * DT_S * np.arange(n_j) - offsets[w]  # road position vs front axle
                known = rho <= gains.preview_length_m + 1e-9
                if not wheelbase:
                    known &= rho >= -1e-9
                want -= kj[known, :, w].T @ r[k + np.flatnonzero(known), w]
            np.testing.assert_allclose(u[0], want, rtol=1e-6, atol=1e-9 * np.abs(want).max())


def _lqr_cost(res, gains, n_state: int) -> float:
    """Σ z'Qz + u'Ru of the LQR design (z = plant state and the attitude integrals)."""
    scales = np.concatenate([gains.attitude_scale, [gains.wheel_scale_m] * 6, gains.rate_scale,
                             [gains.wheel_rate_scale_m_s] * 6, gains.integral_scale])
    z = np.concatenate([res.x[:-1, 0], res.controller_state[:, 0, :n_state]], axis=1)
    u = res.force_applied_n[:, 0]
    return float(np.sum((z / scales) ** 2) + np.sum((u / gains.force_scale_n) ** 2))


def test_full_preview_lowers_the_lqr_cost_on_a_previewed_bump(params: TruckParams) -> None:
    """Without spray, a bump 0.5 m ahead and nothing else: with a 2 m preview and the
    wheelbase preview the whole disturbance is known before it acts, and the preview law is
    the optimum of the LQR's own quadratic cost. So it is below lqr_ff's, and below the
    preview law with its feedforward gains perturbed."""
    n = 4000  # the rear axle leaves the bump at 2.6 s; settled by 4 s
    road = TriangleBump(start_m=0.5, side="left")
    zero_jet = np.zeros(n)
    costs = {}
    for name, kw in (("lqr_ff", {}), ("preview_lqr", {}),
                     ("preview_lqr", {"wheelbase_preview": False})):
        ctrl = baselines.make_controller(name, params, DT_S, **kw)
        res = simulate(ctrl, params, road_under_wheels(road, params, SPEED_M_S, n), zero_jet,
                       preview=RoadPreview(road, SPEED_M_S), x0=np.zeros(N_STATE),
                       record_controller_state=True)
        assert np.abs(res.force_desired_n).max() < 25_000.0  # no saturation, no windup
        costs[name, bool(kw)] = _lqr_cost(res, ctrl.gains, N_BODY)
    full, front_only, none = (costs["preview_lqr", False], costs["preview_lqr", True],
                              costs["lqr_ff", False])
    assert full < front_only < none
    for factor in (0.9, 1.1):
        ctrl = baselines.make_controller("preview_lqr", params, DT_S)
        ctrl._kj = ctrl._kj * factor  # a suboptimal preview gain
        res = simulate(ctrl, params, road_under_wheels(road, params, SPEED_M_S, n), zero_jet,
                       preview=RoadPreview(road, SPEED_M_S), x0=np.zeros(N_STATE),
                       record_controller_state=True)
        assert _lqr_cost(res, ctrl.gains, N_BODY) > full


def test_preview_needed_and_validated(params: TruckParams) -> None:
    ctrl = baselines.make_controller("preview_lqr", params, DT_S)
    meas = np.zeros((1, 31))
    with pytest.raises(ValueError, match="preview"):
        ctrl.compute(meas)
    with pytest.raises(ValueError, match="preview"):
        simulate(ctrl, params, np.zeros((10, 6)), np.zeros(10))
    with pytest.raises(ValueError, match="preview_length_m"):
        PreviewLQRGains(preview_length_m=-1.0)
    with pytest.raises(ValueError, match="whole multiple"):
        PreviewLQRGains(preview_length_m=1.0, preview_spacing_m=0.3)
    with pytest.raises(TypeError, match="wheelbase_preview"):
        PreviewLQRGains(wheelbase_preview=1)
    with pytest.raises(TypeError, match="no gain"):
        baselines.make_controller("preview_lqr", params, DT_S, preview_m=1.0)
    assert baselines.default_gains("preview_lqr") == PreviewLQRGains()
    assert "preview_lqr" in baselines.PREVIEW_CONTROLLERS
    assert PreviewLQRGains(preview_length_m=0.0).preview_distances_m == (0.0,)


def test_batched_trucks_at_different_speeds_equal_single_trucks(params: TruckParams) -> None:
    """Two trucks, two speeds, one controller = two single-truck controllers."""
    gains = PreviewLQRGains(preview_length_m=1.0)
    road = WhiteNoiseRoad(seed=4)
    speeds = (10 / 3.6, 3.2 / 3.6)
    n = 600
    dist = [RoadPreview(road, s).samples(gains.preview_distances_m, n, DT_S) for s in speeds]
    both = PreviewLQRController(params, DT_S, 2, gains=gains)
    single = [PreviewLQRController(params, DT_S, 1, gains=gains) for _ in speeds]
    for k in range(n):
        u2 = both.road_feedforward(np.stack([d[k] for d in dist]))
        for i, c in enumerate(single):
            np.testing.assert_allclose(u2[i], c.road_feedforward(dist[i][k:k + 1])[0],
                                       rtol=1e-12, atol=1e-9)
