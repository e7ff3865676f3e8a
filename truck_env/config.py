"""Keyword arguments of FireTruckAttitude-v0 (single and vector) and of ``reset(options=...)``.

Both envs take the same keyword arguments (unknown ones raise, naming them):

==================== ============================================================================
``scenario``         name in :data:`truck_env.scenarios.SCENARIOS` or a ``Scenario`` (default
                     ``"paper_random"``); ``scenario_kwargs`` its factory's arguments
``randomization``    ``DomainRandomization``, a dict of its fields, or None (default)
``base_controller``  None (action = forces), a registered name (:mod:`truck_env.controllers`:
                     every ``baselines.CONTROLLERS`` name), or an object with ``reset(mask)`` /
                     ``compute(meas) -> forces`` (Contract 2) built for the env's number of
                     trucks; ``controller_kwargs`` go to the name's factory
``control_dt_s``     control step [s] in (0, 1], default 0.01; a whole number k of plant
                     steps, 1 <= k <= ``truck_env.physics.plant.MAX_PLANT_STEPS`` (200)
``plant_dt_s``       plant step [s] in [1e-5, 0.01] and short enough for the wheel hop
                     (``params.TruckParams``), default ``params.sim.plant_dt_s`` (1 ms)
``params``           ``TruckParams`` (default Table 1)
``force_limit_n``    actuator saturation and action scale [N] in [100, 1e6], default 25 kN
``actuator_lag_s``   servo first-order lag [s], 0 (default: none) or in [1e-5, 1]
``residual_scale``   residual authority with a base controller, fraction of the limit in
                     (0, 1] (0.2)
``reward_weights``   ``RewardWeights`` or dict of its fields
``termination``      ``TerminationLimits`` or dict of its fields
``sensors``          sensor errors every consumer sees (base controller, observation):
                     None/"ideal" (default, exact), "realistic", a ``SensorErrors`` or a dict
                     of its fields (truck_env.physics.sensor_errors)
``sensor_noise_std`` shorthand for ``sensors={"noise_std": ...}``: None, 31 stds or
                     {measurement name: std} (SI units); not together with ``sensors``
``include_base_force`` (True or False), ``preview_distances_m`` (at most 64 in [0, 100] m),
``preview_scale_m`` ([1e-4, 10] m): observation extras
``chunk_steps``      control steps of inputs precomputed per refill (None: automatic), an int
                     in [1, 1e6] whose buffers fit ``truck_env.core.steps.MAX_CHUNK_BYTES`` (1 GiB)
``road_sampling``    ``"plant"`` (default: road sampled under the wheels at every plant step)
                     or ``"control_linear"`` (opt-in, faster: sampled at the control-step
                     boundaries and linear in time in between, folded exactly into the
                     control map; an approximation of the road input, see
                     ``truck_env.core.fused.ROAD_SAMPLINGS`` and tests/test_env_road_sampling.py)
``action_layout``    ``"wheels"`` (default: 6 entries, one per strut) or ``"axle_pairs"`` (3,
                     one per axle, equal on left and right: no roll authority; see
                     ``truck_env.spaces.ACTION_LAYOUTS``)
``tyre_contact``     ``"bilateral"`` (default: the paper's linear tyre, which can pull the wheel
                     down) or ``"unilateral"`` (a tyre carries no tension: the wheel leaves the
                     road and lands again; a lifted wheel then ends nothing, the plant-rate
                     path runs; ``truck_env.physics.tyre_contact``)
``render_mode``      None, "rgb_array" or "human"
==================== ============================================================================

``reset(options=...)`` keys (this episode only): ``scenario``, ``scenario_kwargs``,
``road_seed`` (fixes the random road instead of drawing it), ``randomization``.

Numbers are real numbers (int or float; a bool, a numeric string or a complex number is
refused), finite and in the range given here or in the field's docstring; errors name the
keyword (or field), the value and the allowed range
(:func:`truck_env.physics.validation._check_range`).
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .controllers import make_controller
from .core.fused import ROAD_SAMPLINGS
from .core.observation import DEFAULT_PREVIEW_SCALE_M, ObservationConfig
from .core.reward import RewardWeights
from .core.steps import MAX_CHUNK_STEPS, plant_steps_per_control
from .core.termination import TerminationLimits
from .episodes import DomainRandomization
from .physics.actuator import (
    DEFAULT_FORCE_LIMIT_N,
    DEFAULT_RESIDUAL_SCALE,
    FORCE_LIMIT_RANGE_N,
    ActuatorParams,
    check_lag,
)
from .physics.params import MIN_PLANT_DT_S, SimulationParams, TruckParams
from .physics.sensor_errors import IDEAL, SensorErrors
from .physics.tyre_contact import check_tyre_contact
from .physics.validation import _check_range, check_bool, check_int
from .scenarios import (
    DEFAULT_SCENARIO,
    SCENARIOS,
    Scenario,
    coerce_dataclass,
    make_scenario,
)
from .spaces import n_action

RESET_OPTIONS = ("scenario", "scenario_kwargs", "road_seed", "randomization")
RENDER_MODES = (None, "rgb_array", "human")


def _dataclass_from(cls: type, value: Any, name: str) -> Any:
    """``cls()`` for None, else :func:`truck_env.scenarios.coerce_dataclass`."""
    return cls() if value is None else coerce_dataclass(cls, value, name)


@dataclass(frozen=True)
class EnvConfig:
    """Validated env configuration (see the module docstring)."""

    params: TruckParams
    scenario: Scenario
    randomization: DomainRandomization | None
    base_controller: Any
    controller_kwargs: tuple[tuple[str, Any], ...]
    control_dt_s: float
    actuator: ActuatorParams
    reward_weights: RewardWeights
    termination: TerminationLimits
    observation: ObservationConfig
    chunk_steps: int | None
    render_mode: str | None
    road_sampling: str = "plant"
    action_layout: str = "wheels"
    sensors: SensorErrors = IDEAL
    tyre_contact: str = "bilateral"

    @property
    def max_delay_steps(self) -> int:
        """Largest sensor delay an episode can ask for [plant steps] (sensors or the DR)."""
        dr = self.randomization
        drawn = 0 if dr is None or dr.sensor_delay_steps is None else dr.sensor_delay_steps[1]
        return max(self.sensors.delay_steps, drawn)

    @property
    def lag_states(self) -> bool:
        """Whether the core keeps the applied forces as states (a lag, or a drawn one)."""
        dr = self.randomization
        return self.actuator.has_lag or (dr is not None and dr.actuator_lag_s is not None)


def build_config(scenario: str | Scenario = DEFAULT_SCENARIO,
                 scenario_kwargs: Mapping[str, Any] | None = None,
                 randomization: DomainRandomization | Mapping[str, Any] | None = None,
                 base_controller: Any = None,
                 controller_kwargs: Mapping[str, Any] | None = None,
                 control_dt_s: float = 0.01, plant_dt_s: float | None = None,
                 params: TruckParams | None = None,
                 force_limit_n: float = DEFAULT_FORCE_LIMIT_N, actuator_lag_s: float = 0.0,
                 residual_scale: float = DEFAULT_RESIDUAL_SCALE,
                 reward_weights: RewardWeights | Mapping[str, Any] | None = None,
                 termination: TerminationLimits | Mapping[str, Any] | None = None,
                 sensors: Any = None, sensor_noise_std: Any = None,
                 include_base_force: bool = False,
                 preview_distances_m: tuple[float, ...] = (),
                 preview_scale_m: float = DEFAULT_PREVIEW_SCALE_M,
                 chunk_steps: int | None = None, render_mode: str | None = None,
                 road_sampling: str = "plant", action_layout: str = "wheels",
                 tyre_contact: str = "bilateral") -> EnvConfig:
    """Validate the env's keyword arguments into an :class:`EnvConfig` (errors name the
    keyword argument, its value and what is allowed)."""
    params = TruckParams() if params is None else params
    if not isinstance(params, TruckParams):
        raise TypeError(f"params must be a TruckParams, got {type(params).__name__}")
    if plant_dt_s is not None:
        dt = _check_range("", "plant_dt_s", plant_dt_s, MIN_PLANT_DT_S, 0.01)
        params = params.with_changes(sim=SimulationParams(plant_dt_s=dt))
    control_dt_s = _check_range("", "control_dt_s", control_dt_s, 0.0, 1.0, lo_open=True)
    plant_steps_per_control(control_dt_s, params.sim.plant_dt_s)
    force_limit_n = _check_range("", "force_limit_n", force_limit_n, *FORCE_LIMIT_RANGE_N)
    actuator_lag_s = check_lag("", "actuator_lag_s", actuator_lag_s)
    residual_scale = _check_range("", "residual_scale", residual_scale, 0.0, 1.0,
                                  lo_open=True)
    include_base_force = check_bool("", "include_base_force", include_base_force)
    if chunk_steps is not None:
        chunk_steps = check_int("", "chunk_steps", chunk_steps, 1, MAX_CHUNK_STEPS)
    n_action(action_layout)  # validates
    if not isinstance(road_sampling, str) or road_sampling not in ROAD_SAMPLINGS:
        raise ValueError(f"road_sampling = {road_sampling!r}; allowed: {ROAD_SAMPLINGS}")
    check_tyre_contact(tyre_contact)
    if render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode = {render_mode!r}; allowed: {RENDER_MODES}")
    if sensors is not None and sensor_noise_std is not None:
        raise ValueError("give sensor errors either as sensors= or as sensor_noise_std=, not "
                         "both")
    errors = (_named("sensor_noise_std", SensorErrors, noise_std=sensor_noise_std)
              if sensor_noise_std is not None else SensorErrors.from_any(sensors))
    if base_controller is None and include_base_force:
        raise ValueError("include_base_force=True needs a base_controller")
    if base_controller is None and controller_kwargs:
        raise ValueError("controller_kwargs given without a base_controller")
    if base_controller is None and residual_scale != DEFAULT_RESIDUAL_SCALE:
        raise ValueError(f"residual_scale = {residual_scale!r} given without a base_controller "
                         "(without one the action is the force itself)")
    if base_controller is not None and not isinstance(base_controller, str):
        missing = [m for m in ("reset", "compute") if not callable(getattr(base_controller,
                                                                           m, None))]
        if missing:
            raise TypeError(f"base_controller object lacks method(s) {missing} (Contract 2), "
                            f"got {base_controller!r}")
    return EnvConfig(
        params=params,
        scenario=make_scenario(scenario, **_mapping("scenario_kwargs", scenario_kwargs)),
        randomization=DomainRandomization.from_any(randomization),
        base_controller=base_controller,
        controller_kwargs=tuple(sorted(_mapping("controller_kwargs",
                                                controller_kwargs).items())),
        control_dt_s=control_dt_s,
        actuator=ActuatorParams(force_limit_n=force_limit_n, lag_s=actuator_lag_s,
                                residual_scale=residual_scale),
        reward_weights=_dataclass_from(RewardWeights, reward_weights, "reward_weights"),
        termination=_dataclass_from(TerminationLimits, termination, "termination"),
        observation=ObservationConfig(include_base_force=include_base_force,
                                      preview_distances_m=preview_distances_m,
                                      preview_scale_m=preview_scale_m),
        chunk_steps=chunk_steps, render_mode=render_mode, road_sampling=road_sampling,
        action_layout=action_layout, sensors=errors, tyre_contact=tyre_contact)


def _mapping(name: str, value: Any) -> dict[str, Any]:
    """A keyword-argument dict (None: empty); anything else raises TypeError naming it."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise TypeError(f"{name} must be a dict of keyword arguments or None, got {value!r} "
                        f"of type {type(value).__name__}")
    bad = [k for k in value if not isinstance(k, str)]
    if bad:
        raise TypeError(f"{name}: keys must be argument names (str), got {bad!r}")
    return dict(value)


