"""Torch-free inference of a trained agent: the actor MLP, its observation normalisation and
its action post-processing, read from data files (no pickle, no code).

An exported agent is a stem with two files (``agents/README.md``, "Files"):

* ``<stem>.npz`` (read with ``allow_pickle=False``): ``obs_mean``, ``obs_var`` (the
  VecNormalize statistics, if the agent normalised observations), ``W0, b0, …, W{n-1},
  b{n-1}`` (the actor's Linear layers, ``W`` of shape (out, in) as in torch),
  ``action_low``, ``action_high`` and, for a mirror-symmetric actor, ``mirror_obs_perm``,
  ``mirror_obs_sign``, ``mirror_obs_offset``, ``mirror_act_perm``;
* ``<stem>.json``: the agent card (``algo``, ``env_kwargs``, how it was trained, its figures)
  with a ``"policy"`` section (:data:`SPEC_KEYS`) that says how to run the arrays.

The deterministic action, as Stable-Baselines3 computes it (``predict(deterministic=True)``):

0. with ``obs_filter_alpha``: the raw observation low-passed (:mod:`agents.obs_filter`; the
   filter's output is ``predict``'s ``state``, reset where ``episode_start``);
1. ``z = clip((obs − mean) / sqrt(var + ε), ±clip_obs)`` (``VecNormalize.normalize_obs``);
2. ``f(z)``: hidden layers ``h = act(W h + b)``, then the action mean ``W h + b``; with
   ``mirror``: ``½ (f(z) + f(M_o z)[act_perm])``, ``M_o z = sign · z[perm] + offset``
   (:class:`agents.symmetry.MirrorActorCriticPolicy`); with ``mean_clip`` (SAC + gSDE) the
   mean is clipped to ±mean_clip;
3. ``output: clip`` (PPO, Gaussian or gSDE: the mode is the mean): clip to
   [action_low, action_high]; ``output: tanh`` (SAC, TD3, squashed gSDE): ``tanh``, then
   ``low + ½ (a + 1)(high − low)``.

Computed in float64 (SB3: float32), returned as float32: equal to SB3's action within ~1e-6.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .files import read_npz, write_json_atomic, write_npz_atomic
from .obs_filter import check_alpha, low_pass

FORMAT = "firetruck-numpy-policy"
FORMAT_VERSION = 1
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu", "silu")
"""Hidden-layer activations (torch defaults: ELU α = 1, LeakyReLU slope 0.01)."""
OUTPUTS = ("clip", "tanh")
SPEC_KEYS = frozenset({"format", "version", "algo", "obs_dim", "action_dim", "n_layers",
                       "activation", "output", "mean_clip", "normalize", "mirror",
                       "obs_filter_alpha"})
"""Keys of the JSON's ``"policy"`` section; ``normalize`` is null or {clip_obs, epsilon};
``obs_filter_alpha`` (optional, null if absent) the low-pass of :mod:`agents.obs_filter`."""
MIRROR_ARRAYS = ("mirror_obs_perm", "mirror_obs_sign", "mirror_obs_offset", "mirror_act_perm")
SUFFIXES = (".npz", ".json", ".zip", ".pkl")


def stem_of(path: str | Path) -> Path:
    """The stem of a saved agent given the stem or any of its files."""
    path = Path(path)
    return path.with_suffix("") if path.suffix in SUFFIXES else path


@dataclass(frozen=True)
class ObsNormalizer:
    """VecNormalize's observation statistics, frozen: ``clip((obs − mean)/sqrt(var + ε),
    ±clip_obs)``, the formula of ``VecNormalize.normalize_obs``."""

    mean: np.ndarray
    var: np.ndarray
    clip_obs: float
    epsilon: float

    def __post_init__(self) -> None:
        mean = np.array(self.mean, dtype=np.float64)
        var = np.array(self.var, dtype=np.float64)
        if mean.ndim != 1 or var.shape != mean.shape:
            raise ValueError(f"ObsNormalizer: mean {mean.shape} and var {var.shape} must be "
                             "1-D of one length")
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0)):
            raise ValueError("ObsNormalizer: mean must be finite and var finite and >= 0")
        if not (float(self.clip_obs) > 0 and float(self.epsilon) > 0):
            raise ValueError(f"ObsNormalizer: clip_obs = {self.clip_obs!r} and epsilon = "
                             f"{self.epsilon!r} must be > 0")
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "var", var)
        object.__setattr__(self, "clip_obs", float(self.clip_obs))
        object.__setattr__(self, "epsilon", float(self.epsilon))

    @classmethod
    def from_vecnormalize(cls, vecnorm: Any) -> ObsNormalizer | None:
        """The statistics of an SB3 ``VecNormalize`` (None if it does not normalise obs)."""
        if not vecnorm.norm_obs:
            return None
        return cls(mean=vecnorm.obs_rms.mean, var=vecnorm.obs_rms.var,
                   clip_obs=vecnorm.clip_obs, epsilon=vecnorm.epsilon)

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs,
                       self.clip_obs)


def _check_mirror(m: Mapping[str, np.ndarray], obs_dim: int, action_dim: int) -> None:
    """The mirror arrays: involutive permutations, signs ±1 (see :mod:`agents.symmetry`)."""
    for key, n in (("mirror_obs_perm", obs_dim), ("mirror_act_perm", action_dim)):
        perm = m[key]
        if perm.shape != (n,) or sorted(perm.tolist()) != list(range(n)) \
                or np.any(perm[perm] != np.arange(n)):
            raise ValueError(f"{key} = {perm.tolist()} must be an involutive permutation of "
                             f"range({n})")
    if m["mirror_obs_sign"].shape != (obs_dim,) or not np.all(np.isin(m["mirror_obs_sign"],
                                                                       (-1.0, 1.0))):
        raise ValueError(f"mirror_obs_sign must be ({obs_dim},) of ±1")
    if m["mirror_obs_offset"].shape != (obs_dim,) \
            or not np.all(np.isfinite(m["mirror_obs_offset"])):
        raise ValueError(f"mirror_obs_offset must be ({obs_dim},) and finite")


def _activation(name: str, x: np.ndarray) -> np.ndarray:
    if name == "tanh":
        return np.tanh(x)
    if name == "relu":
        return np.maximum(x, 0.0)
    if name == "elu":
        return np.where(x > 0.0, x, np.expm1(np.minimum(x, 0.0)))
    if name == "leaky_relu":
        return np.where(x > 0.0, x, 0.01 * x)
    return x / (1.0 + np.exp(-x))  # silu


class NumpyPolicy:
    """An exported actor with SB3's ``predict`` (Contract 3), plain numpy.

    ``predict(observation, state=None, episode_start=None, deterministic=True)`` takes one raw
    observation (obs_dim,) or a batch (n, obs_dim) of an env built with
    ``gymnasium.make("FireTruckAttitude-v0", **policy.env_kwargs)`` and returns
    ``(action, state)``; ``state`` is None, or with ``obs_filter_alpha`` the filtered
    observation, to be passed back with ``episode_start`` (SB3's recurrent-policy protocol,
    which the harness and ``agents.evaluate`` follow). Attributes: ``algo``, ``env_kwargs``,
    ``metadata`` (the JSON agent card), ``normalizer``, ``stem`` (if loaded),
    ``action_dtype`` (float32 as SB3 returns and the action space holds; float64 keeps the
    full precision of the computation), ``obs_filter_alpha``.
    """

    def __init__(self, weights: Sequence[np.ndarray], biases: Sequence[np.ndarray], *,
                 activation: str | None, output: str, action_low: np.ndarray,
                 action_high: np.ndarray, normalizer: ObsNormalizer | None = None,
                 mirror: Mapping[str, np.ndarray] | None = None, mean_clip: float | None = None,
                 algo: str = "ppo", env_kwargs: Mapping[str, Any] | None = None,
                 metadata: Mapping[str, Any] | None = None,
                 obs_filter_alpha: float | None = None) -> None:
        self.weights = [np.array(w, dtype=np.float64) for w in weights]
        self.biases = [np.array(b, dtype=np.float64) for b in biases]
        self.activation, self.output, self.algo = activation, output, str(algo)
        self.mean_clip = None if mean_clip is None else float(mean_clip)
        self.action_low = np.array(action_low, dtype=np.float64)
        self.action_high = np.array(action_high, dtype=np.float64)
        self.normalizer = normalizer
        self.mirror = None if mirror is None else {
            k: np.array(mirror[k], dtype=np.int64 if k.endswith("perm") else np.float64)
            for k in MIRROR_ARRAYS}
        self.env_kwargs = dict(env_kwargs or {})
        self.metadata = dict(metadata or {})
        self.stem: Path | None = None
        self.action_dtype: type = np.float32
        self.obs_filter_alpha = check_alpha(obs_filter_alpha)
        self._validate()
        self._prepare()

    # ------------------------------------------------------------------ checks
    def _validate(self) -> None:
        w, b = self.weights, self.biases
        if not w or len(w) != len(b):
            raise ValueError(f"NumpyPolicy: {len(w)} weight and {len(b)} bias arrays; need the "
                             "same number, at least 1")
        for i, (wi, bi) in enumerate(zip(w, b, strict=True)):
            if wi.ndim != 2 or bi.shape != (wi.shape[0],):
                raise ValueError(f"NumpyPolicy: layer {i}: W {wi.shape} must be (out, in) and b "
                                 f"{bi.shape} (out,)")
            if i and wi.shape[1] != w[i - 1].shape[0]:
                raise ValueError(f"NumpyPolicy: layer {i} takes {wi.shape[1]} inputs, layer "
                                 f"{i - 1} gives {w[i - 1].shape[0]}")
            if not (np.all(np.isfinite(wi)) and np.all(np.isfinite(bi))):
                raise ValueError(f"NumpyPolicy: layer {i} has non-finite weights")
        if len(w) > 1 and self.activation not in ACTIVATIONS:
            raise ValueError(f"activation = {self.activation!r}; allowed: {ACTIVATIONS}")
        if len(w) == 1 and self.activation is not None:
            raise ValueError(f"activation = {self.activation!r} with no hidden layer: use None")
        if self.output not in OUTPUTS:
            raise ValueError(f"output = {self.output!r}; allowed: {OUTPUTS}")
        if self.mean_clip is not None and not self.mean_clip > 0:
            raise ValueError(f"mean_clip = {self.mean_clip!r} must be > 0 or None")
        n_act = self.action_dim
        if self.action_low.shape != (n_act,) or self.action_high.shape != (n_act,) \
                or not np.all(self.action_low < self.action_high):
            raise ValueError(f"action_low {self.action_low} / action_high {self.action_high} "
                             f"must be ({n_act},) with low < high")
        if self.normalizer is not None and self.normalizer.mean.shape != (self.obs_dim,):
            raise ValueError(f"normalizer of size {self.normalizer.mean.shape} for obs_dim "
                             f"{self.obs_dim}")
        if self.mirror is not None:
            _check_mirror(self.mirror, self.obs_dim, n_act)

    @property
    def obs_dim(self) -> int:
        return int(self.weights[0].shape[1])

    @property
    def action_dim(self) -> int:
        return int(self.weights[-1].shape[0])

    # ------------------------------------------------------------------ inference
    def _prepare(self) -> None:
        """Precompute what ``predict`` needs; fold the mirror into a linear actor."""
        n = self.normalizer
        self._mean = None if n is None else n.mean
        # multiply by 1/σ instead of dividing by σ: 1 ulp from SB3's division, one op cheaper
        self._inv_std = None if n is None else 1.0 / np.sqrt(n.var + n.epsilon)
        self._clip = None if n is None else n.clip_obs
        self._box = bool(np.all(self.action_low == -1.0) and np.all(self.action_high == 1.0))
        if len(self.weights) == 1:
            w, b = self.weights[0], self.biases[0]
            if self.mirror is not None:
                # ½(W z + b + P_a(W M_o z + b)), M_o z = S z[perm] + offset, one affine map
                m = self.mirror
                wa, ba = w[m["mirror_act_perm"]], b[m["mirror_act_perm"]]
                mo = np.zeros((self.obs_dim, self.obs_dim))
                mo[np.arange(self.obs_dim), m["mirror_obs_perm"]] = m["mirror_obs_sign"]
                w, b = 0.5 * (w + wa @ mo), 0.5 * (b + ba + wa @ m["mirror_obs_offset"])
            self._wt, self._b = np.ascontiguousarray(w.T), b
        else:
            self._wt = None

    def _mlp(self, z: np.ndarray) -> np.ndarray:
        h = z
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = _activation(self.activation, h @ w.T + b)  # type: ignore[arg-type]
        return h @ self.weights[-1].T + self.biases[-1]

    def action_mean(self, z: np.ndarray) -> np.ndarray:
        """The actor's mean on normalised observations ``z`` (…, obs_dim), before clip/tanh."""
        if self._wt is not None:
            a = z @ self._wt
            a += self._b
            return a
        if self.mirror is None:
            return self._mlp(z)
        m = self.mirror
        zm = z[..., m["mirror_obs_perm"]] * m["mirror_obs_sign"] + m["mirror_obs_offset"]
        return 0.5 * (self._mlp(z) + self._mlp(zm)[..., m["mirror_act_perm"]])

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """Deterministic action(s) for raw observation(s); ``state`` is passed through."""
        if not deterministic:
            raise ValueError("deterministic = False: the numpy policy holds only the "
                             "deterministic action; sample with the SB3 model "
                             "(agents.load_agent(stem), needs the [rl] extra)")
        x = observation if type(observation) is np.ndarray else np.asarray(observation)
        if x.shape[-1:] != (self.obs_dim,) or x.ndim > 2:
            raise ValueError(f"observation of shape {x.shape}; expected ({self.obs_dim},) or "
                             f"(n, {self.obs_dim})")
        if self.obs_filter_alpha is not None:
            x = state = low_pass(x, state, episode_start, self.obs_filter_alpha)
        # a handful of ufunc calls, in place: at N = 1 each costs ~0.3-1 us, far more than its
        # arithmetic (np.clip, a Python wrapper, costs ~2 us: maximum + minimum instead)
        if self._mean is not None:
            z = x - self._mean
            z *= self._inv_std
            np.maximum(z, -self._clip, out=z)
            np.minimum(z, self._clip, out=z)
        else:
            z = x.astype(np.float64)
        a = self.action_mean(z)
        if self.output == "clip":
            np.maximum(a, self.action_low, out=a)
            np.minimum(a, self.action_high, out=a)
            return a.astype(self.action_dtype), state
        if self.mean_clip is not None:
            np.maximum(a, -self.mean_clip, out=a)
            np.minimum(a, self.mean_clip, out=a)
        a = np.tanh(a)
        if not self._box:
            a = self.action_low + 0.5 * (a + 1.0) * (self.action_high - self.action_low)
        return a.astype(self.action_dtype), state

    # ------------------------------------------------------------------ files
    def spec(self) -> dict[str, Any]:
        """The JSON ``"policy"`` section describing the arrays."""
        n = self.normalizer
        return {"format": FORMAT, "version": FORMAT_VERSION, "algo": self.algo,
                "obs_dim": self.obs_dim, "action_dim": self.action_dim,
                "n_layers": len(self.weights), "activation": self.activation,
                "output": self.output, "mean_clip": self.mean_clip,
                "normalize": None if n is None else {"clip_obs": n.clip_obs,
                                                     "epsilon": n.epsilon},
                "mirror": self.mirror is not None, "obs_filter_alpha": self.obs_filter_alpha}

    def arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {"action_low": self.action_low,
                                      "action_high": self.action_high}
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            out[f"W{i}"], out[f"b{i}"] = w, b
        if self.normalizer is not None:
            out["obs_mean"], out["obs_var"] = self.normalizer.mean, self.normalizer.var
        if self.mirror is not None:
            out.update(self.mirror)
        return out

    def save(self, stem: str | Path, **extra_metadata: Any) -> Path:
        """Write ``<stem>.npz`` and ``<stem>.json`` (each atomically); returns the stem."""
        stem = stem_of(stem)
        meta = {**self.metadata, **extra_metadata, "algo": self.algo,
                "env_kwargs": self.env_kwargs, "policy": self.spec()}
        write_npz_atomic(stem.with_suffix(".npz"), self.arrays())
        write_json_atomic(stem.with_suffix(".json"), meta)
        return stem


