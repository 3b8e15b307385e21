"""Control laws against their equations, and the ECU cycle's fallbacks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ecu.body_velocity import HeaveState, corner_body_velocity, update_heave
from ecu.calibration import EcuCalibration
from ecu.controllers import ControlInputs, controller_names, make_controller
from ecu.core import CommandMode, EcuCore, EcuState, Fault
from ecu.errors import ControllerError

CAL = EcuCalibration()
vel = st.floats(-3, 3, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(vel, min_size=4, max_size=4), st.lists(vel, min_size=4, max_size=4))
def test_two_state_skyhook_is_eq_3_4_and_within_limits(zs, zu) -> None:
    zs, zu = np.array(zs), np.array(zu)
    out = make_controller("skyhook-2state")(ControlInputs(zs, zu, np.ones(4, dtype=bool)))
    expected = np.where(zs * (zs - zu) > 0, CAL.current_max_a, CAL.current_min_a)
    np.testing.assert_array_equal(out, expected)
    for name in controller_names():
        cur = make_controller(name)(ControlInputs(zs, zu, np.ones(4, dtype=bool)))
        assert np.all((cur >= CAL.current_min_a) & (cur <= CAL.current_max_a))


@settings(max_examples=200, deadline=None)
@given(st.lists(vel, min_size=4, max_size=4), st.lists(vel, min_size=4, max_size=4),
       st.lists(st.floats(-20, 20, allow_nan=False), min_size=4, max_size=4))
def test_every_law_only_dissipates_and_stays_in_range(zs, zu, acc) -> None:
    """Every law commands a damping the damper can give: currents within 0.3-1.6 A, coefficients in range."""
    from ecu.damper_calibration import DamperCalibration
    inputs = ControlInputs(np.array(zs), np.array(zu), np.ones(4, dtype=bool), np.array(acc), -np.array(acc))
    dmap = DamperCalibration()
    for name in controller_names():
        cur = make_controller(name)(inputs)
        assert np.all((cur >= CAL.current_min_a) & (cur <= CAL.current_max_a)), name
        coef = dmap.coefficient_at(cur)  # what the damper will do: a coefficient of its own range, never < 0
        (f_lo, f_hi), (r_lo, r_hi) = dmap.range_nspm
        assert np.all((coef[:2] >= f_lo - 1e-9) & (coef[:2] <= f_hi + 1e-9)), name
        assert np.all((coef[2:] >= r_lo - 1e-9) & (coef[2:] <= r_hi + 1e-9)), name


def test_linear_skyhook_at_alpha_one_is_the_two_state_law() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        inp = ControlInputs(rng.normal(size=4), rng.normal(size=4), np.ones(4, dtype=bool))
        np.testing.assert_allclose(make_controller("skyhook-linear", {"alpha": 1.0, "d_max": 6000.0})(inp),
                                   make_controller("skyhook-2state")(inp))


def test_linear_skyhook_matches_eq_3_5() -> None:
    zs, zu = np.array([0.2, 0.2, -0.3, 0.1]), np.array([0.1, 0.3, -0.1, 0.05])
    out = make_controller("skyhook-linear", {"alpha": 0.5, "d_min": 1000.0, "d_max": 6000.0})(
        ControlInputs(zs, zu, np.ones(4, dtype=bool)))
    from ecu.damper_calibration import DamperCalibration
    v = zs - zu
    desired = (0.5 * 6000 * v + 0.5 * 6000 * zs) / v  # FL: on, 9000 -> saturated 6000 (1.6 A)
    assert out[0] == pytest.approx(1.6)
    assert out[1] == pytest.approx(0.3)  # FR: zs (zs - zu) < 0 -> d_min
    rl = np.clip(desired[2], 1200.0, 7200.0)  # RL: on, rear scaled range
    assert out[2] == pytest.approx(DamperCalibration().current_for(np.array([0, 0, rl, 0]))[2])
    assert desired[3] == pytest.approx(9000.0) and out[3] == pytest.approx(1.6)


def test_invalid_estimate_falls_back_to_passive_equivalent_current() -> None:
    out = make_controller("skyhook-2state")(ControlInputs(np.ones(4), np.full(4, np.nan),
                                                          np.array([True, False, True, False])))
    assert out[1] == out[3] == CAL.failsafe_current_a


def test_unknown_controller_and_parameter() -> None:
    with pytest.raises(ControllerError, match="unknown controller 'sky'"):
        make_controller("sky")
    with pytest.raises(ControllerError, match="no parameter 'alpha'"):
        make_controller("passive", {"alpha": 1.0})


def test_leaky_integrator_integrates_and_forgets() -> None:
    s = HeaveState()
    for _ in range(10):
        s = update_heave(s, 1.0, CAL)
    lam = np.exp(-CAL.cycle_s / CAL.heave_leak_time_s)
    assert s.velocity_mps == pytest.approx(0.01 * (1 - lam**10) / (1 - lam), rel=1e-12)
    for _ in range(1000):  # 10 s of no acceleration: decays with tau = 2 s
        s = update_heave(s, 0.0, CAL)
    assert abs(s.velocity_mps) < 0.1 * np.exp(-10.0 / CAL.heave_leak_time_s) * 1.01


def test_dc_blocker_takes_a_bias_out_of_the_laws_heave_velocity() -> None:
    from dataclasses import replace

    from ecu.body_velocity import update_blocked_heave

    bias = 0.0196  # 2 mg
    plain, blocked, off = HeaveState(), HeaveState(), HeaveState()
    cal = replace(CAL, law_bias_time_s=2.0)
    for _ in range(3000):  # 30 s of a constant bias and no motion
        plain = update_heave(plain, bias, CAL)
        blocked = update_blocked_heave(blocked, bias, cal)
        off = update_blocked_heave(off, bias, CAL)
    assert off == plain  # law_bias_time_s 0: the plain leaky integrator
    lam, dt = np.exp(-CAL.cycle_s / CAL.heave_leak_time_s), CAL.cycle_s
    assert plain.velocity_mps == pytest.approx(bias * dt / (1 - lam), rel=1e-6)  # held at bias x ~2 s: 0.039 m/s
    assert abs(blocked.velocity_mps) < 1e-3 * plain.velocity_mps  # the blocker's offset has decayed
    # a 1.2 Hz body motion passes the blocker nearly untouched (gain and phase within a few per cent)
    t = np.arange(0, 30, dt)
    acc = np.cos(2 * np.pi * 1.2 * t)
    a, b = HeaveState(), HeaveState()
    va, vb = [], []
    for x in acc:
        a, b = update_heave(a, x, CAL), update_blocked_heave(b, x, cal)
        va.append(a.velocity_mps)
        vb.append(b.velocity_mps)
    va, vb = np.array(va[-500:]), np.array(vb[-500:])
    assert np.std(vb) == pytest.approx(np.std(va), rel=0.02) and np.corrcoef(va, vb)[0, 1] > 0.995
    for bad in (-1.0, 0.01, float("nan")):
        with pytest.raises(ControllerError, match="law_bias_time_s"):
            replace(CAL, law_bias_time_s=bad)


def test_corner_velocity_kinematics() -> None:
    v = corner_body_velocity(0.0, 0.1, 0.0, CAL)
    np.testing.assert_allclose(v, [0.081, -0.081, 0.081, -0.081])
    v = corner_body_velocity(0.0, 0.0, 0.1, CAL)  # nose down: front goes down
    assert v[0] < 0 < v[2]


def test_core_goes_failsafe_on_missing_input_and_active_when_complete() -> None:
    core = EcuCore(None, "passive")
    out = core.cycle({"accel_z": 0.1})
    assert out.mode == CommandMode.FAILSAFE and out.state == EcuState.INIT
    assert np.all(out.currents_a == CAL.failsafe_current_a) and out.faults & Fault.INPUT_TIMEOUT
    out = core.cycle({"accel_z": 0.1, "roll_rate": 0.0, "pitch_rate": 0.0})
    assert out.mode == CommandMode.CURRENT and out.state == EcuState.ACTIVE
    assert out.faults & Fault.MODEL_MISSING


def test_the_dc_blocker_keeps_its_bias_estimate_through_an_imu_dropout() -> None:
    """After a dropout the heave velocity restarts at zero, and the blocker's mean (the accelerometer's
    bias, which did not change) is kept: from zero it would pass the bias into the velocity again."""
    from dataclasses import replace

    from ecu.body_velocity import update_blocked_heave

    bias = 0.0196  # 2 mg
    core = EcuCore(None, "passive", cal=replace(CAL, law_bias_time_s=2.0))
    still = {"accel_z": bias, "roll_rate": 0.0, "pitch_rate": 0.0}
    for _ in range(3000):  # 30 s: the blocker has learnt the bias
        core.cycle(still)
    assert core.heave.accel_mean_mps2 == pytest.approx(bias, rel=1e-6) and abs(core.heave.velocity_mps) < 1e-5
    core.cycle({**still, "accel_z": None})
    assert core.heave.velocity_mps == 0.0 and core.heave.accel_mean_mps2 == pytest.approx(bias, rel=1e-6)
    after = []
    for _ in range(300):
        core.cycle(still)
        after.append(abs(core.heave.velocity_mps))
    cold = HeaveState()
    for _ in range(300):  # what a blocker restarted from a zero mean does in the same 3 s
        cold = update_blocked_heave(cold, bias, core.cal)
    assert max(after) < 1e-5 < 1e-2 < cold.velocity_mps


def test_core_rate_limits_the_current() -> None:
    core = EcuCore(None, "passive", oracle=True)
    core.controller = make_controller("skyhook-2state")
    sig = {"accel_z": 0.0, "roll_rate": 0.0, "pitch_rate": 0.0, "zu_dot_fl": -1.0, "zu_dot_fr": -1.0,
           "zu_dot_rl": -1.0, "zu_dot_rr": -1.0}
    steps = []
    for _ in range(4):
        sig["accel_z"] = 5.0  # the body rises: zs_dot (zs_dot - zu_dot) > 0 -> hardest
        steps.append(core.cycle(sig).currents_a[0])
    limit = CAL.current_rate_limit_a_per_s * CAL.cycle_s
    assert steps[0] == pytest.approx(CAL.failsafe_current_a + limit)
    assert steps[-1] == pytest.approx(CAL.current_max_a)
    assert np.all(np.diff(steps) <= limit + 1e-12)


def test_one_default_controller_for_every_command_marked_in_the_list() -> None:
    import subprocess
    import sys

    from ecu.controllers import DEFAULT_CONTROLLER

    def help_text(*cmd: str) -> str:  # the --help output, its line wrapping undone
        out = subprocess.run([sys.executable, "-m", *cmd, "--help"], capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        return " ".join(out.stdout.split())

    for cmd in (("ecu", "run"), ("rig", "run"), ("rig", "up"), ("rig", "campaign")):
        assert f"law (default {DEFAULT_CONTROLLER}" in help_text(*cmd), cmd
    listing = subprocess.run([sys.executable, "-m", "ecu", "controllers"], capture_output=True, text=True,
                             timeout=120).stdout.splitlines()
    assert [ln.split()[0] for ln in listing if "(default)" in ln] == [DEFAULT_CONTROLLER]


def test_a_written_controller_file_reads_back_as_the_same_setting(tmp_path) -> None:
    """write_controller_toml is load_controller_params' inverse, and what it writes passes the same checks."""
    from ecu.controllers import load_controller_params, write_controller_toml

    setting = {"crossover_hz": 4.25, "d_min": 1000.0, "d_max": 3187.5}
    path = write_controller_toml(tmp_path / "law.toml", setting)
    assert load_controller_params(path, "mixed-sh-add") == setting
    write_controller_toml(tmp_path / "bad.toml", {"d_min": 5000.0, "d_max": 1000.0})
    with pytest.raises(ControllerError, match=r"bad\.toml"):
        load_controller_params(str(tmp_path / "bad.toml"), "skyhook-2state")


