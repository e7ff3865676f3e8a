"""Multi-seed training and hyperparameter sweeps on Ray Tune (the optional ``[sweep]`` extra).

``python -m agents.sweep --config agents/configs/ppo_robust.yaml --seeds 0 1 2 3 [--algo ppo]
[--base madrc] [--timesteps N] [--grid KEY=V1,V2 ...] [--workers W] [--address HOST:PORT]
[--out DIR] [--no-final-eval]`` (also ``firetruck-sweep``).

Each trial is one ``agents.train`` run (a seed and one grid point), in the run folder layout
``agents.train`` writes, and reports its validation figures to Tune at every validation
(``step``, ``score``, ``best_score``, ...). The sweep's folder::

    <out>/sweep.json        trials, overrides, commands, status and figures (read from the runs)
    <out>/configs/g<k>.yaml the config of grid point k (the file the trials' --config names)
    <out>/<trial>/          one agents.train run: s<seed>, or g<k>_s<seed> with a grid
    <out>/logs/<trial>.log  what the run printed
    <out>/tune/             Ray Tune's own records (per-trial result.json, progress.csv, errors)

A trial's run is the same, bit for bit, as its command (``sweep.json``, ``state.json``) run
plainly. Ray: embedded and local with ``--workers`` CPUs by default, or an existing cluster
with ``--address`` (then ``--out`` must be a folder every node sees, and the project must be
installed on every node); see :mod:`agents._ray` for threads.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .config import ALGOS
from .files import write_json_atomic
from .sweep_plan import (
    GRID_FORM,
    Trial,
    grid_points,
    infer_algo,
    parse_grid,
    plan,
    write_configs,
)

Log = Callable[[str], None]


def _log(msg: str) -> None:
    print(msg, flush=True)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="firetruck-sweep", description=__doc__.splitlines()[0])
    p.add_argument("--config", type=Path, required=True, help="the training config (YAML)")
    p.add_argument("--algo", choices=ALGOS, default=None,
                   help="default: the algorithm the config's file name starts with")
    p.add_argument("--base", default="madrc", type=str.lower,
                   help="baseline of the residual, as agents.train --base (default madrc)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0], metavar="SEED",
                   help="training seeds, one trial each per grid point (default 0)")
    p.add_argument("--timesteps", type=int, default=None,
                   help="env steps per trial (default: the config's n_timesteps)")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2",
                   help=f"a config key and its values, {GRID_FORM}; repeat for more keys "
                        "(their cartesian product)")
    p.add_argument("--workers", type=int, default=None,
                   help="trials at once: the CPUs of the embedded Ray (default min(2, CPUs)); "
                        "with --address at most that many (default: as the cluster's CPUs "
                        "allow)")
    p.add_argument("--address", default=None,
                   help="an existing Ray cluster, HOST:PORT of its head (default: an embedded "
                        "local Ray)")
    p.add_argument("--out", type=Path, default=None,
                   help="the sweep's folder (default runs/sweep_<config name>); must not hold "
                        "files")
    p.add_argument("--no-final-eval", action="store_true",
                   help="each run skips the held-out evaluation of its best model")
    args = p.parse_args(argv)
    if args.timesteps is not None and args.timesteps < 1:
        p.error(f"--timesteps = {args.timesteps} must be >= 1")
    if args.workers is not None and args.workers < 1:
        p.error(f"--workers = {args.workers} must be >= 1")
    if args.workers is None and args.address is None:
        args.workers = min(2, os.cpu_count() or 1)
    return args


def _threads() -> dict[str, int]:
    """The thread settings a trial runs with (reported to Tune, so a sweep shows them)."""
    import torch

    return {"torch_threads": int(torch.get_num_threads()),
            **{k.lower(): int(os.environ.get(k, "0")) for k in ("OMP_NUM_THREADS",
                                                                 "OPENBLAS_NUM_THREADS")}}


def _trial(config: dict[str, Any]) -> None:
    """Ray Tune's trainable: one ``agents.train`` run, its validations reported to Tune."""
    from ray import tune

    from .train import parse_args as train_args
    from .train import run

    spec = config["trial"]
    log_path = Path(spec["log"])
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with log_path.open("a", encoding="utf-8") as fh:
        def log(msg: str) -> None:
            fh.write(msg + "\n")
            fh.flush()

        def on_eval(figures: dict[str, Any]) -> None:
            tune.report({**figures, **_threads(), "done": False})

        out = run(train_args(spec["argv"]), log=log, on_eval=on_eval, command=spec["command"])
    state = json.loads((out / "state.json").read_text(encoding="utf-8"))
    tune.report({"step": int(state["steps"]), "best_score": float(state["best_score"]),
                 **_threads(), "done": True})


