"""Rendering through the env (drawing itself is truck_env.render's, tested there)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("truck_env.render", reason="truck_env/render.py not present")

ENV_ID = "FireTruckAttitude-v0"


def test_rgb_array_frames_have_the_documented_size() -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    for _ in range(30):
        env.step(np.array([1, -1, 1, -1, 1, -1], np.float32) * 0.5)
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    assert not np.array_equal(first, frame)  # the picture follows the state


def test_snapshot_has_the_renderer_keys() -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    snap = env.unwrapped.snapshot()
    assert snap["road_ahead_m"].shape == (2, snap["road_ahead_x_m"].size)
    assert snap["wheel_z_m"].shape == (6,) and snap["pose_rad"].shape == (4,)


def test_render_without_mode_returns_none() -> None:
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    with pytest.warns(UserWarning):
        assert env.render() is None


def test_a_short_video_records(tmp_path) -> None:
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gym.make(ENV_ID, render_mode="rgb_array",
                               scenario_kwargs={"duration_s": 0.2}),
                      video_folder=str(tmp_path / "videos"), episode_trigger=lambda k: True,
                      disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        *_, term, trunc, _ = env.step(np.zeros(6, np.float32))
        done = term or trunc
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 0