def test_the_scalar_damper_map_is_np_interp_to_the_bit() -> None:
    """The ECU maps coefficients to currents on Python floats (ecu.damper_calibration.interp_scalar):
    the same doubles as np.interp, at random points, at every breakpoint, outside the table and for NaN."""
    from ecu.damper_calibration import CAL_CURRENTS_A, CAL_FRONT_NSPM, CAL_REAR_NSPM, DamperCalibration, interp_scalar

    rng = np.random.default_rng(0)
    xs = np.concatenate([rng.uniform(0.0, 8000.0, 20000), CAL_FRONT_NSPM, CAL_REAR_NSPM,
                         np.nextafter(CAL_FRONT_NSPM, 0.0), [np.nan, -1.0, 1e9, 0.0]])
    for table in (CAL_FRONT_NSPM, CAL_REAR_NSPM):
        ref = np.interp(xs, table, CAL_CURRENTS_A)
        got = np.array([interp_scalar(float(x), table, CAL_CURRENTS_A) for x in xs])
        np.testing.assert_array_equal(got, ref)
    cal = DamperCalibration()
    # a law's currents: the same as the map then the clamp done with arrays
    zs, zu = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4)
    out = make_controller("skyhook-linear", {"alpha": 0.5})(ControlInputs(zs, zu, np.array([True, True, False, True])))
    from ecu.controllers import skyhook_linear
    coefs = skyhook_linear(ControlInputs(zs, zu, np.ones(4, bool)), {"alpha": 0.5, "d_min": 1000.0, "d_max": 3000.0,
                                                                      "rear_scale": 1.2})
    ref = np.clip(np.where([True, True, False, True], cal.current_for(coefs), CAL.failsafe_current_a),
                  CAL.current_min_a, CAL.current_max_a)
    np.testing.assert_array_equal(out, ref)


