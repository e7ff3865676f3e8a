"""Scenarios, reset options and domain randomisation of FireTruckAttitude-v0."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from truck_env.episodes import DomainRandomization, sample_episode
from truck_env.physics.profiles import ConstantFlow
from truck_env.physics.random_roads import ISO8608Road, WhiteNoiseRoad
from truck_env.physics.roads import FlatRoad, SineRoad, TriangleBump
from truck_env.physics.spray import BoomPose, jet_lever_arms, jet_reaction_force_n
from truck_env.scenarios import SCENARIOS, Scenario, make_scenario

ENV_ID = "FireTruckAttitude-v0"


def spec_of(env: gym.Env):
    return env.unwrapped.sim.specs[0]


@pytest.mark.parametrize("name,road_type,speed_kmh", [
    ("paper_random", WhiteNoiseRoad, 10.0), ("paper_sine", SineRoad, 10.0),
    ("bump_one_side", TriangleBump, 3.2), ("bump_two_sides", TriangleBump, 3.2),
    ("iso8608", ISO8608Road, 10.0), ("monitor_sweep", FlatRoad, 5.0),
    ("flat_jet", FlatRoad, 10.0),
])
def test_scenarios_build_the_documented_road_and_speed(name: str, road_type: type,
                                                       speed_kmh: float) -> None:
    env = gym.make(ENV_ID, scenario=name)
    env.reset(seed=0)
    spec = spec_of(env)
    assert isinstance(spec.road, road_type)
    assert spec.speed_m_s == pytest.approx(speed_kmh / 3.6)
    assert spec.scenario == name


def test_bump_sides_and_monitor_sweep_moves_the_boom() -> None:
    assert make_scenario("bump_one_side").road_kwargs_dict["side"] == "left"
    assert make_scenario("bump_two_sides").road_kwargs_dict["side"] == "both"
    env = gym.make(ENV_ID, scenario="monitor_sweep")
    _, info0 = env.reset(seed=0)
    for _ in range(100):
        *_, info = env.step(np.zeros(6))
    assert info["pose_rad"][1] != pytest.approx(info0["pose_rad"][1])
    assert info["flow_lps"] > 0


def test_iso8608_class_and_speed_kwargs() -> None:
    env = gym.make(ENV_ID, scenario="iso8608", scenario_kwargs={"road_class": "D",
                                                               "speed_kmh": 20.0})
    env.reset(seed=0)
    spec = spec_of(env)
    assert spec.road.roughness_class == "D"
    assert spec.speed_m_s == pytest.approx(20 / 3.6)
    with pytest.raises(ValueError, match="road_class"):
        make_scenario("iso8608", road_class="Z")


def test_paper_scenarios_default_to_the_calibration_and_keep_the_assumed_values() -> None:
    """The paper_* and bump_* scenarios take the fitted values unless told otherwise;
    ``calibration="assumed"`` gives the values used before the fit (issue 12)."""
    from truck_env.physics.calibration import ASSUMED_V0, PAPER

    sc = make_scenario("paper_random")
    assert sc.road_kwargs_dict == {"rms_m": PAPER.road_rms_m}
    assert (sc.flow.max_flow_lps, sc.flow.period_s) == (PAPER.max_flow_lps, PAPER.flow_period_s)
    old = make_scenario("paper_random", calibration="assumed")
    assert old.road_kwargs_dict == {"roughness_class": "A"}
    assert (old.flow.max_flow_lps, old.flow.period_s) == (120.0, 4.0)
    bump = make_scenario("bump_two_sides").road_kwargs_dict
    assert (bump["height_m"], bump["length_m"]) == (PAPER.bump_height_m, PAPER.bump_length_m)
    assert make_scenario("bump_one_side", calibration="assumed").flow.max_flow_lps == 60.0
    sine = make_scenario("paper_sine").road_kwargs_dict
    assert (sine["amplitude_m"], sine["wavelength_m"]) == (PAPER.sine_amplitude_m,
                                                           PAPER.sine_wavelength_m)
    assert make_scenario("paper_sine", calibration="assumed").road_kwargs_dict[
        "amplitude_m"] == ASSUMED_V0.sine_amplitude_m
    # an explicit keyword wins over the calibration
    assert make_scenario("paper_random", max_flow_lps=10.0).flow.max_flow_lps == 10.0
    with pytest.raises(ValueError, match="calibration = 'fit'"):
        make_scenario("paper_random", calibration="fit")
    with pytest.raises(ValueError, match="at most one of road_class"):
        make_scenario("paper_random", road_class="B", road_rms_m=0.01)


def test_reset_options_override_for_one_episode_only() -> None:
    env = gym.make(ENV_ID)
    env.reset(seed=0, options={"scenario": "bump_one_side"})
    assert spec_of(env).scenario == "bump_one_side"
    env.reset(seed=0)
    assert spec_of(env).scenario == "paper_random"
    env.reset(seed=0, options={"scenario": "iso8608", "scenario_kwargs": {"road_class": "B"}})
    assert spec_of(env).road.roughness_class == "B"


def test_road_seed_option_fixes_the_road_and_seed_draws_it() -> None:
    env = gym.make(ENV_ID)
    env.reset(seed=0, options={"road_seed": 1234})
    assert spec_of(env).road.seed == 1234
    env.reset(seed=1, options={"road_seed": 1234})
    assert spec_of(env).road.seed == 1234
    env.reset(seed=0)
    a = spec_of(env).road.seed
    env.reset(seed=1)
    b = spec_of(env).road.seed
    env.reset(seed=0)
    assert spec_of(env).road.seed == a != b


def test_scenario_object_and_its_validation() -> None:
    sc = Scenario("custom", "sine", (("amplitude_m", 0.01),), 15.0, ConstantFlow(30.0))
    env = gym.make(ENV_ID, scenario=sc)
    env.reset(seed=0)
    assert spec_of(env).road.amplitude_m == 0.01
    with pytest.raises(ValueError, match="road_kind"):
        Scenario("x", "cobbles")
    with pytest.raises(ValueError, match="seed"):
        Scenario("x", "white_noise", (("seed", 3),))
    with pytest.raises(ValueError, match="speed_kmh"):
        Scenario("x", speed_kmh=-1.0)
    with pytest.raises(TypeError, match="amplitude"):
        Scenario("x", "sine", (("amplitude", 0.01),))


def test_every_scenario_is_registered_with_a_factory() -> None:
    assert set(SCENARIOS) == {"paper_random", "paper_sine", "bump_one_side", "bump_two_sides",
                              "iso8608", "monitor_sweep", "flat_jet"}
    for name in SCENARIOS:
        assert make_scenario(name).name == name


def test_randomization_draws_within_ranges_and_from_the_seed() -> None:
    dr = DomainRandomization(speed_kmh=(5.0, 6.0), road_classes=("B",),
                             max_flow_lps=(10.0, 20.0), luffing_deg=(70.0, 71.0),
                             rotation_deg=None, jet_elevation_deg=(10.0, 11.0),
                             jet_azimuth_deg=None, sprung_mass_scale=(0.95, 1.05))
    env = gym.make(ENV_ID, randomization=dr)
    seen = []
    for seed in range(6):
        _, info = env.reset(seed=seed)
        spec = spec_of(env)
        assert 5 / 3.6 <= spec.speed_m_s <= 6 / 3.6
        assert isinstance(spec.road, ISO8608Road) and spec.road.roughness_class == "B"
        assert 10.0 <= spec.flow_scale * spec.flow.max_flow_lps <= 20.0
        assert math.radians(70) <= info["pose_rad"][0] <= math.radians(71)
        assert info["pose_rad"][1] == 0.0  # rotation kept from the scenario
        assert 0.95 <= spec.sprung_mass_scale <= 1.05
        seen.append(spec.speed_m_s)
    assert len(set(seen)) == 6
    env.reset(seed=3)
    again = spec_of(env)
    env.reset(seed=3)
    assert spec_of(env) == again


def test_mass_randomization_changes_the_dynamics() -> None:
    """Heavier sprung body, same suspension: lower bounce frequency, so trajectories differ;
    tyre loads at rest still sum to the (scaled) weight."""
    dr = DomainRandomization(speed_kmh=None, road_classes=None, max_flow_lps=None,
                             luffing_deg=None, rotation_deg=None, jet_elevation_deg=None,
                             jet_azimuth_deg=None, sprung_mass_scale=(1.2, 1.3))
    env = gym.make(ENV_ID, scenario="paper_sine", randomization=dr)
    _, info = env.reset(seed=0)
    scale = spec_of(env).sprung_mass_scale
    from truck_env.physics.params import TruckParams

    v = TruckParams().vehicle
    weight = (v.sprung_mass_kg * scale + sum(v.unsprung_mass_kg)) * 9.81
    b = TruckParams().boom
    flow0 = spec_of(env).flow_scale * float(spec_of(env).flow(np.array(0.0)))
    jet_z = jet_reaction_force_n(flow0, b.outlet_area_m2) * jet_lever_arms(
        b, BoomPose.nominal(b))[0]
    assert np.sum(info["tyre_force_n"]) == pytest.approx(weight - jet_z, rel=1e-9)
    plain = gym.make(ENV_ID, scenario="paper_sine")
    plain.reset(seed=0)
    a = [env.step(np.zeros(6))[0] for _ in range(100)]
    b = [plain.step(np.zeros(6))[0] for _ in range(100)]
    assert not np.allclose(a, b)


def test_sample_episode_draw_order_is_fixed() -> None:
    from truck_env.physics.params import TruckParams

    sc = make_scenario("paper_random")
    dr = DomainRandomization()
    a = sample_episode(sc, TruckParams(), np.random.default_rng(5), dr)
    b = sample_episode(sc, TruckParams(), np.random.default_rng(5), dr)
    assert a == b
    c = sample_episode(sc, TruckParams(), np.random.default_rng(6), dr)
    assert a != c


def test_bad_randomization_raises() -> None:
    with pytest.raises(ValueError, match="speed_kmh"):
        DomainRandomization(speed_kmh=(10.0, 5.0))
    with pytest.raises(ValueError, match="road_classes"):
        DomainRandomization(road_classes=("Q",))
    with pytest.raises(TypeError, match="randomization"):
        gym.make(ENV_ID, randomization=3)