def _trial_name(trial: Any) -> str:
    return str(trial.config["trial"]["name"])


def _reporter(log: Log) -> Any:
    """A Tune callback that prints one line per report and per end of a trial."""
    from ray import tune

    class Reporter(tune.Callback):
        def on_trial_result(self, iteration: int, trials: list, trial: Any, result: dict,
                            **info: Any) -> None:
            if result.get("done"):
                return
            log(f"[sweep] {_trial_name(trial)}: step {result['step']:,}, validation score "
                f"{result['score']:.4f} (best {result['best_score']:.4f}), J "
                f"{100 * result['improvement_vs_madrc']:+.1f} % vs MADRC")

        def on_trial_complete(self, iteration: int, trials: list, trial: Any,
                              **info: Any) -> None:
            log(f"[sweep] {_trial_name(trial)}: done")

        def on_trial_error(self, iteration: int, trials: list, trial: Any,
                           **info: Any) -> None:
            log(f"[sweep] {_trial_name(trial)}: FAILED (see {trial.path}/error.txt)")

    return Reporter()


def run_trials(trials: Sequence[Trial], out: Path, workers: int | None,
               address: str | None = None, log: Log = _log) -> dict[str, str | None]:
    """Every trial on Ray Tune, at most ``workers`` at once, one CPU each; the error text of
    each trial that failed (None for the others)."""
    from ._ray import ray_session

    specs = [{"name": t.name, "argv": list(t.argv), "command": t.command,
              "log": str(out / "logs" / f"{t.name}.log")} for t in trials]
    with ray_session(workers, address, "agents.sweep") as ray:
        from ray import tune

        log(f"[sweep] Ray {ray.__version__}: {len(trials)} trial(s) on "
            f"{'the cluster at ' + address if address else 'an embedded local Ray'}, "
            f"{workers or 'as many as the CPUs allow'} at once")
        tuner = tune.Tuner(
            tune.with_resources(_trial, {"cpu": 1}),
            param_space={"trial": tune.grid_search(specs)},
            tune_config=tune.TuneConfig(max_concurrent_trials=workers,
                                        trial_name_creator=_trial_name,
                                        trial_dirname_creator=_trial_name),
            run_config=tune.RunConfig(name="tune", storage_path=str(out), verbose=0,
                                      callbacks=[_reporter(log)],
                                      failure_config=tune.FailureConfig(max_failures=0)))
        grid = tuner.fit()
        errors: dict[str, str | None] = {t.name: None for t in trials}
        for res in grid:
            if res.error is not None:
                errors[res.config["trial"]["name"]] = f"{type(res.error).__name__}: {res.error}"
    return errors


def record(trial: Trial, error: str | None) -> dict[str, Any]:
    """A trial's entry of ``sweep.json``: its plan and, from its run folder, its figures."""
    rec: dict[str, Any] = {"name": trial.name, "seed": trial.seed, "grid_index": trial.grid_index,
                           "overrides": trial.overrides, "config": str(trial.config_file),
                           "run_dir": str(trial.run_dir), "command": trial.command,
                           "status": "failed" if error else "done", "error": error}
    state_path = trial.run_dir / "state.json"
    if state_path.is_file():
        state = json.loads(state_path.read_text(encoding="utf-8"))
        rec.update(steps=state.get("steps"), wall_time_s=state.get("wall_time_s"),
                   best_validation_score=state.get("best_score"))
    best = trial.run_dir / "best.json"
    if best.is_file():
        meta = json.loads(best.read_text(encoding="utf-8"))
        rec["best_steps"] = meta.get("steps")
        held = meta.get("held_out")
        if held:  # for information: trials are ranked on validation, never on these
            rec["held_out"] = {k: held[k] for k in ("improvement_vs_madrc",
                                                    "force_rms_ratio_vs_madrc", "meets_bar")}
    return rec