def _array_laws() -> dict:
    """The laws as array formulas (each law's docstring): the float versions must give the same doubles."""
    def axle(p, key):
        return p[key] * np.array([1.0, 1.0, p["rear_scale"], p["rear_scale"]])

    def sh(i, p):
        return np.where(i.zs_dot * (i.zs_dot - i.zu_dot) > 0.0, axle(p, "d_max"), axle(p, "d_min"))

    def gh(i, p):
        return np.where(-i.zu_dot * (i.zs_dot - i.zu_dot) > 0.0, axle(p, "d_max"), axle(p, "d_min"))

    def linear(i, p):
        v = i.zs_dot - i.zu_dot
        safe = np.where(np.abs(v) > 1e-9, v, 1e-9)
        d = (p["alpha"] * axle(p, "d_max") * v + (1.0 - p["alpha"]) * axle(p, "d_max") * i.zs_dot) / safe
        return np.where(i.zs_dot * v > 0.0, np.clip(d, axle(p, "d_min"), axle(p, "d_max")), axle(p, "d_min"))

    def add(i, p):
        return np.where(i.zs_ddot * (i.zs_ddot - i.zu_ddot) > 0.0, axle(p, "d_max"), axle(p, "d_min"))

    def mixed(i, p):
        a = 1.0 / (2.0 * np.pi * p["crossover_hz"])
        v = i.zs_dot - i.zu_dot
        on = np.where(i.zs_dot**2 - (a * i.zs_ddot) ** 2 <= 0.0, i.zs_ddot * v > 0.0, i.zs_dot * v > 0.0)
        return np.where(on, axle(p, "d_max"), axle(p, "d_min"))

    return {"skyhook-2state": sh, "groundhook": gh, "skyhook-linear": linear, "add": add, "mixed-sh-add": mixed,
            "hybrid": lambda i, p: p["alpha"] * sh(i, p) + (1.0 - p["alpha"]) * gh(i, p)}


def test_every_law_gives_its_array_formula_s_doubles() -> None:
    """Including NaN inputs, zero relative velocity and a law's own parameters other than the defaults."""
    from ecu.controllers import _LAWS

    rng = np.random.default_rng(11)
    laws = _array_laws()
    assert set(laws) == set(controller_names()) - {"passive"}
    for k in range(400):
        zs, zu, za, ua = (rng.normal(0, 0.3, 4) for _ in range(4))
        if k % 5 == 0:
            zu[rng.integers(4)] = np.nan
        if k % 7 == 0:
            zu[1] = zs[1]  # v_rel exactly 0
        inputs = ControlInputs(zs, zu, np.ones(4, dtype=bool), za * 20, ua * 20)
        for name, ref in laws.items():
            fn, params, _ = _LAWS[name]
            params = {**params, "d_min": float(rng.uniform(500, 2000)), "d_max": float(rng.uniform(2000, 7000))}
            if "alpha" in params:
                params["alpha"] = float(rng.uniform(0, 1))
            got = np.asarray(fn(inputs, params), dtype=np.float64)
            np.testing.assert_array_equal(got, ref(inputs, params), err_msg=name)
