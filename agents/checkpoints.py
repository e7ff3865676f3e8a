"""Training checkpoints without pickle, each file written atomically (temporary file + rename).

A checkpoint at ``S`` env steps in ``<run>/checkpoints/`` is

* ``ckpt_vecnormalize_S_steps.npz`` + ``.json``: the VecNormalize state (running mean,
  variance and count of observations and returns; clip, gamma, ε; the mirror map of
  :class:`agents.symmetry.MirroredRunningMeanStd` if it is one);
* ``ckpt_replay_buffer_S_steps.npz`` (SAC/TD3): the replay buffer's arrays;
* ``ckpt_S_steps.zip``: the SB3 model, written last, so that its presence means the others
  were written before it.

:func:`complete_checkpoints` lists the checkpoints whose files are all present and intact
(zip CRCs, npz readable, JSON parseable): a truncated or half-deleted newest checkpoint is
skipped and resume falls back to the one before.
"""

from __future__ import annotations

import json
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .files import read_npz, write_json_atomic, write_npz_atomic

_CKPT = re.compile(r"ckpt_(\d+)_steps\.zip")
VECNORM_KEYS = frozenset({"norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma",
                          "epsilon", "mirrored", "steps"})
BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


@dataclass(frozen=True)
class Checkpoint:
    steps: int
    model: Path
    vecnormalize: Path
    """Stem of the VecNormalize state (``.npz`` + ``.json``)."""
    replay_buffer: Path


def checkpoint_paths(ckpt_dir: Path, steps: int) -> Checkpoint:
    return Checkpoint(steps, ckpt_dir / f"ckpt_{steps}_steps.zip",
                      ckpt_dir / f"ckpt_vecnormalize_{steps}_steps",
                      ckpt_dir / f"ckpt_replay_buffer_{steps}_steps.npz")


def _intact(ckpt: Checkpoint, need_buffer: bool) -> bool:
    try:
        with zipfile.ZipFile(ckpt.model) as zf:
            if zf.testzip() is not None:
                return False
        read_vecnorm_state(ckpt.vecnormalize)
        if need_buffer:
            with zipfile.ZipFile(ckpt.replay_buffer) as zf:
                if zf.testzip() is not None:
                    return False
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return False
    return True


def complete_checkpoints(ckpt_dir: Path, need_buffer: bool = False) -> list[Checkpoint]:
    """The intact checkpoints in ``ckpt_dir``, by step, oldest first (``need_buffer``: SAC/TD3,
    the replay buffer must be there too)."""
    found = []
    for f in Path(ckpt_dir).glob("ckpt_*_steps.zip"):
        m = _CKPT.fullmatch(f.name)
        if m:
            ckpt = checkpoint_paths(Path(ckpt_dir), int(m.group(1)))
            if _intact(ckpt, need_buffer):
                found.append(ckpt)
    return sorted(found, key=lambda c: c.steps)


def incomplete_checkpoints(ckpt_dir: Path, need_buffer: bool = False) -> list[Path]:
    """Model files of checkpoints that :func:`complete_checkpoints` skips."""
    good = {c.model for c in complete_checkpoints(ckpt_dir, need_buffer)}
    return sorted(f for f in Path(ckpt_dir).glob("ckpt_*_steps.zip")
                  if _CKPT.fullmatch(f.name) and f not in good)


# ------------------------------------------------------------------ VecNormalize state

