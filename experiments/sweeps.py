"""The sensitivity sweeps: how MADRC's advantage over ADRC depends on what the paper leaves open.

Each :class:`Sweep` is a list of :class:`Variant` s applied on top of the random-road case
(Table 2): ``scenario_kwargs`` for the env's ``paper_random`` factory, or gain overrides
(``controller_kwargs``) for ADRC and MADRC. Sweep points are multiples of the nominal values,
read from the calibration the scenario and the baselines' gains default to
(:mod:`truck_env.physics.calibration`, not restated here), so the factor-1 point of every sweep is
the Table 2 case itself.
"""

from __future__ import annotations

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
    nominal_x: float = 1.0
    """The swept value of the Table 2 case (the factor-1 point), in the label's unit."""


FLOW_FACTORS = (0.0, 0.5, 1.0, 1.5, 2.0)
"""Peak spray flow / fitted (≈58 L/s): none up to 2×, the introduction's 30–120 L/s."""
ROUGHNESS_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)
"""Rms elevation of the white-noise road / fitted."""
BANDWIDTH_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0, 4.0)
"""ADRC/MADRC bandwidths (ω_c and ω_o together) / fitted; 4× is about the project's earlier
performance tuning (ω_c = 10 rad/s)."""
QUICK_FACTORS = slice(2, 4)
"""``--quick`` keeps the nominal point and the next one up of each sweep."""


def road_rms_mm(**scenario_kwargs: Any) -> float:
    """Rms elevation [mm] of the ``paper_random`` road the env builds with these kwargs."""
    from truck_env.scenarios import make_road, make_scenario

    sc = make_scenario("paper_random", **scenario_kwargs)
    road = make_road(sc.road_kind, **sc.road_kwargs_dict)
    return 1e3 * float(road.rms_effective_m)


def _nominal() -> Any:
    """The calibration the Table 2 case and the ADRC gains default to."""
    from truck_env.physics.calibration import PAPER

    return PAPER


def _bandwidth_variant(f: float) -> Variant:
    cal = _nominal()
    wc = tuple(f * w for w in cal.controller_bandwidth_rad_s)
    wo = tuple(f * w for w in cal.observer_bandwidth_rad_s)
    return Variant(f"bandwidth_factor={f:g}", f, controller_kwargs=(
        ("controller_bandwidth_rad_s", wc), ("observer_bandwidth_rad_s", wo)))


def default_sweeps(quick: bool = False) -> list[Sweep]:
    """Flow, road roughness and controller bandwidth sweeps (two points each when quick)."""
    pick = QUICK_FACTORS if quick else slice(None)
    cal = _nominal()
    q0, r0 = cal.max_flow_lps, cal.road_rms_m
    return [
        Sweep("flow", "max flow [L/s]", tuple(
            Variant(f"max_flow_lps={f * q0:g}", f * q0,
                    scenario_kwargs=(("max_flow_lps", f * q0),))
            for f in FLOW_FACTORS[pick]),
            "peak of the sinusoidal flow; the jet force grows with its square",
            nominal_x=q0),
        Sweep("roughness", "road rms [mm]", tuple(
            Variant(f"road_rms_m={f * r0:.6g}", road_rms_mm(road_rms_m=f * r0),
                    scenario_kwargs=(("road_rms_m", f * r0),))
            for f in ROUGHNESS_FACTORS[pick]),
            "rms elevation of the white-noise road", log_x=True,
            nominal_x=road_rms_mm(road_rms_m=r0)),
        Sweep("bandwidth", "bandwidth / fitted [-]", tuple(
            _bandwidth_variant(f) for f in BANDWIDTH_FACTORS[pick]),
            "omega_c and omega_o of ADRC and MADRC alike, each channel scaled from the fitted "
            "values; passive unaffected", log_x=True),
    ]
