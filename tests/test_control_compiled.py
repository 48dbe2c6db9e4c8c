"""Compiled runtime controller inside the compiled run loop (railflex.control.compiled_runtime)
against the Python controller path (Simulation(compiled_controller=False)): the same
floor accelerations, voltages and controller state to round-off."""

import numpy as np
import pytest

from railflex.control.design import lq_observer, luenberger_observer
from railflex.actuators.piezo import StackActuator, StackSensor, actuator_limits, elongation_row
from railflex.control.runtime import (
    RuntimeController,
    dead_fault,
    harmonic_fault,
    runtime_controller,
    step_fault,
    stuck_fault,
)
from railflex.control.statespace import modal_state_space
from railflex.errors import InputError
from railflex.mjcf.build import BuildOptions, build_vehicle
from railflex.mjcf.cli import seed_beam_body
from railflex.mjcf.parameters import beam_params
from railflex.mjcf.simulate import Simulation
from railflex.mjcf.track_input import KinematicTrack
from railflex.actuators.placement import choose_stack_segments
from railflex.control.design import modal_velocity_feedback
from railflex.control.statespace import compress_sensors
from railflex.control.zeroed import ZeroedController
from railflex.flexbody.arm_nodes import with_arm_nodes

DURATION = 1.5
TOL = 1e-9


def _vertical_modes(body, count):
    picked = []
    for k in np.argsort(body.frequencies_hz):
        shape = body.Phi[:, :, k]
        if body.kinds[k] == "eigen" and np.sum(shape[:, 2] ** 2) > 0.8 * np.sum(shape ** 2):
            picked.append(int(k))
        if len(picked) == count:
            return picked
    raise AssertionError("too few vertical bending modes")


@pytest.fixture(scope="module")
def rig():
    body = with_arm_nodes(seed_beam_body(n_modes=10, n_elements=20), (0.0, 0.0, -0.2))
    arm = body.node_set("arm_nodes")
    arm = [arm[i] for i in np.argsort(body.coords[body.node_index(arm), 0])]
    modes = _vertical_modes(body, 2)
    pairs = choose_stack_segments(body, arm, modes, 3)
    extra = choose_stack_segments(body, arm, modes, 2, exclude=pairs)
    acts = [StackActuator(f"a{i}", m, n) for i, (m, n) in enumerate(pairs)]
    sens = [StackSensor(f"s{i}", m, n) for i, (m, n) in enumerate(list(pairs) + list(extra))]
    plant = modal_state_space(body, acts, sens)
    plant_c, T = compress_sensors(plant, modes)
    fb = modal_velocity_feedback(plant_c, modes, damping=0.3)
    obs = {"luenberger": luenberger_observer(plant_c, modes, feedback=fb, speed=3.0),
           "lq": lq_observer(plant_c, modes)}
    vehicle = build_vehicle(beam_params(), body, options=BuildOptions(timestep=5e-4), actuators=acts, sensors=sens)
    s = np.linspace(-60.0, 60.0 + 30.0 * DURATION + 20.0, 3001)
    z = 4e-3 * np.sin(2 * np.pi * s / 23.0) + 2e-3 * np.sin(2 * np.pi * s / 4.1)
    track = KinematicTrack(speed=30.0, s=s, vertical=z)
    return dict(body=body, acts=acts, fb=fb, obs=obs, T=T, vehicle=vehicle, track=track)


def _zeroed(rig, inner, **kw):
    v = rig["vehicle"]
    q0 = v.qpos0[v.mode_qadr]
    return ZeroedController(inner, T=rig["T"], y0=v.sen_C @ q0, q0=q0, **kw)


def _pair(rig, make, duration=DURATION):
    """Run the same controller set-up through the Python and the compiled path."""
    out = []
    for compiled in (False, True):
        ctl = make()
        sim = Simulation(rig["vehicle"], compiled_controller=compiled)
        res = sim.run(duration, controller=ctl, track_input=rig["track"], record_every=2)
        out.append((res, ctl))
    return out


def _close(a, b, tol=TOL):
    scale = max(float(np.max(np.abs(a))), 1e-300)
    assert np.max(np.abs(np.asarray(b) - np.asarray(a))) <= tol * scale, (np.max(np.abs(b - a)), scale)


