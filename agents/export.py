"""Export a trained SB3 agent to the numpy format of :mod:`agents.numpy_policy` (needs ``[rl]``).

``python -m agents.export SRC [--out DST] [--legacy-pkl]``: ``SRC`` is the stem of an SB3
agent (``SRC.zip`` + ``SRC.json``, its observation statistics in ``SRC.npz``); writes
``DST.npz`` + ``DST.json`` (default DST = SRC) and copies the zip beside them for
fine-tuning. Every export is checked against SB3's own deterministic action on a batch of
observations, some far outside the normalisation clip range, and refused if they differ.

``--legacy-pkl``: read the statistics from ``SRC.pkl``, the dict of arrays that agents saved
before this format wrote (one-off migration of files you produced; the reader reconstructs
numpy arrays and plain values only and refuses any other object, so it cannot run code).

Supported actors (what ``agents/configs`` can produce): PPO ``MlpPolicy`` and the mirror
policy of :mod:`agents.symmetry` (Gaussian or gSDE, any ``net_arch.pi`` with one of
:data:`agents.numpy_policy.ACTIVATIONS`), SAC (incl. gSDE's clipped mean) and TD3.
"""

from __future__ import annotations

import argparse
import io
import pickle
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._deps import require_rl
from .numpy_policy import NumpyPolicy, ObsNormalizer, read_metadata, stem_of

CHECK_ATOL = 1e-5
"""Largest |numpy − SB3| action difference an export accepts (measured: ~1e-7, float32)."""


def _activation_name(module: Any) -> str | None:
    from torch import nn

    if isinstance(module, nn.Tanh):
        return "tanh"
    if isinstance(module, nn.ReLU):
        return "relu"
    if isinstance(module, nn.ELU) and module.alpha == 1.0:
        return "elu"
    if isinstance(module, nn.LeakyReLU) and module.negative_slope == 0.01:
        return "leaky_relu"
    if isinstance(module, nn.SiLU):
        return "silu"
    return None


def _flatten(modules: Sequence[Any]) -> list[Any]:
    from torch import nn

    out: list[Any] = []
    for m in modules:
        out += _flatten(list(m)) if isinstance(m, nn.Sequential) else [m]
    return out


def _mlp(modules: Sequence[Any], where: str) -> tuple[list[np.ndarray], list[np.ndarray],
                                                      str | None]:
    """Weights, biases and the hidden activation of ``Linear, act, …, Linear``."""
    from torch import nn

    weights, biases, acts = [], [], set()
    mods = _flatten(modules)
    for i, m in enumerate(mods):
        if isinstance(m, nn.Linear):
            if i and isinstance(mods[i - 1], nn.Linear):
                raise ValueError(f"{where}: two Linear layers without an activation between")
            weights.append(m.weight.detach().cpu().double().numpy().copy())
            bias = m.bias if m.bias is not None else None
            biases.append(np.zeros(m.out_features) if bias is None
                          else bias.detach().cpu().double().numpy().copy())
        else:
            name = _activation_name(m)
            if name is None or i == len(mods) - 1:
                raise ValueError(f"{where}: unsupported layer {m!r} (supported: Linear and "
                                 "tanh, relu, elu, leaky_relu, silu with torch defaults "
                                 "between them)")
            acts.add(name)
    if not weights or not isinstance(mods[-1], nn.Linear) or len(acts) > 1:
        raise ValueError(f"{where}: need Linear layers with one activation between them")
    return weights, biases, (acts.pop() if acts else None)


def _flatten_extractor(extractor: Any, where: str) -> None:
    from stable_baselines3.common.torch_layers import FlattenExtractor

    if type(extractor) is not FlattenExtractor:
        raise ValueError(f"{where}: features extractor {type(extractor).__name__} is not "
                         "supported (only FlattenExtractor, the MlpPolicy default)")


