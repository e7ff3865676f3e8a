"""The robustness suite's conditions: named, documented sets of env kwargs (issue 10.2).

Each :class:`Condition` changes the Table 2 case (``paper_random`` with the calibrated values)
in one respect — or all of them at once — through the env's public kwargs only, so that a user
can rebuild any cell with ``gymnasium.make("FireTruckAttitude-v0", **condition.env_kwargs,
scenario_kwargs=condition.scenario_kwargs)``. ``plant_known`` says whether the plant and the
sensors are the nominal ones the model-based controllers are designed for (the clairvoyant
bound, which reads each episode's own plant, applies more widely: wherever there is no lag and
the sensors are exact, ``experiments.robustness_oracle.oracle_applies``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from truck_env.episodes import DomainRandomization
from truck_env.physics.calibration import PAPER

DR_FIELDS = tuple(f for f in DomainRandomization.__dataclass_fields__)


def only(**ranges: Any) -> dict[str, Any]:
    """A randomisation that draws only the given fields (every other one None)."""
    unknown = sorted(set(ranges) - set(DR_FIELDS))
    if unknown:
        raise TypeError(f"only(): unknown randomisation field(s) {unknown}; allowed: "
                        f"{list(DR_FIELDS)}")
    return {name: ranges.get(name) for name in DR_FIELDS if name not in ("road_kind",)}


OFF_POSE = {"luffing_deg": (70.0, 70.0), "rotation_deg": (30.0, 30.0),
            "jet_azimuth_deg": (0.0, 0.0)}
"""An off-nominal boom and monitor pose: luffing 70° (Table 1: 85°), slewed 30°, the jet
straight sideways in the boom frame (β = 0°, Table 1: 45°)."""
DELAY_5_MS = 5
"""Measurement delay [plant steps] at the 1 ms plant step."""


@dataclass(frozen=True)
class Condition:
    """One column of the suite: what changes, as env kwargs and scenario kwargs."""

    name: str
    label: str
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    scenario_kwargs: Mapping[str, Any] = field(default_factory=dict)
    plant_known: bool = True
    """False where the plant or the sensors differ from the nominal design point (lag, mass,
    sensor errors, randomisation)."""
    note: str = ""


def _conditions() -> tuple[Condition, ...]:
    q0 = PAPER.max_flow_lps
    lag = [Condition(f"lag_{ms}ms", f"lag {ms} ms", {"actuator_lag_s": ms / 1000.0},
                     plant_known=False, note="first-order servo lag of every strut")
           for ms in (5, 10, 20, 40)]
    return (
        Condition("nominal", "nominal", note="Table 2 case: exact sensors, ideal actuators"),
        *lag,
        Condition("noise", "noise", {"sensors": {"noise_std": "realistic"}},
                  plant_known=False,
                  note="sensor noise at the realistic level (truck_env.physics.sensor_errors)"),
        Condition("noise_3x", "noise x3", {"sensors": {"noise_std": "realistic x3"}},
                  plant_known=False, note="three times the realistic sensor noise"),
        Condition("bias", "bias", {"sensors": {"bias_std": "realistic"}}, plant_known=False,
                  note="a constant realistic offset per channel, drawn per episode"),
        Condition("delay_5ms", "delay 5 ms", {"sensors": {"delay_steps": DELAY_5_MS}},
                  plant_known=False, note="every measurement 5 plant steps late"),
        Condition("mass_-10", "mass -10%",
                  {"randomization": only(sprung_mass_scale=(0.9, 0.9))}, plant_known=False,
                  note="sprung mass and inertias x0.9 (controllers keep the nominal design)"),
        Condition("mass_+10", "mass +10%",
                  {"randomization": only(sprung_mass_scale=(1.1, 1.1))}, plant_known=False,
                  note="sprung mass and inertias x1.1"),
        Condition("pose", "boom pose", {"randomization": only(**OFF_POSE)},
                  note="luffing 70°, slew 30°, jet azimuth 0°"),
        Condition("flow_x0.5", "flow x0.5", scenario_kwargs={"max_flow_lps": 0.5 * q0}),
        Condition("flow_x1.5", "flow x1.5", scenario_kwargs={"max_flow_lps": 1.5 * q0}),
        Condition("speed_5", "5 km/h", scenario_kwargs={"speed_kmh": 5.0}),
        Condition("speed_20", "20 km/h", scenario_kwargs={"speed_kmh": 20.0}),
        *(Condition(f"iso_{c}", f"ISO {c}", scenario_kwargs={"road_class": c},
                    note=f"white-noise road of ISO 8608 class {c}") for c in "BCD"),
        Condition("full_dr", "full DR", {"randomization": {}}, plant_known=False,
                  note="the env's default domain randomisation (speed, road class A-C, "
                       "flow, pose, mass)"),
        Condition("everything", "everything",
                  {"randomization": {}, "actuator_lag_s": 0.02,
                   "sensors": {"noise_std": "realistic", "bias_std": "realistic",
                               "quantization": "realistic", "delay_steps": DELAY_5_MS}},
                  plant_known=False,
                  note="full DR + 20 ms lag + realistic noise, bias, quantisation + 5 ms delay"),
    )


def resolve_sensors(spec: Mapping[str, Any]) -> dict[str, Any]:
    """Sensor kwargs with the names "realistic" / "realistic x3" replaced by the preset's
    per-channel values (kept as names in the condition so the tables read well)."""
    from truck_env.physics.sensor_errors import REALISTIC

    out: dict[str, Any] = {}
    for key, value in spec.items():
        if isinstance(value, str):
            factor = 3.0 if value == "realistic x3" else 1.0
            if value not in ("realistic", "realistic x3"):
                raise ValueError(f"condition sensors.{key} = {value!r}; allowed: "
                                 "'realistic', 'realistic x3' or values")
            out[key] = tuple(factor * v for v in getattr(REALISTIC, key))
        else:
            out[key] = value
    return out


def env_kwargs_of(cond: Condition) -> dict[str, Any]:
    """The condition's env kwargs ready for ``gymnasium.make``."""
    kw = dict(cond.env_kwargs)
    if "sensors" in kw:
        kw["sensors"] = resolve_sensors(kw["sensors"])
    return kw


CONDITIONS: dict[str, Condition] = {c.name: c for c in _conditions()}
"""Every condition of the suite by name, in table order."""
QUICK_CONDITIONS = ("nominal", "lag_20ms", "noise")
"""A tiny grid for tests and ``--quick``."""
