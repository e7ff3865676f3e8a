"""Summarise training runs over seeds and ship the best one as the pretrained agent.

``python -m agents.ship RUN_DIR [RUN_DIR ...] [--no-copy]``: for each run, the held-out
figures of its best model (computed if ``best.json`` lacks them), then mean and spread over
the runs; the run with the best *validation* score (never the held-out one, so the test seeds
do not pick the model) is copied to ``agents/pretrained/`` with all figures in its JSON.
"""

from __future__ import annotations

import argparse
import json
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .agent import PRETRAINED_DIR, PRETRAINED_STEM, load_agent, load_checkpoint
from .evaluate import TABLE5_SCENARIOS, compare, score
from .seeds import HELD_OUT_ROAD_SEEDS, VALIDATION_ROAD_SEEDS

SUMMARY_KEYS = ("improvement_vs_madrc", "force_rms_ratio_vs_madrc", "J_agent_mean",
                "J_madrc_mean")


def held_out(run: Path, recompute: bool = False) -> dict[str, Any]:
    """The held-out figures of a run's best model (cached in its best.json)."""
    meta_path = run / "best.json"
    meta = json.loads(meta_path.read_text())
    if recompute or "held_out" not in meta:
        agent = load_agent(run / "best")
        res = compare(agent, agent.env_kwargs, HELD_OUT_ROAD_SEEDS)
        res.pop("references")
        meta["held_out"] = res
        meta_path.write_text(json.dumps(meta, indent=2) + "\n")
    return meta


def reselect(run: Path, references: dict[str, Any] | None = None,
             n_seeds: int | None = None) -> dict[str, Any]:
    """Score every checkpoint and the final model of a run on the validation seeds (the run's
    ``eval_seeds`` or ``n_seeds``) with the current :func:`agents.evaluate.score` and make the
    winner the run's ``best.*``."""
    state = json.loads((run / "state.json").read_text())
    seeds = VALIDATION_ROAD_SEEDS[:n_seeds or state["config"]["eval_seeds"]]
    candidates = [load_checkpoint(run, int(p.stem.split("_")[1]))
                  for p in sorted(run.glob("checkpoints/ckpt_*_steps.zip"))]
    if (run / "final.zip").exists():
        candidates.append(load_agent(run / "final"))
    best: tuple[float, Any, dict[str, Any]] | None = None
    for agent in candidates:
        res = compare(agent, agent.env_kwargs, seeds, bump_seed=seeds[0], references=references)
        references = res.pop("references")
        s = score(res)
        label = agent.metadata.get("checkpoint", "final")
        print(f"  {label}: validation {100 * res['improvement_vs_madrc']:+.1f} %, force x"
              f"{res['force_rms_ratio_vs_madrc']:.3f}, score {s:.4f}", flush=True)
        if best is None or s < best[0]:
            best = (s, agent, res)
    assert best is not None
    s, agent, res = best
    steps = (int(agent.model.num_timesteps))
    meta = {k: state[k] for k in ("command", "seed", "reward_kwargs", "config")}
    agent.save(run / "best", steps=steps, validation=res, validation_score=s,
               total_steps=state.get("steps"), wall_time_s=state.get("wall_time_s"),
               selected_from=agent.metadata.get("checkpoint", "final"), **meta)
    return references


def summarise(metas: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean, std, min and max over runs of the held-out figures; bar outcome per run."""
    out: dict[str, Any] = {"n_runs": len(metas)}
    for key in SUMMARY_KEYS:
        v = np.array([m["held_out"][key] for m in metas])
        out[key] = {"mean": float(v.mean()), "std": float(v.std()), "min": float(v.min()),
                    "max": float(v.max())}
    out["bump_ptp_not_worse"] = [bool(m["held_out"]["bump_ptp_not_worse"]) for m in metas]
    out["meets_bar"] = [bool(m["held_out"]["meets_bar"]) for m in metas]
    out["seeds"] = [m.get("seed") for m in metas]
    out["steps"] = [m.get("total_steps", m.get("steps")) for m in metas]
    out["best_steps"] = [m.get("steps") for m in metas]
    out["wall_time_s"] = [m.get("wall_time_s") for m in metas]
    out["commands"] = [m.get("command") for m in metas]
    return out


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--no-copy", action="store_true", help="summarise only")
    p.add_argument("--recompute", action="store_true",
                   help="evaluate again even if best.json holds held-out figures (e.g. after "
                        "the env changed)")
    p.add_argument("--reselect", action="store_true",
                   help="re-pick each run's best model among its checkpoints on the validation "
                        "seeds with the current score (implies --recompute)")
    p.add_argument("--eval-seeds", type=int, default=None,
                   help="number of validation seeds for --reselect (default: the run's)")
    args = p.parse_args(argv)
    if args.reselect:
        refs = None
        for r in args.runs:
            print(f"reselecting {r}", flush=True)
            refs = reselect(r, refs, args.eval_seeds)
    metas = [held_out(r, args.recompute or args.reselect) for r in args.runs]
    summary = summarise(metas)
    chosen = int(np.argmin([m["validation_score"] for m in metas]))
    summary["shipped_run"] = str(args.runs[chosen])
    for m, r in zip(metas, args.runs, strict=True):
        h = m["held_out"]
        bumps = ", ".join(f"{s}: pitch {h[s]['pitch_rad_agent']:.2e}/{h[s]['pitch_rad_madrc']:.2e}"
                          f" roll {h[s]['roll_rad_agent']:.2e}/{h[s]['roll_rad_madrc']:.2e}"
                          for s in TABLE5_SCENARIOS)
        print(f"{r}: J {h['J_agent_mean']:.4f} vs MADRC {h['J_madrc_mean']:.4f} "
              f"({100 * h['improvement_vs_madrc']:+.1f} %), force x"
              f"{h['force_rms_ratio_vs_madrc']:.3f}, ptp agent/MADRC [rad] {bumps}; "
              f"bar {h['meets_bar']}")
    print(json.dumps({k: summary[k] for k in ("n_runs", *SUMMARY_KEYS, "meets_bar",
                                              "shipped_run")}, indent=1))
    if not args.no_copy:
        src = args.runs[chosen] / "best"
        dst = PRETRAINED_DIR / PRETRAINED_STEM
        PRETRAINED_DIR.mkdir(parents=True, exist_ok=True)
        for ext in (".zip", ".pkl"):
            shutil.copyfile(src.with_suffix(ext), dst.with_suffix(ext))
        meta = {**metas[chosen], "over_training_seeds": summary}
        dst.with_suffix(".json").write_text(json.dumps(meta, indent=2) + "\n")
        print(f"shipped {src} -> {dst}.*")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
