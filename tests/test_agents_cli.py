"""The agents/ command lines without sharp edges: train (--base, help, progress messages, step
counts, checkpoints, resume), evaluate (table, --json, progress) and ship (refusal)."""

from __future__ import annotations

import json
import pickle
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
yaml = pytest.importorskip("yaml")

import agents  # noqa: E402
from agents import registry  # noqa: E402
from agents.checkpoints import complete_checkpoints  # noqa: E402
from agents.files import write_atomic  # noqa: E402
from agents.train import main as train_main  # noqa: E402

BASE_KW = {"scenario": "paper_random", "base_controller": "madrc", "include_base_force": True,
           "residual_scale": 0.3, "preview_distances_m": [0.0, 0.5],
           "scenario_kwargs": {"duration_s": 1.0}}


def _config(tmp_path: Path, **over: Any) -> Path:
    section = {"n_timesteps": 512, "n_envs": 4, "policy": "MlpPolicy",
               "normalize": {"norm_obs": True, "norm_reward": True}, "env_kwargs": BASE_KW,
               "train_mix": [{"scenario": "paper_random", "weight": 1.0,
                              "scenario_kwargs": {"duration_s": 1.0}}],
               "reward": {"force_weight": 0.1, "reference_seeds": 1},
               "eval_freq": 512, "eval_seeds": 1, "checkpoint_freq": 256,
               "policy_kwargs": {"net_arch": {"pi": [], "vf": [16]}},
               "n_steps": 64, "batch_size": 128, "n_epochs": 1, **over}
    section = {k: v for k, v in section.items() if v is not None}  # None: leave the key out
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump({"FireTruckAttitude-v0": section}))
    return path


def _train(tmp_path: Path, *extra: str, out: str = "run", **over: Any) -> int:
    return train_main(["--algo", "ppo", "--config", str(_config(tmp_path, **over)), "--out",
                       str(tmp_path / out), "--no-progress", "--no-final-eval", *extra])


def _state(run: Path) -> dict[str, Any]:
    return json.loads((run / "state.json").read_text())


# ------------------------------------------------------------------------------ train

def test_train_help_documents_every_option(capsys) -> None:
    with pytest.raises(SystemExit):
        train_main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "seed of the model and of the training-road stream" in text
    assert "madrc" in text and "none" in text


