"""The native vectorised FireTruckAttitude-v0: N trucks in one batched core, array operations.

``gymnasium.make_vec("FireTruckAttitude-v0", num_envs=N, vectorization_mode="vector_entry_point",
**kwargs)`` takes the single env's keyword arguments (:mod:`truck_env.config`). Semantics:

* Gymnasium 1.x next-step autoreset: a sub-env that ended at step t is reset at step t+1 (its
  action ignored; reward 0, terminated = truncated = False; obs and info from the reset). An
  autoreset uses no options: the env's configured scenario and randomisation, as a single
  env's ``reset()`` would.
* Seeding, as ``SyncVectorEnv``: ``reset(seed=s)`` seeds sub-env i with ``s + i``; a list
  gives each sub-env its seed; ``None`` keeps the generators (fresh entropy the first time).
  Sub-env i then draws exactly what a single env reset with the same seed would draw, so
  trajectories equal those of N single envs (to floating-point rounding of the batched
  matrix product, ~1e-12 relative).
* ``info`` is a Gymnasium vector info dict: every Contract 4 key holds an array over the
  sub-envs (fresh copies) with its ``"_key"`` mask (all True, one
  shared read-only array: every sub-env reports every key every step).
* Large N: from ``truck_env.core.lean.LEAN_MIN_ENVS`` trucks the core uses its narrow product.
* ``blas_threads`` (default 1): BLAS threads while the env steps and resets
  (:class:`truck_env.core.blas.BlasThreads`, restored afterwards; None leaves BLAS alone).
  Multi-threaded BLAS made the N = 64 … 4096 steps 2–10× slower on a busy 2-core machine
  (experiments/bench_env.py). Where the limiter cannot act (no OpenBLAS found, no
  threadpoolctl) set ``OPENBLAS_NUM_THREADS=1`` before starting Python.
* ``reset(options=...)`` applies the options to every sub-env being reset; the extra key
  ``"reset_mask"`` (bool (N,)) resets only the masked sub-envs.
* A base controller object must be built for ``n_envs = num_envs`` trucks.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .config import build_config_checked, parse_options
from .core.blas import BlasThreads
from .env import lookahead_m, make_sim
from .episodes import sample_episode
from .physics.validation import check_int
from .spaces import action_space, check_action, observation_space

MAX_ENVS = 10**7
"""Most sub-envs (the chunk's memory budget, truck_env.core.steps, usually binds first)."""


def _with_masks(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """Gymnasium vector info: each key with its ``_key`` mask (one shared read-only array)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        out[key] = _with_masks(value, mask) if isinstance(value, dict) else value
        out[f"_{key}"] = mask
    return out


class FireTruckAttitudeVectorEnv(VectorEnv):
    """N trucks; see the module docstring."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 100,
                                          "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None,
                 blas_threads: int | None = 1, **kwargs: Any) -> None:
        check_int("", "num_envs", num_envs, 1, MAX_ENVS)
        if max_episode_steps is not None:
            check_int("", "max_episode_steps", max_episode_steps, 1, 2**62)
        self._blas = BlasThreads(blas_threads)
        self.config = build_config_checked(**kwargs)
        if self.config.render_mode == "human":
            raise ValueError("render_mode='human' is not supported by the vector env; "
                             "allowed: None, 'rgb_array'")
        self.num_envs = int(num_envs)
        self.render_mode = self.config.render_mode
        with self._blas:  # the maps too: a product's rounding may depend on the threads
            self.sim = make_sim(self.config, self.num_envs, max_episode_steps)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.sim.control_dt)}
        self.single_action_space = action_space(self.config.action_layout)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.single_observation_space = observation_space(
            self.config.observation, self.config.actuator.force_limit_n,
            self.sim.sensors is None)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs: list[np.random.Generator] | None = None
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._mask = np.ones(self.num_envs, dtype=bool)
        self._mask.flags.writeable = False  # every sub-env reports every key
        self._started = False
        self._renderer: Any = None

    # ----------------------------------------------------------------------------- reset

    def _seed(self, seed: int | list[int | None] | None, idx: np.ndarray) -> None:
        if self._rngs is None:
            self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        if seed is None:
            return
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            seeds = [seed + i for i in range(self.num_envs)]
        elif isinstance(seed, list | tuple):
            seeds = list(seed)
        else:
            raise TypeError(f"reset(seed=...) must be an int, a list of ints/None or None, "
                            f"got {seed!r}")
        for s in seeds:
            if s is not None:
                check_int("", "seed", s, 0, 2**63 - 1)
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset(seed=...) got {len(seeds)} seeds; expected "
                             f"{self.num_envs}")
        for i in idx:
            if seeds[i] is not None:
                self._rngs[i] = seeding.np_random(int(seeds[i]))[0]

    def _reset_idx(self, idx: np.ndarray, options: dict[str, Any] | None) -> None:
        assert self._rngs is not None
        opts = parse_options(self.config, options)
        ahead = lookahead_m(self.config)
        specs = [sample_episode(opts.scenario, self.config.params, self._rngs[i],
                                opts.randomization, opts.road_seed, ahead) for i in idx]
        self.sim.reset_trucks(idx, specs)

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        opts = dict(options or {})
        mask = opts.pop("reset_mask", None)
        if mask is None:
            idx = np.arange(self.num_envs)
        else:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != bool:
                raise ValueError(f"reset option reset_mask must be a bool array of shape "
                                 f"({self.num_envs},), got {mask.dtype} {mask.shape}")
            if not self._started and not mask.all():
                raise ValueError("the first reset must reset every sub-env")
            idx = np.flatnonzero(mask)
        self._seed(seed, idx)
        with self._blas:
            self._reset_idx(idx, opts or None)
        self._autoreset[idx] = False
        self._started = True
        return self.sim.obs.copy(), _with_masks(self.sim.info_batch(), self._mask)

    # ------------------------------------------------------------------------------ step

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a, outside = check_action(actions, self.num_envs, self.config.action_layout)
        sim = self.sim
        restart = np.flatnonzero(self._autoreset)
        if restart.size:
            a = a.copy()
            a[restart] = 0.0  # next-step autoreset: the action of a restarting env is ignored
        with self._blas:
            sim.step(a, clipped=outside)
        reward = sim.reward.copy()
        terminated = sim.terminated.copy()
        truncated = sim.truncated.copy()
        if restart.size:
            with self._blas:
                self._reset_idx(restart, None)
            reward[restart] = 0.0
            terminated[restart] = False
            truncated[restart] = False
        self._autoreset = terminated | truncated
        return (sim.obs.copy(), reward, terminated, truncated,
                _with_masks(sim.info_batch(), self._mask))

    # ---------------------------------------------------------------------------- render

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode is None:
            return None
        from .render import TruckRenderer  # lazy: drawing is optional
        from .render_snapshot import snapshot

        if self._renderer is None:
            self._renderer = TruckRenderer(self.config.params, width=640, height=480)
        return tuple(self._renderer.frame(snapshot(self.sim, i)) for i in range(self.num_envs))