def _mirror_arrays(policy: Any) -> dict[str, np.ndarray] | None:
    from .symmetry import MirrorActorCriticPolicy

    if not isinstance(policy, MirrorActorCriticPolicy):
        return None
    return {"mirror_obs_perm": policy.mirror_obs.perm, "mirror_obs_sign": policy.mirror_obs.sign,
            "mirror_obs_offset": policy.mirror_obs.offset,
            "mirror_act_perm": policy.mirror_act.perm}


def export_policy(model: Any, normalizer: ObsNormalizer | None, algo: str,
                  env_kwargs: dict[str, Any] | None = None,
                  metadata: dict[str, Any] | None = None, check: bool = True) -> NumpyPolicy:
    """The numpy policy of an SB3 ``model`` (PPO, SAC or TD3) with its obs ``normalizer``;
    ``check``: compare with SB3's deterministic action (:func:`max_action_difference`)."""
    require_rl("exporting an SB3 agent")
    from torch import nn

    policy, kw = model.policy, {}
    if len(model.observation_space.shape) != 1:
        raise ValueError(f"observation space of shape {model.observation_space.shape}: only "
                         "flat (1-D) observations are supported")
    if algo == "ppo":
        if not hasattr(policy, "action_net") or not isinstance(policy.action_net, nn.Linear):
            raise ValueError(f"{type(policy).__name__}: not an SB3 ActorCriticPolicy")
        _flatten_extractor(policy.pi_features_extractor, "ppo actor")
        w, b, act = _mlp([*policy.mlp_extractor.policy_net, policy.action_net], "ppo actor")
        output = "tanh" if policy.squash_output else "clip"
        kw["mirror"] = _mirror_arrays(policy)
    elif algo in ("sac", "td3"):
        actor = policy.actor
        _flatten_extractor(actor.features_extractor, f"{algo} actor")
        mods = _flatten([*actor.latent_pi, actor.mu] if algo == "sac" else [actor.mu])
        last = mods[-1]
        if algo == "td3":
            if not isinstance(last, nn.Tanh):
                raise ValueError(f"td3 actor ends with {last!r}, expected Tanh")
            mods = mods[:-1]
        elif isinstance(last, nn.Hardtanh) and not isinstance(last, nn.ReLU6):
            if last.min_val != -last.max_val:
                raise ValueError(f"sac actor: asymmetric mean clip {last!r}")
            kw["mean_clip"], mods = float(last.max_val), mods[:-1]
        w, b, act = _mlp(mods, f"{algo} actor")
        output = "tanh"
    else:
        raise ValueError(f"algo = {algo!r}; allowed: ('ppo', 'sac', 'td3')")
    out = NumpyPolicy(w, b, activation=act, output=output,
                      action_low=model.action_space.low, action_high=model.action_space.high,
                      normalizer=normalizer, algo=algo, env_kwargs=env_kwargs,
                      metadata=metadata, **kw)
    if check:
        diff = max_action_difference(out, model, normalizer)
        if not diff <= CHECK_ATOL:
            raise ValueError(f"export of the {algo} actor differs from SB3 by {diff:.3g} "
                             f"(> {CHECK_ATOL:g}): unsupported policy structure")
        out.metadata["export_check_max_abs_diff"] = diff
    return out


