"""SB3-style policy wrapper of a plant-rate controller (architecture Contract 3)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from truck_env.physics.params import TruckParams
from truck_env.physics.sensors import MEAS_SCALE, N_MEAS
from truck_env.physics.validation import check_real

from .base import Controller
from .registry import make_controller


class ControllerPolicy:
    """Run a :class:`Controller` as a policy at the env's control rate.

    The observation's first ``N_MEAS`` entries are ``meas / MEAS_SCALE``; the action is
    ``clip(forces / force_limit_n, −1, 1)`` (float32), the env's action space [−1, 1]^6.
    ``controller_or_name``: a controller built for ``control_dt_s`` and ``n_envs``, or a name
    for :func:`make_controller` (then ``**gains`` are passed on).
    """

    def __init__(self, controller_or_name: Controller | str, params: TruckParams,
                 control_dt_s: float, force_limit_n: float, n_envs: int = 1,
                 **gains: Any) -> None:
        check_real("", "force_limit_n", force_limit_n, 0.0, 1e6, lo_open=True)
        if isinstance(controller_or_name, str):
            ctrl = make_controller(controller_or_name, params, control_dt_s, n_envs, **gains)
        elif isinstance(controller_or_name, Controller):
            if gains:
                raise TypeError(f"gains {sorted(gains)} given with a ready controller")
            ctrl = controller_or_name
            if not math.isclose(ctrl.dt_s, control_dt_s, rel_tol=1e-9):
                raise ValueError(f"controller dt_s = {ctrl.dt_s!r} differs from "
                                 f"control_dt_s = {control_dt_s!r}")
            if ctrl.n_envs != n_envs:
                raise ValueError(f"controller n_envs = {ctrl.n_envs} differs from "
                                 f"n_envs = {n_envs}")
        else:
            raise TypeError("controller_or_name must be a Controller or a name, got "
                            f"{type(controller_or_name).__name__}")
        self.controller = ctrl
        self.params = params
        self.control_dt_s = float(control_dt_s)
        self.force_limit_n = float(force_limit_n)
        self.n_envs = int(n_envs)

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Clear the controller's states (all, or where ``mask`` is True)."""
        self.controller.reset(mask)

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """SB3 interface: action (6,) or (n_envs, 6) in [−1, 1], and ``state`` passed back.

        ``episode_start`` (bool, one per env) resets those envs' controller states first.
        ``deterministic`` is accepted for compatibility; the controllers are deterministic.
        """
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        batch = obs[None, :] if single else obs
        if batch.ndim != 2 or batch.shape[0] != self.n_envs or batch.shape[1] < N_MEAS:
            raise ValueError(f"observation must have shape (N_obs,) or ({self.n_envs}, N_obs) "
                             f"with N_obs >= {N_MEAS}, got {obs.shape}")
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=bool).reshape(-1)
            if starts.shape != (self.n_envs,):
                raise ValueError(f"episode_start must have {self.n_envs} entries, "
                                 f"got shape {np.shape(episode_start)}")
            if starts.any():
                self.controller.reset(starts)
        forces = self.controller.compute(batch[:, :N_MEAS] * MEAS_SCALE)
        # minimum/maximum rather than np.clip: same result, several µs cheaper on small arrays
        action = np.minimum(np.maximum(forces / self.force_limit_n, -1.0), 1.0).astype(
            np.float32)
        return (action[0] if single else action), state
