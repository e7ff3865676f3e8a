"""Train a PPO / SAC / TD3 agent on FireTruckAttitude-v0, residual on a baseline or from scratch.

``python -m agents.train --algo ppo --base madrc --timesteps N --seed S [--config PATH]
[--out DIR] [--resume]`` (also the console script ``firetruck-train``).

A run directory holds ``tb/`` (TensorBoard), ``checkpoints/`` (model, VecNormalize state and,
for SAC/TD3, the replay buffer every ``checkpoint_freq`` steps and at the end,
:mod:`agents.checkpoints`), ``best.{zip,npz,json}`` (the agent with the best validation
score), ``final.*`` and ``state.json`` (command, references, best score, steps, wall time).
``--resume`` continues from the newest complete checkpoint and refuses if there is none; a
fresh run refuses a folder that already holds one. ``--base none`` learns the whole force and
drops the config's env kwargs that only make sense with a base controller (it says which).
Training roads come from the training seed range only; the periodic evaluation uses the
validation seeds and the final report the held-out seeds (:mod:`agents.seeds`).
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .config import TrainConfig, load_config
from .files import write_json_atomic
from .seeds import HELD_OUT_ROAD_SEEDS, draw_training_seed

REFERENCE_RNG_SEED = 20_240_611  # fixed stream of training-range seeds for reward references
BASE_ONLY_ENV_KWARGS = ("include_base_force", "controller_kwargs", "residual_scale")
"""Env kwargs that the env rejects without a base controller (dropped with ``--base none``)."""
Log = Callable[[str], None]


class TrainError(ValueError):
    """A training request that cannot run (printed without a traceback by :func:`main`)."""


def _log(msg: str) -> None:
    print(msg, flush=True)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    import baselines

    bases = (*baselines.CONTROLLERS, "none")
    p = argparse.ArgumentParser(prog="firetruck-train", description=__doc__.splitlines()[0])
    p.add_argument("--algo", choices=("ppo", "sac", "td3"), required=True)
    p.add_argument("--base", default="madrc", type=str.lower, choices=bases, metavar="BASE",
                   help="baseline the residual is added to, one of " + ", ".join(bases)
                        + " ('none': learn the whole force); default madrc")
    p.add_argument("--timesteps", type=int, default=None,
                   help="total env steps (default: the config's n_timesteps); rounded up to "
                        "whole rollouts")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the model and of the training-road stream (default 0)")
    p.add_argument("--config", default=None, help="YAML file (default agents/configs/ALGO.yaml)")
    p.add_argument("--out", default=None, help="run directory (default runs/ALGO_BASE_sSEED)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in --out from its newest complete checkpoint")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-final-eval", action="store_true",
                   help="skip the held-out evaluation of the best model at the end")
    args = p.parse_args(argv)
    if args.timesteps is not None and args.timesteps < 1:
        p.error(f"--timesteps = {args.timesteps} must be >= 1")
    if args.threads < 1:
        p.error(f"--threads = {args.threads} must be >= 1")
    return args


def reward_kwargs(cfg: TrainConfig, env_kwargs: dict[str, Any]) -> dict[str, Any] | None:
    """Kwargs of :class:`agents.envs.AttitudeCostReward`: references measured on roads from the
    training seed range (passive and MADRC RMS), plus the config's weights."""
    if cfg.reward is None:
        return None
    from .evaluate import ZeroPolicy, episode_metrics, rollout, with_base

    rcfg = dict(cfg.reward)
    n_ref = int(rcfg.pop("reference_seeds", 4))
    rcfg.pop("twin", None)
    rng = np.random.default_rng(REFERENCE_RNG_SEED)
    seeds = [draw_training_seed(rng) for _ in range(n_ref)]
    keys = ("rms_heave_m", "rms_pitch_rad", "rms_roll_rad")
    ref = {}
    for base in ("passive", "madrc"):
        m = [episode_metrics(g) for g in rollout(ZeroPolicy(), with_base(env_kwargs, base),
                                                 seeds)]
        ref[base] = m
    return {"passive_rms": [float(np.mean([m[k] for m in ref["passive"]])) for k in keys],
            "base_rms": [float(np.mean([m[k] for m in ref["madrc"]])) for k in keys],
            "base_force_rms_n": float(np.mean([m["force_rms_n"] for m in ref["madrc"]])),
            **rcfg}


