"""A law's setting is used only at the speeds it was tuned at; elsewhere the car is the passive-equivalent car.

The case it exists for: the comfort mode's setting (tuned at 10-80 km/h) on angled corrugations at 100 km/h,
worse than passive-equivalent with the true wheel velocities (benchmarks/guard_sweep.py --oracle).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from common.stats import rms
from dbc.contract import load_contract
from ecu.controllers import ControllerError, load_controller_params, make_controller
from ecu.core import EcuCore, EcuState
from ecu.law_domain import LawSpeedDomain, SpeedDomainState, domain_of_speeds, split_domain
from ecu.status_flags import CommandMode
from ecu.virtual_sensor import SHIPPED_MODEL, VirtualSensor
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator
from plant.speed_profile import SpeedProfile
from rig.bench.closed_loop import run_closed_loop
from rig.comfort.runs import System, passive_equivalent, simulate
from rig.comfort.tuned import load_tuned

CORRUGATIONS = "corrugations:angle_deg=20,spacing_m=1.6"


def test_the_edges_have_hysteresis_and_an_unknown_speed_keeps_the_last_answer() -> None:
    s = SpeedDomainState(LawSpeedDomain(10.0, 80.0), hysteresis_kmh=1.0, smoothing_s=0.0)
    kmh = [50, 80, 80.5, 80, 79.5, 78.9, None, 9.9, 10.5, 11.1, 0.0]
    got = [s.update(None if v is None else v / 3.6) for v in kmh]
    assert got == [True, True, False, False, False, True, True, False, False, True, False]
    assert s.outside_cycles == 6
    smooth = SpeedDomainState(LawSpeedDomain(10.0, 80.0), cycle_s=0.01, smoothing_s=0.5)
    assert smooth.update(70 / 3.6) and smooth.update(120 / 3.6)  # one wild sample moves the speed by a 50th
    assert smooth.speed_kmh == pytest.approx(71.0)
    assert SpeedDomainState(LawSpeedDomain()).update(300 / 3.6)  # an open domain holds everywhere
    assert SpeedDomainState(LawSpeedDomain(0.0, 50.0)).update(-20 / 3.6)  # reversing: the speed's size


def test_a_setting_tuned_at_10_to_80_kmh_holds_from_8_4_to_85_1_kmh() -> None:
    d = domain_of_speeds([20.0, 10.0, 80.0, 50.0])
    assert (d.min_kmh, d.max_kmh) == pytest.approx((8.42, 85.08))
    assert domain_of_speeds([]) == LawSpeedDomain() and not LawSpeedDomain().bounded
    tuned = load_tuned()
    for law in tuned.laws:  # every shipped setting carries the domain of the tuning speeds, and nothing else changes
        rest, dom = split_domain(tuned.params(law, "comfort"))
        assert dom == d and rest == tuned.laws[law]["comfort"]["params"]


def test_every_law_takes_the_domain_and_a_wrong_one_is_a_one_line_error(tmp_path) -> None:
    path = tmp_path / "law.toml"
    path.write_text("[controller]\nd_min = 1500.0\nspeed_min_kmh = 10\nspeed_max_kmh = 90\n")
    assert load_controller_params(str(path), "skyhook-linear") == {"d_min": 1500.0, "speed_min_kmh": 10.0,
                                                                    "speed_max_kmh": 90.0}
    make_controller("passive", {"speed_max_kmh": 90.0})
    path.write_text("[controller]\nspeed_min_kmh = 90\nspeed_max_kmh = 10\n")
    with pytest.raises(ControllerError, match="speed_min_kmh < speed_max_kmh") as err:
        load_controller_params(str(path), "skyhook-linear")
    assert str(path) in str(err.value) and "\n" not in str(err.value)
    path.write_text("[controller]\nspeed_max_kmh = -5\n")
    with pytest.raises(ControllerError, match="speed_max_kmh' must be > 0"):
        load_controller_params(str(path), "groundhook")


def _run(core: EcuCore, road: str, scenario: Scenario, outs: list):
    sim = Simulator(make_road(road, length_m=road_length_for(scenario.max_speed_kmh, scenario.duration_s)), scenario)
    inner = core.cycle

    def cycle(signals, faults=None):
        out = inner(signals) if faults is None else inner(signals, faults)
        outs.append(out)
        return out

    core.cycle = cycle  # type: ignore[method-assign]
    return run_closed_loop(sim, core, load_contract(), round(scenario.duration_s * 100))


def test_outside_its_speeds_the_tuned_law_is_the_passive_equivalent_car_and_the_ecu_stays_active() -> None:
    tuned = load_tuned()
    law = tuned.proposed_law("comfort")
    outs: list = []
    core = EcuCore(VirtualSensor.load(SHIPPED_MODEL), law, tuned.params(law, "comfort"))
    held = _run(core, CORRUGATIONS, Scenario(speed_kmh=100.0, duration_s=8.0, damper_mode="semi-active"), outs)
    pe = simulate(passive_equivalent(), CORRUGATIONS, 100.0, duration_s=8.0)
    assert np.max(np.abs(held["az_cog"] - pe["az_cog"])) <= 1e-12  # the reference car to the last digit
    active = [o for o in outs if o.state == EcuState.ACTIVE]
    assert len(active) > 700 and all(o.mode == CommandMode.PASSIVE_EQUIVALENT and not o.faults for o in active)
    assert core.law_speed is not None and core.law_speed.outside_cycles == len(active)
    # without the domain the same law does run there: a different car from the first cycles on. (Whether it is worse
    # than the fixed damper there depends on the setting: the mixed law tuned with the earlier sensor made RMS az 1.15
    # times passive-equivalent's on the true wheel velocities, the shipped linear skyhook 0.86 times. The domain is
    # the rule that a setting is trusted only at the speeds it was tuned at, not a verdict on each law.)
    free = simulate(System(law, law, oracle=True, params=split_domain(tuned.params(law, "comfort"))[0]), CORRUGATIONS,
                    100.0, duration_s=20.0)
    pe20 = simulate(passive_equivalent(), CORRUGATIONS, 100.0, duration_s=20.0)
    assert abs(rms(free.window(10.0)["az_cog"]) / rms(pe20.window(10.0)["az_cog"]) - 1.0) > 0.05


def test_inside_its_speeds_the_domain_changes_nothing_and_crossing_an_edge_switches_once() -> None:
    tuned = load_tuned()
    law = tuned.proposed_law("comfort")
    params = tuned.params(law, "comfort")
    sc = Scenario(speed_kmh=30.0, duration_s=6.0, damper_mode="semi-active")
    with_domain = _run(EcuCore(VirtualSensor.load(SHIPPED_MODEL), law, params), "cleats", sc, [])
    without = _run(EcuCore(VirtualSensor.load(SHIPPED_MODEL), law, split_domain(params)[0]), "cleats", sc, [])
    assert np.array_equal(with_domain["az_cog"], without["az_cog"])
    # 78 -> 92 km/h at 2 m/s^2 after 2 s: the law hands over to the damper's setting once, at 85.1 km/h
    ramp = Scenario(speed_kmh=78.0, duration_s=6.0, damper_mode="semi-active",
                    speed_profile=SpeedProfile.ramp("accelerate", 78.0, 92.0, 2.0))
    outs: list = []
    _run(EcuCore(VirtualSensor.load(SHIPPED_MODEL), law, params), "iso8608-B:seed=101", ramp, outs)
    modes = [o.mode for o in outs if o.state == EcuState.ACTIVE]
    switches = sum(a != b for a, b in itertools.pairwise(modes))
    assert switches == 1 and modes[0] == CommandMode.CURRENT and modes[-1] == CommandMode.PASSIVE_EQUIVALENT
