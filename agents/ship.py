"""Summarise training runs over seeds and ship the best one as a pretrained agent.

``python -m agents.ship RUN_DIR [RUN_DIR ...] [--name NAME] [--no-copy] [--force]``: for each
run, the held-out figures of its best model (computed if ``best.json`` lacks them), then mean
and spread over the runs; the run with the best *validation* score (never the held-out one,
so the test seeds do not pick the model) is copied to ``agents/pretrained/NAME.{npz,json,zip}``
with all figures in its JSON. An agent already shipped under NAME is replaced only if the
candidate meets the bar recorded in its held-out evaluation (``meets_bar``), or with
``--force``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .agent import load_agent, load_checkpoint, write_metadata
from .evaluate import TABLE5_SCENARIOS, compare, score
from .files import write_atomic, write_json_atomic
from .numpy_policy import load_policy, policy_files_exist, read_metadata
from .registry import DEFAULT_PRETRAINED, PRETRAINED_DIR
from .seeds import HELD_OUT_ROAD_SEEDS, VALIDATION_ROAD_SEEDS

SUMMARY_KEYS = ("improvement_vs_madrc", "force_rms_ratio_vs_madrc", "J_agent_mean",
                "J_madrc_mean")


def held_out(run: Path, recompute: bool = False) -> dict[str, Any]:
    """The held-out figures of a run's best model (cached in its best.json)."""
    best = run / "best"
    if not policy_files_exist(best):
        raise FileNotFoundError(f"{best}: no numpy export ({best}.npz + .json); a run saved "
                                f"before that format converts with python -m agents.export "
                                f"{best} --legacy-pkl")
    meta = read_metadata(best)
    if recompute or "held_out" not in meta:
        agent = load_policy(best)
        res = compare(agent, agent.env_kwargs, HELD_OUT_ROAD_SEEDS)
        res.pop("references")
        meta["held_out"] = res
        write_metadata(best, meta)
    return meta


def reselect(run: Path, references: dict[str, Any] | None = None,
             n_seeds: int | None = None) -> dict[str, Any]:
    """Score every checkpoint and the final model of a run on the validation seeds (the run's
    ``eval_seeds`` or ``n_seeds``) with the current :func:`agents.evaluate.score` and make the
    winner the run's ``best.*``."""
    from .checkpoints import complete_checkpoints

    state = json.loads((run / "state.json").read_text())
    seeds = VALIDATION_ROAD_SEEDS[:n_seeds or state["config"]["eval_seeds"]]
    candidates = [load_checkpoint(run, c.steps)
                  for c in complete_checkpoints(run / "checkpoints")]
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
    if best is None:
        raise FileNotFoundError(f"{run}: no complete checkpoint and no final model")
    s, agent, res = best
    steps = int(agent.model.num_timesteps)
    meta = {k: state[k] for k in ("command", "seed", "reward_kwargs", "config")}
    agent.save(run / "best", steps=steps, validation=res, validation_score=s,
               total_steps=state.get("steps"), wall_time_s=state.get("wall_time_s"),
               selected_from=agent.metadata.get("checkpoint", "final"), **meta)
    return references


def summarise(metas: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean, sample std, min and max over runs of the held-out figures; bar per run."""
    out: dict[str, Any] = {"n_runs": len(metas)}
    for key in SUMMARY_KEYS:
        v = np.array([m["held_out"][key] for m in metas])
        out[key] = {"mean": float(v.mean()),
                    "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,  # sample std
                    "min": float(v.min()), "max": float(v.max())}
    out["bump_ptp_not_worse"] = [bool(m["held_out"]["bump_ptp_not_worse"]) for m in metas]
    out["meets_bar"] = [bool(m["held_out"]["meets_bar"]) for m in metas]
    out["seeds"] = [m.get("seed") for m in metas]
    out["steps"] = [m.get("total_steps", m.get("steps")) for m in metas]
    out["best_steps"] = [m.get("steps") for m in metas]
    out["wall_time_s"] = [m.get("wall_time_s") for m in metas]
    out["commands"] = [m.get("command") for m in metas]
    return out


def ship(src: Path, name: str, meta: dict[str, Any], force: bool = False) -> Path:
    """Copy the exported agent at stem ``src`` to ``agents/pretrained/<name>.*`` with ``meta``
    as its JSON. Refuses (ValueError) to replace a shipped agent unless ``meta["held_out"]``
    says the candidate meets the bar, or ``force``."""
    if not name or Path(name).name != name or name.startswith("."):
        raise ValueError(f"name = {name!r} must be a plain file stem (no folder)")
    dst = PRETRAINED_DIR / name
    held = meta.get("held_out") or {}
    if policy_files_exist(dst) and not held.get("meets_bar") and not force:
        raise ValueError(f"refusing to replace the shipped agent {name!r}: the candidate "
                         f"{src} does not meet the bar in its held-out evaluation "
                         f"(J {100 * held.get('improvement_vs_madrc', float('nan')):+.1f} % vs "
                         f"MADRC, force x{held.get('force_rms_ratio_vs_madrc', float('nan')):.3f}"
                         f", bump p2p not worse {held.get('bump_ptp_not_worse')}); --force "
                         "replaces it anyway, --name ships it beside it")
    PRETRAINED_DIR.mkdir(parents=True, exist_ok=True)
    for ext in (".npz", ".zip"):  # each atomically: a reader never sees half a file
        data = src.with_suffix(ext).read_bytes()
        write_atomic(dst.with_suffix(ext), lambda fh, data=data: fh.write(data))
    write_json_atomic(dst.with_suffix(".json"), meta)
    dst.with_suffix(".pkl").unlink(missing_ok=True)  # statistics of the old format, unread
    load_policy(dst)  # the shipped files load
    return dst


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.ship", description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path, help="training run directories")
    p.add_argument("--name", default=DEFAULT_PRETRAINED,
                   help=f"name to ship under, agents/pretrained/NAME.* (default "
                        f"{DEFAULT_PRETRAINED})")
    p.add_argument("--no-copy", action="store_true", help="summarise only")
    p.add_argument("--force", action="store_true",
                   help="replace a shipped agent even if the candidate does not meet the bar")
    p.add_argument("--recompute", action="store_true",
                   help="evaluate again even if best.json holds held-out figures (e.g. after "
                        "the env changed)")
    p.add_argument("--reselect", action="store_true",
                   help="re-pick each run's best model among its checkpoints on the validation "
                        "seeds with the current score (implies --recompute)")
    p.add_argument("--eval-seeds", type=int, default=None,
                   help="number of validation seeds for --reselect (default: the run's)")
    args = p.parse_args(argv)
    missing = [str(r) for r in args.runs if not r.is_dir()]
    if missing:
        p.error(f"run directories {missing} do not exist")
    if args.reselect:
        refs = None
        for r in args.runs:
            print(f"reselecting {r}", flush=True)
            refs = reselect(r, refs, args.eval_seeds)
    try:
        metas = [held_out(r, args.recompute or args.reselect) for r in args.runs]
    except FileNotFoundError as exc:
        print(f"agents.ship: error: {exc}", file=sys.stderr)
        return 2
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
        try:
            dst = ship(src, args.name, {**metas[chosen], "over_training_seeds": summary},
                       force=args.force)
        except ValueError as exc:
            print(f"agents.ship: error: {exc}", file=sys.stderr)
            return 1
        print(f"shipped {src} -> {dst}.{{npz,json,zip}}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
