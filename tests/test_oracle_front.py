"""experiments.oracle_front and experiments.pareto: the front's pure functions, the closed-loop
path that stands in for the env's preview, and the experiment end to end (slow)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import baselines
from experiments.oracle_front import (
    FrontPoint,
    gap_closed,
    oracle_j_at_force,
    oracle_j_bounds,
    price_for_force,
    run_oracle_episode,
)
from experiments.pareto import closed_loop_summary, env_batch
from truck_env.physics.params import TruckParams


def _convex_front() -> list[FrontPoint]:
    """Points of J(F) = 1/F on F ∈ [1, 4] kN, each with its own slope as the price."""
    return [FrontPoint(force_price_per_kn=1.0 / f**2, force_rms_n=1e3 * f, cost_j=1.0 / f)
            for f in (4.0, 1.0, 2.0, 3.0)]  # unsorted on purpose


def test_front_interpolation_and_bounds() -> None:
    pts = _convex_front()
    assert oracle_j_at_force(pts, 2000.0) == pytest.approx(0.5)
    assert oracle_j_at_force(pts, 1500.0) == pytest.approx(0.75)  # the chord
    for f_kn in np.linspace(1.0, 4.0, 13):
        lo, hi = oracle_j_bounds(pts, 1e3 * f_kn)
        assert lo <= 1.0 / f_kn + 1e-12 <= hi + 2e-12  # the true front lies in between
    with pytest.raises(ValueError, match="outside the traced range"):
        oracle_j_at_force(pts, 500.0)


def test_gap_closed() -> None:
    assert gap_closed(0.1, 0.1, 0.02) == 0.0
    assert gap_closed(0.02, 0.1, 0.02) == 1.0
    assert gap_closed(0.06, 0.1, 0.02) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="no gap"):
        gap_closed(0.05, 0.02, 0.02)
    with pytest.raises(ValueError, match="finite"):
        gap_closed(float("nan"), 0.1, 0.02)


def test_price_for_force_interpolates_in_log_price() -> None:
    class Run:
        def __init__(self, p: FrontPoint) -> None:
            self.point = p

    runs = [Run(p) for p in _convex_front()]
    lam = price_for_force(runs, 2000.0)
    assert lam == pytest.approx(0.25)


def test_closed_loop_path_reproduces_the_env_path() -> None:
    """The closed loop on the env's episode inputs gives the env's metrics (lqr_ff)."""
    params = TruckParams()
    dt = params.sim.plant_dt_s
    kw = {"duration_s": 4.0}  # past the start-up levelling, whose fast forces the
    # control-step samples of the env info resolve less well
    env = env_batch(baselines.make_controller("lqr_ff", params, dt, 2), (0, 1), kw)
    for seed, want in zip((0, 1), env, strict=True):
        got = closed_loop_summary(baselines.make_controller("lqr_ff", params, dt), seed,
                                  scenario_kwargs=kw)
        for key in ("heave_rms", "pitch_rms", "roll_rms", "force_rms", "force_peak"):
            assert got[key] == pytest.approx(want[key], rel=1e-8), key
        assert got["force_rms_plant"] == pytest.approx(got["force_rms"], rel=0.05)


def test_oracle_episode_runs_through_the_single_env() -> None:
    traj, plan = run_oracle_episode("bump_one_side", 0, 0.05,
                                    scenario_kwargs={"duration_s": 1.5, "speed_kmh": 10.0})
    assert traj.n_steps == 150 and not traj.terminated
    np.testing.assert_allclose(traj.roll_rad, plan.x[10::10, 2], rtol=0,
                               atol=1e-9 * np.abs(plan.x[:, 2]).max())
    assert np.max(np.abs(traj.actuator_force_n)) <= 25_000.0 * (1 + 1e-12)


@pytest.mark.slow
def test_pareto_experiment_end_to_end(tmp_path) -> None:
    """One seed, three prices: every file written, the oracle's chord below every causal
    controller it covers, gap closed 0 for MADRC."""
    from experiments.pareto import main

    main(["--seeds", "1", "--prices", "1.0", "0.1", "0.01", "--no-agent", "--no-saturation",
          "--no-figure", "--out", str(tmp_path)])
    for name in ("pareto.md", "pareto.csv", "pareto_front.csv", "pareto.json"):
        assert (tmp_path / name).is_file()
    rec = json.loads((tmp_path / "pareto.json").read_text())
    rows = rec["tables"]["pareto"]
    madrc = next(r for r in rows if r["controller"] == "MADRC")
    assert madrc["gap closed [%]"] == pytest.approx(0.0, abs=1e-9)
    for r in rows:
        if r["J oracle at this force [-]"] is not None:
            assert r["J oracle at this force [-]"] <= r["J [-]"], r["controller"]
            assert r["J oracle lower bound [-]"] <= r["J oracle at this force [-]"]
