"""The paper-reproduction harness end to end on the real env (quick run), and the directions
the paper reports (Tables 2 and 5). These check directions, not the paper's digits."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from experiments import reproduce_paper as rp
from experiments import sweeps, tables
from experiments.batch import Slot
from experiments.cases import AGENT_KEY, CASES, EVAL_ENV_KWARGS, run_slots
from experiments.metrics import summarise
from experiments.rollout import ZeroResidualPolicy, rollout_episode

BATCH_REL_TOL = 1e-9
"""A truck's numbers depend on its batch only through the rounding of the batched matrix
products (the env documents ~1e-12 relative); this bound is far below any physical effect."""

QUICK = rp.quick_config()


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """``firetruck-reproduce --quick`` into a temporary folder (CLI entry point)."""
    out = tmp_path_factory.mktemp("results")
    assert rp.main(["--quick", "--out", str(out), "--no-progress"]) == 0
    return out, json.loads((out / "results.json").read_text())


def _per_seed(doc: dict[str, Any], group: str, case: str, controller: str,
              variant: str = "") -> dict[int, dict[str, float]]:
    run = next(r for r in doc["runs"] if (r["group"], r["case"], r["controller"],
                                          r["variant"]) == (group, case, controller, variant))
    return dict(zip(run["seeds"], run["per_seed"], strict=True))


def test_rollout_records_a_whole_episode_of_the_real_env() -> None:
    import gymnasium as gym

    import truck_env  # noqa: F401

    env = gym.make("FireTruckAttitude-v0", scenario="paper_random", base_controller="passive",
                   **EVAL_ENV_KWARGS)
    traj = rollout_episode(env, ZeroResidualPolicy(), seed=3, policy_name="passive")
    env.close()
    assert traj.truncated and not traj.terminated
    assert traj.n_steps == 1000
    assert traj.time_s[-1] == pytest.approx(10.0)
    assert traj.dt_s == pytest.approx(0.01)
    assert np.all(traj.actuator_force_n == 0.0)  # passive: no actuator force
    from truck_env.physics.calibration import PAPER

    # Fig. 5a's sinusoid up to the fitted maximum (L/s, errata 13; truck_env.physics.calibration)
    assert traj.flow_lps.max() == pytest.approx(PAPER.max_flow_lps, rel=0.01)


def test_quick_run_writes_every_file(quick_run: tuple[Path, dict[str, Any]]) -> None:
    out, doc = quick_run
    for key in doc["tables"]:
        assert (out / f"{key}.md").read_text().startswith("### ")
        with open(out / f"{key}.csv", newline="") as fh:
            rows = list(csv.reader(fh))
        assert len(rows) - 1 == len(doc["tables"][key]["rows"])
        assert tuple(rows[0]) == tuple(doc["tables"][key]["rows"][0])
    assert {"reproduction_cells", "table2_rms_random_road", "table2_madrc_over_adrc",
            "table3_p2p_sine_road",
            "table5_p2p_obstacle", "all_controllers", "sensitivity"} <= set(doc["tables"])
    readme = (out / "README_tables.md").read_text()
    for title in ("Table 2", "Table 3", "Table 5", "All controllers", "Sensitivity",
                  "Values the paper leaves open"):
        assert title in readme
    figs = doc["run"]["figures"]
    for name in ("fig04_random_road.png", "fig05a_spray_flow.png", "fig05b_random_heave.png",
                 "fig06a_random_pitch.png", "fig06b_random_roll.png", "fig07_sine_road.png",
                 "fig08a_sine_heave.png", "fig08b_sine_pitch.png", "fig09_sine_roll.png",
                 "fig13a_bump_one_side_pitch.png", "fig13b_bump_one_side_roll.png",
                 "fig14a_bump_two_sides_pitch.png", "fig14b_bump_two_sides_roll.png",
                 "sensitivity.png"):
        assert name in figs
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(doc["scenario_parameters"]) == set(CASES)
    assert doc["scenario_parameters"]["paper_random"]["road"]["kind"] == "WhiteNoiseRoad"
    assert doc["metric_units_si"]["pitch_rms"] == "rad"


def test_quick_run_has_every_row_and_column(quick_run: tuple[Path, dict[str, Any]]) -> None:
    _, doc = quick_run
    ran = {r["controller"] for r in doc["runs"]}
    agent = AGENT_KEY in ran
    extra = sum(r in ran for r in tables.REFERENCES)  # preview-LQR, agent, oracle rows
    t = doc["tables"]
    assert len(t["table2_rms_random_road"]["rows"]) == 3 * (3 + extra)
    assert len(t["table3_p2p_sine_road"]["rows"]) == 3 * (2 + extra)
    assert len(t["table5_p2p_obstacle"]["rows"]) == 2 * 2 * (2 + extra)
    controllers = {r["controller"] for r in doc["runs"] if r["group"] == tables.MAIN}
    assert {"passive", "adrc", "madrc", "conventional", "ladrc", "lqr"} <= controllers
    assert len(t["all_controllers"]["rows"]) == len(CASES) * len(controllers)
    n_points = sum(len(s.variants) for s in sweeps.default_sweeps(quick=True))
    assert len(t["sensitivity"]["rows"]) == n_points
    for key, table in t.items():
        for row in table["rows"]:
            for col, val in row.items():
                # every number is finite; empty cells only where a column has no meaning
                assert val is None or not isinstance(val, float) or np.isfinite(val), (key, col)
        # no column is empty in every row
        for col in table["rows"][0]:
            assert any(r[col] is not None for r in table["rows"]), (key, col)
    if not agent:
        assert "no agent row" in doc["run"]["agent"]


def _assert_same(a: dict[str, float], b: dict[str, float]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k] == pytest.approx(b[k], rel=BATCH_REL_TOL, abs=1e-15), k


def test_quick_numbers_equal_a_full_run_on_the_same_seeds(
        quick_run: tuple[Path, dict[str, Any]]) -> None:
    """Quick mode changes only how many seeds and sweep points run, never the physics: its
    per-seed numbers equal those of the full run's batch function on the same seeds (here in
    a batch of another composition)."""
    _, doc = quick_run
    full = rp.HarnessConfig()
    assert set(QUICK.seeds) <= set(full.seeds)
    assert set(QUICK.sensitivity_seeds) <= set(full.sensitivity_seeds)
    full_points = {v.name for s in sweeps.default_sweeps(False) for v in s.variants}
    quick_sweeps = sweeps.default_sweeps(True)
    assert {v.name for s in quick_sweeps for v in s.variants} <= full_points
    seed = QUICK.seeds[-1]
    var = quick_sweeps[2].variants[-1]  # a non-nominal bandwidth point
    kw = dict(var.env_kwargs_for("madrc"))
    slots = [Slot((tables.MAIN, "paper_random", "madrc", ""), seed, "paper_random"),
             Slot((tables.MAIN, "bump_one_side", "passive", ""), QUICK.seeds[0],
                  "bump_one_side"),
             Slot((tables.SENS, "paper_random", "madrc", var.name), QUICK.sensitivity_seeds[0],
                  "paper_random",
                  controller_kwargs=tuple(sorted(kw["controller_kwargs"].items())))]
    direct = run_slots(slots)
    for r in direct.slots:
        g, case, c, v = r.slot.key
        _assert_same(_per_seed(doc, g, case, c, v)[r.slot.seed], r.summary)


def test_batch_rollout_equals_single_env_rollout() -> None:
    """The harness' vector-env batch (stacked controllers, masked scenario resets) gives the
    trajectory a single env gives for the same scenario, controller, gains and seed."""
    import gymnasium as gym

    import truck_env  # noqa: F401

    slots = [Slot((tables.MAIN, "paper_sine", "adrc", ""), 0, "paper_sine"),
             Slot((tables.SENS, "paper_random", "madrc", "x"), 5, "paper_random",
                  (("max_flow_lps", 60.0),), (("controller_bandwidth_rad_s", 15.0),))]
    batch = {r.slot.key: r.summary for r in run_slots(slots).slots}
    for s in slots:
        env = gym.make("FireTruckAttitude-v0", scenario=s.scenario,
                       scenario_kwargs=dict(s.scenario_kwargs), base_controller=s.controller,
                       controller_kwargs=dict(s.controller_kwargs) or None, **EVAL_ENV_KWARGS)
        ref = rollout_episode(env, ZeroResidualPolicy(), seed=s.seed)
        env.close()
        _assert_same(batch[s.key], summarise(ref, CASES[s.key[1]].settle_s))


class ZeroResidualAgent:
    """A stand-in for a trained residual agent: MADRC as base, always a zero residual."""

    def __init__(self) -> None:
        self.env_kwargs = {"base_controller": "madrc", "scenario": "flat_jet"}

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        return np.zeros((len(observation), 6), dtype=np.float32), state


def test_agent_path_runs_the_agent_env_kwargs_per_case() -> None:
    """The agent's batch uses its own env kwargs with each case's scenario (not the one it was
    trained on): a zero-residual agent on MADRC reproduces MADRC's numbers."""
    cases = ("paper_random", "bump_one_side")
    agent = run_slots([Slot((tables.MAIN, c, AGENT_KEY, ""), 1, c) for c in cases],
                      agent=ZeroResidualAgent())
    madrc = run_slots([Slot((tables.MAIN, c, "madrc", ""), 1, c) for c in cases])
    ref = {r.slot.key[1]: r.summary for r in madrc.slots}
    for r in agent.slots:
        _assert_same(r.summary, ref[r.slot.key[1]])


