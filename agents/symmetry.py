"""Left-right mirror symmetry: the mirror maps and a mirror-equivariant PPO residual policy.

The truck is symmetric about its x–z plane (wheel positions ``y = ±l/2``, identical wheels and
struts, CG on the centre line, :mod:`truck_env.physics.params`); only the boom/monitor pose and the
road break the symmetry, and both are in the observation. Mirroring ``y → −y`` (body frame x
forward, y left, z up, ``docs/architecture.md``) acts on the env observation
(:mod:`truck_env.core.observation`, :mod:`truck_env.physics.sensors`) as follows:

* heave, pitch, their rates, vertical acceleration, jet force, flow, luffing δ and jet
  elevation α: unchanged;
* roll and roll rate (roll left-side-up positive, a rotation about +x): sign flips;
* every per-wheel vector (strokes, stroke rates, applied actuator forces, the base
  controller's forces), wheel order FL, FR, ML, MR, RL, RR: left and right swap
  (0↔1, 2↔3, 4↔5);
* boom slew γ (from +x towards −y, i.e. clockwise from above): ``γ → −γ`` (the nozzle's
  ``y = −B cosδ sinγ`` flips, its ``x`` does not);
* monitor azimuth β, measured **from the left axis +y** towards +x and added to γ (water
  along ``(cosα sin(β+γ), cosα cos(β+γ), sinα)``, :mod:`truck_env.physics.spray`): the water's y
  component flips and its x component does not, so ``β + γ → π − (β + γ)``, i.e.
  ``β → π − β`` (not ``−β``: β = 0 is water to the left, its mirror image β = π water to
  the right; the nominal 45° maps to 135°). In the observation (β / scale) this is
  ``o → −o + π / scale``, an affine map;
* road preview: the left-track block and the right-track block swap.

The action (one residual force per strut, same wheel order) mirrors by the same left/right
swap, without sign changes; with ``action_layout: axle_pairs`` (one action per axle) the
action is mirror-invariant and the policy becomes invariant, ``π(M_o o) = π(o)``.

A :class:`MirrorMap` is ``x → sign · x[perm] + offset``, an affine involution.
:class:`MirrorActorCriticPolicy` is SB3's ``ActorCriticPolicy`` with the action mean replaced
by ``½ (f(o) + M_a f(M_o o))`` (f: the usual actor, ``M_a`` the action mirror), so its
deterministic action is exactly equivariant, ``π(M_o o) = M_a π(o)``; with the zero-initialised
action net (:mod:`agents.policies`) it is exactly 0, as before. The exploration noise (gSDE or
diagonal Gaussian) is left as SB3 builds it.

The policy sees VecNormalize's normalised observation ``(o − μ)/σ``. That commutes with the
mirror only if the statistics are mirror-symmetric (``M_o μ = μ``, ``σ`` equal on swapped
components); :class:`MirroredRunningMeanStd` keeps them so by updating on every batch *and*
its mirror image. Then the mirror in the normalised domain is the signed permutation alone
(offset 0), clipping included, and ``π`` is equivariant in the raw observation too.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._deps import require_rl

require_rl("agents.symmetry (the mirror policy)")

from stable_baselines3.common.policies import ActorCriticPolicy  # noqa: E402
from stable_baselines3.common.running_mean_std import RunningMeanStd  # noqa: E402

WHEEL_SWAP = (1, 0, 3, 2, 5, 4)
"""Left↔right wheel permutation in the order FL, FR, ML, MR, RL, RR."""

_FLIP_SIGN = ("roll", "roll_rate", "rotation")
_PER_WHEEL_PREFIX = ("stroke_rate_", "stroke_", "actuator_force_")


@dataclass(frozen=True)
class MirrorMap:
    """Affine involution ``x → sign · x[..., perm] + offset`` on the last axis."""

    perm: np.ndarray
    sign: np.ndarray
    offset: np.ndarray

    def __post_init__(self) -> None:
        perm = np.asarray(self.perm, dtype=np.int64)
        sign = np.asarray(self.sign, dtype=np.float64)
        offset = np.asarray(self.offset, dtype=np.float64)
        n = perm.shape[0]
        if perm.shape != (n,) or sign.shape != (n,) or offset.shape != (n,):
            raise ValueError("MirrorMap: perm, sign and offset must be 1-D of one length")
        if sorted(perm.tolist()) != list(range(n)) or np.any(perm[perm] != np.arange(n)):
            raise ValueError("MirrorMap: perm must be an involutive permutation")
        if not np.all(np.isin(sign, (-1.0, 1.0))) or np.any(sign[perm] != sign):
            raise ValueError("MirrorMap: sign must be ±1 and equal on swapped components")
        if not np.allclose(sign * offset[perm] + offset, 0.0):
            raise ValueError("MirrorMap: offset breaks the involution (need sign·offset[perm] "
                             "= −offset)")
        object.__setattr__(self, "perm", perm)
        object.__setattr__(self, "sign", sign)
        object.__setattr__(self, "offset", offset)

    @property
    def size(self) -> int:
        return int(self.perm.shape[0])

    def apply(self, x: np.ndarray) -> np.ndarray:
        """The mirror image of ``x`` (…, size), float64."""
        return np.asarray(x, dtype=np.float64)[..., self.perm] * self.sign + self.offset

    def linear(self) -> MirrorMap:
        """The same signed permutation without the offset (the map on centred data)."""
        return MirrorMap(self.perm, self.sign, np.zeros(self.size))

    def symmetrize_mean(self, mean: np.ndarray) -> np.ndarray:
        """``½ (m + M m)``: the nearest fixed point of the map."""
        return 0.5 * (np.asarray(mean, dtype=np.float64) + self.apply(mean))

    def symmetrize_var(self, var: np.ndarray) -> np.ndarray:
        """Variances averaged over swapped components (a sign flip keeps a variance)."""
        v = np.asarray(var, dtype=np.float64)
        return 0.5 * (v + v[..., self.perm])


def observation_mirror(include_base_force: bool, n_preview: int) -> MirrorMap:
    """The mirror on the env observation (``meas / MEAS_SCALE``, then the extras)."""
    from truck_env.physics.params import N_WHEELS
    from truck_env.physics.sensors import MEAS_NAMES, MEAS_SCALE, N_MEAS

    n = N_MEAS + (N_WHEELS if include_base_force else 0) + 2 * int(n_preview)
    perm = np.arange(n)
    sign = np.ones(n)
    offset = np.zeros(n)
    for i, name in enumerate(MEAS_NAMES):
        if name in _FLIP_SIGN:
            sign[i] = -1.0
        elif name == "jet_azimuth":  # β → π − β (measured from +y, see the module docstring)
            sign[i] = -1.0
            offset[i] = math.pi / float(MEAS_SCALE[i])
        elif name.startswith(_PER_WHEEL_PREFIX):
            prefix = next(p for p in _PER_WHEEL_PREFIX if name.startswith(p))
            wheel = int(name[len(prefix):]) - 1
            perm[i] = MEAS_NAMES.index(f"{prefix}{WHEEL_SWAP[wheel] + 1}")
    start = N_MEAS
    if include_base_force:
        perm[start:start + N_WHEELS] = start + np.asarray(WHEEL_SWAP)
        start += N_WHEELS
    p = int(n_preview)
    perm[start:start + p] = np.arange(start + p, start + 2 * p)  # left block <- right
    perm[start + p:start + 2 * p] = np.arange(start, start + p)
    return MirrorMap(perm, sign, offset)


def action_mirror(action_layout: str = "wheels") -> MirrorMap:
    """The mirror on the action: ``"wheels"`` (one residual force per strut) left↔right swap;
    ``"axle_pairs"`` (one per axle, equal on both struts) the identity."""
    if action_layout == "axle_pairs":
        return MirrorMap(np.arange(3), np.ones(3), np.zeros(3))
    if action_layout != "wheels":
        raise ValueError(f"action_layout = {action_layout!r}: no mirror map")
    n = len(WHEEL_SWAP)
    return MirrorMap(np.asarray(WHEEL_SWAP), np.ones(n), np.zeros(n))


def observation_mirror_for(env_kwargs: Mapping[str, Any]) -> MirrorMap:
    """:func:`observation_mirror` for the observation layout of an env built with
    ``env_kwargs`` (base-force and preview extras read from the env's own config)."""
    from truck_env.config import build_config_checked

    cfg = build_config_checked(**dict(env_kwargs))
    obs, errors = cfg.observation, cfg.sensors
    swapped = observation_mirror(False, 0).perm
    for name in ("noise_std", "bias_std", "quantization"):
        v = getattr(errors, name)
        if v is not None and not np.allclose(np.asarray(v), np.asarray(v)[swapped]):
            raise ValueError(f"symmetry: mirror needs left/right-symmetric sensor {name}")
    return observation_mirror(obs.include_base_force, obs.n_preview)


class MirroredRunningMeanStd(RunningMeanStd):
    """VecNormalize statistics updated on each batch and its mirror image, then symmetrised
    exactly (``M μ = μ``, equal variances on swapped components), so that normalising
    commutes with the mirror: ``norm(M o) = M_lin norm(o)`` with ``M_lin`` the signed
    permutation of ``mirror``."""

    def __init__(self, mirror: MirrorMap, epsilon: float = 1e-4) -> None:
        super().__init__(epsilon=epsilon, shape=(mirror.size,))
        self.mirror = mirror
        self._symmetrize()

    def _symmetrize(self) -> None:
        self.mean = self.mirror.symmetrize_mean(self.mean)
        self.var = self.mirror.symmetrize_var(self.var)

    def update(self, arr: np.ndarray) -> None:
        x = np.asarray(arr, dtype=np.float64)
        super().update(np.concatenate([x, self.mirror.apply(x)], axis=0))
        self._symmetrize()

    def copy(self) -> MirroredRunningMeanStd:
        new = MirroredRunningMeanStd(self.mirror)
        new.mean, new.var, new.count = self.mean.copy(), self.var.copy(), float(self.count)
        return new


def symmetrize_normalizer(vecnorm: Any, mirror: MirrorMap) -> None:
    """Give a fresh SB3 ``VecNormalize`` mirror-symmetric observation statistics (in place;
    call before training starts, the statistics are reset)."""
    if vecnorm.norm_obs:
        if tuple(vecnorm.observation_space.shape) != (mirror.size,):
            raise ValueError(f"symmetry: observation size {vecnorm.observation_space.shape} "
                             f"does not match the mirror map ({mirror.size})")
        vecnorm.obs_rms = MirroredRunningMeanStd(mirror)


def mirror_policy_kwargs(obs_mirror: MirrorMap, normalized: bool,
                         action_layout: str = "wheels") -> dict[str, Any]:
    """The extra policy kwargs of :class:`MirrorActorCriticPolicy` (plain lists, so that they
    are saved with the model): the observation mirror in the domain the policy sees
    (normalised with symmetric statistics: the signed permutation only), the action mirror."""
    m = obs_mirror.linear() if normalized else obs_mirror
    return {"mirror_obs_perm": m.perm.tolist(), "mirror_obs_sign": m.sign.tolist(),
            "mirror_obs_offset": m.offset.tolist(),
            "mirror_act_perm": action_mirror(action_layout).perm.tolist()}


class MirrorActorCriticPolicy(ActorCriticPolicy):
    """``ActorCriticPolicy`` whose action mean is ``½ (f(o) + M_a f(M_o o))`` (equivariant).

    Extra arguments: ``mirror_obs_perm / _sign / _offset`` (the observation mirror in the
    domain the policy receives) and ``mirror_act_perm`` (the action swap; actions have no
    sign flips). The critic is unconstrained; the exploration noise is SB3's.
    """

    def __init__(self, *args: Any, mirror_obs_perm: Sequence[int] = (),
                 mirror_obs_sign: Sequence[float] = (), mirror_obs_offset: Sequence[float] = (),
                 mirror_act_perm: Sequence[int] = WHEEL_SWAP, **kwargs: Any) -> None:
        import torch

        super().__init__(*args, **kwargs)
        obs = MirrorMap(np.asarray(mirror_obs_perm), np.asarray(mirror_obs_sign),
                        np.asarray(mirror_obs_offset))
        act = MirrorMap(np.asarray(mirror_act_perm), np.ones(len(mirror_act_perm)),
                        np.zeros(len(mirror_act_perm)))
        if obs.size != int(np.prod(self.observation_space.shape)):
            raise ValueError(f"MirrorActorCriticPolicy: observation mirror of size {obs.size} "
                             f"for an observation of shape {self.observation_space.shape}")
        if act.size != int(np.prod(self.action_space.shape)):
            raise ValueError(f"MirrorActorCriticPolicy: action mirror of size {act.size} for "
                             f"an action of shape {self.action_space.shape}")
        self.mirror_obs, self.mirror_act = obs, act
        # buffers: moved with the module, not trained, not in the optimiser
        self.register_buffer("_m_perm", torch.as_tensor(obs.perm), persistent=False)
        self.register_buffer("_m_sign", torch.as_tensor(obs.sign, dtype=torch.float32),
                             persistent=False)
        self.register_buffer("_m_offset", torch.as_tensor(obs.offset, dtype=torch.float32),
                             persistent=False)
        self.register_buffer("_a_perm", torch.as_tensor(act.perm), persistent=False)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(mirror_obs_perm=self.mirror_obs.perm.tolist(),
                    mirror_obs_sign=self.mirror_obs.sign.tolist(),
                    mirror_obs_offset=self.mirror_obs.offset.tolist(),
                    mirror_act_perm=self.mirror_act.perm.tolist())
        return data

    def mirror_observation(self, obs: Any) -> Any:
        """``M_o obs`` on a (batch, n) float tensor."""
        return obs[..., self._m_perm] * self._m_sign + self._m_offset

    def _actor_latent(self, obs: Any) -> Any:
        features = super().extract_features(obs, self.pi_features_extractor)
        return self.mlp_extractor.forward_actor(features)

    def _symmetric_distribution(self, obs: Any, latent_pi: Any) -> Any:
        from stable_baselines3.common.distributions import (
            DiagGaussianDistribution,
            StateDependentNoiseDistribution,
        )

        # the buffers' dtype (float32 in training; float64 after .double(), for exact checks)
        latent_m = self._actor_latent(self.mirror_observation(obs.to(self._m_sign.dtype)))
        mean = 0.5 * (self.action_net(latent_pi) + self.action_net(latent_m)[..., self._a_perm])
        if isinstance(self.action_dist, DiagGaussianDistribution):
            return self.action_dist.proba_distribution(mean, self.log_std)
        if isinstance(self.action_dist, StateDependentNoiseDistribution):
            return self.action_dist.proba_distribution(mean, self.log_std, latent_pi)
        raise TypeError(f"MirrorActorCriticPolicy: unsupported distribution "
                        f"{type(self.action_dist).__name__} (continuous actions only)")

    def _latents(self, obs: Any) -> tuple[Any, Any]:
        features = self.extract_features(obs)
        if self.share_features_extractor:
            return self.mlp_extractor(features)
        pi_features, vf_features = features
        return (self.mlp_extractor.forward_actor(pi_features),
                self.mlp_extractor.forward_critic(vf_features))

    def forward(self, obs: Any, deterministic: bool = False) -> tuple[Any, Any, Any]:
        latent_pi, latent_vf = self._latents(obs)
        values = self.value_net(latent_vf)
        distribution = self._symmetric_distribution(obs, latent_pi)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob = distribution.log_prob(actions)
        return actions.reshape((-1, *self.action_space.shape)), values, log_prob

    def evaluate_actions(self, obs: Any, actions: Any) -> tuple[Any, Any, Any]:
        latent_pi, latent_vf = self._latents(obs)
        distribution = self._symmetric_distribution(obs, latent_pi)
        return self.value_net(latent_vf), distribution.log_prob(actions), distribution.entropy()

    def get_distribution(self, obs: Any) -> Any:
        return self._symmetric_distribution(obs, self._actor_latent(obs))

