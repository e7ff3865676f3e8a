"""The controller registry (truck_env.controllers): names the env accepts as base_controller."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np
import pytest

import baselines
from truck_env.controllers import (
    ENTRY_POINT_GROUP,
    controller_factory,
    register_controller,
    registered_controllers,
)
from truck_env.env import FireTruckAttitudeEnv

REPO = Path(__file__).resolve().parents[1]
SHORT = {"scenario_kwargs": {"duration_s": 0.05}}


def test_baselines_registers_every_name() -> None:
    assert set(baselines.CONTROLLERS) <= set(registered_controllers())
    assert "oracle_lq" not in registered_controllers()  # not causal: attached explicitly


def test_unknown_name_names_the_parameter_the_value_and_the_names() -> None:
    with pytest.raises(ValueError, match=r"base_controller = 'pid' is not a registered") as exc:
        FireTruckAttitudeEnv(base_controller="pid")
    for name in baselines.CONTROLLERS:
        assert repr(name) in str(exc.value)
    with pytest.raises(ValueError, match=r"ctrl = 'pid'"):
        controller_factory("pid", parameter="ctrl")


def test_a_registered_factory_drives_the_env() -> None:
    calls = []

    class Push:
        meas_used_during_call_only = True

        def __init__(self, n_envs: int) -> None:
            self.out = np.full((n_envs, 6), 100.0)

        def reset(self, mask: np.ndarray | None = None) -> None:
            pass

        def compute(self, meas: np.ndarray) -> np.ndarray:
            return self.out

    def factory(params, dt_s, n_envs, **kwargs):
        calls.append((dt_s, n_envs, kwargs))
        return Push(n_envs)

    register_controller("test_push", factory)
    env = FireTruckAttitudeEnv(base_controller="test_push", controller_kwargs={"k": 1}, **SHORT)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(6))
    np.testing.assert_allclose(info["base_force_n"], 100.0)
    assert calls == [(env.config.params.sim.plant_dt_s, 1, {"k": 1})]


def test_bad_registrations_raise() -> None:
    with pytest.raises(TypeError, match="non-empty str"):
        register_controller("", lambda *a: None)
    with pytest.raises(TypeError, match="callable"):
        register_controller("x", 3)


@pytest.mark.skipif(not entry_points(group=ENTRY_POINT_GROUP),
                    reason="the truck_env.controllers entry point is not in the installed "
                           "metadata: reinstall the project (pip install -e .)")
def test_a_name_works_without_importing_baselines() -> None:
    """A fresh process: the entry point imports baselines when the env meets 'madrc'."""
    code = ("import sys, gymnasium as gym\n"
            "env = gym.make('truck_env:FireTruckAttitude-v0', base_controller='madrc')\n"
            "assert 'baselines' in sys.modules\n"
            "env.reset(seed=0); env.step(env.action_space.sample() * 0)\n"
            "print(type(env.unwrapped.sim.controller).__name__)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=REPO, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ADRCController"