def check_observations(normalizer: ObsNormalizer | None, obs_dim: int, n: int = 256,
                       seed: int = 0) -> np.ndarray:
    """Raw observations for the export check: around the statistics (±3σ), far outside the
    clip range (up to ±1e3 σ), and zeros."""
    rng = np.random.default_rng(seed)
    mean = np.zeros(obs_dim) if normalizer is None else normalizer.mean
    std = np.ones(obs_dim) if normalizer is None else np.sqrt(normalizer.var + 1e-8)
    scale = np.concatenate([np.full(n - n // 4, 3.0), np.full(n // 4, 1e3)])[:, None]
    obs = mean + std * scale * rng.standard_normal((n, obs_dim))
    obs[0] = 0.0
    return obs.astype(np.float32)


def max_action_difference(policy: NumpyPolicy, model: Any, normalizer: ObsNormalizer | None,
                          obs: np.ndarray | None = None) -> float:
    """max |numpy action − SB3 action| on ``obs`` (default :func:`check_observations`), SB3
    fed as :class:`agents.agent.ResidualAgent` feeds it (float32 after normalisation)."""
    from .agent import ResidualAgent

    if obs is None:
        obs = check_observations(normalizer, policy.obs_dim)
    ref = ResidualAgent(model, normalizer, policy.algo, policy.env_kwargs).predict(obs)[0]
    return float(np.max(np.abs(policy.predict(obs)[0].astype(np.float64) - ref)))


class _ArraysOnly(pickle.Unpickler):
    """Unpickler of the legacy statistics file: numpy arrays and plain values only."""

    ALLOWED = frozenset({("numpy", "ndarray"), ("numpy", "dtype"),
                         ("numpy.core.multiarray", "_reconstruct"),
                         ("numpy._core.multiarray", "_reconstruct")})

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) not in self.ALLOWED:
            raise pickle.UnpicklingError(f"legacy statistics file refers to {module}.{name}; "
                                         "only numpy arrays and plain values are read")
        return super().find_class(module, name)


def read_legacy_normalizer(path: str | Path) -> ObsNormalizer:
    """The ``{mean, var, clip_obs, epsilon}`` dict of a pre-npz ``.pkl`` (arrays only)."""
    data = _ArraysOnly(io.BytesIO(Path(path).read_bytes())).load()
    if not isinstance(data, dict) or set(data) != {"mean", "var", "clip_obs", "epsilon"}:
        raise ValueError(f"{path}: expected a dict with mean, var, clip_obs, epsilon")
    return ObsNormalizer(np.asarray(data["mean"]), np.asarray(data["var"]),
                         float(data["clip_obs"]), float(data["epsilon"]))


def export_stem(src: str | Path, dst: str | Path | None = None,
                legacy_pkl: bool = False) -> NumpyPolicy:
    """Export the SB3 agent at ``src`` to ``dst`` (default: beside it); returns the policy."""
    from .agent import load_sb3_model
    from .numpy_policy import read_normalizer

    src = stem_of(src)
    dst = src if dst is None else stem_of(dst)
    meta = read_metadata(src)
    meta.pop("policy", None)
    meta.pop("export_check_max_abs_diff", None)
    normalizer = (read_legacy_normalizer(src.with_suffix(".pkl")) if legacy_pkl
                  else read_normalizer(src))
    model = load_sb3_model(src, meta["algo"])
    policy = export_policy(model, normalizer, meta["algo"], meta["env_kwargs"], meta)
    if dst != src:
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src.with_suffix(".zip"), dst.with_suffix(".zip"))
    policy.save(dst)
    return policy


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.export",
                                description=__doc__.splitlines()[0])
    p.add_argument("src", type=Path, help="stem of the SB3 agent (or its .zip / .json)")
    p.add_argument("--out", type=Path, default=None, help="stem to write (default: SRC)")
    p.add_argument("--legacy-pkl", action="store_true",
                   help="read the observation statistics from SRC.pkl (pre-npz agents)")
    args = p.parse_args(argv)
    src = stem_of(args.src)
    for ext in (".zip", ".json", *((".pkl",) if args.legacy_pkl else ())):
        if not src.with_suffix(ext).is_file():
            p.error(f"SRC = {args.src}: {src.with_suffix(ext)} does not exist")
    policy = export_stem(src, args.out, args.legacy_pkl)
    dst = src if args.out is None else stem_of(args.out)
    print(f"exported {src} -> {dst}.npz + {dst}.json ({policy.algo}, {policy.obs_dim} -> "
          f"{policy.action_dim}, {len(policy.weights)} layer(s), mirror "
          f"{policy.mirror is not None}); max |numpy - SB3| = "
          f"{policy.metadata['export_check_max_abs_diff']:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
