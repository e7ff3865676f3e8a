"""A core-only install (gymnasium, numpy, scipy; no torch, no SB3): the shipped agent loads and
runs, the harness has its agent row, and what needs SB3 says how to install it.

Each test runs Python in a subprocess whose imports of torch and stable_baselines3 fail (a
``sys.meta_path`` finder installed by a ``sitecustomize`` on PYTHONPATH, so that the harness'
spawned workers are blocked too)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import agents
from experiments.cases import AgentLoadError, agent_status

REPO = Path(__file__).resolve().parents[1]
BLOCKER = '''
import sys


class _BlockRL:
    """Import of torch or stable_baselines3 fails, as in an install without the [rl] extra."""

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("torch", "stable_baselines3"):
            raise ImportError(f"{name} is blocked (core-only install)")
        return None


sys.meta_path.insert(0, _BlockRL())
'''
RL_HINT = 'pip install -e ".[rl]"'


@pytest.fixture
def blocked(tmp_path: Path) -> dict[str, str]:
    """Environment variables of a subprocess that cannot import torch or SB3."""
    folder = tmp_path / "block"
    folder.mkdir()
    (folder / "sitecustomize.py").write_text(BLOCKER)
    path = os.pathsep.join(p for p in (str(folder), os.environ.get("PYTHONPATH")) if p)
    env = {**os.environ, "PYTHONPATH": path}
    probe = _run(["-c", "import torch"], env)
    assert probe.returncode != 0 and "blocked" in probe.stderr  # the block works
    return env


def _run(args: list[str], env: dict[str, str], timeout: float = 300
         ) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=timeout)


def test_shipped_agent_loads_and_predicts_without_torch_or_sb3(blocked: dict[str, str]
                                                               ) -> None:
    code = """
import sys
import numpy as np
import agents
policy = agents.load_pretrained()
assert policy.predict(np.zeros(43))[0].shape == (3,)
assert policy.predict(np.zeros((5, 43)))[0].shape == (5, 3)
assert not {"torch", "stable_baselines3"} & set(sys.modules), sorted(sys.modules)
try:
    agents.load_agent(agents.PRETRAINED_DIR / agents.DEFAULT_PRETRAINED)
except ImportError as exc:
    print("IMPORT ERROR:", exc)
"""
    res = _run(["-c", code], blocked)
    assert res.returncode == 0, res.stderr
    assert "IMPORT ERROR" in res.stdout and RL_HINT in res.stdout
    assert "torch==2.13.0" in res.stdout and "download.pytorch.org/whl/cpu" in res.stdout


def test_train_without_the_rl_extra_names_it_and_writes_nothing(blocked: dict[str, str],
                                                               tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = _run(["-m", "agents.train", "--algo", "ppo", "--out", str(out)], blocked)
    assert res.returncode == 2 and RL_HINT in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()


def test_evaluate_cli_runs_the_shipped_agent_without_torch(blocked: dict[str, str]) -> None:
    res = _run(["-m", "agents.evaluate", "--seeds", "0", "--no-progress"], blocked)
    assert res.returncode == 0, res.stderr
    assert "meets bar" in res.stdout and "residual_madrc" in res.stdout


def test_harness_has_the_agent_row_without_torch_or_sb3(blocked: dict[str, str],
                                                         tmp_path: Path) -> None:
    """The quick reproduction (~7 s here) with the agent row, torch and SB3 unimportable."""
    out = tmp_path / "results"
    res = _run(["-m", "experiments.reproduce_paper", "--quick", "--no-figures",
                "--no-progress", "--out", str(out)], blocked)
    assert res.returncode == 0, res.stderr[-3000:]
    tables = (out / "README_tables.md").read_text()
    assert "| RL agent (residual) |" in tables and "agent row: the residual agent" in tables
    doc = json.loads((out / "results.json").read_text())
    assert doc["run"]["agent"].startswith("agent row")


def test_harness_fails_when_the_agent_it_was_given_does_not_load(tmp_path: Path) -> None:
    """--agent PATH that does not load: exit non-zero with the note, not a run without it."""
    missing = tmp_path / "nowhere" / "best"
    with pytest.raises(AgentLoadError, match="failed to load"):
        agent_status(str(missing))
    policy, note = agent_status()
    assert isinstance(policy, agents.NumpyPolicy) and note.startswith("agent row")
    res = _run(["-m", "experiments.reproduce_paper", "--quick", "--no-figures",
                "--no-progress", "--out", str(tmp_path / "out"), "--agent", str(missing)],
               dict(os.environ))
    assert res.returncode != 0 and "failed to load" in res.stderr
