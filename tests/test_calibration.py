"""The paper calibration: stored values, their provenance and the fit that makes them (issue 12)."""

from __future__ import annotations

import json
import math

import pytest

import baselines
from experiments import calibrate
from truck_env.physics.calibration import (
    ASSUMED_V0,
    DATA_FILE,
    PAPER,
    PaperCalibration,
    calibration,
    load_paper_calibration,
)


def _stored_fits() -> dict[str, dict]:
    doc = json.loads(DATA_FILE.read_text(encoding="utf-8"))
    return {f["name"]: f for f in doc["provenance"]["fits"]}


def test_calibration_seeds_are_disjoint_from_every_other_seed_set() -> None:
    from agents.seeds import HELD_OUT_ROAD_SEEDS, RESERVED_SEED_HIGH, VALIDATION_ROAD_SEEDS

    seeds = set(calibrate.CALIBRATION_ROAD_SEEDS)
    assert not seeds & set(HELD_OUT_ROAD_SEEDS) and not seeds & set(VALIDATION_ROAD_SEEDS)
    assert max(seeds) < RESERVED_SEED_HIGH  # never a training seed


def test_stored_values_reproduce_the_recorded_cells() -> None:
    """The data file's values, run again, give the cells its provenance records (so the
    values and the report cannot drift apart); fitted random-road cells on the 128
    calibration seeds."""
    fits = _stored_fits()
    plant = {"road_rms_m": PAPER.road_rms_m, "max_flow_lps": PAPER.max_flow_lps,
             "flow_period_s": PAPER.flow_period_s}
    m = calibrate.mean_metrics("paper_random", "passive", calibrate.CALIBRATION_ROAD_SEEDS,
                               plant)
    for cell in fits["plant inputs on Table 2, passive"]["cells"]:
        ours = calibrate._in_table_units(m, cell["metric"])
        assert ours == pytest.approx(cell["ours"], rel=1e-4), cell
        assert abs(ours / cell["paper"] - 1.0) < 0.05  # the fitted cells' goal
    gains = {"controller_bandwidth_rad_s": PAPER.controller_bandwidth_rad_s,
             "observer_bandwidth_rad_s": PAPER.observer_bandwidth_rad_s}
    m = calibrate.mean_metrics("paper_random", "adrc", calibrate.CALIBRATION_ROAD_SEEDS,
                               plant, gains)
    for cell in fits["controller bandwidths on Table 2, ADRC"]["cells"]:
        assert calibrate._in_table_units(m, cell["metric"]) == pytest.approx(cell["ours"],
                                                                             rel=1e-4)


def test_defaults_use_the_stored_calibration() -> None:
    g = baselines.default_gains("madrc")
    assert g.controller_bandwidth_rad_s == PAPER.controller_bandwidth_rad_s
    assert g.observer_bandwidth_rad_s == pytest.approx(PAPER.observer_bandwidth_rad_s)
    assert baselines.default_gains("adrc") == g  # shared by ADRC and MADRC, as in the paper
    assert load_paper_calibration() == PAPER
    assert calibration("assumed") is ASSUMED_V0 and calibration("paper") is PAPER
    # ISO 8608 class A with the white-noise road's cut-off: rms = sqrt(π Gd n0² / (2 n00))
    assert ASSUMED_V0.road_rms_m == pytest.approx(4.78e-3, rel=1e-3)


def test_calibration_values_are_validated(tmp_path) -> None:
    with pytest.raises(ValueError, match="road_rms_m"):
        PaperCalibration(**{**PAPER.as_dict(), "road_rms_m": -1.0})
    with pytest.raises(ValueError, match=r"controller_bandwidth_rad_s\[roll\]"):
        PaperCalibration(**{**PAPER.as_dict(), "controller_bandwidth_rad_s": (1.0, 1.0, 0.0)})
    bad = tmp_path / "cal.json"
    bad.write_text(json.dumps({"values": {**PAPER.as_dict(), "extra": 1}}))
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['extra'\]"):
        load_paper_calibration(bad)
    assert PaperCalibration.from_dict(PAPER.as_dict()) == PAPER


@pytest.mark.slow
def test_calibration_script_reproduces_the_stored_values_from_scratch() -> None:
    """``python -m experiments.calibrate`` from its starting points gives the stored values
    (to the data file's 6 significant digits; ≈2 min)."""
    cal, fits = calibrate.calibrate()
    for name, value in cal.as_dict().items():
        stored = PAPER.as_dict()[name]
        if isinstance(value, list):
            assert value == pytest.approx(stored, rel=1e-5), name
        else:
            assert value == pytest.approx(stored, rel=1e-5), name
    assert all(math.isfinite(c["ours"]) for f in fits for c in f.cells)
