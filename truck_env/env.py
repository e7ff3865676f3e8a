"""FireTruckAttitude-v0: the Gymnasium env (the batched core :class:`TruckSim` at N = 1).

Action ``Box(-1, 1, (6,), float32)``, one per strut in wheel order (front-left, front-right,
middle-left, middle-right, rear-left, rear-right), or with ``action_layout="axle_pairs"``
``Box(-1, 1, (3,))``, one per axle applied to both its struts (truck_env.spaces):

* no base controller: force command ``U = force_limit_n · a`` (default limit 25 kN ≈ half the
  ≈49 kN static suspension load per wheel);
* with a base controller (Contract 2, run at the plant rate inside each control step):
  ``U = sat(U_base + residual_scale · force_limit_n · a)`` (default residual_scale 0.2), so an
  all-zero action reproduces the baseline exactly.

Actions outside [-1, 1] are clipped (documented, counted per strut in ``info["n_clipped"]``,
so an axle-pair entry counts twice); a non-finite action raises ``ValueError``, one that is not
real numbers (bools, complex numbers, strings, None) ``TypeError``. A base controller's
non-finite forces, or a non-finite state, raise :class:`truck_env.core.checks.NonFiniteError` (a
``ValueError``): no step returns NaN; reset the env after one (the step was not completed).
The observation is described in :mod:`truck_env.core.observation`, the reward in
:mod:`truck_env.core.reward`, the keyword arguments and reset options in :mod:`truck_env.config`.

Episodes last the scenario's ``duration_s`` (10 s, i.e. 1000 steps at the default 10 ms
control step, also registered as ``max_episode_steps``) and start at rest in the static
equilibrium for the road under the wheels and the initial jet. ``terminated`` when a physical
limit is crossed; ``info["termination"]`` says which: ``"bump_stop"`` (|stroke| >
``vehicle.stroke_limit_m``), ``"wheel_lift"`` (a tyre load < 0; never with
``tyre_contact="unilateral"``, where the wheel leaves the road and lands), ``"rollover"`` (lateral
load-transfer ratio ≥ 1 or |roll| > 6°); "" otherwise (limits and the set of enabled causes:
``termination=`` kwarg, :class:`truck_env.core.termination.TerminationLimits`; ``{"enabled": ()}``
runs every episode to its end). ``truncated`` at the end of the scenario. Note: at the
nominal pose a steady 120 L/s jet alone deflects the front-left strut by ≈0.101 m of the
±0.15 m travel, so a passive truck on a rough road under the full jet can reach the stop.

``info`` every step: Contract 4 (SI; per-wheel arrays are fresh copies) plus
``termination``, ``scenario`` and ``road_seed``. Seeding: everything random (road seed,
randomisation, sensor noise) comes from the generator seeded by ``reset(seed=...)``, in the
order documented in :class:`truck_env.episodes.DomainRandomization`.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from .config import EnvConfig, build_config_checked, make_base_controller, parse_options
from .core.checks import as_real_array
from .core.sim import TruckSim
from .core.sim_one import info_one, step_one
from .episodes import sample_episode
from .render_snapshot import RENDER_AHEAD_M
from .spaces import action_space, observation_space, per_wheel


def make_sim(config: EnvConfig, n_envs: int, max_episode_steps: int | None = None,
             single: bool = False) -> TruckSim:
    """The batched core for a config (shared by the single and the vector env); ``single``:
    for the single env (its N = 1 fast path, truck_env.core.sim_one)."""
    dr = config.randomization
    return TruckSim(config.params, n_envs, config.control_dt_s, config.actuator,
                    config.reward_weights, config.termination, config.observation,
                    controller=make_base_controller(config, n_envs),
                    per_truck_plant=dr is not None and dr.sprung_mass_scale is not None,
                    chunk_steps=config.chunk_steps, max_episode_steps=max_episode_steps,
                    road_sampling=config.road_sampling, single=single,
                    sensors=config.sensors, max_delay_steps=config.max_delay_steps,
                    lag_states=config.lag_states, tyre_contact=config.tyre_contact)


def lookahead_m(config: EnvConfig) -> float:
    """How far ahead of the front axle the env reads the road [m] (preview, rendering)."""
    return max((*config.observation.preview_distances_m, RENDER_AHEAD_M))


class FireTruckAttitudeEnv(gym.Env):
    """One truck; see the module docstring."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"],
                                          "render_fps": 100}

    def __init__(self, **kwargs: Any) -> None:
        self.config = build_config_checked(**kwargs)
        self.render_mode = self.config.render_mode
        self.sim = make_sim(self.config, 1, single=True)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.sim.control_dt)}
        self.action_space = action_space(self.config.action_layout)
        self._pairs = self.config.action_layout == "axle_pairs"
        self.observation_space = observation_space(self.config.observation,
                                                   self.config.actuator.force_limit_n,
                                                   self.sim.sensors is None)
        self._renderer: Any = None
        self._figure: Any = None
        self._started = False

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        opts = parse_options(self.config, options)
        spec = sample_episode(opts.scenario, self.config.params, self.np_random,
                              opts.randomization, opts.road_seed, lookahead_m(self.config))
        self.sim.reset_trucks(np.array([0]), [spec])
        self._n_steps = int(self.sim.n_steps[0])
        self._k0 = self.sim.t
        self._spec = spec
        self._started = True
        if self.render_mode == "human":
            self.render()
        return self.sim.obs[0].copy(), self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        sim = self.sim
        a = action
        if not isinstance(a, np.ndarray) or a.dtype.kind != "f":
            a = as_real_array("action", action)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action has shape {a.shape}; expected {self.action_space.shape}")
        if self._pairs:  # one entry per axle -> both struts of the axle
            a = per_wheel(a, "axle_pairs")
        # 6 numbers: plain Python is cheaper than numpy here, and one chained comparison each
        # than max and min (NaN fails every comparison: it takes the second branch)
        v0, v1, v2, v3, v4, v5 = values = a.tolist()
        if (-1.0 <= v0 <= 1.0 and -1.0 <= v1 <= 1.0 and -1.0 <= v2 <= 1.0
                and -1.0 <= v3 <= 1.0 and -1.0 <= v4 <= 1.0 and -1.0 <= v5 <= 1.0):
            n_clip = 0
        else:
            if not all(map(math.isfinite, values)):
                raise ValueError(f"action must be finite, got {action!r}")
            n_clip = sum(1 for x in values if x > 1.0 or x < -1.0)
        if sim.one is not None:
            step_one(sim, a, n_clip)
            info = self._info()
            reward = sim._last_terms[-1]
        else:
            sim.step(np.asarray(a, dtype=np.float64)[None], clipped=n_clip > 0)
            info = self._info()
            reward = float(sim.terms[0, -1])
        if self.render_mode == "human":
            self.render()
        code = sim.one.code if sim.one is not None else int(sim.code[0])
        truncated = code == 0 and sim.t - self._k0 >= self._n_steps
        return sim.obs[0].copy(), reward, code > 0, truncated, info

    def _info(self) -> dict[str, Any]:
        info = info_one(self.sim) if self.sim.one is not None else self.sim.info_one(0)
        info["scenario"] = self._spec.scenario
        info["road_seed"] = self._spec.road_seed
        return info

    # --------------------------------------------------------------------------- render

    def snapshot(self) -> dict[str, Any]:
        """The renderer's input (truck_env.render.TruckRenderer.frame), SI units."""
        from .render_snapshot import snapshot

        return snapshot(self.sim, 0)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode="
                            "'rgb_array' or 'human' to gymnasium.make")
            return None
        if self._renderer is None:
            from .render import TruckRenderer  # lazy: drawing is optional

            self._renderer = TruckRenderer(self.config.params, width=640, height=480)
        frame = self._renderer.frame(self.snapshot())
        if self.render_mode == "rgb_array":
            return frame
        self._show(frame)
        return None

    def _show(self, frame: np.ndarray) -> None:
        import matplotlib
        import matplotlib.pyplot as plt  # lazy

        if self._figure is None and not matplotlib.get_backend().lower().startswith(
                ("qt", "tk", "gtk", "wx", "macosx", "nbagg", "webagg")):
            gym.logger.warn(f"render_mode='human': matplotlib backend "
                            f"{matplotlib.get_backend()!r} cannot open a window (no display?); "
                            "nothing is shown. Use render_mode='rgb_array' to get frames.")
        if self._figure is None:
            plt.ion()
            self._figure = plt.figure("FireTruckAttitude-v0")
            self._image = self._figure.add_subplot(111).imshow(frame)
            self._figure.axes[0].set_axis_off()
        else:
            self._image.set_data(frame)
        self._figure.canvas.draw_idle()
        plt.pause(1e-3)

    def close(self) -> None:
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None


__all__ = ["FireTruckAttitudeEnv", "lookahead_m", "make_sim"]
