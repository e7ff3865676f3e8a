"""The catalogue of fuzz cases over the env's inputs (issue 13; run by ``fuzz_env.py``).

Each case changes ONE input of an otherwise valid setup: a make keyword argument, a field of a
dict-valued one (reward weights, termination, randomisation, sensors, truck parameters), a
scenario factory's argument (at make time and as a reset option), a reset option, a vector
env argument, a controller gain, an action, or the output of a user's base controller
(Contract 2), with one of the values of :data:`VALUES` (or a shaped action / controller
output). :func:`wrong_kind` says which values a parameter must refuse even if it runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

SHORT_S = 0.05
"""Episode length of the base setups [s]: 5 control steps, enough for fuzz_env.N_STEPS."""


# -------------------------------------------------------------------------- the values


def _values() -> dict[str, Callable[[], Any]]:
    """Value label -> factory (fresh objects per case)."""
    return {
        "nan": lambda: math.nan, "inf": lambda: math.inf, "-inf": lambda: -math.inf,
        "tiny": lambda: 1e-300, "huge": lambda: 1e308, "-huge": lambda: -1e308,
        "neg": lambda: -1.0, "zero": lambda: 0.0, "one": lambda: 1.0, "half": lambda: 0.5,
        "mid": lambda: 3.0, "big": lambda: 1e6, "int": lambda: 2, "bigint": lambda: 10**7,
        "np_float": lambda: np.float64(0.02), "true": lambda: True, "false": lambda: False,
        "str_num": lambda: "0.5", "str": lambda: "abc", "none": lambda: None,
        "list": lambda: [], "dict": lambda: {}, "complex": lambda: 1 + 1j,
        "object": lambda: object(), "pair": lambda: (0.1, 0.2),
    }


VALUES = _values()
NUMERIC_BAD_KIND = ("true", "false", "str_num", "str", "complex", "object", "list", "dict",
                    "pair")
"""Labels of values that are not a real number: accepting one for a number is ``silent``."""


# --------------------------------------------------------------------------- the cases


@dataclass(frozen=True)
class Case:
    """One fuzz case: ``kind`` says where ``value`` goes; ``name`` is the parameter that an
    error must name; ``kind_of`` is the parameter's kind ("num", "int", "bool", "any")."""

    kind: str
    name: str
    label: str
    kind_of: str = "num"
    path: tuple[str, ...] = ()
    base: tuple[tuple[str, Any], ...] = ()
    extra: tuple[tuple[str, Any], ...] = field(default=())

    @property
    def value(self) -> Any:
        return VALUES[self.label]()


BASE_PLAIN = (("scenario", "flat_jet"), ("scenario_kwargs", (("duration_s", SHORT_S),)))
BASE_MADRC = (*BASE_PLAIN, ("base_controller", "madrc"))

MAKE_NUM = ("control_dt_s", "plant_dt_s", "force_limit_n", "actuator_lag_s",
            "preview_scale_m")
MAKE_OTHER: dict[str, str] = {
    "scenario": "any", "scenario_kwargs": "any", "randomization": "any",
    "base_controller": "any", "controller_kwargs": "any", "params": "any",
    "reward_weights": "any", "termination": "any", "sensors": "any",
    "sensor_noise_std": "any", "preview_distances_m": "any", "chunk_steps": "int",
    "render_mode": "any", "road_sampling": "any", "action_layout": "any",
    "tyre_contact": "any",
}
NEEDS_BASE = {"residual_scale": "num", "include_base_force": "bool",
              "controller_kwargs": "any"}

