"""The out-of-domain guard: a sensor outside its training domain is not trusted, and no false alarm inside it.

The failure it exists for: the thesis network (trained 10-25 km/h) on long undulations at 60 km/h
made comfort far worse than passive while every estimate looked plausible. The shipped sensor must
raise no flag on any scenario of the thesis and held-out sets (the false alarm costs comfort too).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.stats import rms
from dbc.contract import load_contract
from ecu.core import NO_FAULT, EcuCore, EcuState, Fault
from ecu.domain_guard import DomainGuard, TrainingDomain
from ecu.virtual_sensor import MODELS_DIR, SHIPPED_MODEL, VirtualSensor
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator
from rig.bench.closed_loop import run_closed_loop
from rig.comfort.sets import scenarios as _set_scenarios

THESIS = MODELS_DIR / "thesis-mlp"
WAVES = "waves:wavelength_m=15,amplitude_m=0.025"


def _loop(core: EcuCore, road: str, speed: float, seconds: float = 20.0, states: list | None = None):
    sim = Simulator(make_road(road, length_m=road_length_for(speed, seconds)),
                    Scenario(speed_kmh=speed, duration_s=seconds, damper_mode="semi-active"))
    if states is not None:  # record the ECU's state and faults each cycle
        inner = core.cycle

        def cycle(signals, faults=NO_FAULT):
            out = inner(signals, faults)
            states.append((out.state, out.faults))
            return out

        core.cycle = cycle  # type: ignore[method-assign]
    return run_closed_loop(sim, core, load_contract(), round(seconds * 100))


def test_the_thesis_network_at_60_kmh_degrades_instead_of_harming_comfort() -> None:
    from rig.comfort.runs import passive_equivalent, simulate

    pe = rms(simulate(passive_equivalent(), WAVES, 60.0, duration_s=20.0)["az_cog"])  # the damper held there, no ECU
    unguarded = rms(_loop(EcuCore(VirtualSensor.load(THESIS), "skyhook-linear", guard=False), WAVES, 60.0)["az_cog"])
    states: list = []
    guarded = rms(_loop(EcuCore(VirtualSensor.load(THESIS), "skyhook-linear"), WAVES, 60.0, states=states)["az_cog"])
    assert unguarded > 1.3 * pe  # the harm the guard exists for
    # the guard's fall-back is the damper's own passive-equivalent setting (mode PASSIVE_EQUIVALENT), so the
    # guarded car is the passive-equivalent car to the last digit, not a bus current 0.002 A away from it
    assert guarded == pytest.approx(pe, rel=1e-12)
    assert all(f & Fault.VS_OUT_OF_DOMAIN for _, f in states)  # from the first cycle on
    assert {s for s, _ in states} == {EcuState.INIT, EcuState.DEGRADED}  # never ACTIVE with the untrusted sensor


@pytest.mark.parametrize(("road", "speed"), [("fatigue", 25.0), ("cleats", 20.0)])
def test_no_false_alarm_for_the_thesis_network_on_its_own_roads_in_the_loop(road: str, speed: float) -> None:
    """The speed, input and agreement checks alone (the damper-policy check set aside: it holds this network
    under any law, the test below)."""
    states: list = []
    core = EcuCore(VirtualSensor.load(THESIS), "skyhook-linear")
    assert core.guard is not None and core.guard.policy_reason
    core.guard.policy_reason = ""
    _loop(core, road, speed, seconds=30.0, states=states)
    assert not any(f & Fault.VS_OUT_OF_DOMAIN for _, f in states)


def test_a_network_trained_on_the_passive_car_does_not_drive_a_law() -> None:
    """The thesis dataset is the passive car (training_policies ["passive"]): under a law its estimate is not
    trusted from the first cycle, and the car is the passive-equivalent car; the corpus sensor saw every policy."""
    from rig.comfort.runs import passive_equivalent, simulate

    for name in ("thesis-mlp", "mlp4/mlp4.onnx", "tdnn4/tdnn4.onnx"):
        assert TrainingDomain.from_metadata(VirtualSensor.load(MODELS_DIR / name).metadata).policies == {"passive"}
    shipped = TrainingDomain.from_metadata(VirtualSensor.load(SHIPPED_MODEL).metadata)
    assert shipped.policies is not None and {"passive", "law"} <= shipped.policies
    states: list = []
    held = _loop(EcuCore(VirtualSensor.load(THESIS), "skyhook-linear"), "cleats", 20.0, seconds=8.0, states=states)
    pe = simulate(passive_equivalent(), "cleats", 20.0, duration_s=8.0)
    assert np.max(np.abs(held["az_cog"] - pe["az_cog"])) <= 1e-12
    assert all(f & Fault.VS_OUT_OF_DOMAIN for s, f in states if s != EcuState.INIT)
    core = EcuCore(VirtualSensor.load(THESIS), "skyhook-linear")
    assert "damper policy 'law' not in the model's training data (passive)" in core.guard.policy_reason
    assert EcuCore(VirtualSensor.load(THESIS), "passive").guard.policy_reason == ""  # the passive law is its data
    from ecu.domain_guard import policy_warning

    assert "--no-guard" in policy_warning(VirtualSensor.load(THESIS).metadata, "groundhook")
    assert policy_warning(VirtualSensor.load(THESIS).metadata, "passive") is None
    assert policy_warning(VirtualSensor.load(SHIPPED_MODEL).metadata, "groundhook") is None
    meta = {"training_policies": '["passive", "law"]'}
    assert TrainingDomain.from_metadata(meta).policies == {"passive", "law"}
    assert TrainingDomain.from_metadata({}).policies is None  # a model that does not say: not checked


def test_the_domain_comes_from_the_metadata() -> None:
    d = TrainingDomain.from_metadata(VirtualSensor.load(THESIS).metadata)
    assert d.speed_mps == pytest.approx((10 / 3.6, 25 / 3.6)) and d.quantiles == {}
    meta = {"training_domain": '{"speed_mps": [1.0, 30.0], "input_quantiles": {"accel_z": [-2.0, 2.0]}}'}
    g = DomainGuard(TrainingDomain.from_metadata(meta), ("accel_z", "roll_rate"))
    wheels = [f"wheel_speed_{c}" for c in ("fl", "fr", "rl", "rr")]
    base = {"accel_z": 0.0, "roll_rate": 0.0, "pitch_rate": 0.0, **dict.fromkeys(wheels, 30.0)}
    assert g.check(base, np.zeros(4))
    for _ in range(4):  # a short excursion is debounced
        assert g.check(base | {"accel_z": 9.0}, np.zeros(4))
    assert not g.check(base | {"accel_z": 9.0}, np.zeros(4)) and "accel_z" in g.reason
    g.reset()
    assert not g.check(base | dict.fromkeys(wheels, 200.0), np.zeros(4))
    assert "speed" in g.reason


@pytest.mark.parametrize(("kmh", "inside"), [(5.0, False), (8.0, False), (9.0, True), (10.0, True), (25.0, True),
                                             (27.0, True), (28.0, False), (30.0, False)])
def test_the_speed_domain_is_the_training_speeds_and_little_more(kmh: float, inside: bool) -> None:
    """Trained at 10-25 km/h: 5 % and 0.3 m/s around them, 8.4-27.3 km/h (5 and 30 km/h harmed comfort)."""
    from ecu.calibration import EcuCalibration

    radius_m = EcuCalibration().wheel_rolling_radius_m
    g = DomainGuard(TrainingDomain((10 / 3.6, 25 / 3.6), {}), ("accel_z",))
    signals = {"accel_z": 0.0, "roll_rate": 0.0, "pitch_rate": 0.0,
               **{f"wheel_speed_{c}": kmh / 3.6 / radius_m for c in ("fl", "fr", "rl", "rr")}}
    assert g.check(signals, np.zeros(4)) is inside
    assert ("speed" in g.reason) is not inside


@pytest.mark.parametrize("sc", _set_scenarios("held-out"), ids=lambda sc: f"{sc.road.split(':')[0]}-{sc.speed_kmh:g}")
def test_no_false_alarm_for_the_shipped_sensor_on_any_held_out_scenario(sc) -> None:
    """The thesis set's twelve: tests/test_ecu_no_false_alarm.py (no fault bit at all there)."""
    from rig.comfort.tuned import load_tuned

    tuned = load_tuned()
    law = tuned.proposed_law("comfort")
    states: list = []
    _loop(EcuCore(VirtualSensor.load(SHIPPED_MODEL), law, tuned.params(law, "comfort")), sc.road, sc.speed_kmh,
          seconds=12.0, states=states)
    assert len(states) == 1199 and not any(f & Fault.VS_OUT_OF_DOMAIN for _, f in states)