def vecnorm_state(vecnorm: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(arrays, settings) of an SB3 ``VecNormalize``."""
    arrays = {"obs_mean": vecnorm.obs_rms.mean, "obs_var": vecnorm.obs_rms.var,
              "obs_count": np.float64(vecnorm.obs_rms.count),
              "ret_mean": vecnorm.ret_rms.mean, "ret_var": vecnorm.ret_rms.var,
              "ret_count": np.float64(vecnorm.ret_rms.count)}
    mirror = getattr(vecnorm.obs_rms, "mirror", None)
    if mirror is not None:
        arrays.update(mirror_perm=mirror.perm, mirror_sign=mirror.sign,
                      mirror_offset=mirror.offset)
    settings = {"norm_obs": bool(vecnorm.norm_obs), "norm_reward": bool(vecnorm.norm_reward),
                "clip_obs": float(vecnorm.clip_obs), "clip_reward": float(vecnorm.clip_reward),
                "gamma": float(vecnorm.gamma), "epsilon": float(vecnorm.epsilon),
                "mirrored": mirror is not None}
    return arrays, settings


def save_vecnorm_state(vecnorm: Any, stem: Path, steps: int) -> None:
    arrays, settings = vecnorm_state(vecnorm)
    write_npz_atomic(stem.with_suffix(".npz"), arrays)
    write_json_atomic(stem.with_suffix(".json"), {**settings, "steps": int(steps)})


def read_vecnorm_state(stem: Path) -> dict[str, Any]:
    """Settings and arrays of a saved VecNormalize state, checked (raises ValueError)."""
    settings = json.loads(stem.with_suffix(".json").read_text(encoding="utf-8"))
    if set(settings) != VECNORM_KEYS:
        raise ValueError(f"{stem}.json: keys {sorted(settings)}; expected "
                         f"{sorted(VECNORM_KEYS)}")
    arrays = read_npz(stem.with_suffix(".npz"))
    need = {"obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count"}
    if settings["mirrored"]:
        need |= {"mirror_perm", "mirror_sign", "mirror_offset"}
    if set(arrays) != need:
        raise ValueError(f"{stem}.npz holds {sorted(arrays)}; expected {sorted(need)}")
    return {**settings, **arrays}


def restore_vecnormalize(venv: Any, stem: Path) -> Any:
    """A ``VecNormalize`` around ``venv`` with the state saved at ``stem`` (training mode)."""
    from stable_baselines3.common.vec_env import VecNormalize

    s = read_vecnorm_state(stem)
    vn = VecNormalize(venv, norm_obs=s["norm_obs"], norm_reward=s["norm_reward"],
                      clip_obs=s["clip_obs"], clip_reward=s["clip_reward"], gamma=s["gamma"],
                      epsilon=s["epsilon"])
    if s["mirrored"]:
        from .symmetry import MirroredRunningMeanStd, MirrorMap

        vn.obs_rms = MirroredRunningMeanStd(MirrorMap(s["mirror_perm"], s["mirror_sign"],
                                                      s["mirror_offset"]))
    if vn.obs_rms.mean.shape != s["obs_mean"].shape:
        raise ValueError(f"{stem}: observation statistics of shape {s['obs_mean'].shape} for "
                         f"an env with observations of shape {vn.obs_rms.mean.shape}")
    vn.obs_rms.mean, vn.obs_rms.var = s["obs_mean"].copy(), s["obs_var"].copy()
    vn.obs_rms.count = float(s["obs_count"])
    vn.ret_rms.mean, vn.ret_rms.var = s["ret_mean"].copy(), s["ret_var"].copy()
    vn.ret_rms.count = float(s["ret_count"])
    return vn


# ------------------------------------------------------------------ replay buffer

def save_replay_buffer(buffer: Any, path: Path) -> None:
    arrays = {k: getattr(buffer, k) for k in BUFFER_ARRAYS if getattr(buffer, k, None)
              is not None}
    arrays.update(pos=np.int64(buffer.pos), full=np.bool_(buffer.full))
    write_npz_atomic(path, arrays)


def load_replay_buffer(buffer: Any, path: Path) -> None:
    """Fill an SB3 ``ReplayBuffer`` (already built with the model) from ``path``."""
    arrays = read_npz(path)
    for k in BUFFER_ARRAYS:
        have = getattr(buffer, k, None)
        if have is None:
            continue
        if k not in arrays or arrays[k].shape != have.shape:
            raise ValueError(f"{path}: {k} of shape {arrays.get(k, np.empty(0)).shape}, the "
                             f"model's buffer has {have.shape}")
        setattr(buffer, k, arrays[k].astype(have.dtype, copy=False))
    buffer.pos, buffer.full = int(arrays["pos"]), bool(arrays["full"])


# ------------------------------------------------------------------ whole checkpoints

def save_checkpoint(model: Any, vecnorm: Any, ckpt_dir: Path, with_buffer: bool) -> Checkpoint:
    """Write the checkpoint of ``model`` at its ``num_timesteps`` (model zip last)."""
    from .agent import save_sb3_model

    ckpt = checkpoint_paths(Path(ckpt_dir), int(model.num_timesteps))
    save_vecnorm_state(vecnorm, ckpt.vecnormalize, ckpt.steps)
    if with_buffer:
        save_replay_buffer(model.replay_buffer, ckpt.replay_buffer)
    save_sb3_model(model, ckpt.model)
    return ckpt
