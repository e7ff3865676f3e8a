"""A trained agent as a policy with the baselines' interface (Contract 3), and its files.

A saved agent is three files sharing a stem: ``<stem>.zip`` (the SB3 model), ``<stem>.pkl``
(the observation statistics of the VecNormalize it was trained with, as a dict of arrays) and
``<stem>.json`` (algorithm, the env kwargs the agent expects, how it was trained, its
results). :class:`ResidualAgent` applies the saved observation normalisation itself, so it
takes the raw observation of an env built with
``gymnasium.make("FireTruckAttitude-v0", **agent.env_kwargs)``.
"""

from __future__ import annotations

import json
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .config import algo_class

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
PRETRAINED_STEM = "residual_madrc"
"""Stem of the shipped agent's files in :data:`PRETRAINED_DIR`."""

# Inference needs no schedules; rl-zoo3 passes the same overrides when it loads a model.
_INFERENCE_OBJECTS = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0,
                      "clip_range": lambda _: 0.0}


class ResidualAgent:
    """SB3 model + observation normaliser + the env kwargs it was trained for.

    ``predict(observation, state=None, episode_start=None, deterministic=True)`` accepts one
    observation or a batch and returns the action(s) in [-1, 1]^6 (the residual when
    ``env_kwargs["base_controller"]`` names a baseline). Attributes: ``algo``, ``env_kwargs``
    (dict for ``gymnasium.make``), ``metadata`` (the JSON), ``model`` (SB3), ``obs_normalizer``.
    """

    def __init__(self, model: Any, obs_normalizer: Any | None, algo: str,
                 env_kwargs: dict[str, Any], metadata: dict[str, Any] | None = None) -> None:
        self.model = model
        self.obs_normalizer = obs_normalizer
        self.algo = algo
        self.env_kwargs = dict(env_kwargs)
        self.metadata = dict(metadata or {})

    @property
    def base_controller(self) -> Any:
        return self.env_kwargs.get("base_controller")

    def normalize_obs(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float32)
        if self.obs_normalizer is None:
            return obs
        return self.obs_normalizer.normalize_obs(obs).astype(np.float32)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        action, state = self.model.predict(self.normalize_obs(observation), state=state,
                                           episode_start=episode_start,
                                           deterministic=deterministic)
        return action, state

    def save(self, stem: str | Path, **extra_metadata: Any) -> Path:
        """Write ``<stem>.zip``, ``<stem>.pkl``, ``<stem>.json``; returns the zip's path."""
        stem = Path(stem)
        stem.parent.mkdir(parents=True, exist_ok=True)
        self.model.save(stem.with_suffix(".zip"))
        if self.obs_normalizer is not None:
            self.obs_normalizer.save(stem.with_suffix(".pkl"))
        meta = {**self.metadata, **extra_metadata, "algo": self.algo,
                "env_kwargs": self.env_kwargs}
        stem.with_suffix(".json").write_text(json.dumps(meta, indent=2, default=_jsonable)
                                             + "\n", encoding="utf-8")
        return stem.with_suffix(".zip")


@dataclass(frozen=True)
class ObsNormalizer:
    """VecNormalize's observation statistics, frozen: ``clip((obs − mean)/sqrt(var + ε), ±clip)``
    (the same formula as ``VecNormalize.normalize_obs``, hence the same actions)."""

    mean: np.ndarray
    var: np.ndarray
    clip_obs: float
    epsilon: float

    @classmethod
    def from_vecnormalize(cls, vecnorm: Any) -> ObsNormalizer | None:
        if not vecnorm.norm_obs:
            return None
        return cls(mean=np.array(vecnorm.obs_rms.mean, dtype=np.float64),
                   var=np.array(vecnorm.obs_rms.var, dtype=np.float64),
                   clip_obs=float(vecnorm.clip_obs), epsilon=float(vecnorm.epsilon))

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs,
                       self.clip_obs)

    def save(self, path: str | Path) -> None:
        """Plain dict of arrays in a pickle (no class needed to read it)."""
        with open(path, "wb") as fh:
            pickle.dump({"mean": self.mean, "var": self.var, "clip_obs": self.clip_obs,
                         "epsilon": self.epsilon}, fh)

    @classmethod
    def load(cls, path: str | Path) -> ObsNormalizer:
        with open(path, "rb") as fh:
            d = pickle.load(fh)
        return cls(mean=np.asarray(d["mean"]), var=np.asarray(d["var"]),
                   clip_obs=float(d["clip_obs"]), epsilon=float(d["epsilon"]))


def snapshot_normalizer(vecnorm: Any) -> ObsNormalizer | None:
    """The observation statistics of a (training) VecNormalize, frozen."""
    return ObsNormalizer.from_vecnormalize(vecnorm)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _stem(path: str | Path) -> Path:
    path = Path(path)
    return path.with_suffix("") if path.suffix in (".zip", ".pkl", ".json") else path


def load_agent(path: str | Path) -> ResidualAgent:
    """Load a saved agent from its stem or any of its three files."""
    stem = _stem(path)
    meta_path = stem.with_suffix(".json")
    if not meta_path.is_file() or not stem.with_suffix(".zip").is_file():
        raise FileNotFoundError(f"no saved agent at {stem} (need {stem}.zip and {stem}.json)")
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    cls = algo_class(meta["algo"])
    model = cls.load(stem.with_suffix(".zip"), device="cpu", custom_objects=_INFERENCE_OBJECTS)
    normalizer = None
    if stem.with_suffix(".pkl").is_file():
        normalizer = ObsNormalizer.load(stem.with_suffix(".pkl"))
    return ResidualAgent(model, normalizer, meta["algo"], meta["env_kwargs"], meta)


def pretrained_available(path: str | Path | None = None) -> bool:
    """True if the shipped agent's files (or those at ``path``) exist."""
    stem = _stem(path) if path is not None else PRETRAINED_DIR / PRETRAINED_STEM
    return stem.with_suffix(".zip").is_file() and stem.with_suffix(".json").is_file()


def load_pretrained(path: str | Path | None = None) -> ResidualAgent:
    """The shipped residual agent (or the one saved at ``path``)."""
    return load_agent(path if path is not None else PRETRAINED_DIR / PRETRAINED_STEM)


def load_checkpoint(run_dir: str | Path, steps: int | None = None) -> ResidualAgent:
    """The agent of a training run's checkpoint (default: the last one), e.g. to evaluate it."""
    import json as _json

    from stable_baselines3.common.vec_env import VecNormalize  # noqa: F401  (unpickling)

    run = Path(run_dir)
    state = _json.loads((run / "state.json").read_text(encoding="utf-8"))
    ckpts = sorted(run.glob("checkpoints/ckpt_*_steps.zip"),
                   key=lambda p: int(p.stem.split("_")[1]))
    if steps is not None:
        ckpts = [p for p in ckpts if int(p.stem.split("_")[1]) == steps]
    if not ckpts:
        raise FileNotFoundError(f"no checkpoint{'' if steps is None else f' at {steps}'} "
                                f"in {run / 'checkpoints'}")
    zip_path = ckpts[-1]
    n = zip_path.stem.split("_")[1]
    model = algo_class(state["algo"]).load(zip_path, device="cpu",
                                           custom_objects=_INFERENCE_OBJECTS)
    with open(run / "checkpoints" / f"ckpt_vecnormalize_{n}_steps.pkl", "rb") as fh:
        vecnorm = pickle.load(fh)
    return ResidualAgent(model, ObsNormalizer.from_vecnormalize(vecnorm), state["algo"],
                         state["env_kwargs"], {"checkpoint": str(zip_path)})
