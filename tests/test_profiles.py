"""Prescribed signals: flow profiles [L/s] and boom/monitor angle schedules (profiles.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from truck_env.physics.profiles import (
    ConstantFlow,
    HoldAngle,
    PoseSchedule,
    RampAngle,
    RandomFlow,
    SinusoidalFlow,
    StepFlow,
    SweepAngle,
)
from truck_env.physics.spray import BoomPose

T = np.linspace(0.0, 20.0, 20_001)  # [s], 1 ms grid


def test_constant_flow() -> None:
    f = ConstantFlow(45.0)
    assert f.max_flow_lps == 45.0
    np.testing.assert_array_equal(f(T[:7]), 45.0)
    assert f(np.zeros((2, 3))).shape == (2, 3)


def test_sinusoidal_flow_spans_zero_to_max_with_its_period() -> None:
    """Paper Fig. 5a: Q = Q_max/2 (1 − cos(2πt/P)); 0 at t = 0, Q_max at P/2, period P."""
    f = SinusoidalFlow(max_flow_lps=120.0, period_s=4.0)
    y = f(T)
    assert y.min() == pytest.approx(0.0, abs=1e-9) and y.max() == pytest.approx(120.0)
    assert f(np.array([0.0]))[0] == pytest.approx(0.0, abs=1e-12)
    assert f(np.array([2.0]))[0] == pytest.approx(120.0)
    np.testing.assert_allclose(f(T[:4000] + 4.0), y[:4000], atol=1e-9)
    assert np.mean(y[:16_000]) == pytest.approx(60.0, abs=1e-2)  # 4 whole periods
    shifted = SinusoidalFlow(120.0, 4.0, phase_rad=math.pi)
    assert shifted(np.array([0.0]))[0] == pytest.approx(120.0)


def test_step_flow_ramps_linearly_on_and_off() -> None:
    """Pump on at on_s, linear ramp over ramp_s to Q_max, off at off_s with the same ramp."""
    f = StepFlow(max_flow_lps=100.0, on_s=1.0, off_s=5.0, ramp_s=0.5)
    t = np.array([0.0, 0.99, 1.0, 1.25, 1.5, 3.0, 5.0, 5.25, 5.5, 9.0])
    np.testing.assert_allclose(f(t), [0, 0, 0, 50, 100, 100, 100, 50, 0, 0], atol=1e-9)
    slope = np.diff(f(T)) / np.diff(T)
    assert np.abs(slope).max() == pytest.approx(100.0 / 0.5, rel=1e-6)
    instant = StepFlow(max_flow_lps=80.0, on_s=2.0, ramp_s=0.0)  # off_s = inf: stays on
    np.testing.assert_allclose(instant(np.array([1.999, 2.0 + 1e-9, 1e6])), [0, 80, 80])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.0, 2.0), st.floats(0.2, 5.0))
def test_random_flow_is_seeded_deterministic_bounded(seed: int, ramp: float, hold: float) -> None:
    """Seeded: the same seed gives the same signal whatever the sampling grid; the signal stays
    in [0, Q_max] and changes no faster than a full-range pump ramp Q_max/ramp_s."""
    f = RandomFlow(max_flow_lps=120.0, mean_hold_s=hold, ramp_s=ramp, seed=seed, horizon_s=30.0)
    y = f(T)
    np.testing.assert_array_equal(y, RandomFlow(120.0, hold, ramp, seed, 30.0)(T))
    np.testing.assert_array_equal(y[::10], f(T[::10]))  # coarse grid = subsample of fine
    assert y.min() >= 0.0 and y.max() <= 120.0
    if ramp > 0.01:
        assert np.abs(np.diff(y) / np.diff(T)).max() <= 120.0 / ramp * (1 + 1e-9)


def test_random_flow_seeds_differ_and_signal_varies() -> None:
    a, b = RandomFlow(seed=1)(T), RandomFlow(seed=2)(T)
    assert np.abs(a - b).max() > 10.0
    assert a.max() - a.min() > 30.0  # several levels within 20 s at a 2 s mean hold


@pytest.mark.parametrize(("cls", "kwargs", "field"), [
    (ConstantFlow, {"flow_lps": -1.0}, "flow_lps"),
    (SinusoidalFlow, {"max_flow_lps": 600.0}, "max_flow_lps"),
    (SinusoidalFlow, {"period_s": 0.0}, "period_s"),
    (SinusoidalFlow, {"phase_rad": 7.0}, "phase_rad"),
    (StepFlow, {"max_flow_lps": -5.0}, "max_flow_lps"),
    (StepFlow, {"ramp_s": -0.1}, "ramp_s"),
    (StepFlow, {"ramp_s": 61.0}, "ramp_s"),
    (StepFlow, {"on_s": math.inf}, "on_s"),
    (StepFlow, {"on_s": 3.0, "off_s": 2.0}, "off_s"),
    (RandomFlow, {"max_flow_lps": math.nan}, "max_flow_lps"),
    (RandomFlow, {"ramp_s": -1.0}, "ramp_s"),
    (RandomFlow, {"mean_hold_s": 0.0}, "mean_hold_s"),
    (RandomFlow, {"horizon_s": -1.0}, "horizon_s"),
    (HoldAngle, {"value_rad": math.nan}, "value_rad"),
    (RampAngle, {"start_rad": math.nan, "end_rad": 1.0}, "start_rad"),
    (RampAngle, {"start_rad": 0.0, "end_rad": math.inf}, "end_rad"),
    (RampAngle, {"start_rad": 0.0, "end_rad": 1.0, "t0_s": math.nan}, "t0_s"),
    (RampAngle, {"start_rad": 0.0, "end_rad": 1.0, "duration_s": 0.0}, "duration_s"),
    (SweepAngle, {"centre_rad": 0.0, "amplitude_rad": 4.0}, "amplitude_rad"),
    (SweepAngle, {"centre_rad": math.nan, "amplitude_rad": 1.0}, "centre_rad"),
    (SweepAngle, {"centre_rad": 0.0, "amplitude_rad": 1.0, "period_s": -8.0}, "period_s"),
])
def test_profile_validation_names_the_field(cls, kwargs, field: str) -> None:
    with pytest.raises(ValueError, match=rf"{cls.__name__}\.{field} = "):
        cls(**kwargs)


def test_angle_schedules() -> None:
    """Hold is constant; a ramp moves linearly and holds its end values; a sweep oscillates
    centre ± amplitude with its period."""
    np.testing.assert_array_equal(HoldAngle(0.3)(T[:5]), 0.3)
    ramp = RampAngle(start_rad=0.2, end_rad=1.2, t0_s=1.0, duration_s=2.0)
    np.testing.assert_allclose(ramp(np.array([0.0, 1.0, 2.0, 3.0, 10.0])),
                               [0.2, 0.2, 0.7, 1.2, 1.2])
    sweep = SweepAngle(centre_rad=0.1, amplitude_rad=0.5, period_s=8.0)
    y = sweep(T)
    assert y.max() == pytest.approx(0.6) and y.min() == pytest.approx(-0.4)
    np.testing.assert_allclose(sweep(T[:8000] + 8.0), y[:8000], atol=1e-12)
    assert sweep(np.array([0.0]))[0] == pytest.approx(0.1)


def test_pose_schedule_returns_boom_pose() -> None:
    """The four prescribed DOFs (errata 17) evaluated together as a BoomPose of arrays."""
    sched = PoseSchedule(RampAngle(1.0, 1.4, 0.0, 4.0), SweepAngle(0.0, 0.5, 8.0),
                         HoldAngle(0.35), HoldAngle(0.8))
    t = np.array([0.0, 2.0, 4.0])
    pose = sched(t)
    assert isinstance(pose, BoomPose)
    np.testing.assert_allclose(pose.luffing_rad, [1.0, 1.2, 1.4])
    np.testing.assert_allclose(pose.rotation_rad, [0.0, 0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(pose.jet_elevation_rad, 0.35)
    np.testing.assert_allclose(pose.jet_azimuth_rad, 0.8)
    held = PoseSchedule.hold(1.48, 0.0, 0.35, 0.79)(t)
    np.testing.assert_allclose(held.luffing_rad, 1.48)
    assert np.shape(held.jet_azimuth_rad) == t.shape
