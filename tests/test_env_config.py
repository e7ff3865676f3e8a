"""Keyword arguments that cannot take effect are rejected, naming what is allowed."""

import gymnasium as gym
import pytest

import truck_env  # noqa: F401  (registers the env)


def test_unknown_kwarg_error_lists_the_allowed_ones():
    with pytest.raises(TypeError, match=r"bogus_kw.*allowed: .*base_controller"):
        gym.make("FireTruckAttitude-v0", bogus_kw=1)


def test_residual_scale_without_base_controller_is_rejected():
    with pytest.raises(ValueError, match=r"residual_scale = 0\.5 .*base_controller"):
        gym.make("FireTruckAttitude-v0", residual_scale=0.5)
    gym.make("FireTruckAttitude-v0", residual_scale=0.5, base_controller="passive").close()