def env_kwargs_for(cfg: TrainConfig, base: str | None, log: Log = _log
                   ) -> tuple[dict[str, Any], dict[str, Any]]:
    """(evaluation env kwargs, training env kwargs) for ``base``, validated by the env's own
    config; with ``base=None`` the base-controller-only kwargs are dropped with a note."""
    from truck_env.config import build_config_checked

    env_kwargs = {**cfg.env_kwargs, "base_controller": base}
    train_kwargs = dict(cfg.train_env_kwargs)
    if base is None:
        dropped = {k: v for d in (env_kwargs, train_kwargs) for k, v in d.items()
                   if k in BASE_ONLY_ENV_KWARGS}
        if dropped:
            log("[train] --base none: dropping the config's env kwargs that need a base "
                "controller: " + ", ".join(f"{k}={v!r}" for k, v in dropped.items()))
        env_kwargs = {k: v for k, v in env_kwargs.items() if k not in BASE_ONLY_ENV_KWARGS}
        train_kwargs = {k: v for k, v in train_kwargs.items() if k not in BASE_ONLY_ENV_KWARGS}
    train_kwargs = {**env_kwargs, **train_kwargs}
    for where, kw in (("env_kwargs", env_kwargs), ("train_env_kwargs", train_kwargs)):
        try:
            build_config_checked(**kw)
        except (TypeError, ValueError) as exc:
            raise TrainError(f"config {where} with --base {base or 'none'}: {exc}") from exc
    return env_kwargs, train_kwargs


def _plain(x: Any) -> Any:
    return json.loads(json.dumps(x))


def resume_state(out: Path, algo: str, seed: int, env_kwargs: dict[str, Any], cfg: TrainConfig
                 ) -> dict[str, Any]:
    """The saved state of the run in ``out``, checked against this request."""
    path = out / "state.json"
    if not path.is_file():
        raise TrainError(f"--resume: {path} does not exist, there is no run to resume in "
                         f"{out} (start it without --resume)")
    state = json.loads(path.read_text(encoding="utf-8"))
    for key, want in (("algo", algo), ("seed", seed), ("env_kwargs", _plain(env_kwargs)),
                      ("config", _plain(cfg.to_dict()))):
        have = state.get(key)
        if have != want:
            if isinstance(have, dict) and isinstance(want, dict):
                diff = sorted(k for k in set(have) | set(want) if have.get(k) != want.get(k))
                what = "; ".join(f"{k}: run {have.get(k)!r}, now {want.get(k)!r}" for k in diff)
            else:
                what = f"run {have!r}, now {want!r}"
            raise TrainError(f"--resume: this command differs from the run in {out} in {key} "
                             f"({what}); use the run's own --algo, --seed, --base and "
                             "--config, or a new --out")
    return state


def _rollout_size(model: Any) -> int | None:
    """Env steps per iteration of ``learn`` (PPO: n_steps × n_envs; SAC/TD3 with a step
    train_freq: frequency × n_envs; None if counted in episodes)."""
    if hasattr(model, "n_steps") and hasattr(model, "rollout_buffer"):
        return int(model.n_steps * model.n_envs)
    tf = getattr(model, "train_freq", None)
    if tf is not None and getattr(tf.unit, "value", None) == "step":
        return int(tf.frequency * model.n_envs)
    return None


