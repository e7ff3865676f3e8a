"""Metric functions against hand-computed arrays, the Trajectory container and the table writer."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from experiments import metrics, paper_values, report
from experiments.rollout import (
    SCALAR_KEYS,
    WHEEL_KEYS,
    Trajectory,
    ZeroResidualPolicy,
    snapshot_info,
)


def test_rms_hand_computed() -> None:
    # sqrt((9 + 16) / 2) = sqrt(12.5)
    assert metrics.rms([3.0, -4.0]) == pytest.approx(math.sqrt(12.5))
    # (T, 2) over all samples: sqrt((1 + 1 + 4 + 4) / 4)
    assert metrics.rms(np.array([[1.0, -1.0], [2.0, -2.0]])) == pytest.approx(math.sqrt(2.5))
    np.testing.assert_allclose(metrics.rms(np.array([[1.0, 3.0], [1.0, 4.0]]), axis=0),
                               [1.0, math.sqrt(12.5)])


def test_rms_of_sine_is_amplitude_over_sqrt2() -> None:
    """Parseval: the RMS of A·sin over whole periods is A/√2."""
    t = np.arange(1000) / 1000.0
    assert metrics.rms(2.0 * np.sin(2 * np.pi * 5 * t)) == pytest.approx(2.0 / math.sqrt(2),
                                                                         rel=1e-12)


def test_peak_to_peak_and_max_abs_hand_computed() -> None:
    x = [0.5, -1.5, 2.0, 0.0]
    assert metrics.peak_to_peak(x) == pytest.approx(3.5)
    assert metrics.max_abs(x) == pytest.approx(2.0)
    assert metrics.max_abs([-3.0, 1.0]) == pytest.approx(3.0)
    np.testing.assert_allclose(metrics.peak_to_peak(np.array([[0.0, 1.0], [2.0, -1.0]]),
                                                    axis=0), [2.0, 2.0])


def test_percent_change_and_reduction_match_the_papers_table2() -> None:
    """The paper's ↓% is (passive − value)/passive: 2.638 mm -> 1.140 mm is 56.79 %."""
    assert metrics.percent_reduction(1.140, 2.638) == pytest.approx(56.785, abs=1e-3)
    assert metrics.percent_change(1.5, 1.0) == pytest.approx(50.0)
    assert metrics.percent_change(0.5, 1.0) == pytest.approx(-50.0)
    with pytest.raises(ValueError, match="reference"):
        metrics.percent_change(1.0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        metrics.percent_change(float("nan"), 1.0)


def test_actuator_power_is_sum_of_absolute_force_times_velocity() -> None:
    """P = Σ_i |U_i·ż_i|: a braking actuator (U·ż < 0) still costs power."""
    u = np.array([[100.0, -200.0], [0.0, 50.0]])
    v = np.array([[0.1, 0.5], [1.0, -2.0]])
    np.testing.assert_allclose(metrics.actuator_power_w(u, v), [10.0 + 100.0, 0.0 + 100.0])
    with pytest.raises(ValueError, match="equal"):
        metrics.actuator_power_w(u, v[:, :1])


def test_metrics_reject_empty_and_non_finite() -> None:
    with pytest.raises(ValueError, match="empty"):
        metrics.rms([])
    with pytest.raises(ValueError, match="non-finite"):
        metrics.peak_to_peak([1.0, float("inf")])


def test_attitude_cost_and_aggregate() -> None:
    passive = {"heave": 2.0, "pitch": 4.0, "roll": 1.0}
    assert metrics.attitude_cost(passive, passive) == pytest.approx(3.0)
    assert metrics.attitude_cost({"heave": 1.0, "pitch": 1.0, "roll": 0.5},
                                 passive) == pytest.approx(0.5 + 0.25 + 0.5)
    agg = metrics.aggregate([{"a": 1.0}, {"a": 3.0}])
    assert agg["a"]["mean"] == pytest.approx(2.0)
    assert agg["a"]["std"] == pytest.approx(math.sqrt(2.0))  # sample std, ddof = 1
    assert metrics.aggregate([{"a": 1.0}])["a"]["std"] == 0.0


def synthetic_trajectory(n: int = 5, scale: float = 1.0) -> Trajectory:
    """A hand-made recording: heave ramps, pitch/roll constants, 2 actuators active."""
    t = 0.01 * np.arange(1, n + 1)
    six = np.zeros((n, 6))
    force = six.copy()
    force[:, 0] = 1000.0 * scale
    force[:, 1] = -2000.0 * scale
    rate = six.copy()
    rate[:, 0] = 0.1
    rate[:, 1] = 0.1
    stroke = six.copy()
    stroke[:, 2] = np.linspace(-0.01, 0.02, n)
    return Trajectory(
        time_s=t, heave_m=np.linspace(-0.002, 0.002, n) * scale,
        pitch_rad=np.full(n, 0.001), roll_rad=np.full(n, -0.002), heave_rate_m_s=np.zeros(n),
        pitch_rate_rad_s=np.zeros(n), roll_rate_rad_s=np.zeros(n),
        vertical_acc_m_s2=np.ones(n), jet_force_n=np.zeros(n), flow_lps=np.zeros(n),
        n_clipped=np.array([0, 1, 0, 0, 2][:n] + [0] * max(0, n - 5)),
        actuator_force_n=force, base_force_n=force, stroke_m=stroke, stroke_rate_m_s=rate,
        tyre_force_n=six, road_height_m=six, pose_rad=np.zeros((n, 4)), reward=np.zeros(n))


def test_summarise_on_a_hand_made_trajectory() -> None:
    s = metrics.summarise(synthetic_trajectory())
    assert s["heave_p2p"] == pytest.approx(0.004)
    assert s["heave_max_abs"] == pytest.approx(0.002)
    # linspace(-2, 2, 5) mm = -2, -1, 0, 1, 2: RMS = sqrt(10/5) mm
    assert s["heave_rms"] == pytest.approx(math.sqrt(2.0) * 1e-3)
    assert s["pitch_rms"] == pytest.approx(0.001)
    assert s["roll_p2p"] == pytest.approx(0.0)
    assert s["force_peak"] == pytest.approx(2000.0)
    assert s["force_rms"] == pytest.approx(math.sqrt((1000.0**2 + 2000.0**2) / 6))
    assert s["power_mean"] == pytest.approx(100.0 + 200.0)
    assert s["stroke_max_abs"] == pytest.approx(0.02)
    assert s["n_clipped"] == 3.0
    assert s["duration"] == pytest.approx(0.04)
    assert set(s) == {m.key for m in metrics.METRICS}
    assert metrics.to_display("pitch_rms", s["pitch_rms"]) == pytest.approx(math.degrees(0.001))


def test_summarise_over_a_window_leaves_out_the_start() -> None:
    """With t_start_s the metrics use only the samples at or after it (t = 0.03, 0.04, 0.05 s:
    heave 0, 1, 2 mm)."""
    s = metrics.summarise(synthetic_trajectory(), t_start_s=0.03)
    assert s["heave_p2p"] == pytest.approx(0.002)
    assert s["heave_rms"] == pytest.approx(math.sqrt(5.0 / 3.0) * 1e-3)
    assert s["n_clipped"] == 2.0
    with pytest.raises(ValueError, match="no samples"):
        metrics.summarise(synthetic_trajectory(), t_start_s=1.0)
    with pytest.raises(ValueError, match="t_start_s"):
        metrics.summarise(synthetic_trajectory(), t_start_s=-1.0)


def test_trajectory_is_frozen_validated_and_copied() -> None:
    traj = synthetic_trajectory()
    assert traj.n_steps == 5 and traj.dt_s == pytest.approx(0.01)
    with pytest.raises(ValueError):
        traj.heave_m[0] = 1.0  # read-only
    with pytest.raises(ValueError, match="samples"):
        Trajectory(**{**traj.__dict__, "heave_m": np.zeros(4)})
    with pytest.raises(ValueError, match="shape"):
        Trajectory(**{**traj.__dict__, "stroke_m": np.zeros((5, 5))})


def _info(k: float, wheel_buf: np.ndarray) -> dict:
    info: dict = {key: k for key in SCALAR_KEYS}
    info.update({key: wheel_buf for key in WHEEL_KEYS})
    info["pose_rad"] = np.zeros(4)
    return info


def test_snapshot_copies_an_info_buffer_the_env_reuses() -> None:
    """An env that mutates one info buffer in place must still give a faithful record."""
    buf = np.zeros(6)
    snaps = []
    for k in range(3):
        buf[:] = k
        snaps.append(snapshot_info(_info(float(k), buf)))
    traj = Trajectory.from_infos(snaps, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(traj.stroke_m[:, 0], [0.0, 1.0, 2.0])
    bad = _info(0.0, buf)
    del bad["pose_rad"]
    with pytest.raises(KeyError, match="pose_rad"):
        snapshot_info(bad)


def test_zero_residual_policy_shapes() -> None:
    pol = ZeroResidualPolicy()
    a, s = pol.predict(np.ones(31))
    assert a.shape == (6,) and not a.any() and s is None
    a, _ = pol.predict(np.ones((4, 31)))
    assert a.shape == (4, 6)
    with pytest.raises(ValueError, match="action_dim"):
        ZeroResidualPolicy(0)


def test_paper_values_are_consistent_with_their_own_differences() -> None:
    """Printed differences = row differences (Table 5 roll two sides is the known 0.09, errata
    21); printed improvements = difference / reference to within rounding."""
    for q in ("heave", "pitch", "roll"):
        conv = paper_values.TABLE3_P2P[(q, "conventional")]
        integ = paper_values.TABLE3_P2P[(q, "madrc")]
        assert conv - integ == pytest.approx(paper_values.TABLE3_DIFFERENCE[q], abs=0.006)
    for (q, case), diff in paper_values.TABLE5_DIFFERENCE.items():
        p = paper_values.TABLE5_P2P[(q, case, "passive")]
        m = paper_values.TABLE5_P2P[(q, case, "madrc")]
        tol = 0.011 if (q, case) == ("roll", "two_sides") else 1e-9
        assert p - m == pytest.approx(diff, abs=tol)
    for (q, c), pct in paper_values.TABLE2_REDUCTION_PCT.items():
        ref = paper_values.TABLE2_RMS[(q, "passive")]
        got = metrics.percent_reduction(paper_values.TABLE2_RMS[(q, c)], ref)
        assert got == pytest.approx(pct, abs=0.7)  # printed from unrounded values
    assert len(paper_values.all_values()) > 30


def test_table_rendering_round_trip() -> None:
    t = report.Table("t", "Title", ("name", "value [mm]"), (("a", 1.23456), ("b", None)),
                     notes=("a note",))
    txt = report.to_text(t)
    assert "1.235" in txt and "a note" in txt
    md = report.to_markdown(t)
    assert "| a | 1.235 |" in md and "| b |  |" in md
    csv_text = report.to_csv(t)
    assert csv_text.splitlines() == ["name,value [mm]", "a,1.23456", "b,"]
    assert t.cell("value [mm]", name="a") == 1.23456
    with pytest.raises(ValueError, match="row 0"):
        report.Table("x", "X", ("a",), (("1", "2"),))
    assert report.jsonable({"x": np.float64("nan"), "y": (np.int64(2),)}) == {"x": None,
                                                                               "y": [2]}


@given(st.lists(st.floats(-1e3, 1e3).filter(lambda v: v == 0.0 or abs(v) > 1e-100),
                min_size=1, max_size=50))
def test_metric_inequalities_hold_for_any_signal(xs: list[float]) -> None:
    """For any signal: |mean| <= RMS <= max|x| (power means) and p2p <= 2·max|x| (values
    whose square would underflow are left out)."""
    x = np.asarray(xs)
    r, m = metrics.rms(x), metrics.max_abs(x)
    assert abs(x.mean()) <= r * (1 + 1e-12) + 1e-300
    assert r <= m * (1 + 1e-12) + 1e-300
    assert metrics.peak_to_peak(x) <= 2 * m * (1 + 1e-12) + 1e-300