def test_table2_directions_of_the_paper(quick_run: tuple[Path, dict[str, Any]]) -> None:
    """Table 2: on every road seed ADRC and MADRC lower the RMS heave, pitch and roll below
    passive, and MADRC lowers pitch and roll below ADRC."""
    _, doc = quick_run
    runs = {c: _per_seed(doc, tables.MAIN, "paper_random", c) for c in ("passive", "adrc",
                                                                       "madrc")}
    for seed in QUICK.seeds:
        p, a, m = (runs[c][seed] for c in ("passive", "adrc", "madrc"))
        for q in ("heave", "pitch", "roll"):
            assert a[f"{q}_rms"] < p[f"{q}_rms"], (seed, q, "adrc", a[f"{q}_rms"],
                                                    p[f"{q}_rms"])
            assert m[f"{q}_rms"] < p[f"{q}_rms"], (seed, q, "madrc", m[f"{q}_rms"],
                                                    p[f"{q}_rms"])
        for q in ("pitch", "roll"):
            assert m[f"{q}_rms"] < a[f"{q}_rms"], (seed, q, m[f"{q}_rms"], a[f"{q}_rms"])


@pytest.mark.parametrize("case", ["bump_one_side", "bump_two_sides"])
def test_table5_directions_of_the_paper(quick_run: tuple[Path, dict[str, Any]],
                                        case: str) -> None:
    """Table 5: the integrated spray-active suspension (MADRC) lowers the peak-to-peak pitch
    and roll below the passive suspension over the obstacle."""
    _, doc = quick_run
    seed = QUICK.seeds[0]
    p = _per_seed(doc, tables.MAIN, case, "passive")[seed]
    m = _per_seed(doc, tables.MAIN, case, "madrc")[seed]
    for q in ("pitch", "roll"):
        assert m[f"{q}_p2p"] < p[f"{q}_p2p"], (case, q, m[f"{q}_p2p"], p[f"{q}_p2p"])


def test_config_and_cli_reject_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="seeds"):
        rp.HarnessConfig(seeds=())
    with pytest.raises(ValueError, match="jobs"):
        rp.HarnessConfig(jobs=0)
    with pytest.raises(ValueError, match="controllers"):
        rp.HarnessConfig(controllers=("passive",))
    with pytest.raises(SystemExit):
        rp.main(["--seeds", "0", "--out", str(tmp_path)])
    with pytest.raises(SystemExit):
        rp.main(["--unknown-flag"])