def run(args: argparse.Namespace, log: Log = _log,
        on_eval: Callable[[dict[str, Any]], None] | None = None,
        command: str | None = None) -> Path:
    """One training run into ``args.out``. ``on_eval``: called after every validation with
    its figures (:data:`agents.callbacks.EVAL_REPORT_KEYS`, step, score, best score), e.g. by a
    Ray Tune trial; ``command``: the command recorded in ``state.json`` (default: this
    process's command line; a sweep's trial gives the equivalent plain command)."""
    t_start = time.perf_counter()
    log("[train] loading torch and Stable-Baselines3 ...")
    from ._deps import require_rl

    require_rl("training")  # the config is checked against SB3's signatures
    cfg = load_config(args.algo, args.config)
    base = None if args.base in (None, "none") else args.base
    requested = args.timesteps if args.timesteps is not None else cfg.n_timesteps
    out = Path(args.out or f"runs/{args.algo}_{base or 'scratch'}_s{args.seed}")
    log(f"[train] {args.algo}, base {base or 'none'}, seed {args.seed}, {requested:,} steps "
        f"-> {out}")
    env_kwargs, train_kwargs = env_kwargs_for(cfg, base, log)
    ckpt_dir = out / "checkpoints"
    if args.resume:
        state = resume_state(out, args.algo, args.seed, env_kwargs, cfg)
    elif (out / "state.json").exists() or any(ckpt_dir.glob("ckpt_*")):
        raise TrainError(f"{out} already holds a run (state.json / checkpoints): continue it "
                         "with --resume, or choose another --out")
    import torch
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from .callbacks import TrainingCallback
    from .checkpoints import complete_checkpoints, incomplete_checkpoints
    from .envs import env_factory, make_vec_env

    torch.set_num_threads(max(1, args.threads))
    if args.resume:
        ckpts = complete_checkpoints(ckpt_dir, need_buffer=args.algo != "ppo")
        for bad in incomplete_checkpoints(ckpt_dir, need_buffer=args.algo != "ppo"):
            log(f"[train] skipping incomplete checkpoint {bad.name} (truncated or missing its "
                "VecNormalize / replay-buffer files)")
        if not ckpts:
            raise TrainError(f"--resume: no complete checkpoint in {ckpt_dir}; nothing to "
                             "resume from (start a new run with another --out)")
    else:  # the folder appears with the first file written (state.json), after every check
        prog = ("python -m agents.train" if Path(sys.argv[0]).name == "train.py"
                else Path(sys.argv[0]).name)
        state = {"command": command or f"{prog} {shlex.join(sys.argv[1:])}", "algo": args.algo,
                 "seed": args.seed, "env_kwargs": env_kwargs, "config": cfg.to_dict(),
                 "last_eval_step": 0, "last_checkpoint_step": 0, "wall_time_s": 0.0,
                 "steps": 0}
        if cfg.reward is not None:
            t0 = time.perf_counter()
            log(f"[train] reward references: passive and MADRC on "
                f"{cfg.reward.get('reference_seeds', 4)} training roads ...")
            state["reward_kwargs"] = reward_kwargs(cfg, env_kwargs)
            log(f"[train]   done in {time.perf_counter() - t0:.1f} s")
        else:
            state["reward_kwargs"] = None
    t0, wall0 = time.perf_counter(), float(state.get("wall_time_s", 0.0))
    state_path = out / "state.json"

    def save_state() -> None:
        state["wall_time_s"] = wall0 + time.perf_counter() - t0
        write_json_atomic(state_path, state)

    log(f"[train] building {cfg.n_envs} training envs ({cfg.vec_env}) ...")
    if cfg.vec_env == "native":
        from .vec import TruckVecEnv

        twin = bool((cfg.reward or {}).get("twin", False))
        raw = VecMonitor(TruckVecEnv(cfg.n_envs, train_kwargs, state["reward_kwargs"],
                                     cfg.train_mix, twin=twin))
    else:
        if (cfg.reward or {}).get("twin") or any(m["reward_scale"] != 1.0
                                                 for m in cfg.train_mix):
            raise TrainError(f"vec_env = {cfg.vec_env!r}: reward.twin and train_mix "
                             "reward_scale need vec_env: native")
        raw = make_vec_env([env_factory(train_kwargs, state["reward_kwargs"], mix=cfg.train_mix)
                            for _ in range(cfg.n_envs)], cfg.vec_env)
    raw.seed(args.seed)
    if cfg.obs_filter_alpha is not None:
        from .vec import LowPassVecEnv

        raw = LowPassVecEnv(raw, cfg.obs_filter_alpha)
    if args.resume:
        venv, model = _restore(args.algo, raw, ckpts, out, state, log)
    else:
        gamma = float(cfg.algo_kwargs.get("gamma", 0.99))
        venv = VecNormalize(raw, **{"gamma": gamma, **cfg.normalize})
        model = build_model(cfg, venv, args.seed, out, residual=base is not None,
                            env_kwargs=env_kwargs)
    per_iter = _rollout_size(model)
    target = math.ceil(requested / per_iter) * per_iter if per_iter else requested
    if target != requested:
        log(f"[train] {requested:,} steps round up to {target:,}: {args.algo} collects whole "
            f"rollouts of {per_iter:,} env steps")
    state["timesteps"] = target
    save_state()
    remaining = target - model.num_timesteps
    log(f"[train] {remaining:,} steps to go (setup {time.perf_counter() - t_start:.1f} s)")
    if remaining > 0:
        model.learn(total_timesteps=remaining,
                    callback=TrainingCallback(cfg, out, env_kwargs, state, save_state, log,
                                              on_eval=on_eval),
                    progress_bar=not args.no_progress, reset_num_timesteps=not args.resume,
                    tb_log_name="run")
    from .agent import ResidualAgent, snapshot_normalizer

    ResidualAgent(model, snapshot_normalizer(venv), args.algo, env_kwargs,
                  obs_filter_alpha=cfg.obs_filter_alpha).save(
        out / "final", steps=model.num_timesteps)
    venv.close()
    state["steps"] = int(model.num_timesteps)
    save_state()
    if not args.no_final_eval and (out / "best.npz").exists():
        final_evaluation(out, env_kwargs, state, log)
    return out


