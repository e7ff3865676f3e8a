"""Pure metric functions on recorded arrays (SI in, SI out), and the per-rollout summary.

Every function takes plain arrays, so each can be checked against hand-computed numbers. The
attitude states are deviations from the static equilibrium under gravity (Contract 4), so RMS
and maximum are about that equilibrium; a jet's static offset is part of them, as in the paper.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .rollout import Trajectory


def _as_array(name: str, x: np.ndarray | list[float]) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.size == 0:
        raise ValueError(f"{name}: empty array; a metric needs at least one sample")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: array contains non-finite values")
    return a


def rms(x: np.ndarray | list[float], axis: int | None = None) -> np.ndarray | float:
    """Root mean square sqrt(mean(x²)) over ``axis`` (all samples if None), same unit as x."""
    a = _as_array("rms", x)
    return np.sqrt(np.mean(a * a, axis=axis))


def peak_to_peak(x: np.ndarray | list[float], axis: int | None = None) -> np.ndarray | float:
    """max(x) − min(x) over ``axis``, same unit as x."""
    a = _as_array("peak_to_peak", x)
    return np.max(a, axis=axis) - np.min(a, axis=axis)


def max_abs(x: np.ndarray | list[float], axis: int | None = None) -> np.ndarray | float:
    """max |x| over ``axis``, same unit as x."""
    return np.max(np.abs(_as_array("max_abs", x)), axis=axis)


def percent_change(value: float, reference: float) -> float:
    """100 · (value − reference) / reference [%]; negative means ``value`` is lower."""
    if not (math.isfinite(value) and math.isfinite(reference)):
        raise ValueError(f"percent_change: value={value!r}, reference={reference!r} must be finite")
    if reference == 0.0:
        raise ValueError("percent_change: reference = 0.0; a relative change needs a nonzero "
                         "reference")
    return 100.0 * (value - reference) / reference


def percent_reduction(value: float, reference: float) -> float:
    """The paper's "improvement": 100 · (reference − value) / reference [%]."""
    return -percent_change(value, reference)


def actuator_power_w(force_n: np.ndarray, stroke_rate_m_s: np.ndarray) -> np.ndarray:
    """Instantaneous actuator power Σ_i |U_i · ż_i| [W] per sample, from (T, 6) arrays.

    The absolute value counts power the servo must deliver whether it pushes or brakes, since a
    hydraulic actuator does not recover energy.
    """
    u = _as_array("actuator_power_w force_n", force_n)
    v = _as_array("actuator_power_w stroke_rate_m_s", stroke_rate_m_s)
    if u.shape != v.shape or u.ndim != 2:
        raise ValueError(f"actuator_power_w: force_n {u.shape} and stroke_rate_m_s {v.shape} "
                         "must be equal (T, n_actuators) arrays")
    return np.sum(np.abs(u * v), axis=1)


def attitude_cost(rms_values: Mapping[str, float], passive_rms: Mapping[str, float]) -> float:
    """Combined attitude cost Σ_q RMS_q / RMS_q,passive over heave, pitch and roll [-].

    Passive scores 3; the agents issue's bar is stated in this cost.
    """
    return float(sum(rms_values[q] / passive_rms[q] for q in ("heave", "pitch", "roll")))


@dataclass(frozen=True)
class MetricSpec:
    """A summary metric: its key, SI unit, display unit and SI -> display factor."""

    key: str
    si_unit: str
    display_unit: str
    factor: float
    label: str


M_TO_MM = 1e3
RAD_TO_DEG = 180.0 / math.pi
N_TO_KN = 1e-3
W_TO_KW = 1e-3

