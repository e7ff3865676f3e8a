"""The table of every ``gymnasium.make("FireTruckAttitude-v0", ...)`` keyword (README).

:data:`KWARGS` holds, per keyword of :func:`truck_env.config.build_config`, its unit, allowed
values and meaning; the defaults are read from the function's signature, so they cannot
drift. Numbers are real numbers (int or float, never a bool or a string), finite and in the
range given; a value outside raises an error naming the keyword, the value and the range.
``tests/test_kwargs_doc.py`` checks that every keyword is here (and nothing else) and that the
README's table is :func:`markdown_table`'s output (``python -m experiments.update_readme``
writes it).
"""

from __future__ import annotations

import inspect
from typing import Any

KWARGS: dict[str, tuple[str, str, str]] = {
    # name: (unit, allowed, what it is)
    "scenario": ("-", "a name of truck_env.scenarios.SCENARIOS or a Scenario",
                 "the driving-and-spraying situation"),
    "scenario_kwargs": ("-", "the scenario factory's keywords",
                        "e.g. {'max_flow_lps': 80.0}; calibration='assumed' for the values "
                        "before the paper fit"),
    "randomization": ("-", "None, a DomainRandomization or a dict of its fields",
                      "ranges drawn at every reset (truck_env.episodes)"),
    "base_controller": ("-", "None, a baselines.CONTROLLERS name, or an object with reset/"
                             "compute", "the action becomes a residual on its forces"),
    "controller_kwargs": ("-", "the controller's gain fields (baselines.gains)",
                          "overrides of the base controller's gains"),
    "control_dt_s": ("s", "(0, 1], a whole number k of plant steps, 1 <= k <= 200",
                     "control step"),
    "plant_dt_s": ("s", "None or [1e-5, min(0.01, 1/(20 f_hop))] (5.6 ms for Table 1)",
                   "physics step"),
    "params": ("-", "None or a TruckParams", "the truck (Table 1 by default)"),
    "force_limit_n": ("N", "[100, 1e6]", "actuator saturation per strut and action scale"),
    "actuator_lag_s": ("s", "0 or [1e-5, 1]", "first-order servo lag of every strut"),
    "residual_scale": ("-", "(0, 1], fraction of force_limit_n",
                       "residual authority with a base controller"),
    "reward_weights": ("-", "None, a RewardWeights or a dict of its fields",
                       "weights and references of the reward terms"),
    "termination": ("-", "None, a TerminationLimits or a dict of its fields",
                    "which physical limits end an episode"),
    "sensors": ("SI per channel", "None, 'ideal', 'realistic', a SensorErrors or a dict",
                "noise, per-episode bias, delay [plant steps], quantisation every consumer "
                "reads"),
    "sensor_noise_std": ("SI per channel", "None, 31 stds or {measurement: std}, each in "
                         "[0, 100 × the channel's scale]",
                         "shorthand for sensors={'noise_std': ...}"),
    "include_base_force": ("-", "True or False (nothing else)",
                           "the base controller's forces in the observation"),
    "preview_distances_m": ("m", "at most 64 distances in [0, 100]",
                            "road heights ahead of the front axle in the observation"),
    "preview_scale_m": ("m", "[1e-4, 10]", "normalisation of the previewed heights"),
    "chunk_steps": ("control steps", "None or an int in [1, 1e6] within a 1 GiB chunk",
                    "inputs precomputed per refill (None: automatic)"),
    "render_mode": ("-", "None, 'rgb_array', 'human'", "Gymnasium rendering"),
    "road_sampling": ("-", "'plant', 'control_linear'",
                      "road sampled every plant step, or linear over a control step"),
    "action_layout": ("-", "'wheels', 'axle_pairs'",
                      "one action per strut (6) or per axle (3, equal left and right)"),
    "tyre_contact": ("-", "'bilateral', 'unilateral'",
                     "linear tyre (the paper's), or one that leaves the road (no tension)"),
}


def defaults() -> dict[str, Any]:
    """Every keyword's default, from :func:`truck_env.config.build_config`'s signature."""
    from .config import build_config

    return {n: p.default for n, p in inspect.signature(build_config).parameters.items()}


def markdown_table() -> str:
    """The README's table: name, unit, default, allowed values, meaning."""
    rows = ["| keyword | unit | default | allowed | what |", "|---|---|---|---|---|"]
    for name, default in defaults().items():
        unit, allowed, what = KWARGS[name]
        rows.append(f"| `{name}` | {unit} | `{default!r}` | {allowed} | {what} |")
    return "\n".join(rows) + "\n"