def by_grid_point(records: Sequence[dict[str, Any]], points: Sequence[dict[str, Any]]
                  ) -> list[dict[str, Any]]:
    """Per grid point: its overrides and the best validation score over its seeds."""
    out = []
    for k, point in enumerate(points):
        scores = [r["best_validation_score"] for r in records
                  if r["grid_index"] == k and r.get("best_validation_score") is not None]
        entry: dict[str, Any] = {"grid_index": k, "overrides": point, "runs": len(scores)}
        if scores:
            v = np.asarray(scores, dtype=float)
            entry["best_validation_score"] = {"mean": float(v.mean()), "std": float(v.std()),
                                              "min": float(v.min()), "max": float(v.max())}
        out.append(entry)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    from ._ray import require_ray

    try:
        require_ray("agents.sweep", local=args.address is None)
        algo = infer_algo(args.config, args.algo)
        grid = parse_grid(args.grid)
        out = (args.out or Path("runs") / f"sweep_{args.config.stem}").resolve()
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise ValueError(f"--out {out} holds files; choose another --out (each run of a "
                             "previous sweep continues with its command from sweep.json plus "
                             "--resume)")
        trials, sections = plan(args.config, algo, args.base, args.seeds, grid, out,
                                args.timesteps, final_eval=not args.no_final_eval)
    except (ImportError, ValueError, OSError) as exc:
        print(f"firetruck-sweep: error: {exc}", file=sys.stderr)
        return 2
    write_configs(sections, out)
    points = grid_points(grid)
    doc: dict[str, Any] = {"command": "python -m agents.sweep " + " ".join(sys.argv[1:]),
                           "config": str(args.config.resolve()), "algo": algo,
                           "base": args.base, "timesteps": args.timesteps,
                           "seeds": list(args.seeds), "grid": grid, "workers": args.workers,
                           "address": args.address,
                           "trials": [record(t, None) | {"status": "planned"} for t in trials]}
    write_json_atomic(out / "sweep.json", doc)
    t0 = time.perf_counter()
    errors = run_trials(trials, out, args.workers, args.address)
    doc["wall_time_s"] = time.perf_counter() - t0
    doc["trials"] = [record(t, errors[t.name]) for t in trials]
    doc["grid_points"] = by_grid_point(doc["trials"], points)
    write_json_atomic(out / "sweep.json", doc)
    print(summary_text(doc))
    failed = [t["name"] for t in doc["trials"] if t["status"] == "failed"]
    if failed:
        print(f"firetruck-sweep: {len(failed)} trial(s) failed: {', '.join(failed)} (errors in "
              f"{out / 'sweep.json'} and {out / 'tune'})", file=sys.stderr)
        return 1
    return 0


def summary_text(doc: dict[str, Any]) -> str:
    """The sweep as a plain-text table: one line per trial, then one per grid point."""
    lines = [f"sweep of {len(doc['trials'])} trial(s) in {doc.get('wall_time_s', 0.0):.0f} s"]
    for t in doc["trials"]:
        score = t.get("best_validation_score")
        lines.append(f"  {t['name']:>12}  {t['status']:>6}  steps {t.get('steps') or 0:>9,}  "
                     f"best validation score {'-' if score is None else f'{score:.4f}'}  "
                     f"{t.get('wall_time_s') or 0:.0f} s  {t['overrides'] or ''}")
    if len(doc.get("grid_points", ())) > 1:
        for g in doc["grid_points"]:
            s = g.get("best_validation_score")
            text = "-" if s is None else f"{s['mean']:.4f} ± {s['std']:.4f} over {g['runs']}"
            lines.append(f"  grid point {g['grid_index']} {g['overrides']}: {text}")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
