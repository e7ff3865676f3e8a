"""The sensitivity sweeps: how MADRC's advantage over ADRC depends on what the paper leaves open.

Each :class:`Sweep` is a list of :class:`Variant` s applied on top of the random-road case
(Table 2): ``scenario_kwargs`` for the env's ``paper_random`` factory, or gain overrides
(``controller_kwargs``) for ADRC and MADRC. Sweep points are multiples of the nominal values,
read from the env's scenario factory and the baselines' default gains (not restated here), so
the factor-1 point of every sweep is the Table 2 case itself.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

Pairs = tuple[tuple[str, Any], ...]

ADRC_PAIR = ("adrc", "madrc")
"""Controllers whose gains the bandwidth sweep changes (passive has none)."""


@dataclass(frozen=True)
class Variant:
    """One sweep point: env ``scenario_kwargs`` and gain overrides for the two ADRCs."""

    name: str
    x: float
    scenario_kwargs: Pairs = ()
    controller_kwargs: Pairs = ()

    def env_kwargs_for(self, controller: str) -> Pairs:
        """``gymnasium.make`` kwargs of this point for ``controller``."""
        out: list[tuple[str, Any]] = []
        if self.scenario_kwargs:
            out.append(("scenario_kwargs", dict(self.scenario_kwargs)))
        if self.controller_kwargs and controller in ADRC_PAIR:
            out.append(("controller_kwargs", dict(self.controller_kwargs)))
        return tuple(out)


@dataclass(frozen=True)
class Sweep:
    key: str
    label: str
    variants: tuple[Variant, ...]
    note: str = ""
    log_x: bool = False
    """Plot the swept value on a log axis (geometric sweeps)."""


FLOW_FACTORS = (0.0, 0.25, 0.5, 1.0, 1.5, 2.0)
"""Peak spray flow / nominal (120 L/s): none, the introduction's 30–120 L/s, up to 2×."""
ROUGHNESS_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)
"""Rms elevation of the white-noise road / nominal, if the scenario takes ``rms_m``."""
ROUGHNESS_CLASS_STEPS = (-2, -1, 0, 1, 2)
"""ISO 8608 classes around the nominal one, if the scenario takes ``road_class`` (each class
is 4x the PSD, 2x the rms of the previous); classes outside A–H are dropped and the sweep is
shifted up to keep five points."""
BANDWIDTH_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0)
"""ADRC/MADRC controller bandwidth ω_c / nominal (observer bandwidth ω_o kept nominal)."""
QUICK_FACTORS = slice(2, 4)
"""``--quick`` keeps the nominal point and the next one up of each sweep."""


def _factory_parameters() -> Mapping[str, inspect.Parameter]:
    from truck_env.scenarios import SCENARIOS

    return inspect.signature(SCENARIOS["paper_random"]).parameters


def _factory_default(name: str) -> Any:
    params = _factory_parameters()
    if name not in params:
        raise KeyError(f"paper_random scenario has no parameter {name!r}; it has "
                       f"{list(params)}")
    return params[name].default


def road_rms_mm(**scenario_kwargs: Any) -> float:
    """Rms elevation [mm] of the ``paper_random`` road the env builds with these kwargs."""
    from truck_env.roads import make_road
    from truck_env.scenarios import make_scenario

    sc = make_scenario("paper_random", **scenario_kwargs)
    road = make_road(sc.road_kind, **sc.road_kwargs_dict)
    return 1e3 * float(road.rms_effective_m)


def _roughness_variants(quick: bool) -> tuple[Variant, ...]:
    """Road roughness points, by rms scaling or by ISO class, whichever the env exposes."""
    params = _factory_parameters()
    if "rms_m" in params:
        r0 = float(params["rms_m"].default)
        factors = ROUGHNESS_FACTORS[QUICK_FACTORS] if quick else ROUGHNESS_FACTORS
        kws: list[dict[str, Any]] = [{"rms_m": f * r0} for f in factors]
    else:
        from truck_env.roads import ISO8608_GD_N0_M3

        classes = list(ISO8608_GD_N0_M3)
        i0 = classes.index(_factory_default("road_class"))
        lo = min(max(0, i0 + ROUGHNESS_CLASS_STEPS[0]),
                 len(classes) - len(ROUGHNESS_CLASS_STEPS))
        idx = [lo + k for k in range(len(ROUGHNESS_CLASS_STEPS))]
        if quick:  # the nominal class and the next rougher one (both in the full sweep)
            idx = [i0, min(i0 + 1, len(classes) - 1)]
        kws = [{"road_class": classes[i]} for i in idx]
    return tuple(Variant("roughness:" + ",".join(f"{k}={v:g}" if isinstance(v, float)
                                                   else f"{k}={v}" for k, v in kw.items()),
                         road_rms_mm(**kw), scenario_kwargs=tuple(kw.items())) for kw in kws)


def nominal_bandwidth_rad_s() -> float:
    """ω_c of the nominal (M)ADRC gains, common to the three channels [rad/s]."""
    import baselines

    bw = {float(w) for c in ADRC_PAIR
          for w in baselines.default_gains(c).controller_bandwidth_rad_s}
    if len(bw) != 1:
        raise ValueError(f"ADRC and MADRC nominal bandwidths differ: {sorted(bw)}; the sweep "
                         "scales one common value")
    return bw.pop()


def default_sweeps(quick: bool = False) -> list[Sweep]:
    """Flow, road roughness and controller bandwidth sweeps (two points each when quick)."""
    pick = QUICK_FACTORS if quick else slice(None)
    q0, w0 = float(_factory_default("max_flow_lps")), nominal_bandwidth_rad_s()
    return [
        Sweep("flow", "max flow [L/s]", tuple(
            Variant(f"max_flow_lps={f * q0:g}", f * q0,
                    scenario_kwargs=(("max_flow_lps", f * q0),))
            for f in FLOW_FACTORS[pick]),
            "peak of the sinusoidal flow; the jet force grows with its square"),
        Sweep("roughness", "road rms [mm]", _roughness_variants(quick),
              "roughness of the white-noise road (rms elevation as the env's road reports)",
              log_x=True),
        Sweep("bandwidth", "controller bandwidth [rad/s]", tuple(
            Variant(f"controller_bandwidth_rad_s={f * w0:g}", f * w0,
                    controller_kwargs=(("controller_bandwidth_rad_s", f * w0),))
            for f in BANDWIDTH_FACTORS[pick]),
            "omega_c of ADRC and MADRC alike, observer bandwidth nominal; passive unaffected"),
    ]
