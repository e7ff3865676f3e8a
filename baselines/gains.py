"""Tuning of every baseline controller: one frozen, validated dataclass per controller family.

Channels are always (heave, pitch, roll) with units (m, rad, rad). Per-channel fields accept a
scalar (used for all three channels) or three numbers. The raw gains of the paper (β_1..β_3 of
eq 33, β_1, β_2 of eq 35) are derived properties, so that the tuning is expressed in
bandwidths, which is how the nominal values were chosen (``experiments/tune_baselines.py``).

Nominal ADRC-family bandwidths: **fitted to the paper** (``truck_env.physics.calibration.PAPER``,
``python -m experiments.calibrate``): the control-law bandwidth ω_c per channel on Table 2's
ADRC column, the observer at ω_o = 6 ω_c, shared by ADRC and MADRC as in the paper. They are
far lower than a tuning for performance gives; the project's earlier tuning (below) is
:data:`TUNED_ADRC_BANDWIDTHS`, reachable as controller kwargs.

How the tuned values were chosen (``python -m experiments.tune_baselines``: sweep on the
paper's random-road case as assumed before the calibration, Table 1 truck, 1 ms step):
* ω_c = 10 rad/s, ω_o = 60 rad/s (all channels): the lowest mean RMS relative to passive
  among the designs whose linearised closed loop has least damping ≥ 0.1, whose peak
  desired force stays below the 25 kN actuator limit and with ω_o ≥ 3 ω_c (the usual LADRC
  rule, Gao 2003). ω_c is ~2× the body modes (5–9 rad/s). The least-damped poles
  (ζ ≈ 0.105 at 35 rad/s) are the wheel-hop modes: cancelling the suspension forces as a
  body disturbance also removes the damper's action on the wheels, so a faster observer
  isolates the body better and damps the wheels less.
* fal exponents and zones (not swept, not fitted): the ESO's δ = 0.2 mm / 0.2 mrad is ~10× the
  observer error seen on the road cases (≈10–30 µm), so the ESO is linear in normal driving
  and the fal's lower large-error gain acts on transients only (episode start at the static
  jet offset, pump steps); the control law's position zones δ_1 = 5 mm (heave) and 1 mrad
  (pitch, roll) with α_1 = 0.75 soften the levelling of a large offset; the rate term is
  linear (α_2 = 1).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from truck_env.physics.calibration import PAPER
from truck_env.physics.validation import check_real

N_CHANNELS = 3
FAL_DELTA_RANGE = (1e-6, 10.0)
"""Allowed fal zone half-width δ [m, rad, m/s, rad/s] (toward zero the zone's slope
δ^(α−1) of eq 34 grows without bound for α < 1)."""
CHANNEL_NAMES = ("heave", "pitch", "roll")
CHANNEL_UNITS = ("m", "rad", "rad")


TUNED_ADRC_BANDWIDTHS: dict[str, tuple[float, float, float]] = {
    "controller_bandwidth_rad_s": (10.0, 10.0, 10.0),
    "observer_bandwidth_rad_s": (60.0, 60.0, 60.0),
}
"""The project's performance tuning of the ADRC family before the calibration (module
docstring): pass as ``controller_kwargs`` / ``**gains`` to get it."""


def _three(owner: str, name: str, value: Any, lo: float, hi: float
           ) -> tuple[float, float, float]:
    """A real number or 3 of them (heave, pitch, roll), each in [lo, hi]; a 3-tuple of
    floats (TypeError / ValueError naming ``owner.name[channel]``)."""
    if isinstance(value, bool | int | float | np.integer | np.floating) or value is None \
            or isinstance(value, str | bytes | complex):
        value = (value,) * N_CHANNELS
    elif not isinstance(value, tuple | list | np.ndarray):
        raise TypeError(f"{owner}.{name} must be a number or {N_CHANNELS} numbers "
                        f"(heave, pitch, roll), got {value!r}")
    vals = list(value)
    if len(vals) != N_CHANNELS:
        raise ValueError(f"{owner}.{name} has {len(vals)} entries; {N_CHANNELS} required "
                         "(heave, pitch, roll)")
    return tuple(check_real(owner, f"{name}[{ch}]", v, lo, hi)  # type: ignore[return-value]
                 for ch, v in zip(CHANNEL_NAMES, vals, strict=True))


def _scalar(owner: str, name: str, value: Any, lo: float, hi: float,
            lo_open: bool = True) -> float:
    """A real number in (lo, hi] (``lo_open=False``: [lo, hi]), named ``owner.name``."""
    return check_real(owner, name, value, lo, hi, lo_open=lo_open)


class _Gains:
    """Common helpers: validated replacement from keyword overrides."""

    @classmethod
    def from_overrides(cls, **overrides: Any) -> Any:
        names = [f.name for f in fields(cls)]  # type: ignore[arg-type]
        unknown = sorted(set(overrides) - set(names))
        if unknown:
            raise TypeError(f"{cls.__name__} has no gain(s) {unknown}; allowed: {names}")
        return cls(**overrides)


@dataclass(frozen=True)
class PassiveGains(_Gains):
    """The passive suspension has nothing to tune (zero actuator force)."""


@dataclass(frozen=True)
class LinearADRCGains(_Gains):
    """Linear ADRC by bandwidth parameterisation (Gao 2003), per channel.

    ESO (eq 33 with fal linear): β_1 = 3ω_o, β_2 = 3ω_o², β_3 = ω_o³ (triple pole at −ω_o).
    Control law (eq 35 with fal linear): k_p = ω_c², k_d = 2ζ_c ω_c.
    """

    observer_bandwidth_rad_s: tuple[float, ...] = PAPER.observer_bandwidth_rad_s
    """ω_o per channel [rad/s] (default: fitted to the paper, truck_env.physics.calibration)."""
    controller_bandwidth_rad_s: tuple[float, ...] = PAPER.controller_bandwidth_rad_s
    """ω_c per channel [rad/s] (default: fitted to the paper, truck_env.physics.calibration)."""
    controller_damping: tuple[float, ...] = (1.0, 1.0, 1.0)
    """ζ_c per channel [-] (1 = critically damped closed loop of the ideal double integrator)."""

    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "observer_bandwidth_rad_s": (0.01, 1e4), "controller_bandwidth_rad_s": (0.01, 1e4),
        "controller_damping": (0.01, 10.0)}
    """Allowed range per channel: bandwidths from a 100 s time constant (beyond an episode)
    to 10⁴ rad/s (the Euler observer is unstable above ≈1.5/dt_s, checked at construction);
    damping 0.01–10."""

    def __post_init__(self) -> None:
        o = type(self).__name__
        for name, (lo, hi) in self.RANGES.items():
            object.__setattr__(self, name, _three(o, name, getattr(self, name), lo, hi))

    # Paper-form gains (the ones eqs 33, 35 print), derived in the fal linear zone.
    @property
    def beta1(self) -> np.ndarray:
        """β_i1 of eq 33 [1/s]."""
        return 3.0 * np.asarray(self.observer_bandwidth_rad_s)

    @property
    def beta2(self) -> np.ndarray:
        """β_i2 of eq 33 [1/s²] (linear fal)."""
        return 3.0 * np.asarray(self.observer_bandwidth_rad_s) ** 2

    @property
    def beta3(self) -> np.ndarray:
        """β_i3 of eq 33 [1/s³] (linear fal)."""
        return np.asarray(self.observer_bandwidth_rad_s) ** 3

    @property
    def kp(self) -> np.ndarray:
        """Position gain of eq 35 [1/s²]."""
        return np.asarray(self.controller_bandwidth_rad_s) ** 2

    @property
    def kd(self) -> np.ndarray:
        """Rate gain of eq 35 [1/s]."""
        return 2.0 * np.asarray(self.controller_damping) * np.asarray(
            self.controller_bandwidth_rad_s)


@dataclass(frozen=True)
class NonlinearADRCGains(LinearADRCGains):
    """Nonlinear ADRC (Han's ESO and NLSEF with fal, eqs 33–35, errata 18–19), per channel.

    The fal gains are matched to the linear design inside each fal's linear zone: a fal of
    exponent τ and half-width δ has slope δ^(τ−1) there, so the paper's gain is the linear gain
    times δ^(1−τ). Inside the zone the controller *is* the LADRC of the same bandwidths;
    outside, the fal's sub-linear growth lowers the gain on large errors (less peaking).
    """

    eso_fal_exponent: float = 0.5
    """τ of the ESO's fal (eq 33) [-], in (0, 1]."""
    eso_fal_delta: tuple[float, ...] = (2e-4, 2e-4, 2e-4)
    """δ of the ESO's fal: linear-zone half-width of the output error [m, rad, rad]."""
    position_fal_exponent: float = 0.75
    """α_1 of the control law's position fal (eq 35) [-], in (0, 1]."""
    position_fal_delta: tuple[float, ...] = (5e-3, 1e-3, 1e-3)
    """δ_1 of the position fal [m, rad, rad] (errata 19: its own threshold)."""
    rate_fal_exponent: float = 1.0
    """α_2 of the control law's rate fal (eq 35) [-], in (0, 2]."""
    rate_fal_delta: tuple[float, ...] = (1e-2, 1e-2, 1e-2)
    """δ_2 of the rate fal [m/s, rad/s, rad/s]."""

    EXPONENT_RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "eso_fal_exponent": (0.01, 1.0), "position_fal_exponent": (0.01, 1.0),
        "rate_fal_exponent": (0.01, 2.0)}
    """Allowed fal exponents [-] (0 would make fal a sign function)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        o = type(self).__name__
        for name, (lo, hi) in self.EXPONENT_RANGES.items():
            object.__setattr__(self, name, _scalar(o, name, getattr(self, name), lo, hi,
                                                   lo_open=False))
        for name in ("eso_fal_delta", "position_fal_delta", "rate_fal_delta"):
            object.__setattr__(self, name, _three(o, name, getattr(self, name),
                                                  *FAL_DELTA_RANGE))

    @staticmethod
    def _zone_scale(exponent: float, delta: tuple[float, ...]) -> np.ndarray:
        """δ^(1−τ): turns a linear gain into the fal gain with the same slope in the zone."""
        return np.asarray(delta) ** (1.0 - exponent)

    @property
    def beta2(self) -> np.ndarray:
        """β_i2 of eq 33 [1/s² · (unit)^(1−τ)]."""
        return super().beta2 * self._zone_scale(self.eso_fal_exponent, self.eso_fal_delta)

    @property
    def beta3(self) -> np.ndarray:
        """β_i3 of eq 33 [1/s³ · (unit)^(1−τ)]."""
        return super().beta3 * self._zone_scale(self.eso_fal_exponent, self.eso_fal_delta)

    @property
    def kp(self) -> np.ndarray:
        """β_1 of eq 35 [1/s² · (unit)^(1−α_1)]."""
        return super().kp * self._zone_scale(self.position_fal_exponent,
                                             self.position_fal_delta)

    @property
    def kd(self) -> np.ndarray:
        """β_2 of eq 35 [1/s · (unit/s)^(1−α_2)]."""
        return super().kd * self._zone_scale(self.rate_fal_exponent, self.rate_fal_delta)


@dataclass(frozen=True)
class LQRGains(_Gains):
    """LQR with integral action on heave/pitch/roll; weights by Bryson's rule.

    Q = diag(1/scale²) on [body attitude, wheel displacements, body rates, wheel rates,
    attitude integrals], R = I/force_scale². A scale is the largest acceptable excursion.
    Nominal values: the sweep of the tune script (same rule as the ADRC: lowest mean RMS
    relative to passive with least damping ≥ 0.1 and peak force < 25 kN on the random-road
    case; ≈17 kN, ζ_min ≈ 0.37); tighter scales lower the RMS further but saturate.
    """

    attitude_scale: tuple[float, ...] = (2e-3, 2e-3, 2e-3)
    """Acceptable heave [m], pitch [rad], roll [rad]."""
    rate_scale: tuple[float, ...] = (2e-2, 2e-2, 2e-2)
    """Acceptable heave rate [m/s], pitch and roll rate [rad/s]."""
    integral_scale: tuple[float, ...] = (2e-4, 2e-4, 2e-4)
    """Acceptable integrated attitude error [m·s, rad·s, rad·s] (sets the integral action)."""
    wheel_scale_m: float = 0.05
    """Acceptable wheel displacement [m]."""
    wheel_rate_scale_m_s: float = 1.0
    """Acceptable wheel speed [m/s]."""
    force_scale_n: float = 10_000.0
    """Acceptable actuator force [N] (the env's limit is 25 kN)."""
    anti_windup_limit_n: float = 25_000.0
    """Integration holds while any desired force exceeds this [N] (the env's actuator limit;
    a very large value disables the anti-windup)."""

    THREE_RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "attitude_scale": (1e-6, 1.0), "rate_scale": (1e-5, 10.0),
        "integral_scale": (1e-7, 1.0)}
    """Allowed scales per channel [m or rad, /s, ·s]: 1 µm … 1 m of heave (1 µrad … 1 rad)."""
    SCALAR_RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "wheel_scale_m": (1e-4, 10.0), "wheel_rate_scale_m_s": (1e-3, 100.0),
        "force_scale_n": (1.0, 1e7), "anti_windup_limit_n": (1.0, 1e12)}
    """Allowed scalar scales [m, m/s, N, N]."""

    def __post_init__(self) -> None:
        o = type(self).__name__
        for name, (lo, hi) in self.THREE_RANGES.items():
            object.__setattr__(self, name, _three(o, name, getattr(self, name), lo, hi))
        for name, (lo, hi) in self.SCALAR_RANGES.items():
            object.__setattr__(self, name, _scalar(o, name, getattr(self, name), lo, hi,
                                                   lo_open=False))