SCENARIO_ARGS: dict[str, tuple[str, ...]] = {
    "paper_random": ("speed_kmh", "road_rms_m", "max_flow_lps", "flow_period_s",
                     "duration_s"),
    "paper_sine": ("speed_kmh", "amplitude_m", "wavelength_m", "phase_rad", "max_flow_lps",
                   "flow_period_s", "duration_s"),
    "bump_one_side": ("speed_kmh", "height_m", "length_m", "start_m", "max_flow_lps",
                      "flow_period_s", "duration_s"),
    "iso8608": ("speed_kmh", "max_flow_lps", "flow_period_s", "duration_s"),
    "monitor_sweep": ("speed_kmh", "flow_lps", "amplitude_deg", "period_s", "luffing_deg",
                      "jet_elevation_deg", "jet_azimuth_deg", "duration_s"),
    "flat_jet": ("speed_kmh", "flow_lps", "duration_s"),
}
SCENARIO_STR_ARGS = {"paper_random": ("road_class", "calibration"),
                     "iso8608": ("road_class",)}

DATACLASS_FIELDS: dict[str, tuple[str, ...]] = {
    "reward_weights": ("heave_ref_m", "pitch_ref_deg", "roll_ref_deg", "heave", "pitch",
                       "roll", "effort", "stroke"),
    "termination": ("max_roll_deg", "max_load_transfer_ratio", "min_tyre_force_n",
                    "stroke_limit_m"),
}
DR_RANGES = ("speed_kmh", "max_flow_lps", "luffing_deg", "rotation_deg", "jet_elevation_deg",
             "jet_azimuth_deg", "sprung_mass_scale", "actuator_lag_s", "sensor_noise_scale",
             "sensor_bias_scale")
VEHICLE_FIELDS = ("chassis_mass_kg", "boom_mass_kg", "pitch_inertia_kgm2",
                  "roll_inertia_kgm2", "track_m", "front_axle_m", "middle_axle_m",
                  "rear_axle_m", "stroke_limit_m")
BOOM_FIELDS = ("hinge_distance_m", "hinge_height_m", "boom_length_m", "boom_cg_distance_m",
               "luffing_deg", "rotation_deg", "jet_elevation_deg", "jet_azimuth_deg",
               "outlet_area_m2")
GAINS: dict[str, tuple[tuple[str, str], ...]] = {
    "madrc": (("observer_bandwidth_rad_s", "num"), ("controller_bandwidth_rad_s", "num"),
              ("controller_damping", "num"), ("eso_fal_exponent", "num"),
              ("eso_fal_delta", "num"), ("position_fal_exponent", "num"),
              ("position_fal_delta", "num"), ("rate_fal_exponent", "num"),
              ("rate_fal_delta", "num")),
    "ladrc": (("observer_bandwidth_rad_s", "num"), ("controller_bandwidth_rad_s", "num"),
              ("controller_damping", "num")),
    "lqr": (("attitude_scale", "num"), ("rate_scale", "num"), ("integral_scale", "num"),
            ("wheel_scale_m", "num"), ("wheel_rate_scale_m_s", "num"),
            ("force_scale_n", "num"), ("anti_windup_limit_n", "num")),
}
ACTION_LABELS = ("list6", "tuple6", "float32", "int6", "bool6", "str6", "complex6", "object6",
                 "nan6", "inf6", "huge6", "short5", "row1x6", "col6x1", "scalar", "none",
                 "mixed_bool", "str")
CONTROLLER_OUTPUTS = ("nan", "inf", "-inf", "huge", "finite", "shape1x5", "shape2x6",
                      "shape6", "list", "none", "str", "complex", "bool", "int")


def cases() -> list[Case]:
    """Every case, in a fixed order (the tally's index)."""
    return list(_all_cases())


