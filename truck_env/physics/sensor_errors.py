"""What is wrong with real sensors: noise, a constant bias, a delay and quantisation.

Every consumer of the measurement vector (Contract 1, :mod:`truck_env.physics.sensors`) — a base
controller at the plant rate, a user's controller, the observation — reads the same
*measured* value, made from the true one at every plant step by :func:`measure`::

    measured_k = Q(true_{k−d} + bias + noise_{k−d})

with ``noise`` Gaussian, drawn per plant step from the episode's generator, ``bias`` drawn once
per episode (Gaussian with std ``bias_std``), a delay of ``d = delay_steps`` plant steps, and
``Q`` rounding to the channel's resolution (``quantization``; 0 = none). Exact sensors
(:data:`IDEAL`) are the default: the paper's case.

:data:`REALISTIC` is a documented realistic set for this truck's instruments (Section 5 of the
paper: MTi-300 AHRS, PM95B pressure transmitters 0–40 MPa, < 0.25 % accuracy, 16-bit
acquisition); the values and where each comes from are in :data:`REALISTIC_SOURCES`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .sensors import MEAS_NAMES, MEAS_SCALE, N_MEAS
from .validation import _check_range, check_int

MAX_DELAY_STEPS = 1000
"""Largest measurement delay [plant steps] (1 s at the default 1 ms step)."""
MAX_ERROR_SCALES = 100.0
"""A noise or bias std or a resolution may be at most this many times the channel's
normalisation scale (``sensors.MEASUREMENTS``, e.g. 5 m for heave): errors beyond that swamp
the signal by orders of magnitude, and the bound keeps the float32 observation finite."""

PerChannel = tuple[float, ...] | None


def _per_channel(owner: str, name: str, value: Any) -> PerChannel:
    """31 non-negative SI numbers from None, 31 numbers or {measurement name: value}."""
    if value is None:
        return None
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(MEAS_NAMES))
        if unknown:
            raise ValueError(f"{owner}.{name}: unknown measurement(s) {unknown}; allowed: "
                             f"{list(MEAS_NAMES)}")
        raw = [value.get(n, 0.0) for n in MEAS_NAMES]
    elif isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise TypeError(f"{owner}.{name} must be None, {N_MEAS} numbers or a {{measurement "
                        f"name: value}} dict, got {type(value).__name__}")
    else:
        raw = list(value)
        if len(raw) != N_MEAS:
            raise ValueError(f"{owner}.{name} has {len(raw)} entries; exactly {N_MEAS} (one "
                             "per measurement, sensors.MEAS_NAMES) or a name->value dict")
    out = [_check_range(owner, f"{name}[{n}]", v, 0.0, MAX_ERROR_SCALES * scale)
           for n, v, scale in zip(MEAS_NAMES, raw, MEAS_SCALE.tolist(), strict=True)]
    return tuple(out) if any(out) else None


@dataclass(frozen=True)
class SensorErrors:
    """Imperfections of the measurement vector, per channel in SI units (see module doc)."""

    noise_std: PerChannel = None
    """Std of white Gaussian noise per plant-step sample, or None; each in
    [0, MAX_ERROR_SCALES × the channel's scale] (as ``bias_std`` and ``quantization``)."""
    bias_std: PerChannel = None
    """Std of the constant bias drawn once per episode, or None."""
    delay_steps: int = 0
    """Delay of every channel [plant steps], 0 … :data:`MAX_DELAY_STEPS`."""
    quantization: PerChannel = None
    """Resolution per channel (a reading is a whole multiple of it), 0 or None = none."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("noise_std", "bias_std", "quantization"):
            object.__setattr__(self, name, _per_channel(owner, name, getattr(self, name)))
        object.__setattr__(self, "delay_steps", check_int(owner, "delay_steps",
                                                          self.delay_steps, 0, MAX_DELAY_STEPS))

    @property
    def ideal(self) -> bool:
        """True for exact sensors (nothing to simulate)."""
        return (self.noise_std is None and self.bias_std is None and self.delay_steps == 0
                and self.quantization is None)

    def scaled(self, noise: float = 1.0, bias: float = 1.0,
               delay_steps: int | None = None) -> SensorErrors:
        """Noise and bias stds times factors, and optionally another delay."""
        def times(v: PerChannel, f: float) -> PerChannel:
            return None if v is None or f == 0.0 else tuple(f * x for x in v)

        return replace(self, noise_std=times(self.noise_std, noise),
                       bias_std=times(self.bias_std, bias),
                       delay_steps=self.delay_steps if delay_steps is None else delay_steps)

    @classmethod
    def from_any(cls, value: SensorErrors | Mapping[str, Any] | str | None) -> SensorErrors:
        """An instance, a dict of its fields (unknown keys raise), a preset name or None."""
        if value is None:
            return IDEAL
        if isinstance(value, cls):
            return value
        if isinstance(value, str):
            if value not in SENSOR_PRESETS:
                raise ValueError(f"sensors = {value!r}; allowed presets: "
                                 f"{tuple(SENSOR_PRESETS)}")
            return SENSOR_PRESETS[value]
        if isinstance(value, Mapping):
            allowed = ("noise_std", "bias_std", "delay_steps", "quantization")
            unknown = sorted(set(value) - set(allowed))
            if unknown:
                raise TypeError(f"sensors: unknown key(s) {unknown}; allowed: {list(allowed)}")
            return cls(**value)
        raise TypeError(f"sensors must be a SensorErrors, a dict of its fields, a preset name "
                        f"{tuple(SENSOR_PRESETS)} or None, got {type(value).__name__}")


def quantize(values: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Round each channel to a whole multiple of its resolution (0: unchanged)."""
    q = np.where(step > 0.0, step, 1.0)
    return np.where(step > 0.0, np.round(values / q) * q, values)


IDEAL = SensorErrors()
"""Exact sensors (the default; the paper's simulations)."""

_DEG = math.pi / 180.0
REALISTIC_SOURCES: dict[str, tuple[float, float, float, str]] = {
    # name: (noise std, bias std, resolution) [SI], where it comes from
    "heave": (5e-4, 1e-3, 0.0, "INS heave estimate (double-integrated acceleration fused "
              "with the strokes): assumption 0.5 mm noise, 1 mm offset"),
    "pitch": (0.01 * _DEG, 0.05 * _DEG, 0.0, "MTi-300 AHRS orientation output noise "
              "≈0.01°; 0.05° residual mounting/static offset after calibration (datasheet "
              "static accuracy 0.2°)"),
    "roll": (0.01 * _DEG, 0.05 * _DEG, 0.0, "as pitch"),
    "heave_rate": (2e-3, 1e-3, 0.0, "INS velocity estimate: assumption"),
    "pitch_rate": (0.1 * _DEG, 0.003 * _DEG, 0.0, "MTi-300 gyro noise density "
                   "0.01 °/s/√Hz over ≈100 Hz; in-run bias 10 °/h"),
    "roll_rate": (0.1 * _DEG, 0.003 * _DEG, 0.0, "as pitch_rate"),
    "vertical_acc": (0.01, 0.05, 0.0, "MTi-300 accelerometer 60 µg/√Hz over ≈300 Hz; "
                     "5 mg bias"),
    "stroke": (5e-5, 5e-4, 0.3 / 2**16, "linear position sensor 0.05 mm noise, 0.5 mm "
               "zero offset; 16-bit acquisition (ADT882, Section 5) over the 300 mm travel"),
    "stroke_rate": (5e-3, 0.0, 0.0, "differentiated and filtered stroke: 5 mm/s"),
    "actuator_force": (100.0, 370.0, 40e6 / 2**16 * 3.7e-3, "PM95B 0–40 MPa, < 0.25 % "
                       "(0.1 MPa) on a 3.7e-3 m² piston: 370 N offset, ≈100 N noise; "
                       "16-bit acquisition"),
    "jet_force": (10.0, 25.0, 0.0, "nozzle pressure 0–1.6 MPa transmitter, 0.25 % on "
                  "2·A_e: 25 N offset, 10 N noise"),
    "flow": (0.5, 0.5, 0.0, "flow meter ≈1 % of 60 L/s"),
    "pose": (0.05 * _DEG, 0.1 * _DEG, 0.01 * _DEG, "boom/monitor angle encoders: 0.05° "
             "noise, 0.1° offset, 0.01° resolution"),
}
"""Realistic sensor errors by instrument (noise std, bias std, resolution [SI], source)."""

_GROUP = {**{n: n for n in MEAS_NAMES},
          **{f"stroke_{i}": "stroke" for i in range(1, 7)},
          **{f"stroke_rate_{i}": "stroke_rate" for i in range(1, 7)},
          **{f"actuator_force_{i}": "actuator_force" for i in range(1, 7)},
          **{n: "pose" for n in ("luffing", "rotation", "jet_elevation", "jet_azimuth")}}


def _realistic(column: int) -> tuple[float, ...]:
    return tuple(REALISTIC_SOURCES[_GROUP[n]][column] for n in MEAS_NAMES)


REALISTIC = SensorErrors(noise_std=_realistic(0), bias_std=_realistic(1),
                         quantization=_realistic(2))
"""The documented realistic set (:data:`REALISTIC_SOURCES`), no delay."""

SENSOR_PRESETS: dict[str, SensorErrors] = {"ideal": IDEAL, "realistic": REALISTIC}
"""Names accepted by the env's ``sensors=`` kwarg."""

