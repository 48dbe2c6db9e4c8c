"""``metro-curve`` (seed 10.3.2.2) smoke run on the wheel-rail contact: load path, Y/Q, fault."""

import numpy as np
import pytest

from railflex.scenarios.metro_curve import twisting_signs
from railflex.scenarios.runner import run_scenario

SMOKE = ["duration=2.5", "settle=1.5", "cases=regular,fault1", "variants=uncontrolled", "level=none"]


@pytest.fixture(scope="module")
def curve():
    result, _ = run_scenario("metro-curve", overrides=SMOKE)
    return result


def test_wheel_loads_carry_the_vehicle(curve):
    """On perfect track the eight wheel loads Q add up to the vehicle's weight (sum of the
    MuJoCo body masses x g), and on the straight Y/Q stays far below the Nadal limit."""
    case = curve.metrics["cases"]["regular"]
    assert case["mean_wheel_load_sum_n"]["uncontrolled"] == pytest.approx(case["vehicle_weight_n"], rel=0.02)
    yq = case["variants"]["uncontrolled"]["y_over_q_max"]
    assert set(yq) == {"wheelset1_left", "wheelset1_right", "wheelset3_left", "wheelset3_right"}
    assert max(yq.values()) < 0.3 * case["nadal_limit"]
    assert case["variants"]["uncontrolled"]["wheel_lift_s"] == {name: 0.0 for name in yq}  # no wheel lifts
    assert "Wheels lifted" not in curve.notes


def test_fault1_drives_the_actuators_at_10_hz(curve):
    s = curve.run("fault1", "uncontrolled").series
    f = s["actuator/a1/force"]
    t = s.axis
    # the harmonic's largest sample (+-F_max sin(2 pi 10 t) at the recorded times)
    assert np.abs(f).max() == pytest.approx(25e3 * np.abs(np.sin(2 * np.pi * 10.0 * t)).max(), rel=1e-6)
    spectrum = np.abs(np.fft.rfft(f * np.hanning(f.size)))
    assert np.fft.rfftfreq(f.size, t[1] - t[0])[np.argmax(spectrum)] == pytest.approx(10.0, abs=0.5)
    regular = curve.run("regular", "uncontrolled").series


    def at_10_hz(series):  # amplitude of the 10 Hz line of the outer floor point (1 s, whole periods)
        a = series["floor/bogie1_left/acc_z"][series.axis > 1.5]
        freq = np.fft.rfftfreq(a.size, t[1] - t[0])
        return np.abs(np.fft.rfft(a - a.mean()))[np.argmin(np.abs(freq - 10.0))]

    assert at_10_hz(s) > 3.0 * at_10_hz(regular)  # seed: large vertical accelerations under fault 1


def test_twisting_signs_are_antisymmetric():
    from railflex.scenarios.metro_common import MetroControlConfig, build_design

    signs = np.array(twisting_signs(build_design(MetroControlConfig())))
    assert signs.size == 12 and signs.sum() == 0 and set(signs) == {-1.0, 1.0}


def test_friction_sets_the_contact_and_the_nadal_limit():
    """``friction`` is the contact's friction coefficient as well as the Nadal limit's (one value)."""
    from railflex.scenarios.metro_curve import contact_element
    from railflex.scenarios.metro_common import build_design
    from railflex.scenarios.runner import resolve_config

    cfg = resolve_config("metro-curve", overrides=("friction=0.2",))
    element = contact_element(cfg, build_design(cfg.control).vehicle_params)
    assert element.settings.friction == 0.2
    assert element._sett[0] == 0.2


@pytest.mark.parametrize("overrides, variant", [((), "uncontrolled"), (("timestep=0.00025",), "uncontrolled"),
                                               (("control.method=lqr",), "observer")],
                         ids=["shipped", "0.25ms", "lqg"])
def test_fault2_step_leaves_the_floor_accelerations_physical(overrides, variant):
    """Fault 2's 25 kN step (here at t = 3 s) at the shipped step, every step recorded: the car
    body's response to it dies out (largest floor acceleration 0.3-0.4 s after the step at
    most 5 m/s^2, measured 1.9, the level before the step 2.1) and the faulted stacks hold their
    voltage (no stroke-limit chatter: within 0.1 % after 0.1 s).

    At 0.5 ms (the step shipped before) and at 0.25 ms the same step sets off a limit cycle:
    the car body's 420-430 Hz modes overshoot the stacks' free stroke, the stroke limit cuts the
    faulted voltages to 0 V and back every controller period, and the floor rang at 500-1200
    m/s^2 for the rest of the run (the output rate's decimation hid most of it) -- until the
    faulted commands' stroke limit became a gate behind the output low-pass
    (railflex.control.runtime); the test at 0.25 ms checks that. The LQG controller (dynamic
    output feedback, no output low-pass) rang at 1200 m/s^2 after the step even at 1 ms with the
    plain cut; its commands now pass the same gate."""
    from railflex.scenarios import metro_common, metro_curve
    from railflex.scenarios.runner import resolve_config

    cfg = resolve_config("metro-curve", overrides=("fault2_time_s=3.0",) + overrides)
    design = metro_common.build_design(cfg.control)
    vehicle, sim, _ = metro_curve.rolling_simulation(cfg, design)
    ctl = metro_curve.make_controller(cfg, design, variant, "fault2", vehicle)
    res = sim.run(3.4, controller=ctl, record_every=1)
    acc = np.abs(res.floor_acc).max(axis=tuple(range(1, res.floor_acc.ndim)))
    before = acc[(res.time > 2.9) & (res.time < 3.0)].max()
    late = acc[res.time >= 3.3].max()
    assert acc[(res.time >= 3.0) & (res.time < 3.05)].max() > 10.0  # the step does shake the car body
    assert late < 5.0 and late < 2.0 * before, (late, before)
    held = res.voltage[res.time >= 3.1]  # a stroke-limit cut recovers smoothly (the gate of the faulted commands)
    assert np.all(np.abs(held - held[-1]) <= 1e-3 * np.abs(held[-1])) and np.abs(held[-1]).min() > 980.0


def test_track_option_names_the_bad_value():
    from railflex.errors import ConfigError
    from railflex.scenarios.runner import resolve_config

    with pytest.raises(ConfigError, match="track: expected one of"):
        resolve_config("metro-curve", overrides=["track=elastic"])
    assert resolve_config("metro-curve", overrides=["track=rigid"]).track == "rigid"