def _all_cases() -> Iterator[Case]:
    labels = tuple(VALUES)
    for name in MAKE_NUM:
        for lab in labels:
            yield Case("make", name, lab, "num", base=BASE_PLAIN)
    for name, kind_of in MAKE_OTHER.items():
        for lab in labels:
            yield Case("make", name, lab, kind_of, base=BASE_PLAIN)
    for name, kind_of in NEEDS_BASE.items():
        for lab in labels:
            yield Case("make", name, lab, kind_of, base=BASE_MADRC)
    for scen, args in SCENARIO_ARGS.items():
        for arg in args:
            for lab in labels:
                yield Case("scenario_make", arg, lab, "num", extra=(("scenario", scen),))
                yield Case("scenario_reset", arg, lab, "num", extra=(("scenario", scen),))
        for arg in SCENARIO_STR_ARGS.get(scen, ()):
            for lab in labels:
                yield Case("scenario_make", arg, lab, "any", extra=(("scenario", scen),))
    for opt in ("scenario", "scenario_kwargs", "road_seed", "randomization"):
        for lab in labels:
            yield Case("reset", opt, lab, "int" if opt == "road_seed" else "any",
                       base=BASE_PLAIN)
    for group, names in DATACLASS_FIELDS.items():
        for name in names:
            for lab in labels:
                yield Case("field", name, lab, "num", path=(group,), base=BASE_PLAIN)
    for name in DR_RANGES:
        for lab in labels:
            yield Case("dr", name, lab, "num", base=BASE_PLAIN)
            yield Case("dr_pair", name, lab, "num", base=BASE_PLAIN)
    for name in ("noise_std", "bias_std", "quantization"):
        for lab in labels:
            yield Case("sensor", name, lab, "num", base=BASE_PLAIN)
    for lab in labels:
        yield Case("field", "delay_steps", lab, "int", path=("sensors",), base=BASE_PLAIN)
    for name in VEHICLE_FIELDS:
        for lab in labels:
            yield Case("params", name, lab, "num", path=("vehicle",), base=BASE_PLAIN)
    for name in BOOM_FIELDS:
        for lab in labels:
            yield Case("params", name, lab, "num", path=("boom",), base=BASE_PLAIN)
    for lab in labels:
        yield Case("params", "density_kg_m3", lab, "num", path=("water",), base=BASE_PLAIN)
    for name in ("num_envs", "max_episode_steps", "blas_threads"):
        for lab in labels:
            yield Case("vector", name, lab, "int", base=BASE_PLAIN)
    for ctrl, gains in GAINS.items():
        for gain, kind_of in gains:
            for lab in labels:
                yield Case("gain", gain, lab, kind_of, extra=(("controller", ctrl),),
                           base=BASE_PLAIN)
    for where in ("single", "single_madrc", "pairs", "vector"):
        for lab in ACTION_LABELS:
            yield Case("action", "action", lab, "any", extra=(("where", where),),
                       base=BASE_PLAIN)
    for n_envs in (1, 2):
        for lab in CONTROLLER_OUTPUTS:
            yield Case("controller", "base_controller", lab, "any",
                       extra=(("n_envs", n_envs),), base=BASE_PLAIN)


def wrong_kind(case: Case) -> bool:
    """Whether the case's value is of a kind its parameter must refuse."""
    lab = case.label
    if case.kind == "action":
        return lab in ("bool6", "str6", "complex6", "object6", "mixed_bool", "str", "none")
    if case.kind == "controller":
        return lab in ("shape2x6", "none", "str", "complex", "bool")
    if case.kind == "dr_pair" and lab == "pair":
        return True
    if case.kind == "dr":  # a range is a (low, high) pair
        return lab in NUMERIC_BAD_KIND and lab != "pair"
    if case.kind_of == "num":
        return lab in NUMERIC_BAD_KIND
    if case.kind_of == "int":
        return lab in (*NUMERIC_BAD_KIND, "np_float", "half", "tiny", "huge")
    if case.kind_of == "bool":
        return lab not in ("true", "false")
    return False


def label_of(value: Any) -> str:
    """The label of the kind of an arbitrary value (for :func:`wrong_kind`)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return "one"
    for label, kind in (("str", str), ("complex", complex), ("none", type(None)),
                        ("list", list), ("dict", dict), ("pair", tuple)):
        if isinstance(value, kind):
            return label
    return "object"