METRICS: tuple[MetricSpec, ...] = (
    *(MetricSpec(f"{q}_{stat}", su, du, f, f"{q} {stat.replace('_', ' ')}")
      for q, su, du, f in (("heave", "m", "mm", M_TO_MM), ("pitch", "rad", "deg", RAD_TO_DEG),
                           ("roll", "rad", "deg", RAD_TO_DEG))
      for stat in ("rms", "p2p", "max_abs")),
    MetricSpec("vertical_acc_rms", "m/s^2", "m/s^2", 1.0, "vertical acc. RMS"),
    MetricSpec("stroke_rms", "m", "mm", M_TO_MM, "stroke RMS"),
    MetricSpec("stroke_max_abs", "m", "mm", M_TO_MM, "stroke max"),
    MetricSpec("tyre_force_min", "N", "kN", N_TO_KN, "min tyre load"),
    MetricSpec("force_rms", "N", "kN", N_TO_KN, "force RMS"),
    MetricSpec("force_peak", "N", "kN", N_TO_KN, "force peak"),
    MetricSpec("power_mean", "W", "kW", W_TO_KW, "power mean"),
    MetricSpec("power_peak", "W", "kW", W_TO_KW, "power peak"),
    MetricSpec("n_clipped", "count", "count", 1.0, "clipped actions"),
    MetricSpec("duration", "s", "s", 1.0, "duration"),
)
"""Every metric that :func:`summarise` returns, in this order."""

METRIC_BY_KEY: dict[str, MetricSpec] = {m.key: m for m in METRICS}


def summarise(traj: Trajectory, t_start_s: float = 0.0) -> dict[str, float]:
    """All :data:`METRICS` of one rollout over the samples at ``time_s >= t_start_s``, in SI
    units (keys without unit, see ``METRICS``)."""
    if not (math.isfinite(t_start_s) and t_start_s >= 0.0):
        raise ValueError(f"summarise: t_start_s = {t_start_s!r} must be finite and >= 0 s")
    keep = traj.time_s >= t_start_s
    if not keep.any():
        raise ValueError(f"summarise: no samples at or after t_start_s = {t_start_s} s (the "
                         f"rollout ends at {traj.time_s[-1]} s)")
    if not keep.all():
        traj = traj.window(keep)
    out: dict[str, float] = {}
    for q, x in (("heave", traj.heave_m), ("pitch", traj.pitch_rad), ("roll", traj.roll_rad)):
        out[f"{q}_rms"] = float(rms(x))
        out[f"{q}_p2p"] = float(peak_to_peak(x))
        out[f"{q}_max_abs"] = float(max_abs(x))
    out["vertical_acc_rms"] = float(rms(traj.vertical_acc_m_s2))
    out["stroke_rms"] = float(rms(traj.stroke_m))
    out["stroke_max_abs"] = float(max_abs(traj.stroke_m))
    out["tyre_force_min"] = float(np.min(traj.tyre_force_n))
    out["force_rms"] = float(rms(traj.actuator_force_n))
    out["force_peak"] = float(max_abs(traj.actuator_force_n))
    power = actuator_power_w(traj.actuator_force_n, traj.stroke_rate_m_s)
    out["power_mean"] = float(np.mean(power))
    out["power_peak"] = float(np.max(power))
    out["n_clipped"] = float(np.sum(traj.n_clipped))
    out["duration"] = float(traj.time_s[-1] - traj.time_s[0])
    return out


def aggregate(summaries: list[dict[str, float]]) -> dict[str, dict[str, float]]:
    """Mean, sample standard deviation (ddof=1; 0 for one sample), min and max per metric."""
    if not summaries:
        raise ValueError("aggregate: no summaries")
    keys = summaries[0].keys()
    out: dict[str, dict[str, float]] = {}
    for k in keys:
        v = np.array([s[k] for s in summaries], dtype=float)
        out[k] = {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
                  "min": float(v.min()), "max": float(v.max()), "n": float(v.size)}
    return out


def to_display(key: str, value_si: float) -> float:
    """Convert a :func:`summarise` value to its display unit (mm, deg, kN, kW)."""
    return value_si * METRIC_BY_KEY[key].factor
