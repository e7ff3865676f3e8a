"""Hyperparameter files in the rl-zoo3 style: one YAML per algorithm, keyed by the env id.

A file looks like ``agents/configs/ppo.yaml``::

    FireTruckAttitude-v0:
      n_timesteps: !!float 1e6
      policy: MlpPolicy
      n_envs: 8
      normalize: {norm_obs: true, norm_reward: true}
      env_kwargs: {scenario: paper_random, base_controller: madrc, ...}
      policy_kwargs: {net_arch: [64, 64], activation_fn: tanh, log_std_init: -2.0}
      learning_rate: lin_3e-4          # rl-zoo3 linear schedule
      ...                              # any other keyword of the SB3 algorithm

Besides the SB3 keywords (checked against the algorithm's signature) and rl-zoo3's
``n_timesteps / policy / n_envs / normalize / env_kwargs / policy_kwargs / noise_type / noise_std``,
the section may hold this project's training keys (:data:`TRAINING_KEYS`). Every unknown key,
at any level, raises ``ValueError`` naming it.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .obs_filter import check_alpha

ENV_ID = "FireTruckAttitude-v0"
CONFIG_DIR = Path(__file__).resolve().parent / "configs"
ALGOS = ("ppo", "sac", "td3")

ZOO_KEYS = frozenset({"n_timesteps", "policy", "n_envs", "normalize", "env_kwargs",
                      "policy_kwargs", "noise_type", "noise_std"})
TRAINING_KEYS = frozenset({"reward", "eval_freq", "eval_seeds", "checkpoint_freq", "vec_env",
                           "train_env_kwargs", "train_mix", "symmetry", "obs_filter_alpha"})
"""``reward``: mapping for :class:`agents.envs.AttitudeCostReward` (or null for the env's own
reward); ``eval_freq`` / ``checkpoint_freq``: in env steps (summed over the parallel envs);
``eval_seeds``: how many of the validation seeds to use; ``vec_env``: ``native`` (the env's
batched twin through :class:`agents.vec.TruckVecEnv`, default), ``dummy`` or ``subproc``;
``train_env_kwargs``: env kwargs for the training envs only (e.g. domain randomisation),
merged over ``env_kwargs``; ``train_mix``: list of training scenarios drawn per episode (see
:class:`agents.envs.TrainingRoadSeeds`); ``symmetry``: null (default) or ``mirror`` (PPO only:
left-right mirror-equivariant action mean and mirror-symmetric observation statistics,
:mod:`agents.symmetry`); ``obs_filter_alpha``: null (default) or (0, 1], a first-order
low-pass on the raw observation in training and in the exported policy
(:mod:`agents.obs_filter`)."""

NORMALIZE_KEYS = frozenset({"norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma",
                            "epsilon"})
REWARD_KEYS = frozenset({"force_weight", "termination_penalty", "reference_seeds", "twin"})
_SB3_RESERVED = frozenset({"self", "policy", "env", "policy_kwargs", "seed", "tensorboard_log",
                           "verbose", "device", "_init_setup_model", "action_noise"})
VEC_ENVS = ("native", "dummy", "subproc")
SYMMETRIES = ("mirror",)
"""Values of ``symmetry`` besides null (see :mod:`agents.symmetry`)."""
_ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu", "silu")


@dataclass(frozen=True)
class TrainConfig:
    """A validated configuration section (hyperparameters kept as plain YAML values)."""

    algo: str
    n_timesteps: int
    n_envs: int
    policy: str = "MlpPolicy"
    normalize: dict[str, Any] = field(default_factory=dict)
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    train_env_kwargs: dict[str, Any] = field(default_factory=dict)
    train_mix: list[dict[str, Any]] = field(default_factory=list)
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    reward: dict[str, Any] | None = None
    noise_type: str | None = None
    noise_std: float = 0.1
    eval_freq: int = 50_000
    eval_seeds: int = 6
    checkpoint_freq: int = 100_000
    vec_env: str = "native"
    symmetry: str | None = None
    obs_filter_alpha: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The section back as YAML-ready plain values (what a run saves next to its model)."""
        out: dict[str, Any] = {"n_timesteps": self.n_timesteps, "policy": self.policy,
                               "n_envs": self.n_envs, "normalize": dict(self.normalize),
                               "env_kwargs": dict(self.env_kwargs),
                               "train_env_kwargs": dict(self.train_env_kwargs),
                               "train_mix": [dict(m) for m in self.train_mix],
                               "policy_kwargs": dict(self.policy_kwargs),
                               "reward": None if self.reward is None else dict(self.reward),
                               "eval_freq": self.eval_freq, "eval_seeds": self.eval_seeds,
                               "checkpoint_freq": self.checkpoint_freq, "vec_env": self.vec_env}
        if self.noise_type is not None:
            out.update(noise_type=self.noise_type, noise_std=self.noise_std)
        if self.symmetry is not None:
            out["symmetry"] = self.symmetry
        if self.obs_filter_alpha is not None:
            out["obs_filter_alpha"] = self.obs_filter_alpha
        out.update(self.algo_kwargs)
        return out


