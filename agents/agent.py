"""An SB3 agent as a policy with the baselines' interface (Contract 3), and its files.

A saved agent is a stem with three files: ``<stem>.zip`` (the SB3 model, for fine-tuning and
stochastic actions), ``<stem>.npz`` (the exported actor and the observation statistics of the
VecNormalize it was trained with) and ``<stem>.json`` (algorithm, env kwargs, how it was
trained, its results, and the ``"policy"`` section of :mod:`agents.numpy_policy`).
:func:`agents.numpy_policy.load_policy` runs the npz + json alone, without torch;
:func:`load_agent` loads the SB3 model (needs the ``[rl]`` extra).

Trust boundary: the npz and json are data, read without pickle. The SB3 ``.zip`` is not:
SB3 deserialises parts of it with cloudpickle, so loading a zip can run code; load only zips
you trust (``agents/README.md``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ._deps import require_rl
from .files import write_atomic, write_json_atomic
from .numpy_policy import NumpyPolicy, ObsNormalizer, read_metadata, read_normalizer, stem_of
from .obs_filter import check_alpha, low_pass

# Inference needs no schedules; rl-zoo3 passes the same overrides when it loads a model.
_INFERENCE_OBJECTS = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0,
                      "clip_range": lambda _: 0.0}


class ResidualAgent:
    """SB3 model + observation normaliser + the env kwargs it was trained for.

    ``predict(observation, state=None, episode_start=None, deterministic=True)`` accepts one
    observation or a batch and returns the action(s) in the env's action space (the residual
    when ``env_kwargs["base_controller"]`` names a baseline). Attributes: ``algo``,
    ``env_kwargs`` (dict for ``gymnasium.make``), ``metadata`` (the JSON), ``model`` (SB3),
    ``obs_normalizer``, ``obs_filter_alpha`` (the low-pass of :mod:`agents.obs_filter` applied
    to the raw observation first; its output is ``predict``'s ``state``).
    """

    def __init__(self, model: Any, obs_normalizer: ObsNormalizer | None, algo: str,
                 env_kwargs: dict[str, Any], metadata: dict[str, Any] | None = None,
                 obs_filter_alpha: float | None = None) -> None:
        self.model = model
        self.obs_normalizer = obs_normalizer
        self.algo = algo
        self.env_kwargs = dict(env_kwargs)
        self.metadata = dict(metadata or {})
        self.obs_filter_alpha = check_alpha(obs_filter_alpha)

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
        if self.obs_filter_alpha is not None:
            observation = state = low_pass(observation, state, episode_start,
                                           self.obs_filter_alpha)
            action, _ = self.model.predict(self.normalize_obs(observation),
                                           deterministic=deterministic)
            return action, state
        action, state = self.model.predict(self.normalize_obs(observation), state=state,
                                           episode_start=episode_start,
                                           deterministic=deterministic)
        return action, state

    def to_numpy(self, check: bool = True) -> NumpyPolicy:
        """The torch-free policy (:func:`agents.export.export_policy`)."""
        from .export import export_policy

        policy = export_policy(self.model, self.obs_normalizer, self.algo, self.env_kwargs,
                               self.metadata, check=check)
        policy.obs_filter_alpha = self.obs_filter_alpha
        return policy

    def save(self, stem: str | Path, **extra_metadata: Any) -> Path:
        """Write ``<stem>.zip`` (SB3), ``<stem>.npz`` and ``<stem>.json``, each atomically
        (temporary file + rename); returns the zip's path."""
        stem = stem_of(stem)
        stem.parent.mkdir(parents=True, exist_ok=True)
        save_sb3_model(self.model, stem.with_suffix(".zip"))
        policy = self.to_numpy()
        policy.metadata.update(extra_metadata)
        policy.save(stem)
        return stem.with_suffix(".zip")


def snapshot_normalizer(vecnorm: Any) -> ObsNormalizer | None:
    """The observation statistics of a (training) VecNormalize, frozen."""
    return ObsNormalizer.from_vecnormalize(vecnorm)


def save_sb3_model(model: Any, path: Path) -> None:
    """``model.save`` through a temporary file in the same folder, then rename."""
    write_atomic(path, model.save)  # SB3 writes to an open binary file as well


def load_sb3_model(stem: str | Path, algo: str) -> Any:
    """The SB3 model of ``<stem>.zip`` on the CPU, without training schedules (trusted zip)."""
    require_rl("loading an SB3 agent (.zip)")
    from .config import algo_class

    path = stem_of(stem).with_suffix(".zip")
    if not path.is_file():
        raise FileNotFoundError(f"no SB3 model at {path}")
    return algo_class(algo).load(path, device="cpu", custom_objects=_INFERENCE_OBJECTS)


def load_agent(path: str | Path) -> ResidualAgent:
    """The SB3 agent saved at a stem (or any of its files), e.g. to fine-tune it; needs the
    ``[rl]`` extra. Its observation statistics come from ``<stem>.npz`` (never a pickle)."""
    stem = stem_of(path)
    for ext in (".zip", ".json"):
        if not stem.with_suffix(ext).is_file():
            raise FileNotFoundError(f"no saved agent at {stem} (need {stem}.zip, {stem}.npz "
                                    f"and {stem}.json)")
    meta = read_metadata(stem)
    if "policy" not in meta:
        raise ValueError(f"{stem}: saved before the npz format (its statistics are in "
                         f"{stem}.pkl, which is never read: unpickling runs code); convert it "
                         f"with python -m agents.export {stem} --legacy-pkl")
    normalizer = read_normalizer(stem)
    model = load_sb3_model(stem, meta["algo"])
    return ResidualAgent(model, normalizer, meta["algo"], meta["env_kwargs"], meta,
                         obs_filter_alpha=meta["policy"].get("obs_filter_alpha"))


def load_checkpoint(run_dir: str | Path, steps: int | None = None) -> ResidualAgent:
    """The agent of a training run's checkpoint (default: the newest complete one)."""
    require_rl("loading a training checkpoint")
    from .checkpoints import complete_checkpoints, read_vecnorm_state
    from .config import algo_class

    run = Path(run_dir)
    state = json.loads((run / "state.json").read_text(encoding="utf-8"))
    ckpts = complete_checkpoints(run / "checkpoints", need_buffer=False)
    if steps is not None:
        ckpts = [c for c in ckpts if c.steps == steps]
    if not ckpts:
        raise FileNotFoundError(f"no complete checkpoint{'' if steps is None else f' at {steps}'}"
                                f" in {run / 'checkpoints'}")
    ckpt = ckpts[-1]
    model = algo_class(state["algo"]).load(ckpt.model, device="cpu",
                                           custom_objects=_INFERENCE_OBJECTS)
    vn = read_vecnorm_state(ckpt.vecnormalize)
    normalizer = (ObsNormalizer(vn["obs_mean"], vn["obs_var"], vn["clip_obs"], vn["epsilon"])
                  if vn["norm_obs"] else None)
    return ResidualAgent(model, normalizer, state["algo"], state["env_kwargs"],
                         {"checkpoint": str(ckpt.model), "steps": ckpt.steps},
                         obs_filter_alpha=state.get("config", {}).get("obs_filter_alpha"))


def write_metadata(stem: str | Path, meta: dict[str, Any]) -> None:
    """Rewrite ``<stem>.json`` atomically (e.g. after adding held-out figures)."""
    write_json_atomic(stem_of(stem).with_suffix(".json"), meta)
