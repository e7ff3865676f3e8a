"""Prescribed time signals: spray flow profiles and the operator's boom/monitor motions.

Each profile is a frozen dataclass, validated on construction, called on an array of times
``t_s`` [s] and returning the signal at those times. Random profiles are fully determined by
their ``seed``, so a profile sampled twice (or at another step size) gives the same signal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import _check_positive, _check_range
from .spray import BoomPose

# ---------------------------------------------------------------------------------- flow [L/s]


@dataclass(frozen=True)
class ConstantFlow:
    """Constant flow [L/s]."""

    flow_lps: float = 60.0

    def __post_init__(self) -> None:
        _check_range(type(self).__name__, "flow_lps", self.flow_lps, 0.0, 500.0)

    @property
    def max_flow_lps(self) -> float:
        return self.flow_lps

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        return np.full(np.shape(t_s), float(self.flow_lps))


@dataclass(frozen=True)
class SinusoidalFlow:
    """The paper's flow (Fig. 5a): a sinusoid between 0 and ``max_flow_lps``.

    Q(t) = Q_max/2 · (1 − cos(2π t / period + phase)); starts at 0 for phase 0. The paper does
    not give the period; 4 s (2.5 cycles in the 10 s run) is our choice.
    """

    max_flow_lps: float = 120.0
    period_s: float = 4.0
    phase_rad: float = 0.0

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _check_range(owner, "max_flow_lps", self.max_flow_lps, 0.0, 500.0)
        _check_positive(owner, "period_s", self.period_s)
        _check_range(owner, "phase_rad", self.phase_rad, -2 * math.pi, 2 * math.pi)

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        t = np.asarray(t_s, dtype=float)
        return 0.5 * self.max_flow_lps * (1.0 - np.cos(2 * math.pi * t / self.period_s
                                                       + self.phase_rad))


@dataclass(frozen=True)
class StepFlow:
    """Pump switched on at ``on_s`` and off at ``off_s``, ramping linearly over ``ramp_s``."""

    max_flow_lps: float = 120.0
    on_s: float = 1.0
    off_s: float = math.inf
    ramp_s: float = 0.5

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _check_range(owner, "max_flow_lps", self.max_flow_lps, 0.0, 500.0)
        _check_range(owner, "on_s", self.on_s, 0.0, math.inf, hi_open=True)
        if not self.off_s > self.on_s:
            raise ValueError(f"{owner}.off_s = {self.off_s!r} must be > on_s = {self.on_s!r}")
        _check_range(owner, "ramp_s", self.ramp_s, 0.0, 60.0)

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        t = np.asarray(t_s, dtype=float)
        ramp = max(self.ramp_s, 1e-12)
        up = np.clip((t - self.on_s) / ramp, 0.0, 1.0)
        down = np.clip((t - self.off_s) / ramp, 0.0, 1.0) if math.isfinite(self.off_s) else 0.0
        return self.max_flow_lps * (up - down)


@dataclass(frozen=True)
class RandomFlow:
    """Seeded random flow: levels uniform in [0, max] held for exponential times, joined by
    linear pump ramps of ``ramp_s``. Deterministic in ``seed`` and independent of sampling."""

    max_flow_lps: float = 120.0
    mean_hold_s: float = 2.0
    ramp_s: float = 0.5
    seed: int = 0
    horizon_s: float = 600.0

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _check_range(owner, "max_flow_lps", self.max_flow_lps, 0.0, 500.0)
        _check_positive(owner, "mean_hold_s", self.mean_hold_s)
        _check_range(owner, "ramp_s", self.ramp_s, 0.0, 60.0)
        _check_positive(owner, "horizon_s", self.horizon_s)

    def _knots(self) -> tuple[np.ndarray, np.ndarray]:
        rng = np.random.default_rng(self.seed)
        times, values, t = [0.0], [float(rng.uniform(0, self.max_flow_lps))], 0.0
        while t < self.horizon_s:
            t += float(rng.exponential(self.mean_hold_s))
            level = float(rng.uniform(0, self.max_flow_lps))
            times += [t, t + self.ramp_s]
            values += [values[-1], level]
            t += self.ramp_s
        return np.asarray(times), np.asarray(values)

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        times, values = self._knots()
        return np.interp(np.asarray(t_s, dtype=float), times, values)


FlowProfile = ConstantFlow | SinusoidalFlow | StepFlow | RandomFlow

# ------------------------------------------------------------------------ boom angles [rad]


def _check_finite(owner: str, name: str, value: float) -> None:
    _check_range(owner, name, value, -math.inf, math.inf, lo_open=True, hi_open=True)


@dataclass(frozen=True)
class HoldAngle:
    """Angle held at ``value_rad``."""

    value_rad: float

    def __post_init__(self) -> None:
        _check_finite(type(self).__name__, "value_rad", self.value_rad)

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        return np.full(np.shape(t_s), float(self.value_rad))


@dataclass(frozen=True)
class RampAngle:
    """Linear move from ``start_rad`` to ``end_rad`` between ``t0_s`` and ``t0_s + duration_s``."""

    start_rad: float
    end_rad: float
    t0_s: float = 0.0
    duration_s: float = 5.0

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("start_rad", "end_rad", "t0_s"):
            _check_finite(owner, name, getattr(self, name))
        _check_positive(owner, "duration_s", self.duration_s)

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        frac = np.clip((np.asarray(t_s, dtype=float) - self.t0_s) / self.duration_s, 0.0, 1.0)
        return self.start_rad + (self.end_rad - self.start_rad) * frac


@dataclass(frozen=True)
class SweepAngle:
    """Back-and-forth sweep: ``centre ± amplitude`` with a smooth (sinusoidal) turn-around."""

    centre_rad: float
    amplitude_rad: float
    period_s: float = 8.0

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _check_finite(owner, "centre_rad", self.centre_rad)
        _check_range(owner, "amplitude_rad", self.amplitude_rad, 0.0, math.pi)
        _check_positive(owner, "period_s", self.period_s)

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        t = np.asarray(t_s, dtype=float)
        return self.centre_rad + self.amplitude_rad * np.sin(2 * math.pi * t / self.period_s)


AngleProfile = HoldAngle | RampAngle | SweepAngle


@dataclass(frozen=True)
class PoseSchedule:
    """The four prescribed DOFs (luffing δ, rotation γ, jet elevation α, jet azimuth β)."""

    luffing: AngleProfile
    rotation: AngleProfile
    jet_elevation: AngleProfile
    jet_azimuth: AngleProfile

    @classmethod
    def hold(cls, luffing_rad: float, rotation_rad: float, jet_elevation_rad: float,
             jet_azimuth_rad: float) -> PoseSchedule:
        return cls(HoldAngle(luffing_rad), HoldAngle(rotation_rad),
                   HoldAngle(jet_elevation_rad), HoldAngle(jet_azimuth_rad))

    def __call__(self, t_s: np.ndarray) -> BoomPose:
        return BoomPose(self.luffing(t_s), self.rotation(t_s), self.jet_elevation(t_s),
                        self.jet_azimuth(t_s))
