"""Train a PPO / SAC / TD3 agent on FireTruckAttitude-v0, residual on a baseline or from scratch.

``python -m agents.train --algo ppo --base madrc --timesteps N --seed S [--config PATH]
[--out DIR] [--resume]`` (also the console script ``firetruck-train``).

A run directory holds ``tb/`` (TensorBoard), ``checkpoints/`` (model, VecNormalize and, for
SAC/TD3, the replay buffer every ``checkpoint_freq`` steps), ``best`` (the agent with the best
validation score, as ``best.zip / .pkl / .json``), ``final.*`` and ``state.json`` (references,
best score, wall time, so that ``--resume`` continues where the last checkpoint left off).
Training roads come from the training seed range only; the periodic evaluation uses the
validation seeds and the final report the held-out seeds (:mod:`agents.seeds`).
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .config import TrainConfig, algo_class, build_algo_kwargs, build_policy_kwargs, load_config
from .seeds import HELD_OUT_ROAD_SEEDS, VALIDATION_ROAD_SEEDS, draw_training_seed

REFERENCE_RNG_SEED = 20_240_611  # fixed stream of training-range seeds for reward references


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="firetruck-train", description=__doc__.splitlines()[0])
    p.add_argument("--algo", choices=("ppo", "sac", "td3"), required=True)
    p.add_argument("--base", default="madrc",
                   help="baseline the residual is added to (e.g. madrc, adrc, passive), "
                        "or 'none' to learn the whole force")
    p.add_argument("--timesteps", type=int, default=None, help="default: the config's")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--config", default=None, help="YAML file (default agents/configs/ALGO.yaml)")
    p.add_argument("--out", default=None, help="run directory (default runs/ALGO_BASE_sSEED)")
    p.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-final-eval", action="store_true",
                   help="skip the held-out evaluation of the best model at the end")
    args = p.parse_args(argv)
    if args.timesteps is not None and args.timesteps < 1:
        p.error(f"--timesteps = {args.timesteps} must be >= 1")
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


def latest_checkpoint(ckpt_dir: Path) -> tuple[int, Path] | None:
    best: tuple[int, Path] | None = None
    for f in ckpt_dir.glob("ckpt_*_steps.zip"):
        m = re.fullmatch(r"ckpt_(\d+)_steps\.zip", f.name)
        if m and (best is None or int(m.group(1)) > best[0]):
            best = (int(m.group(1)), f)
    return best


def make_callbacks(cfg: TrainConfig, out: Path, env_kwargs: dict[str, Any],
                   state: dict[str, Any], save_state: Any) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

    from .agent import ResidualAgent, snapshot_normalizer
    from .evaluate import compare, score

    seeds = VALIDATION_ROAD_SEEDS[:cfg.eval_seeds]

    class ValidationCallback(BaseCallback):
        """Every ``eval_freq`` steps: the bar's figures on the validation seeds; keep the best.
        A fresh run is evaluated at step 0 too (the untrained residual: exactly MADRC)."""

        def _on_training_start(self) -> None:
            if self.num_timesteps == 0:
                self.evaluate()

        def _on_step(self) -> bool:
            if self.num_timesteps - state["last_eval_step"] >= cfg.eval_freq:
                self.evaluate()
            return True

        def evaluate(self) -> None:
            state["last_eval_step"] = self.num_timesteps
            agent = ResidualAgent(self.model, snapshot_normalizer(self.model.get_env()),
                                  cfg.algo, env_kwargs)
            res = compare(agent, env_kwargs, seeds, bump_seed=seeds[0],
                          references=state.get("validation_references"))
            state.setdefault("validation_references", res.pop("references"))
            res.pop("references", None)
            s = score(res)
            for key in ("improvement_vs_madrc", "force_rms_ratio_vs_madrc",
                        "return_agent_mean", "J_agent_mean"):
                self.logger.record(f"eval/{key}", res[key])
            self.logger.record("eval/score", s)
            line = (f"[eval] step {self.num_timesteps}: J {res['J_agent_mean']:.4f} "
                    f"(MADRC {res['J_madrc_mean']:.4f}, {100 * res['improvement_vs_madrc']:+.1f}"
                    f" %), force x{res['force_rms_ratio_vs_madrc']:.3f}, ptp ok "
                    f"{res['bump_ptp_not_worse']}, score {s:.4f}")
            print(line, flush=True)
            if s < state.get("best_score", float("inf")):
                state["best_score"] = s
                agent.save(out / "best", steps=self.num_timesteps, validation=res,
                           validation_score=s)
            save_state()

    return [CheckpointCallback(save_freq=max(cfg.checkpoint_freq // cfg.n_envs, 1),
                               save_path=str(out / "checkpoints"), name_prefix="ckpt",
                               save_replay_buffer=cfg.algo != "ppo", save_vecnormalize=True),
            ValidationCallback()]


def build_model(cfg: TrainConfig, venv: Any, seed: int, out: Path, residual: bool,
                env_kwargs: dict[str, Any] | None = None) -> Any:
    """The SB3 model for a fresh run (``venv``: the VecNormalize; with ``symmetry: mirror``
    its statistics are made mirror-symmetric here, ``env_kwargs`` give the obs layout)."""
    from stable_baselines3.common.noise import NormalActionNoise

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


def run(args: argparse.Namespace) -> Path:
    import torch
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from .agent import ResidualAgent, load_agent, snapshot_normalizer
    from .envs import env_factory, make_vec_env
    from .evaluate import compare

    torch.set_num_threads(max(1, args.threads))
    cfg = load_config(args.algo, args.config)
    base = None if str(args.base).lower() == "none" else args.base
    timesteps = args.timesteps if args.timesteps is not None else cfg.n_timesteps
    out = Path(args.out or f"runs/{args.algo}_{base or 'scratch'}_s{args.seed}")
    out.mkdir(parents=True, exist_ok=True)
    state_path = out / "state.json"
    env_kwargs = {**cfg.env_kwargs, "base_controller": base}
    ckpt = latest_checkpoint(out / "checkpoints") if args.resume else None
    state: dict[str, Any] = (json.loads(state_path.read_text()) if ckpt and state_path.exists()
                             else {"last_eval_step": 0, "wall_time_s": 0.0})
    if ckpt is None:
        prog = ("python -m agents.train" if Path(sys.argv[0]).name == "train.py"
                else Path(sys.argv[0]).name)
        state.update(command=f"{prog} {shlex.join(sys.argv[1:])}",
                     algo=args.algo, seed=args.seed, timesteps=timesteps,
                     env_kwargs=env_kwargs, config=cfg.to_dict())
        state["reward_kwargs"] = reward_kwargs(cfg, env_kwargs)
    t0 = time.perf_counter()
    wall0 = float(state["wall_time_s"])

    def save_state() -> None:
        state["wall_time_s"] = wall0 + time.perf_counter() - t0
        state_path.write_text(json.dumps(state, indent=1) + "\n")

    train_kwargs = {**env_kwargs, **cfg.train_env_kwargs}
    if cfg.vec_env == "native":
        from .vec import TruckVecEnv

        twin = bool((cfg.reward or {}).get("twin", False))
        venv = TruckVecEnv(cfg.n_envs, train_kwargs, state["reward_kwargs"], cfg.train_mix,
                           twin=twin)
        venv = VecMonitor(venv)
    else:
        if (cfg.reward or {}).get("twin") or any(m["reward_scale"] != 1.0
                                                 for m in cfg.train_mix):
            raise ValueError(f"vec_env = {cfg.vec_env!r}: reward.twin and train_mix "
                             "reward_scale need vec_env: native")
        thunks = [env_factory(train_kwargs, state["reward_kwargs"], mix=cfg.train_mix)
                  for _ in range(cfg.n_envs)]
        venv = make_vec_env(thunks, cfg.vec_env)
    venv.seed(args.seed)
    gamma = float(cfg.algo_kwargs.get("gamma", 0.99))
    if ckpt is not None:
        venv = VecNormalize.load(str(out / "checkpoints" / f"ckpt_vecnormalize_{ckpt[0]}_steps"
                                     ".pkl"), venv)
        model = algo_class(args.algo).load(ckpt[1], env=venv, device="cpu",
                                           tensorboard_log=str(out / "tb"))
        buffer = out / "checkpoints" / f"ckpt_replay_buffer_{ckpt[0]}_steps.pkl"
        if args.algo != "ppo" and buffer.exists():
            model.load_replay_buffer(buffer)
        print(f"resuming from {ckpt[1]} at step {model.num_timesteps}", flush=True)
    else:
        venv = VecNormalize(venv, **{"gamma": gamma, **cfg.normalize})
        model = build_model(cfg, venv, args.seed, out, residual=base is not None,
                            env_kwargs=env_kwargs)
    save_state()
    remaining = timesteps - model.num_timesteps
    if remaining > 0:
        model.learn(total_timesteps=remaining,
                    callback=make_callbacks(cfg, out, env_kwargs, state, save_state),
                    progress_bar=not args.no_progress, reset_num_timesteps=ckpt is None,
                    tb_log_name="run")
    final = ResidualAgent(model, snapshot_normalizer(venv), args.algo, env_kwargs)
    final.save(out / "final", steps=model.num_timesteps)
    venv.close()
    state["steps"] = int(model.num_timesteps)
    save_state()
    if not args.no_final_eval and (out / "best.zip").exists():
        best = load_agent(out / "best")
        res = compare(best, env_kwargs, HELD_OUT_ROAD_SEEDS)
        res.pop("references")
        meta = json.loads((out / "best.json").read_text())
        meta.update(held_out=res, command=state["command"], seed=args.seed,
                    total_steps=state["steps"], wall_time_s=state["wall_time_s"],
                    reward_kwargs=state["reward_kwargs"], config=state["config"])
        (out / "best.json").write_text(json.dumps(meta, indent=2) + "\n")
        print(f"[held-out] J {res['J_agent_mean']:.4f} ± {res['J_agent_std']:.4f} vs MADRC "
              f"{res['J_madrc_mean']:.4f}: {100 * res['improvement_vs_madrc']:+.1f} %, force "
              f"x{res['force_rms_ratio_vs_madrc']:.3f}, ptp ok {res['bump_ptp_not_worse']}, "
              f"meets bar {res['meets_bar']}", flush=True)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    run(parse_args(argv))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