def _restore(algo: str, raw: Any, ckpts: Sequence[Any], out: Path, state: dict[str, Any],
             log: Log) -> tuple[Any, Any]:
    """VecNormalize + model of the newest checkpoint that loads (older ones as fallback)."""
    import zipfile

    from .checkpoints import load_replay_buffer, restore_vecnormalize
    from .config import algo_class

    for ckpt in reversed(ckpts):
        try:
            venv = restore_vecnormalize(raw, ckpt.vecnormalize)
            model = algo_class(algo).load(ckpt.model, env=venv, device="cpu",
                                          tensorboard_log=str(out / "tb"))
            if algo != "ppo":
                load_replay_buffer(model.replay_buffer, ckpt.replay_buffer)
        except (ValueError, KeyError, OSError, RuntimeError, EOFError,
                zipfile.BadZipFile) as exc:
            log(f"[train] checkpoint {ckpt.model.name} does not load ({exc}); trying an "
                "older one")
            continue
        steps = int(model.num_timesteps)
        state.update(steps=steps, last_checkpoint_step=steps,
                     last_eval_step=min(int(state.get("last_eval_step", 0)), steps))
        best = out / "best.json"
        if best.is_file():  # the best model on disk stays the one to beat
            state["best_score"] = json.loads(best.read_text())["validation_score"]
        state.setdefault("resumed", []).append({"from_step": steps,
                                                "checkpoint": ckpt.model.name})
        log(f"[train] resuming from {ckpt.model.name} at step {steps:,}")
        return venv, model
    raise TrainError(f"--resume: no checkpoint in {out / 'checkpoints'} loads")


def final_evaluation(out: Path, env_kwargs: dict[str, Any], state: dict[str, Any],
                     log: Log) -> None:
    """The held-out figures of ``best`` (numpy policy), written into ``best.json``."""
    from .agent import write_metadata
    from .evaluate import compare
    from .numpy_policy import load_policy, read_metadata

    log(f"[held-out] evaluating the best model on {len(HELD_OUT_ROAD_SEEDS)} held-out roads ...")
    best = load_policy(out / "best")
    res = compare(best, env_kwargs, HELD_OUT_ROAD_SEEDS)
    res.pop("references")
    meta = read_metadata(out / "best")
    meta.update(held_out=res, command=state["command"], seed=state["seed"],
                total_steps=state["steps"], wall_time_s=state["wall_time_s"],
                reward_kwargs=state["reward_kwargs"], config=state["config"])
    write_metadata(out / "best", meta)
    log(f"[held-out] J {res['J_agent_mean']:.4f} ± {res['J_agent_std']:.4f} vs MADRC "
        f"{res['J_madrc_mean']:.4f}: {100 * res['improvement_vs_madrc']:+.1f} %, force "
        f"x{res['force_rms_ratio_vs_madrc']:.3f}, ptp ok {res['bump_ptp_not_worse']}, "
        f"meets bar {res['meets_bar']}")


def build_model(cfg: TrainConfig, venv: Any, seed: int, out: Path, residual: bool,
                env_kwargs: dict[str, Any] | None = None) -> Any:
    """The SB3 model for a fresh run (``venv``: the VecNormalize; with ``symmetry: mirror``
    its statistics are made mirror-symmetric here, ``env_kwargs`` give the obs layout)."""
    from stable_baselines3.common.noise import NormalActionNoise

    from .config import algo_class, build_algo_kwargs, build_policy_kwargs
    from .policies import zero_init_residual

    cls = algo_class(cfg.algo)
    kwargs = build_algo_kwargs(cfg)
    if cfg.noise_type == "normal":
        n = venv.action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n), cfg.noise_std * np.ones(n))
    policy: Any = cfg.policy
    policy_kwargs = build_policy_kwargs(cfg.policy_kwargs)
    if cfg.symmetry == "mirror":
        from .symmetry import (
            MirrorActorCriticPolicy,
            mirror_policy_kwargs,
            observation_mirror_for,
            symmetrize_normalizer,
        )

        kw = env_kwargs if env_kwargs is not None else cfg.env_kwargs
        mirror = observation_mirror_for(kw)
        normalized = bool(getattr(venv, "norm_obs", False))
        symmetrize_normalizer(venv, mirror)
        policy = MirrorActorCriticPolicy
        policy_kwargs.update(mirror_policy_kwargs(mirror, normalized,
                                                  kw.get("action_layout", "wheels")))
    model = cls(policy, venv, seed=seed, tensorboard_log=str(out / "tb"), device="cpu",
                policy_kwargs=policy_kwargs, **kwargs)
    if residual:
        zero_init_residual(model)
    return model


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        run(args)
    except (TrainError, ImportError) as exc:
        print(f"firetruck-train: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
