"""Reproduce the paper's Tables 2, 3 and 5 and Figures 4–9, 13–14; compare every controller.

``python -m experiments.reproduce_paper [--quick] [--out DIR] [--seeds N] [--jobs J]``
(console script ``firetruck-reproduce``) writes into DIR (default ``results/``):

* ``<table>.md`` and ``<table>.csv`` for every table, ``README_tables.md`` (README-ready),
* ``results.json``: every number with its unit, per seed, the paper's values, the scenario
  parameters the env used where the paper is silent, the agent's env kwargs, timings,
* ``fig*.png``: road profiles, spray flow, heave/pitch/roll of every controller per case,
  and the sensitivity plot,

and prints each table with the paper's values beside ours. ``--quick`` runs fewer seeds and
sweep points (same physics, same episode length), so its numbers equal the full run's on the
seeds they share.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from . import paper_cells, paper_figures, paper_values, report, tables
from .batch import Slot
from .batch_pool import partition, run_batches
from .cases import (
    AGENT_KEY,
    CASES,
    ENV_ID,
    EVAL_ENV_KWARGS,
    agent_status,
    available_controllers,
    collect,
)
from .metrics import METRICS
from .sweeps import Sweep, default_sweeps


@dataclass(frozen=True)
class HarnessConfig:
    """What one reproduction run does."""

    seeds: tuple[int, ...] = tuple(range(16))
    """Road seeds of the random-road case (Table 2): the 16 held-out seeds 0–15
    (agents.seeds.HELD_OUT_ROAD_SEEDS); the first also drives the other cases."""
    sensitivity_seeds: tuple[int, ...] = tuple(range(4))
    quick: bool = False
    jobs: int = 2
    figures: bool = True
    include_agent: bool = True
    controllers: tuple[str, ...] | None = None
    """Baselines to run (default: all that ``baselines`` provides)."""
    agent_path: str | None = None
    """A saved agent (stem or file) for the agent row; None: the shipped one if present."""
    env_id: str = ENV_ID
    robustness: bool = True
    """Run the robustness suite too (experiments.robustness; off with --quick)."""
    oracle: bool = True
    """Add the clairvoyant oracle's rows at MADRC's force (experiments.oracle_rows; off with
    --quick)."""

    def __post_init__(self) -> None:
        if not self.seeds:
            raise ValueError("HarnessConfig.seeds must not be empty")
        if not self.sensitivity_seeds:
            raise ValueError("HarnessConfig.sensitivity_seeds must not be empty")
        if self.jobs < 1:
            raise ValueError(f"HarnessConfig.jobs = {self.jobs!r} must be >= 1")
        needed = {"passive", "adrc", "madrc", "conventional"}
        if self.controllers is not None and not needed <= set(self.controllers):
            raise ValueError(f"HarnessConfig.controllers = {self.controllers!r} must include "
                             f"{sorted(needed)} (the paper's tables need them)")


def quick_config(**changes: Any) -> HarnessConfig:
    """The ``--quick`` configuration: 2 road seeds, 1 sensitivity seed, 2 points per sweep."""
    base = {"seeds": (0, 1), "sensitivity_seeds": (0,), "quick": True, "robustness": False,
            "oracle": False}
    return HarnessConfig(**{**base, **changes})


def build_slots(cfg: HarnessConfig, controllers: Sequence[str],
                sweeps: Sequence[Sweep]) -> list[Slot]:
    """One truck per (case, controller, seed) of the main tables and per sensitivity point."""
    slots: list[Slot] = []
    for case in CASES.values():
        seeds = cfg.seeds if case.random_road else cfg.seeds[:1]
        slots += [Slot((tables.MAIN, case.key, c, ""), s, case.scenario,
                       keep=cfg.figures and s == seeds[0])
                  for c in controllers for s in seeds]
    for sw in sweeps:
        for var in sw.variants:
            for c in ("passive", "adrc", "madrc"):
                kw = dict(var.env_kwargs_for(c))
                slots += [Slot((tables.SENS, "paper_random", c, var.name), s, "paper_random",
                               tuple(sorted(kw.get("scenario_kwargs", {}).items())),
                               tuple(sorted(kw.get("controller_kwargs", {}).items())))
                          for s in cfg.sensitivity_seeds]
    return slots


def compute(cfg: HarnessConfig, progress: bool = True) -> tuple[tables.Results, list[Sweep],
                                                                dict[str, Any]]:
    """Run everything; return the results, the sweeps used and facts about the run."""
    controllers = list(cfg.controllers or available_controllers())
    agent_note, agent_env_kwargs = "agent row not requested (--no-agent)", None
    sweeps = default_sweeps(cfg.quick)
    batches = partition(build_slots(cfg, controllers, sweeps), cfg.jobs)
    if cfg.include_agent:
        agent, agent_note = agent_status(cfg.agent_path)
        if agent is not None:
            agent_env_kwargs = dict(agent.env_kwargs)
            batches.append([Slot((tables.MAIN, s.key[1], AGENT_KEY, ""), s.seed, s.scenario,
                                 keep=s.keep) for s in build_slots(cfg, ["passive"], [])])
            controllers.append(AGENT_KEY)
    t0 = time.perf_counter()
    done = run_batches(batches, cfg.env_id, cfg.jobs, progress, cfg.agent_path)
    by_key = collect(done)
    oracle_facts: list[dict[str, Any]] = []
    if cfg.oracle:
        from .oracle_rows import ORACLE_KEY, oracle_tasks

        if progress:
            print("oracle: pricing it at MADRC's force on every case ...", file=sys.stderr)
        tasks, oracle_facts = oracle_tasks(by_key, cfg.seeds, cfg.jobs)
        by_key.update(tasks)
        controllers.append(ORACLE_KEY)
    scen: dict[str, Any] = {}
    for b in done:
        for case, desc in b.scenarios.items():
            scen.setdefault(case, desc)
    facts = {"wall_time_s": time.perf_counter() - t0, "n_batches": len(batches),
             "n_trucks": sum(len(b) for b in batches),
             "batch_times_s": [b.elapsed_s for b in done],
             "batch_cpu_s": [b.cpu_s for b in done], "batch_sizes": [len(b.slots) for b in done],
             "agent": agent_note, "oracle": oracle_facts,
             "agent_env_kwargs": agent_env_kwargs, "jobs": cfg.jobs,
             "scenario_parameters": {c: scen[c] for c in CASES if c in scen}}
    return (tables.Results(by_key, tuple(controllers), cfg.seeds, agent_note), sweeps, facts)


def stroke_limit_m(facts: dict[str, Any]) -> float:
    """The bump-stop travel the env used [m] (the same for every case)."""
    limits = {d["stroke_limit_m"] for d in facts["scenario_parameters"].values()}
    if len(limits) != 1:
        raise ValueError(f"cases ran with different stroke limits {sorted(limits)}")
    return float(limits.pop())


def spraying_at_start(facts: dict[str, Any]) -> tuple[str, ...]:
    """Notes for cases whose spray is on at t = 0 with no start-up left out: their active
    trucks start in the passive equilibrium under the jet, and the levelling is measured."""
    return tuple(f"{case} sprays {d['flow_at_start_lps']:g} L/s from t = 0: the active "
                 "controllers' levelling from the passive jet equilibrium is in its metrics."
                 for case, d in facts["scenario_parameters"].items()
                 if d["flow_at_start_lps"] > 0.0 and CASES[case].settle_s == 0.0)


def make_tables(res: tables.Results, sweeps: Sequence[Sweep],
                facts: dict[str, Any]) -> list[report.Table]:
    limit = stroke_limit_m(facts)
    t5 = tables.table5(res)
    t5 = replace(t5, notes=(*t5.notes, *spraying_at_start(facts)))
    return [paper_cells.reproduction_table(res), tables.table2(res, limit),
            tables.table2_text(res), tables.table3(res), t5, tables.all_controllers(res, limit),
            tables.sensitivity(res, [(s.key, s.label, [(v.name, v.x) for v in s.variants])
                                     for s in sweeps])]


def _flat(d: dict[str, Any], prefix: str = "") -> list[str]:
    out: list[str] = []
    for k, v in d.items():
        if isinstance(v, dict):
            out += _flat(v, f"{prefix}{k}.")
        else:
            out.append(f"{prefix}{k} = {v}")
    return out


def parameters_markdown(params: dict[str, Any], heading: str = "####") -> str:
    """The scenario parameters as a Markdown list (one line per case)."""
    lines = [f"{heading} Values the paper leaves open (as the env's scenarios define them)", ""]
    for case, desc in params.items():
        lines.append(f"- **{case}**: " + "; ".join(_flat(desc)))
    return "\n".join(lines) + "\n"


def controller_gains(controllers: Sequence[str]) -> dict[str, Any]:
    """The nominal gains of every baseline run (fields of its gains dataclass, with units)."""
    import baselines

    return {c: asdict(baselines.default_gains(c)) for c in controllers
            if c in baselines.CONTROLLERS}


def results_json(res: tables.Results, tabs: Sequence[report.Table], cfg: HarnessConfig,
                 facts: dict[str, Any], sweeps: Sequence[Sweep]) -> dict[str, Any]:
    runs = [{"group": g, "case": c, "controller": k, "variant": v,
             "seeds": list(r.seeds), "terminated": list(r.terminated),
             "termination_reasons": list(r.reasons), "per_seed": list(r.summaries)}
            for (g, c, k, v), r in res.by_key.items()]
    return {
        "config": asdict(cfg), "run": facts,
        "metric_units_si": {m.key: m.si_unit for m in METRICS},
        "table_units": "as in each column name (mm, deg, kN, kW, %)",
        "scenario_parameters": facts["scenario_parameters"],
        "controller_gains": controller_gains(res.controllers),
        "eval_env_kwargs": EVAL_ENV_KWARGS,
        "sweeps": [{"key": s.key, "label": s.label, "note": s.note,
                    "variants": [{"name": v.name, "x": v.x,
                                  "scenario_kwargs": dict(v.scenario_kwargs),
                                  "controller_kwargs": dict(v.controller_kwargs)}
                                 for v in s.variants]}
                   for s in sweeps],
        "tables": {t.key: {"title": t.title, "rows": report.table_as_records(t),
                           "notes": list(t.notes)} for t in tabs},
        "paper_values": [asdict(p) for p in paper_values.all_values()],
        "runs": runs,
    }


def reproduce(cfg: HarnessConfig, out: Path, progress: bool = True,
              echo: bool = True, link_dir: Path | None = None) -> dict[str, Any]:
    """Run, write every file into ``out``, print the tables; return the JSON document."""
    res, sweeps, facts = compute(cfg, progress)
    tabs = make_tables(res, sweeps, facts)
    out.mkdir(parents=True, exist_ok=True)
    for t in tabs:
        report.write_table(t, out)
        if echo:
            print("\n" + report.to_text(t))
    params = facts["scenario_parameters"]
    readme = report.join_markdown(
        [tabs[0]],
        preamble=(f"<!-- written by python -m experiments.reproduce_paper"
                  f"{' --quick' if cfg.quick else ''}; do not edit by hand -->\n"
                  f"{facts['agent']}."), heading="####")
    readme += "\n" + report.to_markdown(tabs[-2], "####")
    readme += "\n" + report.to_markdown(tabs[-1], "####")
    readme += "\n" + parameters_markdown(params)
    t_fig = time.perf_counter()
    if cfg.figures:
        figs = paper_figures.make_figures(res, sweeps, out)
        figs.append(paper_cells.plot_ours_vs_paper(res, out / "paper_vs_ours.png"))
        # Relative to the working directory: the snippet goes into the repository's README.
        for name, alt in (("paper_vs_ours.png", "Every printed cell: ours against the paper"),
                          ("fig06a_random_pitch.png", "Pitch on the random road, every "
                                                      "controller")):
            fig = Path(os.path.relpath((link_dir or out) / name, Path.cwd())).as_posix()
            readme += f"\n![{alt}]({fig})\n"
        facts["figures"] = [p.name for p in figs]
    facts["figures_time_s"] = time.perf_counter() - t_fig
    if cfg.robustness:
        readme += "\n" + robustness_section(cfg, out, facts, progress, echo, link_dir)
    (out / "README_tables.md").write_text(readme)
    doc = results_json(res, tabs, cfg, facts, sweeps)
    report.write_json(doc, out / "results.json")
    if echo:
        print(f"\n{facts['agent']}. {facts['n_trucks']} episodes in "
              f"{facts['wall_time_s']:.1f} s ({cfg.jobs} jobs), figures "
              f"{facts['figures_time_s']:.1f} s; written to {link_dir or out}/")
    return doc


def robustness_section(cfg: HarnessConfig, out: Path, facts: dict[str, Any], progress: bool,
                       echo: bool, link_dir: Path | None = None) -> str:
    """Run the suite on the harness' road seeds with every shipped agent (if agents are
    wanted), write its files into ``out``; its README matrix (Markdown)."""
    from . import robustness, robustness_report
    from .conditions import CONDITIONS

    agents: tuple[str, ...] = ()
    if cfg.include_agent:
        try:
            from agents import available_pretrained
        except ImportError:
            available_pretrained = tuple  # type: ignore[assignment]
        agents = tuple(available_pretrained())
    runs, rfacts = robustness.run_suite(list(CONDITIONS.values()), cfg.seeds, agents=agents,
                                        jobs=cfg.jobs, progress=progress, env_id=cfg.env_id)
    robustness_report.write(runs, rfacts, out, figure=cfg.figures)
    facts["robustness"] = {k: v for k, v in rfacts.items() if k != "batch_times_s"}
    if echo:
        print("\n" + report.to_text(robustness_report.matrix(runs)))
    md = report.to_markdown(robustness_report.matrix(runs), "####")
    if cfg.figures:
        fig = Path(os.path.relpath((link_dir or out) / "robustness.png", Path.cwd())).as_posix()
        md += f"\n![Robustness heatmap: J / J_MADRC per controller and condition]({fig})\n"
    return md


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="firetruck-reproduce",
                                description="Reproduce the paper's Tables 2, 3, 5 and figures.")
    p.add_argument("--quick", action="store_true",
                   help="2 road seeds, 1 sensitivity seed, 2 points per sweep (for tests)")
    p.add_argument("--out", type=Path, default=Path("results"),
                   help="output folder (default results/); written whole at the end, never "
                        "mixed with a previous run")
    p.add_argument("--force", action="store_true",
                   help="replace a previous run in --out (refused without it)")
    p.add_argument("--seeds", type=int, default=None,
                   help="number of random-road seeds (0..N-1); default 16, quick 2")
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                   help="worker processes (default: min(2, CPUs))")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-agent", action="store_true", help="skip the pretrained agent's row")
    p.add_argument("--agent", default=None, metavar="PATH",
                   help="a saved agent (stem, .zip or .json) for the agent row instead of the "
                        "shipped one")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-robustness", action="store_true",
                   help="skip the robustness suite (also skipped by --quick)")
    p.add_argument("--no-oracle", action="store_true",
                   help="skip the clairvoyant oracle's rows (also skipped by --quick)")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    changes: dict[str, Any] = {"jobs": args.jobs, "figures": not args.no_figures,
                               "include_agent": not args.no_agent, "agent_path": args.agent}
    if args.no_robustness:
        changes["robustness"] = False
    if args.no_oracle:
        changes["oracle"] = False
    if args.seeds is not None:
        if args.seeds < 1:
            raise SystemExit(f"--seeds = {args.seeds} must be >= 1")
        changes["seeds"] = tuple(range(args.seeds))
    cfg = quick_config(**changes) if args.quick else HarnessConfig(**changes)
    from .cases import AgentLoadError
    from .outdir import OutputError, staged_output

    try:
        with staged_output(args.out, args.force) as tmp:  # checked before any work
            reproduce(cfg, tmp, progress=not args.no_progress, link_dir=args.out)
    except (AgentLoadError, OutputError) as exc:  # an asked-for agent must not be dropped
        raise SystemExit(f"error: {exc}") from exc
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
