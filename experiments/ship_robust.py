"""Pick the shipped agent among training runs by the robustness suite on validation roads.

``python -m experiments.ship_robust RUN_DIR [RUN_DIR ...] [--name NAME] [--seeds N]
[--no-copy] [--force]``: every run's ``best`` model goes through every condition of the
robustness suite on the first N *validation* road seeds (agents.seeds; never the held-out
ones, which stay for reporting); a run qualifies if, in every condition, J ≤
:data:`MAX_RATIO` × MADRC's and force RMS ≤ :data:`MAX_FORCE_RATIO` × MADRC's, J ≤
:data:`NOMINAL_RATIO` × MADRC's at nominal, and it crosses a physical limit only where MADRC
does. Among the qualifying runs the one with the lowest worst-condition J ratio is shipped
(``agents.ship.ship``, which refuses to replace a shipped agent that meets the bar with one
that does not, unless ``--force``); the held-out nominal figures and every run's validation
suite go into its JSON. Without a qualifying run nothing is shipped (exit 1).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .conditions import CONDITIONS
from .robustness import cells, run_suite
from .robustness_report import STROKE_LIMIT_M

MAX_RATIO = 0.85
"""J / J_MADRC in every condition of the suite (issue 10)."""
NOMINAL_RATIO = 0.75
MAX_FORCE_RATIO = 1.25


def suite_scores(runs: Sequence[Path], n_seeds: int, jobs: int = 2) -> list[dict[str, Any]]:
    """Per run: per-condition ratios and force ratios of its best model, worst cases, verdict."""
    from agents.seeds import VALIDATION_ROAD_SEEDS

    stems = [str(r / "best") for r in runs]
    results, _ = run_suite(list(CONDITIONS.values()), VALIDATION_ROAD_SEEDS[:n_seeds],
                           agents=stems, jobs=jobs)
    by = {(c.condition, c.controller): c for c in cells(results, STROKE_LIMIT_M)}
    out = []
    for stem in stems:
        per = {cond: {"ratio": by[(cond, stem)].ratio,
                      "force_ratio": by[(cond, stem)].force_ratio,
                      "extra_crossings": max(0, by[(cond, stem)].crossed
                                             - by[(cond, stem)].madrc_crossed)}
               for cond in CONDITIONS}
        worst = max(v["ratio"] for v in per.values())
        worst_force = max(v["force_ratio"] for v in per.values())
        ok = (worst <= MAX_RATIO and worst_force <= MAX_FORCE_RATIO
              and per["nominal"]["ratio"] <= NOMINAL_RATIO
              and not any(v["extra_crossings"] for v in per.values()))
        out.append({"run": str(Path(stem).parent), "conditions": per, "worst_ratio": worst,
                    "worst_force_ratio": worst_force, "qualifies": ok,
                    "validation_seeds": n_seeds})
    return out


def main(argv: Sequence[str] | None = None) -> int:
    from agents.ship import held_out, ship, summarise

    p = argparse.ArgumentParser(prog="python -m experiments.ship_robust",
                                description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path, help="training run directories")
    p.add_argument("--name", default="residual_madrc", help="shipped name (default "
                                                             "residual_madrc)")
    p.add_argument("--seeds", type=int, default=8, help="validation road seeds (default 8)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--no-copy", action="store_true", help="score and summarise only")
    p.add_argument("--force", action="store_true", help="see agents.ship")
    p.add_argument("--report", type=Path, default=None,
                   help="write every run's validation-suite scores to this JSON file")
    args = p.parse_args(argv)
    missing = [str(r) for r in args.runs if not (r / "best.npz").is_file()]
    if missing:
        p.error(f"runs without an exported best model: {missing}")
    scores = suite_scores(args.runs, args.seeds, args.jobs)
    if args.report is not None:
        args.report.write_text(json.dumps(scores, indent=1) + "\n", encoding="utf-8")
    metas = [held_out(r) for r in args.runs]
    summary = summarise(metas)
    for s, m in zip(scores, metas, strict=True):
        h = m["held_out"]
        worst_at = max(s["conditions"], key=lambda c: s["conditions"][c]["force_ratio"])
        print(f"{s['run']}: validation suite worst J/J_MADRC {s['worst_ratio']:.3f}, worst "
              f"force x{s['worst_force_ratio']:.3f} ({worst_at}), qualifies "
              f"{s['qualifies']}; held-out "
              f"nominal J {100 * h['improvement_vs_madrc']:+.1f} %, force "
              f"x{h['force_rms_ratio_vs_madrc']:.3f}, bar {h['meets_bar']}")
    ok = [i for i, s in enumerate(scores) if s["qualifies"]]
    print(json.dumps({k: summary[k] for k in ("n_runs", "improvement_vs_madrc",
                                              "force_rms_ratio_vs_madrc", "meets_bar")},
                     indent=1))
    if not ok:
        print("no run qualifies on the validation suite: nothing shipped")
        return 1
    chosen = min(ok, key=lambda i: scores[i]["worst_ratio"])
    print(f"chosen: {scores[chosen]['run']}")
    if args.no_copy:
        return 0
    meta = {**metas[chosen], "over_training_seeds": summary, "validation_suite": scores,
            "selection": "experiments.ship_robust: lowest worst-condition J ratio among the "
                         f"runs meeting the suite's bars on {args.seeds} validation roads"}
    src = args.runs[chosen] / "best"
    try:
        dst = ship(src, args.name, meta, force=args.force)
    except ValueError as exc:
        print(f"ship_robust: error: {exc}")
        return 1
    print(f"shipped {src} -> {dst}.{{npz,json,zip}}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