def read_normalizer(stem: str | Path) -> ObsNormalizer | None:
    """The observation statistics saved with an agent (None if it did not normalise)."""
    stem = stem_of(stem)
    spec = _read_spec(stem)
    if spec["normalize"] is None:
        return None
    arrays = read_npz(stem.with_suffix(".npz"))
    return ObsNormalizer(arrays["obs_mean"], arrays["obs_var"], **spec["normalize"])


def _read_spec(stem: Path) -> dict[str, Any]:
    meta = read_metadata(stem)
    spec = meta.get("policy")
    if not isinstance(spec, Mapping) or spec.get("format") != FORMAT:
        raise ValueError(f"{stem}.json has no numpy policy section ('policy' with format "
                         f"{FORMAT!r}); convert it with python -m agents.export {stem}")
    unknown = sorted(set(spec) - SPEC_KEYS)
    if unknown:
        raise ValueError(f"{stem}.json: unknown policy key(s) {unknown}; allowed: "
                         f"{sorted(SPEC_KEYS)}")
    if spec.get("version") != FORMAT_VERSION:
        raise ValueError(f"{stem}.json: policy version = {spec.get('version')!r}; this code "
                         f"reads version {FORMAT_VERSION}")
    return dict(spec)


def read_metadata(stem: str | Path) -> dict[str, Any]:
    path = stem_of(stem).with_suffix(".json")
    if not path.is_file():
        raise FileNotFoundError(f"no agent card at {path}")
    return json.loads(path.read_text(encoding="utf-8"))