def _assert_same(pair, tol=TOL):
    (ra, ca), (rb, cb) = pair
    _close(ra.floor_acc, rb.floor_acc, tol)
    _close(ra.voltage, rb.voltage, tol)
    _close(ra.qpos, rb.qpos, tol)
    ia = getattr(ca, "inner", ca)
    ib = getattr(cb, "inner", cb)
    for name in ("x_bar", "x_hat", "x_hp", "u_prev", "u_cmd", "last_command"):
        _close(getattr(ia, name), getattr(ib, name), 1e-7)
    assert (ia.y_lp is None) == (ib.y_lp is None) and (ia.x_prev is None) == (ib.x_prev is None)
    return ra


def _inner(rig, observer="luenberger", **kw):
    mode = kw.pop("mode", "ZRmB")
    ob = rig["obs"][observer] if mode == "ZRmB" else None
    return runtime_controller(rig["body"], rig["fb"], ob, mode=mode, dt=1e-3, **kw)


@pytest.mark.parametrize("mode, observer", [("ZRoB", None), ("ZRmB", "luenberger"), ("ZRmB", "lq")])
def test_compiled_equals_python(rig, mode, observer):
    res = _assert_same(_pair(rig, lambda: _zeroed(rig, _inner(rig, observer, mode=mode))))
    assert np.max(np.abs(res.voltage)) > 10.0  # the controller acts


def test_scale_saturation_output_lowpass_and_reduced_c(rig):
    def make():
        inner = _inner(rig, "lq", saturation="scale", output_lowpass_hz=150.0, t_on=0.2, sensor_source="reduced_c")
        inner.K = inner.K * 30.0  # saturates
        return _zeroed(rig, inner)

    res = _assert_same(_pair(rig, make))
    lim = actuator_limits(rig["acts"])
    assert np.any(np.isclose(res.voltage, lim["voltage_max"], rtol=1e-3, atol=0) | np.isclose(res.voltage,
                  lim["voltage_min"], rtol=1e-3, atol=0) | (np.abs(res.voltage) > 0.5 * lim["voltage_max"]))
    assert np.all(res.voltage[res.time < 0.2] == 0.0)  # t_on


def test_stroke_limit(rig):
    body, acts = rig["body"], rig["acts"]
    lim = actuator_limits(acts)
    rows = np.array([elongation_row(body, a.node_m, a.node_n) for a in acts])

    def make():
        c = RuntimeController(rig["fb"], rig["obs"]["luenberger"], gains=lim["gain"], voltage_min=lim["voltage_min"],
                              voltage_max=lim["voltage_max"], stroke_rows=rows, max_stroke=np.full(len(acts), 2e-7),
                              mode="ZRmB", dt=1e-3)
        c.K = c.K * 10.0
        return _zeroed(rig, c)

    res = _assert_same(_pair(rig, make))
    beyond = np.abs(res.actuator_stroke) >= 2e-7
    assert beyond.mean() > 0.05 and np.any(res.voltage[beyond] == 0.0)  # the limit acts


def test_stroke_limit_gate_of_a_faulted_command(rig):
    """A step fault pushing the stacks beyond a small free stroke, with the output low-pass:
    the faulted commands' stroke-limit gate (railflex.control.runtime) acts, compiled = Python."""
    body, acts = rig["body"], rig["acts"]
    lim = actuator_limits(acts)
    rows = np.array([elongation_row(body, a.node_m, a.node_n) for a in acts])
    faults = (step_fault([1, -1, 1], force=2e3, t_start=0.2, t_end=0.8),)

    def make():
        c = RuntimeController(rig["fb"], rig["obs"]["luenberger"], gains=lim["gain"], voltage_min=lim["voltage_min"],
                              voltage_max=lim["voltage_max"], stroke_rows=rows, max_stroke=np.full(len(acts), 2e-7),
                              mode="ZRmB", dt=1e-3, output_lowpass_hz=25.0, faults=faults)
        return _zeroed(rig, c)

    res = _assert_same(_pair(rig, make))
    faulted = (res.time >= 0.21) & (res.time < 0.8)
    full = 2e3 / np.asarray(lim["gain"])
    ratio = np.abs(res.voltage[faulted]) / full
    assert ratio.min() < 0.9 and ratio.max() > 0.99  # cut and recovered, through the gate (no 0 V steps)
    assert np.all(ratio > 0.0)