def test_train_unknown_base_is_a_usage_error_listing_the_names(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        train_main(["--algo", "ppo", "--base", "madrx"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "madrx" in err and "'madrc'" in err and "'none'" in err
    assert "Traceback" not in err


def test_train_base_none_drops_base_only_env_kwargs_and_trains(tmp_path: Path, capsys) -> None:
    assert _train(tmp_path, "--base", "none", "--timesteps", "256") == 0
    out = capsys.readouterr().out
    assert "dropping" in out and "include_base_force=True" in out and "residual_scale=0.3" in out
    state = _state(tmp_path / "run")
    assert state["env_kwargs"]["base_controller"] is None
    assert not {"include_base_force", "residual_scale"} & set(state["env_kwargs"])
    assert agents.load_policy(tmp_path / "run" / "final").env_kwargs["base_controller"] is None


def test_train_prints_setup_steps_and_counts_that_match_tensorboard(tmp_path: Path,
                                                                    capsys) -> None:
    """1000 requested steps become 1024 (whole rollouts of 64 × 4): said up front, equal to the
    model's count at the end; every printed eval step is a TensorBoard step of eval/score;
    a run shorter than checkpoint_freq still ends with a checkpoint."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    assert _train(tmp_path, "--timesteps", "1000", checkpoint_freq=100_000) == 0
    out = capsys.readouterr().out
    for phase in ("loading torch", "reward references", "building 4 training envs",
                  "round up to 1,024"):
        assert phase in out, out
    run = tmp_path / "run"
    assert _state(run)["steps"] == _state(run)["timesteps"] == 1024
    printed = [int(s) for s in re.findall(r"\[eval\] step (\d+): J", out)]
    assert printed == [0, 512, 1024]
    (tb,) = (run / "tb").iterdir()
    events = EventAccumulator(str(tb))
    events.Reload()
    assert [e.step for e in events.Scalars("eval/score")] == printed
    assert [c.steps for c in complete_checkpoints(run / "checkpoints")] == [1024]


def test_resume_without_a_checkpoint_refuses_and_writes_nothing(tmp_path: Path,
                                                                capsys) -> None:
    assert _train(tmp_path, "--resume") == 2
    assert "no run to resume" in capsys.readouterr().err and not (tmp_path / "run").exists()
    run = tmp_path / "run"
    assert _train(tmp_path, "--timesteps", "256") == 0
    for f in (run / "checkpoints").iterdir():
        f.unlink()
    shutil.rmtree(run / "tb")
    assert _train(tmp_path, "--resume") == 2
    assert "no complete checkpoint" in capsys.readouterr().err
    assert not (run / "tb").exists()  # no second TensorBoard run from step 0


def test_fresh_run_refuses_a_folder_that_holds_a_run(tmp_path: Path, capsys) -> None:
    assert _train(tmp_path, "--timesteps", "256") == 0
    before = (tmp_path / "run" / "state.json").read_text()
    assert _train(tmp_path, "--timesteps", "256") == 2
    assert "--resume" in capsys.readouterr().err
    assert (tmp_path / "run" / "state.json").read_text() == before


def test_resume_refuses_another_seed_or_base_than_the_run(tmp_path: Path, capsys) -> None:
    assert _train(tmp_path, "--timesteps", "256") == 0
    capsys.readouterr()
    assert _train(tmp_path, "--timesteps", "512", "--resume", "--seed", "1") == 2
    assert "seed (run 0, now 1)" in capsys.readouterr().err
    assert _train(tmp_path, "--timesteps", "512", "--resume", "--base", "adrc") == 2
    assert "base_controller: run 'madrc', now 'adrc'" in capsys.readouterr().err
    assert _state(tmp_path / "run")["steps"] == 256


def test_resume_falls_back_over_a_truncated_and_an_incomplete_checkpoint(tmp_path: Path,
                                                                         capsys) -> None:
    """Checkpoints at 256, 512, 768, 1024; the newest truncated, 768's VecNormalize file
    missing: resume from 512, one TensorBoard run, state.json at the final step."""
    run = tmp_path / "run"
    assert _train(tmp_path, "--timesteps", "1024") == 0
    ckpt = run / "checkpoints"
    assert [c.steps for c in complete_checkpoints(ckpt)] == [256, 512, 768, 1024]
    newest = ckpt / "ckpt_1024_steps.zip"
    newest.write_bytes(newest.read_bytes()[:2000])
    (ckpt / "ckpt_vecnormalize_768_steps.npz").unlink()
    marker = tmp_path / "marker"
    (ckpt / "ckpt_vecnormalize_1024_steps.pkl").write_bytes(pickle.dumps(_Marker(marker)))
    capsys.readouterr()
    assert _train(tmp_path, "--timesteps", "1280", "--resume") == 0
    out = capsys.readouterr().out
    assert "skipping incomplete checkpoint ckpt_1024_steps.zip" in out
    assert "skipping incomplete checkpoint ckpt_768_steps.zip" in out
    assert "resuming from ckpt_512_steps.zip at step 512" in out
    state = _state(run)
    assert state["steps"] == state["timesteps"] == 1280
    assert state["resumed"] == [{"from_step": 512, "checkpoint": "ckpt_512_steps.zip"}]
    assert [c.steps for c in complete_checkpoints(ckpt)][-1] == 1280
    assert len(list((run / "tb").iterdir())) == 1
    assert agents.load_checkpoint(run).metadata["steps"] == 1280
    assert not marker.exists()  # the SB3-style pickle beside it was never opened


class _Marker:
    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (open, (str(self.path), "w"))


def test_atomic_write_leaves_the_old_file_when_writing_fails(tmp_path: Path) -> None:
    path = tmp_path / "f.npz"
    path.write_bytes(b"old")

    def half(fh) -> None:
        fh.write(b"new, half wri")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_atomic(path, half)
    assert path.read_bytes() == b"old" and sorted(tmp_path.iterdir()) == [path]


# ------------------------------------------------------------------------------ evaluate

def test_evaluate_prints_a_table_json_on_request_and_a_progress_bar(capsys) -> None:
    from agents.evaluate import main as evaluate_main

    assert evaluate_main(["--seeds", "0"]) == 0
    captured = capsys.readouterr()
    assert "meets bar: yes" in captured.out and "J, 1 roads" in captured.out
    assert len(captured.out.splitlines()) < 20 and "evaluating [" in captured.err
    assert "9/9 episodes" in captured.err
    assert evaluate_main(["residual_madrc", "--seeds", "0", "--json", "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["seeds"] == [0] and captured.err == ""


def test_evaluate_rejects_unknown_agents_and_documents_seeds(capsys) -> None:
    from agents.evaluate import main as evaluate_main

    with pytest.raises(SystemExit):
        evaluate_main(["--help"])
    assert "held-out seeds 0-15" in " ".join(capsys.readouterr().out.split())
    with pytest.raises(SystemExit) as exc:
        evaluate_main(["residual_madrx"])
    assert exc.value.code == 2 and "residual_madrc" in capsys.readouterr().err


# ------------------------------------------------------------------------------ ship

def _run_with_best(tmp_path: Path, meets_bar: bool) -> Path:
    """A run folder whose best.* is the shipped agent with made-up held-out figures."""
    run = tmp_path / f"run_{meets_bar}"
    run.mkdir()
    src = registry.pretrained_stem()
    for ext in (".npz", ".zip"):
        shutil.copyfile(src.with_suffix(ext), run / f"best{ext}")
    meta = json.loads(src.with_suffix(".json").read_text())
    meta.pop("over_training_seeds")
    meta["held_out"] = {**meta["held_out"], "meets_bar": meets_bar,
                        "improvement_vs_madrc": 0.25 if meets_bar else 0.1}
    (run / "best.json").write_text(json.dumps(meta))
    return run


def test_ship_refuses_to_replace_an_agent_with_one_below_the_bar(tmp_path: Path, monkeypatch,
                                                                 capsys) -> None:
    from agents.ship import main as ship_main

    weak, good = _run_with_best(tmp_path, False), _run_with_best(tmp_path, True)
    shipped = tmp_path / "pretrained"
    shipped.mkdir()
    monkeypatch.setattr(registry, "PRETRAINED_DIR", shipped)
    monkeypatch.setattr("agents.ship.PRETRAINED_DIR", shipped)
    assert ship_main([str(weak), "--name", "candidate"]) == 0  # nothing to replace yet
    before = (shipped / "candidate.json").read_text()
    assert ship_main([str(weak), "--name", "candidate"]) == 1
    assert "refusing to replace" in capsys.readouterr().err
    assert (shipped / "candidate.json").read_text() == before
    assert ship_main([str(good), "--name", "candidate"]) == 0
    assert json.loads((shipped / "candidate.json").read_text())["held_out"]["meets_bar"]
    assert ship_main([str(weak), "--name", "candidate", "--force"]) == 0
    assert sorted(p.name for p in shipped.iterdir()) == ["candidate.json", "candidate.npz",
                                                        "candidate.zip"]
    assert agents.available_pretrained() == ("candidate",)
    policy = agents.load_pretrained("candidate")
    obs = np.zeros((2, policy.obs_dim))
    np.testing.assert_array_equal(policy.predict(obs)[0],
                                  agents.load_policy(weak / "best").predict(obs)[0])


def test_sac_resume_restores_the_replay_buffer_from_npz(tmp_path: Path) -> None:
    """SAC checkpoints hold the replay buffer as npz; a resumed run continues filling it."""
    sac = {"policy_kwargs": {"net_arch": [16]}, "buffer_size": 1000, "learning_starts": 16,
           "batch_size": 32, "train_freq": 1, "gradient_steps": 1, "checkpoint_freq": 64,
           "eval_freq": 10_000, "n_steps": None, "n_epochs": None}
    cfg = _config(tmp_path, **sac)
    args = ["--algo", "sac", "--config", str(cfg), "--out", str(tmp_path / "run"),
            "--no-progress", "--no-final-eval"]
    assert train_main([*args, "--timesteps", "64"]) == 0
    ckpt = tmp_path / "run" / "checkpoints"
    first = np.load(ckpt / "ckpt_replay_buffer_64_steps.npz")
    assert int(first["pos"]) == 16  # 64 steps of 4 envs
    assert train_main([*args, "--timesteps", "128", "--resume"]) == 0
    second = np.load(ckpt / "ckpt_replay_buffer_128_steps.npz")
    assert int(second["pos"]) == 32
    np.testing.assert_array_equal(second["observations"][:16], first["observations"][:16])