def policy_files_exist(stem: str | Path) -> bool:
    """True if ``<stem>.npz`` and ``<stem>.json`` exist."""
    stem = stem_of(stem)
    return stem.with_suffix(".npz").is_file() and stem.with_suffix(".json").is_file()


def load_policy(stem: str | Path) -> NumpyPolicy:
    """The numpy policy saved at ``stem`` (or any of its files); needs no torch."""
    stem = stem_of(stem)
    if not policy_files_exist(stem):
        raise FileNotFoundError(f"no exported policy at {stem} (need {stem}.npz and "
                                f"{stem}.json; an SB3 agent converts with python -m "
                                f"agents.export {stem})")
    spec = _read_spec(stem)
    meta = read_metadata(stem)
    arrays = read_npz(stem.with_suffix(".npz"))
    n = int(spec["n_layers"])
    expected = {"action_low", "action_high", *(f"{c}{i}" for i in range(n) for c in "Wb")}
    if spec["normalize"] is not None:
        expected |= {"obs_mean", "obs_var"}
    if spec["mirror"]:
        expected |= set(MIRROR_ARRAYS)
    if set(arrays) != expected:
        raise ValueError(f"{stem}.npz holds {sorted(arrays)}; the policy section needs "
                         f"{sorted(expected)}")
    normalizer = None if spec["normalize"] is None else ObsNormalizer(
        arrays["obs_mean"], arrays["obs_var"], **spec["normalize"])
    policy = NumpyPolicy(
        [arrays[f"W{i}"] for i in range(n)], [arrays[f"b{i}"] for i in range(n)],
        activation=spec["activation"], output=spec["output"],
        action_low=arrays["action_low"], action_high=arrays["action_high"],
        normalizer=normalizer, mean_clip=spec["mean_clip"],
        mirror={k: arrays[k] for k in MIRROR_ARRAYS} if spec["mirror"] else None,
        algo=spec["algo"], env_kwargs=meta.get("env_kwargs", {}), metadata=meta,
        obs_filter_alpha=spec.get("obs_filter_alpha"))
    if (policy.obs_dim, policy.action_dim) != (spec["obs_dim"], spec["action_dim"]):
        raise ValueError(f"{stem}: arrays give obs_dim {policy.obs_dim}, action_dim "
                         f"{policy.action_dim}; the policy section says {spec['obs_dim']}, "
                         f"{spec['action_dim']}")
    policy.stem = stem
    return policy
