"""Prescribed time signals: spray flow profiles and the operator's boom/monitor motions.

Each profile is a frozen dataclass, validated on construction, called on an array of times
``t_s`` [s] and returning the signal at those times. Random profiles are fully determined by
their ``seed``, so a profile sampled twice (or at another step size) gives the same signal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .spray import BoomPose
from .validation import _set_range, check_int

# ---------------------------------------------------------------------------------- flow [L/s]

MAX_FLOW_LPS = 500.0
"""Largest flow of a profile [L/s]: the biggest fire monitors deliver ~400 L/s."""
PERIOD_RANGE_S = (0.01, 1e4)
"""Allowed period of a periodic profile [s]."""
MAX_TIME_S = 1e5
"""Largest switching time, ramp duration or horizon of a profile [s] (~28 h)."""


@dataclass(frozen=True)
class ConstantFlow:
    """Constant flow [L/s]."""

    flow_lps: float = 60.0

    def __post_init__(self) -> None:
        _set_range(self, "flow_lps", 0.0, MAX_FLOW_LPS)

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
        _set_range(self, "max_flow_lps", 0.0, MAX_FLOW_LPS)
        _set_range(self, "period_s", *PERIOD_RANGE_S)
        _set_range(self, "phase_rad", -2 * math.pi, 2 * math.pi)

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
        _set_range(self, "max_flow_lps", 0.0, MAX_FLOW_LPS)
        _set_range(self, "on_s", 0.0, MAX_TIME_S)
        if not (isinstance(self.off_s, float) and self.off_s == math.inf):
            _set_range(self, "off_s", 0.0, MAX_TIME_S)
        if not self.off_s > self.on_s:
            raise ValueError(f"{owner}.off_s = {self.off_s!r} must be > on_s = {self.on_s!r}")
        _set_range(self, "ramp_s", 0.0, 60.0)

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
        _set_range(self, "max_flow_lps", 0.0, MAX_FLOW_LPS)
        _set_range(self, "mean_hold_s", 0.01, 1e4)
        _set_range(self, "ramp_s", 0.0, 60.0)
        _set_range(self, "horizon_s", 1e-3, MAX_TIME_S)  # ≤ 1e7 knots at the shortest hold
        check_int(owner, "seed", self.seed, 0, 2**63 - 1)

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


MAX_ANGLE_RAD = 4 * math.pi
"""Largest |angle| of an angle profile [rad] (two turns); :class:`PoseSchedule` narrows it
per degree of freedom."""


def _check_angle(obj: object, name: str) -> None:
    _set_range(obj, name, -MAX_ANGLE_RAD, MAX_ANGLE_RAD)


@dataclass(frozen=True)
class HoldAngle:
    """Angle held at ``value_rad``."""

    value_rad: float

    def __post_init__(self) -> None:
        _check_angle(self, "value_rad")

    @property
    def span_rad(self) -> tuple[float, float]:
        """(smallest, largest) angle over time [rad]."""
        return (self.value_rad, self.value_rad)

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
        for name in ("start_rad", "end_rad"):
            _check_angle(self, name)
        _set_range(self, "t0_s", -MAX_TIME_S, MAX_TIME_S)
        _set_range(self, "duration_s", 1e-3, MAX_TIME_S)

    @property
    def span_rad(self) -> tuple[float, float]:
        """(smallest, largest) angle over time [rad]."""
        return (min(self.start_rad, self.end_rad), max(self.start_rad, self.end_rad))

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
        _check_angle(self, "centre_rad")
        _set_range(self, "amplitude_rad", 0.0, math.pi)
        _set_range(self, "period_s", *PERIOD_RANGE_S)

    @property
    def span_rad(self) -> tuple[float, float]:
        """(smallest, largest) angle over time [rad]."""
        return (self.centre_rad - self.amplitude_rad, self.centre_rad + self.amplitude_rad)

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

    SPANS_RAD: ClassVar[dict[str, tuple[float, float]]] = {
        "luffing": (0.0, 0.5 * math.pi), "rotation": (-2 * math.pi, 2 * math.pi),
        "jet_elevation": (-0.5 * math.pi, 0.5 * math.pi),
        "jet_azimuth": (-2 * math.pi, 2 * math.pi),
    }
    """Where each angle may go over time [rad]: luffing 0–90°, jet elevation ±90° (as
    ``BoomParams``), slew and azimuth one turn either way."""

    def __post_init__(self) -> None:
        for name, (lo, hi) in self.SPANS_RAD.items():
            prof = getattr(self, name)
            if not isinstance(prof, HoldAngle | RampAngle | SweepAngle):
                raise TypeError(f"PoseSchedule.{name} must be a HoldAngle, RampAngle or "
                                f"SweepAngle, got {type(prof).__name__}")
            a, b = prof.span_rad
            slack = 1e-12  # degrees converted to radians may land an ulp outside
            if not (a >= lo - slack and b <= hi + slack):
                raise ValueError(f"PoseSchedule.{name} spans [{a!r}, {b!r}] rad; allowed "
                                 f"[{lo!r}, {hi!r}] rad")

    @classmethod
    def hold(cls, luffing_rad: float, rotation_rad: float, jet_elevation_rad: float,
             jet_azimuth_rad: float) -> PoseSchedule:
        return cls(HoldAngle(luffing_rad), HoldAngle(rotation_rad),
                   HoldAngle(jet_elevation_rad), HoldAngle(jet_azimuth_rad))

    def __call__(self, t_s: np.ndarray) -> BoomPose:
        return BoomPose(self.luffing(t_s), self.rotation(t_s), self.jet_elevation(t_s),
                        self.jet_azimuth(t_s))