def _named(name: str, build: Any, **kwargs: Any) -> Any:
    """``build(**kwargs)`` with its ValueError / TypeError prefixed by the kwarg's name (the
    dataclass names its own field, which the caller did not write)."""
    try:
        return build(**kwargs)
    except (ValueError, TypeError) as exc:
        raise type(exc)(f"{name}: {exc}") from exc


def make_base_controller(config: EnvConfig, n_envs: int) -> Any:
    """Resolve ``base_controller``: a registered name (:mod:`truck_env.controllers`) or the
    object itself."""
    ctrl = config.base_controller
    if ctrl is None or not isinstance(ctrl, str):
        return ctrl
    return make_controller(ctrl, config.params, config.params.sim.plant_dt_s, n_envs,
                           **dict(config.controller_kwargs))


@dataclass(frozen=True)
class ResetOptions:
    """Parsed ``reset(options=...)``."""

    scenario: Scenario
    randomization: DomainRandomization | None
    road_seed: int | None


def parse_options(config: EnvConfig, options: Mapping[str, Any] | None) -> ResetOptions:
    """Validate reset options against the env's config; unknown keys raise."""
    if options is not None and not isinstance(options, Mapping):
        raise TypeError(f"reset(options=...) must be a dict or None, got {options!r}")
    opts = dict(options or {})
    unknown = sorted(map(str, set(opts) - set(RESET_OPTIONS)))
    if unknown:
        raise ValueError(f"reset(options=...): unknown key(s) {unknown}; allowed: "
                         f"{list(RESET_OPTIONS)}")
    scenario = config.scenario
    if "scenario" in opts or "scenario_kwargs" in opts:
        # scenario_kwargs alone apply to the configured scenario's factory defaults
        default = config.scenario.name if config.scenario.name in SCENARIOS else config.scenario
        scenario = make_scenario(opts.get("scenario", default),
                                 **_mapping("scenario_kwargs", opts.get("scenario_kwargs")))
    randomization = config.randomization
    if "randomization" in opts:
        randomization = DomainRandomization.from_any(opts["randomization"])
    seed = opts.get("road_seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)
                             or not 0 <= seed < 2**63):
        raise ValueError(f"reset option road_seed = {seed!r}; allowed: an int in [0, 2**63)")
    return ResetOptions(scenario, randomization, seed)


def build_config_checked(**kwargs: Any) -> EnvConfig:
    """:func:`build_config` with unknown keyword arguments named next to the allowed ones."""
    allowed = inspect.signature(build_config).parameters
    unknown = sorted(set(kwargs) - set(allowed))
    if unknown:
        raise TypeError(f"FireTruckAttitude-v0 got unknown keyword argument(s) {unknown}; "
                        f"allowed: {sorted(allowed)}")
    return build_config(**kwargs)


__all__ = ["RENDER_MODES", "RESET_OPTIONS", "EnvConfig", "ResetOptions", "build_config",
           "build_config_checked", "make_base_controller", "parse_options"]
