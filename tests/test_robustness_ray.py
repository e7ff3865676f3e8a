"""The robustness suite's batches as Ray tasks give the plain run's numbers, bit for bit."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import pytest

from experiments import robustness

pytestmark = pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                                reason="ray is not installed (the [sweep] extra: "
                                       "pip install -e '.[rl,sweep]')")


def _suite(out: Path, *extra: str) -> dict[str, Any]:
    from agents import available_pretrained

    assert robustness.main(["--conditions", "nominal,lag_20ms", "--seeds", "2", "--agents",
                            available_pretrained()[0], "--out", str(out), "--no-progress",
                            *extra]) == 0
    return json.loads((out / "robustness.json").read_text())


def test_suite_on_ray_tasks_writes_the_numbers_of_the_plain_suite(tmp_path) -> None:
    plain = _suite(tmp_path / "plain", "--jobs", "1")
    on_ray = _suite(tmp_path / "ray", "--ray", "--jobs", "2")
    assert on_ray["run"]["executor"] == "ray" and on_ray["run"]["jobs"] == 2
    assert "executor" not in plain["run"]
    # 2 conditions x 2 roads x (the baselines + the agent), every figure equal, not merely close
    assert len(plain["runs"]) == 2 * 2 * (len(robustness.SUITE_CONTROLLERS) + 1)
    for key in ("runs", "cells", "table"):
        assert json.dumps(on_ray[key], sort_keys=True) == json.dumps(plain[key], sort_keys=True)
    # and the conditions change the numbers, so the equality is not that of a constant
    madrc = {(r["condition"], r["seed"]): r["summary"] for r in plain["runs"]
             if r["controller"] == "madrc"}
    assert madrc[("lag_20ms", 0)] != madrc[("nominal", 0)]
