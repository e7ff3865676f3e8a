"""agents.sweep: trials planned from a config and a grid (bad keys refused before any run), the
error without ray, and a two-trial sweep on an embedded Ray whose runs equal plain runs."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.sweep_plan import apply_overrides, parse_grid, split_values

HAS_RAY = importlib.util.find_spec("ray") is not None  # not imported here: see agents._ray
needs_ray = pytest.mark.skipif(not HAS_RAY, reason="ray is not installed (the [sweep] extra: "
                                                   "pip install -e '.[rl,sweep]')")
TINY = {"n_timesteps": 2048, "n_envs": 4, "policy": "MlpPolicy",
        "normalize": {"norm_obs": True, "norm_reward": True},
        "env_kwargs": {"scenario": "paper_random", "base_controller": "madrc",
                       "include_base_force": True, "residual_scale": 0.3,
                       "preview_distances_m": [0.0, 0.5], "scenario_kwargs": {"duration_s": 1.0}},
        "train_mix": [{"scenario": "paper_random", "weight": 1.0,
                       "scenario_kwargs": {"duration_s": 1.0}}],
        "reward": {"force_weight": 0.1, "reference_seeds": 1},
        "eval_freq": 1024, "eval_seeds": 1, "checkpoint_freq": 1024,
        "policy_kwargs": {"net_arch": {"pi": [], "vf": [16]}},
        "n_steps": 64, "batch_size": 128, "n_epochs": 1}
"""A config whose run takes seconds: 4 trucks, 1 s episodes, one validation road."""


def _config(tmp_path: Path, **over: Any) -> Path:
    yaml = pytest.importorskip("yaml")
    path = tmp_path / "ppo_tiny.yaml"
    path.write_text(yaml.safe_dump({"FireTruckAttitude-v0": {**TINY, **over}}))
    return path


def test_grid_values_split_outside_brackets_and_read_numbers_as_numbers() -> None:
    assert split_values("[0.0,0.5],[0.0], 3") == ["[0.0,0.5]", "[0.0]", "3"]
    grid = parse_grid(["learning_rate=lin_1e-4,lin_2e-4", "preview_distances_m=[0.0,0.5],[0.0]",
                       "n_steps=32,64", "ent_coef=1e-3,0", "reward.force_weight=0.1"])
    assert grid == {"learning_rate": ["lin_1e-4", "lin_2e-4"],
                    "preview_distances_m": [[0.0, 0.5], [0.0]], "n_steps": [32, 64],
                    "ent_coef": [1e-3, 0], "reward.force_weight": [0.1]}
    assert isinstance(grid["n_steps"][0], int) and isinstance(grid["ent_coef"][0], float)
    for bad, match in (("learning_rate", "KEY=V1"), ("=1,2", "KEY=V1"), ("a..b=1", "KEY=V1"),
                       ("n_steps=32,,64", "empty value"), ("n_steps=32,32", "given twice")):
        with pytest.raises(ValueError, match=match):
            parse_grid([bad])
    with pytest.raises(ValueError, match="given twice"):
        parse_grid(["n_steps=32", "n_steps=64"])


def test_overrides_set_nested_keys_on_a_copy_and_refuse_a_path_through_a_value() -> None:
    section = {"reward": {"force_weight": 0.1}, "policy": "MlpPolicy"}
    out = apply_overrides(section, {"reward.force_weight": 0.3, "gamma": 0.9})
    assert out == {"reward": {"force_weight": 0.3}, "policy": "MlpPolicy", "gamma": 0.9}
    assert section["reward"]["force_weight"] == 0.1
    with pytest.raises(ValueError, match="policy is 'MlpPolicy' in the config, not a mapping"):
        apply_overrides(section, {"policy.net_arch": [8]})


def test_plan_names_the_trials_and_checks_every_grid_point_before_any_run(tmp_path) -> None:
    pytest.importorskip("stable_baselines3")
    from agents.sweep_plan import plan, write_configs

    cfg = _config(tmp_path)
    trials, sections = plan(cfg, "ppo", "madrc", [0, 1], {"n_epochs": [1, 2]}, tmp_path / "sw",
                            timesteps=512, final_eval=False)
    assert [t.name for t in trials] == ["g0_s0", "g0_s1", "g1_s0", "g1_s1"]
    assert [s["n_epochs"] for s in sections] == [1, 2]
    t = trials[3]
    assert t.seed == 1 and t.overrides == {"n_epochs": 2} and t.run_dir == tmp_path / "sw/g1_s1"
    assert t.command == ("python -m agents.train --algo ppo --base madrc --seed 1 --config "
                         f"{tmp_path}/sw/configs/g1.yaml --out {tmp_path}/sw/g1_s1 "
                         "--no-progress --timesteps 512 --no-final-eval")
    assert [p.name for p in write_configs(sections, tmp_path / "sw")] == ["g0.yaml", "g1.yaml"]
    no_grid, _ = plan(cfg, "ppo", "none", [3], {}, tmp_path / "sw2")
    assert [t.name for t in no_grid] == ["s3"] and "--no-final-eval" not in no_grid[0].argv
    bad = [({"no_such_key": [1]}, r"unknown key\(s\) \['no_such_key'\]"),
           ({"reward.nope": [1]}, r"reward: unknown key\(s\) \['nope'\]"),
           ({"env_kwargs.residual_scale": [0.2, 5.0]}, "grid point 1 .*residual_scale"),
           ({"vec_env": ["subproc"]}, "vec_env = 'subproc'")]
    for grid, match in bad:
        with pytest.raises(ValueError, match=match):
            plan(cfg, "ppo", "madrc", [0], grid, tmp_path / "x")
    with pytest.raises(ValueError, match="distinct ints >= 0"):
        plan(cfg, "ppo", "madrc", [0, 0], {}, tmp_path / "x")
    with pytest.raises(ValueError, match="--base 'bogus' is not one of"):
        plan(cfg, "ppo", "bogus", [0], {}, tmp_path / "x")
    assert not (tmp_path / "x").exists()


def test_without_ray_the_sweep_and_the_ray_suite_name_the_sweep_extra(tmp_path, monkeypatch,
                                                                       capsys) -> None:
    from agents import sweep
    from agents._ray import require_ray
    from experiments import robustness

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    monkeypatch.setenv("RAY_USAGE_STATS_ENABLED", "0")
    with pytest.raises(ImportError, match=r'agents.sweep needs ray\[tune\].*"\.\[rl,sweep\]"'):
        require_ray("agents.sweep")
    assert sweep.main(["--config", str(tmp_path / "ppo.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert '".[rl,sweep]"' in capsys.readouterr().err and not (tmp_path / "o").exists()
    with pytest.raises(SystemExit, match=r"robustness --ray needs ray\[tune\].*sweep"):
        robustness.main(["--ray", "--quick", "--out", str(tmp_path / "r")])
    with pytest.raises(SystemExit, match="--address needs --ray"):
        robustness.main(["--address", "127.0.0.1:6379", "--out", str(tmp_path / "r")])


def _results(tune_trial_dir: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (tune_trial_dir / "result.json").read_text().splitlines()]


@needs_ray
def test_two_trial_sweep_on_local_ray_reports_validations_and_equals_plain_runs(tmp_path,
                                                                                 capsys) -> None:
    pytest.importorskip("stable_baselines3")
    from agents.sweep import main as sweep_main
    from agents.train import main as train_main

    cfg = _config(tmp_path)
    out = tmp_path / "sweep"
    assert sweep_main(["--config", str(cfg), "--seeds", "0", "1", "--timesteps", "2048",
                       "--workers", "2", "--out", str(out), "--no-final-eval"]) == 0
    assert "[sweep] s1: step 1,024, validation score" in capsys.readouterr().out
    doc = json.loads((out / "sweep.json").read_text())
    assert [(t["name"], t["status"], t["steps"]) for t in doc["trials"]] == \
        [("s0", "done", 2048), ("s1", "done", 2048)]
    for name in ("s0", "s1"):  # agents.train's layout, nothing else in the run folder
        assert {p.name for p in (out / name).iterdir()} == {
            "state.json", "tb", "checkpoints", "best.npz", "best.json", "best.zip",
            "final.npz", "final.json", "final.zip"}
        reports = _results(out / "tune" / name)
        assert [r["step"] for r in reports if not r["done"]] == [0, 1024, 2048]
        assert all(r["torch_threads"] == r["omp_num_threads"] == r["openblas_num_threads"] == 1
                   for r in reports)
        state = json.loads((out / name / "state.json").read_text())
        assert reports[-1]["best_score"] == state["best_score"]
        assert state["command"] == doc["trials"][int(name[1])]["command"]
    # the same seed plainly, with the original config file: the same run, bit for bit
    plain = tmp_path / "plain_s1"
    assert train_main(["--algo", "ppo", "--base", "madrc", "--seed", "1", "--config", str(cfg),
                       "--out", str(plain), "--no-progress", "--timesteps", "2048",
                       "--no-final-eval"]) == 0
    for stem in ("final", "best"):
        a, b = np.load(out / "s1" / f"{stem}.npz"), np.load(plain / f"{stem}.npz")
        assert a.files == b.files
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"{stem}.npz {key}")
    sa, sb = (json.loads((d / "state.json").read_text()) for d in (out / "s1", plain))
    assert {k for k in sa.keys() | sb.keys() if sa.get(k) != sb.get(k)} == {"command",
                                                                            "wall_time_s"}
    s0 = np.load(out / "s0" / "final.npz")  # and the seed matters: s0 is another run
    assert not np.array_equal(s0["obs_mean"], np.load(plain / "final.npz")["obs_mean"])