def test_zeroed_basis_map_with_plant_stroke_rows(rig):
    """Non-identity basis (signed permutation of the non-design modes plus a small coupling)
    and the plant's own stroke rows (the stroke argument of the inner controller)."""
    body, acts, v = rig["body"], rig["acts"], rig["vehicle"]
    n = v.n_modes
    design = set(rig["fb"].modes)
    free = [k for k in range(n) if k not in design]
    P = np.eye(n)
    P[[free[-1], free[-2]]] = P[[free[-2], free[-1]]]
    P[free[0]] *= -1.0
    P += 1e-3 * np.random.default_rng(1).standard_normal((n, n))
    lim = actuator_limits(acts)
    rows = np.array([elongation_row(body, a.node_m, a.node_n) for a in acts])

    def make():
        inner = RuntimeController(rig["fb"], rig["obs"]["luenberger"], gains=lim["gain"],
                                  voltage_min=lim["voltage_min"], voltage_max=lim["voltage_max"], stroke_rows=rows @ P.T,
                                  max_stroke=np.full(len(acts), 3e-7), mode="ZRoB", dt=1e-3)
        return _zeroed(rig, inner, basis=P, stroke_rows=rows)

    _assert_same(_pair(rig, make))


def test_faults_and_noise(rig):
    n = len(rig["acts"])
    faults = (harmonic_fault([1, 0, 0], force=2e3, frequency_hz=7.0, t_start=0.3, t_end=0.9),
              step_fault([0, -1, 0], force=1e3, t_start=0.5, t_end=0.7),
              stuck_fault([0, 0, 1], t_start=0.4, t_end=1.1),
              stuck_fault([0, 1, 0], t_start=1.0, voltage=-50.0),
              dead_fault([1, 0, 0], t_start=1.2))
    assert all(len(f.signs) == n for f in faults)

    def make():
        return _zeroed(rig, _inner(rig, "lq", faults=faults, noise_std=3e-7, seed=5))

    pair = _pair(rig, make)
    _assert_same(pair)
    (_, ca), (_, cb) = pair
    assert ca.inner.rng.bit_generator.state == cb.inner.rng.bit_generator.state  # same draws consumed
    assert set(ca.inner.stuck_value) == set(cb.inner.stuck_value) == {2, 3}


def test_run_split_in_two_continues_seamlessly(rig):
    """A run continued with reset=False: compiled + compiled and compiled + Python == Python +
    Python. (The reference is split the same way: a continued run starts at MuJoCo's
    accumulated ``data.time``, and the piecewise-linear track's slope at a grid kink may then
    differ from the one-piece run's, a ~1e-3 effect unrelated to the controller.)"""
    v, trk = rig["vehicle"], rig["track"]

    def make():
        return _zeroed(rig, _inner(rig, "luenberger", noise_std=2e-7, seed=2))

    def split(first, second):
        ctl = make()
        sim = Simulation(v, compiled_controller=first)
        a = sim.run(0.7, controller=ctl, track_input=trk)
        sim.compiled_controller = second
        b = sim.run(DURATION - 0.7, controller=ctl, track_input=trk, reset=False)
        return {name: np.concatenate([getattr(a, name), getattr(b, name)]) for name in ("floor_acc", "voltage")}, ctl

    ref, c_ref = split(False, False)
    for first, second in ((True, True), (True, False)):
        out, ctl = split(first, second)
        for name in ("floor_acc", "voltage"):
            _close(ref[name], out[name])
        _close(c_ref.inner.x_bar, ctl.inner.x_bar, 1e-7)
        assert c_ref.inner.rng.bit_generator.state == ctl.inner.rng.bit_generator.state


def test_compiled_path_does_not_call_python(rig, monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("Python controller called")

    ctl = _zeroed(rig, _inner(rig))
    monkeypatch.setattr(RuntimeController, "__call__", boom)
    monkeypatch.setattr(ZeroedController, "__call__", boom)
    res = Simulation(rig["vehicle"]).run(0.05, controller=ctl, track_input=rig["track"])
    assert res.steps == 100


def test_size_mismatch_is_an_input_error(rig):
    v = rig["vehicle"]
    q0 = v.qpos0[v.mode_qadr]
    ctl = ZeroedController(_inner(rig), T=rig["T"], y0=v.sen_C @ q0, q0=q0[:-1])  # one modal coordinate short
    with pytest.raises(InputError, match="modal coordinates"):
        Simulation(v).run(0.01, controller=ctl, track_input=rig["track"])