def algo_class(algo: str) -> type:
    """The SB3 class for ``algo`` (imports SB3 lazily)."""
    if algo not in ALGOS:
        raise ValueError(f"algo = {algo!r} is not one of {ALGOS}")
    from ._deps import require_rl

    sb3 = require_rl(f"the {algo} algorithm")
    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


def default_config_path(algo: str) -> Path:
    if algo not in ALGOS:
        raise ValueError(f"algo = {algo!r} is not one of {ALGOS}")
    return CONFIG_DIR / f"{algo}.yaml"


def _reject_unknown(where: str, given: Mapping[str, Any], allowed: frozenset[str] | set[str]
                    ) -> None:
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(allowed)}")


def _positive_int(where: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float) or value < 1 \
            or int(value) != value:
        raise ValueError(f"{where} = {value!r} must be a positive integer")
    return int(value)


def _mapping(where: str, value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ValueError(f"{where} = {value!r} must be a mapping")
    return dict(value)


def _mix(where: str, value: Any) -> list[dict[str, Any]]:
    from .envs import _check_mix

    if value is None:
        return []
    if not isinstance(value, list):
        raise ValueError(f"{where} must be a list of mappings, got {value!r}")
    return _check_mix([_mapping(f"{where}[{i}]", v) for i, v in enumerate(value)])


def validate_section(algo: str, section: Mapping[str, Any]) -> TrainConfig:
    """Check one env section of a config file and return it as a :class:`TrainConfig`."""
    cls = algo_class(algo)
    sig = inspect.signature(cls.__init__).parameters
    algo_keys = {k for k in sig if k not in _SB3_RESERVED}
    _reject_unknown(f"{algo} config", section, ZOO_KEYS | TRAINING_KEYS | algo_keys)
    algo_kwargs = {k: v for k, v in section.items() if k in algo_keys}
    normalize = section.get("normalize", {})
    if isinstance(normalize, bool):
        normalize = {"norm_obs": normalize, "norm_reward": normalize} if normalize else {}
    normalize = _mapping("normalize", normalize)
    _reject_unknown("normalize", normalize, NORMALIZE_KEYS)
    reward = section.get("reward")
    if reward is not None:
        reward = _mapping("reward", reward)
        _reject_unknown("reward", reward, REWARD_KEYS)
    policy_kwargs = _mapping("policy_kwargs", section.get("policy_kwargs"))
    policy_cls = cls.policy_aliases.get(section.get("policy", "MlpPolicy"))
    if policy_cls is None:
        raise ValueError(f"policy = {section.get('policy')!r} is not one of "
                         f"{sorted(cls.policy_aliases)}")
    allowed_pk = {k for k in inspect.signature(policy_cls.__init__).parameters
                  if k not in {"self", "observation_space", "action_space", "lr_schedule"}}
    _reject_unknown("policy_kwargs", policy_kwargs, allowed_pk)
    act = policy_kwargs.get("activation_fn")
    if act is not None and act not in _ACTIVATIONS:
        raise ValueError(f"policy_kwargs.activation_fn = {act!r} is not one of {_ACTIVATIONS}")
    vec_env = section.get("vec_env", "native")
    if vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env = {vec_env!r} must be one of {VEC_ENVS}")
    noise_type = section.get("noise_type")
    if noise_type not in (None, "normal"):
        raise ValueError(f"noise_type = {noise_type!r} must be 'normal' or absent")
    for key in ("learning_rate", "clip_range"):
        if isinstance(algo_kwargs.get(key), str):
            parse_schedule(key, algo_kwargs[key])  # fail early on a bad schedule string
    symmetry = _symmetry(algo, section.get("symmetry"))
    if symmetry is not None and section.get("policy", "MlpPolicy") != "MlpPolicy":
        raise ValueError(f"symmetry = {symmetry!r} needs policy: MlpPolicy")
    return TrainConfig(
        algo=algo, n_timesteps=_positive_int("n_timesteps", section.get("n_timesteps", 1)),
        n_envs=_positive_int("n_envs", section.get("n_envs", 1)),
        policy=section.get("policy", "MlpPolicy"), normalize=normalize,
        env_kwargs=_mapping("env_kwargs", section.get("env_kwargs")),
        train_env_kwargs=_mapping("train_env_kwargs", section.get("train_env_kwargs")),
        train_mix=_mix("train_mix", section.get("train_mix")),
        policy_kwargs=policy_kwargs, algo_kwargs=algo_kwargs, reward=reward,
        noise_type=noise_type, noise_std=float(section.get("noise_std", 0.1)),
        eval_freq=_positive_int("eval_freq", section.get("eval_freq", 50_000)),
        eval_seeds=_positive_int("eval_seeds", section.get("eval_seeds", 6)),
        checkpoint_freq=_positive_int("checkpoint_freq", section.get("checkpoint_freq", 100_000)),
        vec_env=vec_env, symmetry=symmetry,
        obs_filter_alpha=check_alpha(section.get("obs_filter_alpha")))


def _symmetry(algo: str, value: Any) -> str | None:
    """The ``symmetry`` key: null or one of :data:`SYMMETRIES` (PPO only)."""
    if value is None:
        return None
    if value not in SYMMETRIES:
        raise ValueError(f"symmetry = {value!r} must be null or one of {SYMMETRIES}")
    if algo != "ppo":
        raise ValueError(f"symmetry = {value!r} is implemented for PPO only, not {algo!r}")
    return str(value)


def load_config(algo: str, path: str | Path | None = None, env_id: str = ENV_ID) -> TrainConfig:
    """Read and validate the ``env_id`` section of a YAML file (default: the algorithm's)."""
    from ._deps import require_module

    yaml = require_module("yaml", "reading a training config")
    path = Path(path) if path is not None else default_config_path(algo)
    with open(path, encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, Mapping) or env_id not in data:
        raise ValueError(f"{path}: no section {env_id!r} (found {list(data or {})})")
    _reject_unknown(str(path), data, {env_id})
    return validate_section(algo, data[env_id])


def parse_schedule(name: str, value: float | str) -> float | Callable[[float], float]:
    """A constant, or rl-zoo3's ``lin_<v>`` (linear decay from ``v`` to 0 over training)."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            start = float(value[4:])
        except ValueError:
            start = float("nan")
        if start == start and start > 0:
            return lambda progress_remaining: progress_remaining * start
    raise ValueError(f"{name} = {value!r} must be a number or 'lin_<positive number>'")


def build_policy_kwargs(policy_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Turn YAML values into SB3 objects (activation name -> torch module class)."""
    from torch import nn

    out = dict(policy_kwargs)
    if "activation_fn" in out:
        out["activation_fn"] = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU,
                                "leaky_relu": nn.LeakyReLU, "silu": nn.SiLU}[out["activation_fn"]]
    return out


def build_algo_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """Algorithm keywords with schedules parsed (YAML numbers may arrive as strings)."""
    out = dict(cfg.algo_kwargs)
    for key in ("learning_rate", "clip_range"):
        if key in out:
            out[key] = parse_schedule(key, out[key])
    if "train_freq" in out and isinstance(out["train_freq"], list):
        out["train_freq"] = tuple(out["train_freq"])
    return out