def test_an_estimate_far_from_the_filter_trips_the_agreement_check() -> None:
    """A car at rest (the filter stays at 0): the default limit 0.3 m/s, or the model's own from its domain."""
    from ecu.domain_guard import GuardConfig

    cfg = GuardConfig()
    wheels = {f"wheel_speed_{c}": 10.0 for c in ("fl", "fr", "rl", "rr")}
    still = {"accel_z": 0.0, "roll_rate": 0.0, "pitch_rate": 0.0, **wheels}
    for own, level, trips in ((None, 0.25, False), (None, 0.35, True), (0.6, 0.5, False), (0.6, 0.7, True)):
        g = DomainGuard(TrainingDomain(None, {}, own), ("accel_z",), cfg)
        verdicts = [g.check(still, np.array([0.0, level, 0.0, 0.0])) for _ in range(cfg.window_cycles + 5)]
        assert all(verdicts[:cfg.window_cycles - 1])  # no verdict before the window is full
        assert (not verdicts[-1]) is trips
        if trips:
            assert "disagrees" in g.reason and "corner 1" in g.reason
    meta = {"training_domain": '{"speed_mps": [1.0, 30.0], "agreement_abs_limit_mps": 0.55}'}
    assert TrainingDomain.from_metadata(meta).agreement_abs_limit_mps == 0.55
    assert TrainingDomain.from_metadata(VirtualSensor.load(THESIS).metadata).agreement_abs_limit_mps is None


