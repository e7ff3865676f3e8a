"""The paper reproduction's figure set: analogues of Figures 4–9 and 13–14 and the sensitivity
plot, from the harness's results (``experiments.reproduce_paper``; the drawing itself is
:mod:`experiments.figures`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import figures, tables
from .cases import CASES
from .sweeps import Sweep


def axle_marks(case: str) -> list[tuple[float, str]]:
    """(time [s], label) at which the front, middle and rear axle reach the case's obstacle."""
    from truck_env.physics.params import VehicleParams
    from truck_env.scenarios import make_scenario

    sc = make_scenario(CASES[case].scenario)
    start = dict(sc.road_kwargs)["start_m"]
    v = VehicleParams()
    behind = {"front": 0.0, "middle": v.front_axle_m + v.middle_axle_m,
              "rear": v.front_axle_m + v.rear_axle_m}
    return [((start - sc.start_distance_m + d) / sc.speed_m_s, f"{name} axle")
            for name, d in behind.items()]


def make_figures(res: tables.Results, sweeps: Sequence[Sweep], out: Path) -> list[Path]:
    """Figures 4–9 and 13–14 analogues (first seed of each case) and the sensitivity plot."""
    def trajs(case: str) -> dict[str, Any]:
        return {tables.label(c): res.by_key[(tables.MAIN, case, c, "")].trajectory
                for c in res.controllers
                if res.by_key[(tables.MAIN, case, c, "")].trajectory is not None}

    paths: list[Path] = []
    rnd, sine = trajs("paper_random"), trajs("paper_sine")
    seed = res.seeds[0]
    paths.append(figures.plot_road(rnd["Passive"], out / "fig04_random_road.png",
                                   f"random road, seed {seed}"))
    paths.append(figures.plot_flow(rnd["Passive"], out / "fig05a_spray_flow.png"))
    for q, name in (("heave", "fig05b"), ("pitch", "fig06a"), ("roll", "fig06b")):
        paths.append(figures.plot_quantity(rnd, q, out / f"{name}_random_{q}.png",
                                           f"{q}, random road 10 km/h + spray (seed {seed})"))
    paths.append(figures.plot_road(sine["Passive"], out / "fig07_sine_road.png",
                                   "sinusoidal road"))
    for q, name in (("heave", "fig08a"), ("pitch", "fig08b"), ("roll", "fig09")):
        paths.append(figures.plot_quantity(sine, q, out / f"{name}_sine_{q}.png",
                                           f"{q}, sinusoidal road"))
    for case, fig in (("bump_one_side", "fig13"), ("bump_two_sides", "fig14")):
        tr = trajs(case)
        for q, sub in (("pitch", "a"), ("roll", "b")):
            paths.append(figures.plot_quantity(
                tr, q, out / f"{fig}{sub}_{case}_{q}.png",
                f"{q}, triangular obstacle {case.split('_', 1)[1].replace('_', ' ')}",
                exclude_before_s=CASES[case].settle_s, marks=axle_marks(case)))
    series = {}
    case = "paper_random"
    for sw in sweeps:
        xs = [v.x for v in sw.variants]
        ys = {q: [100.0 * (res.mean(case, "adrc", f"{q}_rms", tables.SENS, v.name)
                           - res.mean(case, "madrc", f"{q}_rms", tables.SENS, v.name))
                  / res.mean(case, "adrc", f"{q}_rms", tables.SENS, v.name)
                  for v in sw.variants] for q in tables.QUANTITIES}
        series[sw.label] = (xs, ys)
    paths.append(figures.plot_sensitivity(series, out / "sensitivity.png",
                                          frozenset(s.label for s in sweeps if s.log_x),
                                          {s.label: s.nominal_x for s in sweeps}))
    return paths
