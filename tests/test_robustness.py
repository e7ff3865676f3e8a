"""The robustness suite on a tiny grid (issue 10.2): conditions, runs, statistics, files."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import truck_env  # noqa: F401
from experiments import robustness, robustness_report
from experiments.conditions import CONDITIONS, QUICK_CONDITIONS, env_kwargs_of, only


def test_every_condition_builds_an_env_and_names_what_it_changes() -> None:
    assert next(iter(CONDITIONS)) == "nominal" and "everything" in CONDITIONS
    for cond in CONDITIONS.values():
        env = gym.make("FireTruckAttitude-v0", base_controller="madrc",
                       scenario_kwargs=dict(cond.scenario_kwargs), **env_kwargs_of(cond))
        env.reset(seed=0)
        env.step(np.zeros(6))
    assert not CONDITIONS["lag_20ms"].plant_known and CONDITIONS["speed_5"].plant_known
    with pytest.raises(TypeError, match="unknown randomisation field"):
        only(wind_mps=(1.0, 2.0))


def test_cost_and_interval_are_pure_functions_of_the_runs() -> None:
    s = {"heave_rms": 2.0, "pitch_rms": 1.0, "roll_rms": 4.0}
    assert robustness.cost_j(s, s) == 3.0
    assert robustness.cost_j({"heave_rms": 1.0, "pitch_rms": 1.0, "roll_rms": 1.0}, s) == \
        pytest.approx(0.5 + 1.0 + 0.25)
    j = np.array([0.5, 0.6, 0.4, 0.55])
    cell = robustness.Cell("nominal", "x", j, np.ones(4), 2 * j, np.ones(4), 0, 0)
    assert cell.ratio == pytest.approx(0.5) and cell.wins == 4
    lo, hi = cell.interval()
    assert lo == pytest.approx(0.5) and hi == pytest.approx(0.5)  # a constant ratio
    noisy = robustness.Cell("nominal", "x", j, np.ones(4), j[::-1], np.ones(4), 0, 0)
    lo, hi = noisy.interval()
    assert lo < noisy.ratio < hi


def test_tiny_suite_runs_baselines_and_an_agent_and_writes_every_file(tmp_path) -> None:
    from agents import available_pretrained

    conds = [CONDITIONS[n] for n in QUICK_CONDITIONS]
    agents = available_pretrained()[:1]
    runs, facts = robustness.run_suite(conds, [0, 1], ("passive", "madrc"), agents, jobs=1,
                                       progress=False)
    assert facts["n_episodes"] == len(conds) * 2 * (2 + len(agents))
    cells = robustness.cells(runs, robustness_report.STROKE_LIMIT_M)
    for c in cells:
        if c.controller == "passive":
            np.testing.assert_allclose(c.j, 3.0)
        if c.controller == "madrc":
            assert c.ratio == 1.0 and c.wins == 0
        assert np.all(np.isfinite(c.j)) and c.j.size == 2
    # the conditions change the outcome: MADRC's J differs from the nominal one
    jm = {c.condition: c.j_madrc.mean() for c in cells}
    assert jm["lag_20ms"] != pytest.approx(jm["nominal"], rel=1e-3)
    assert jm["noise"] != pytest.approx(jm["nominal"], rel=1e-3)
    paths = robustness_report.write(runs, facts, tmp_path)
    assert {p.name for p in paths} == {"robustness.md", "robustness.csv", "robustness.json",
                                       "robustness.png", "robustness_matrix.md",
                                       "robustness_matrix.csv"}
    doc = json.loads((tmp_path / "robustness.json").read_text())
    assert len(doc["cells"]) == len(cells) and doc["conditions"][0]["name"] == "nominal"
    assert "J / J_MADRC" in (tmp_path / "robustness.md").read_text()


def test_suite_oracle_bounds_the_causal_controllers_where_the_plant_is_its_model() -> None:
    """--oracle: run only where the plant is the oracle's model; there, priced at MADRC's
    force or above, its J is below every causal controller's of no more force, its gap
    closed is 100 % and MADRC's 0 %; elsewhere the gap column is blank."""
    from experiments.oracle_rows import ORACLE_KEY
    from experiments.robustness_oracle import oracle_condition, oracle_runs

    conds = [CONDITIONS["nominal"], CONDITIONS["lag_20ms"]]
    runs, _ = robustness.run_suite(conds, [0, 1], ("passive", "madrc", "lqr_ff"), jobs=1,
                                   progress=False)
    extra, facts = oracle_runs(runs, [0, 1], jobs=1)
    assert {r.condition for r in extra} == {"nominal"} and len(extra) == 2
    assert {r.controller for r in extra} == {ORACLE_KEY}
    cells = {(c.condition, c.controller): c
             for c in robustness.cells(runs + extra, robustness_report.STROKE_LIMIT_M)}
    oracle = cells[("nominal", ORACLE_KEY)]
    madrc = cells[("nominal", "madrc")]
    assert np.mean(oracle.force_rms_n) >= np.mean(madrc.force_rms_n)
    for name in ("madrc", "lqr_ff"):
        c = cells[("nominal", name)]
        if np.mean(c.force_rms_n) <= np.mean(oracle.force_rms_n):
            assert oracle.j.mean() < c.j.mean()
    table = robustness_report.table(runs + extra)
    cols = table.columns
    gap = {(r[0], r[1]): r[cols.index("gap closed [%]")] for r in table.rows}
    assert gap[("nominal", "MADRC")] == pytest.approx(0.0, abs=1e-9)
    assert gap[("nominal", "Oracle LQ (clairvoyant)")] == pytest.approx(100.0)
    assert all(v == "" for (cond, _), v in gap.items() if cond != "nominal")
    assert facts["conditions"]["nominal"]["force_price_per_kn"] > 0
    with pytest.raises(ValueError, match="actuator lag or sensor errors"):
        oracle_condition(CONDITIONS["lag_20ms"], [0], 1000.0)
    # it reads each episode's own plant; a lag or a sensor error takes it off
    from experiments.robustness_oracle import oracle_applies

    off = {n for n, c in CONDITIONS.items() if not oracle_applies(c)}
    assert off == {"lag_5ms", "lag_10ms", "lag_20ms", "lag_40ms", "noise", "noise_3x",
                   "bias", "delay_5ms", "everything"}


@pytest.mark.slow
def test_shipped_agent_meets_issue_10_bars_in_every_condition_on_held_out_roads() -> None:
    """Issue 10.3 on the 16 held-out roads: J ≤ 0.85 × MADRC's in every condition and ≤ 0.75 ×
    at nominal, force RMS ≤ 1.25 × MADRC's, a physical limit crossed only where MADRC does."""
    from agents import available_pretrained
    from agents.seeds import HELD_OUT_ROAD_SEEDS
    from experiments.ship_robust import MAX_FORCE_RATIO, MAX_RATIO, NOMINAL_RATIO

    agent = "residual_madrc"
    assert agent in available_pretrained()
    runs, _ = robustness.run_suite(list(CONDITIONS.values()), HELD_OUT_ROAD_SEEDS[:16],
                                   ("passive", "madrc"), [agent], jobs=2, progress=False)
    cells = [c for c in robustness.cells(runs, robustness_report.STROKE_LIMIT_M)
             if c.controller == agent]
    assert len(cells) == len(CONDITIONS)
    for c in cells:
        assert c.ratio <= (NOMINAL_RATIO if c.condition == "nominal" else MAX_RATIO), c
        assert c.force_ratio <= MAX_FORCE_RATIO, c
        assert c.crossed == 0 or c.madrc_crossed > 0, c