def test_the_windowed_sums_are_the_window_s_exact_sums() -> None:
    """The running sums of squares equal the last window's own sums (fsum) on every cycle, over several laps."""
    from ecu.domain_guard import GuardConfig

    cfg = GuardConfig()
    n = cfg.window_cycles
    rng = np.random.default_rng(3)
    wheels = {f"wheel_speed_{c}": 10.0 for c in ("fl", "fr", "rl", "rr")}
    g = DomainGuard(TrainingDomain(None, {}, 50.0), ("accel_z",), cfg)  # a limit never reached
    diffs, refs = [], []
    for k in range(int(3.5 * n)):
        signals = {"accel_z": float(rng.normal()), "roll_rate": float(rng.normal(0, 0.1)),
                   "pitch_rate": float(rng.normal(0, 0.1)), **wheels}
        est = rng.normal(0, 0.3, 4)
        assert g.check(signals, est)
        refs.append(np.array(g._ref[k % n]))
        diffs.append(est - refs[-1])
        last_d, last_r = np.array(diffs[-n:]), np.array(refs[-n:])
        for c in range(4):
            assert g._d2[c] == pytest.approx(math.fsum(last_d[:, c] ** 2), rel=1e-12, abs=1e-15)
            assert g._r2[c] == pytest.approx(math.fsum(last_r[:, c] ** 2), rel=1e-12, abs=1e-15)


def test_the_limit_is_the_largest_windowed_excess_times_the_margin() -> None:
    from rig.sensor.guard_limit import MARGIN, limit_from_excess, window_excess

    n = 400
    ref = np.zeros((n, 4))
    est = np.zeros((n, 4))
    est[100:150, 2] = 0.8  # one 50-cycle window fully 0.8 m/s off
    assert window_excess(est, ref, 50, 3.0) == pytest.approx(0.8)
    ref[:, 2] = 0.1  # the filter's own motion earns 3 x its RMS
    assert window_excess(est + ref, ref, 50, 3.0) == pytest.approx(0.8 - 0.3)
    assert limit_from_excess(0.1) == 0.3 and limit_from_excess(0.8) == pytest.approx(MARGIN * 0.8)
