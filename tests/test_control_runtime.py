"""Runtime controller: discrete vs continuous loop, ZRoB == ZRmB with an exact observer,
saturation, stroke limit, filters, faults, noise."""

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla

from railflex.constants import STROKE_GATE_HZ
from railflex.errors import InputError
from railflex.control.beams import clamped_beam_body
from railflex.control.design import lq_observer, lqr_feedback, luenberger_observer, place_damping
from railflex.actuators.piezo import PatchActuator, PatchSensor, PiezoPatch, StackActuator, StackSensor, elongation_row
from railflex.control.robustness import feedback_on_plant
from railflex.control.runtime import (
    dead_fault,
    harmonic_fault,
    runtime_controller,
    step_fault,
    stuck_fault,
)
from railflex.control.simulate import simulate
from railflex.control.statespace import modal_state_space

PATCH = PiezoPatch(beam_height=0.00493)
BEAM = dict(length=0.7, height=0.00493, width=0.1)  # a 0.7 m strip, VB1 8.41 Hz


def _cantilever(modes=(0, 1, 2)):
    body = clamped_beam_body(n_modes=6, **BEAM)
    acts = [PatchActuator(f"a{i}", *n, patch=PATCH) for i, n in enumerate([(2, 6), (12, 16), (24, 28)])]
    sens = [PatchSensor(f"s{i}", *n, patch=PATCH) for i, n in enumerate([(4, 8), (16, 20), (30, 34)])]
    return body, modal_state_space(body, acts, sens, modes=list(modes))


@pytest.fixture(scope="module")
def lqr_design():
    body, m = _cantilever()
    fb = lqr_feedback(m, [0, 1, 2], target_damping=0.3)
    return body, m, fb, luenberger_observer(m, feedback=fb, speed=3.0)


def _stack_body():
    """Clamped beam with stacks 10 mm above the neutral axis: u_x = z0 theta_y."""
    body = clamped_beam_body(n_modes=3, **BEAM)
    Phi = body.Phi.copy()
    Phi[:, 0, :] = 0.01 * body.Psi[:, 1, :]
    coords = body.coords.copy()
    coords[:, 2] = 0.01
    return replace(body, Phi=Phi, coords=coords)


def _stack_rig():
    """(body, actuators, damping feedback) of two stacks on :func:`_stack_body`, each with a
    collocated elongation sensor (pole placement on the first two modes)."""
    body = _stack_body()
    acts = [StackActuator("s1", 5, 15), StackActuator("s2", 20, 30)]
    sens = [StackSensor("g1", 5, 15, output="elongation"), StackSensor("g2", 20, 30, output="elongation")]
    return body, acts, place_damping(modal_state_space(body, acts, sens), [0, 1])


def _tip(body, X):
    r = X.shape[1] // 2
    return X[:, :r] @ body.Phi[-1, 2, :r]


@pytest.mark.parametrize("design_modes, dt, tol", [([0], 1e-3, 0.02), ([0, 1], 2e-4, 0.03)])
def test_discrete_loop_reproduces_continuous_design(design_modes, dt, tol):
    """ZOH controller at 1/dt vs the continuous closed loop expm((A - B K) t) x0: tip
    deflection within ``tol`` of its peak (1 kHz for the 8.4 Hz mode, 5 kHz with 53 Hz)."""
    body, m = _cantilever()
    fb = place_damping(m, design_modes, damping=0.3)
    ctl = runtime_controller(body, fb, mode="ZRoB", dt=dt, lowpass_hz=None, highpass_hz=None)
    x0 = np.zeros(6)
    x0[0], x0[1] = 1e-6, 1e-7
    out = simulate(m, ctl, t_end=0.6, x0=x0, substeps=4)
    Acl = m.A - m.B @ feedback_on_plant(m, fb)
    step = sla.expm(Acl * ctl.dt)
    Xc = np.zeros_like(out["x"])
    Xc[0] = x0
    for k in range(1, Xc.shape[0]):
        Xc[k] = step @ Xc[k - 1]
    assert np.abs(out["u"]).max() < 200.0  # linear range
    err = np.abs(_tip(body, out["x"]) - _tip(body, Xc)).max() / np.abs(_tip(body, Xc)).max()
    assert err < tol


@pytest.mark.parametrize("observer_kind", ["luenberger", "lq"])
def test_zrob_equals_zrmb_with_exact_observer(lqr_design, observer_kind):
    body, m, fb, ob = lqr_design
    if observer_kind == "lq":
        ob = lq_observer(m, [0, 1, 2])
    x0 = np.array([2e-6, -1e-7, 3e-8, 0.0, 1e-5, 0.0])
    load = lambda t: np.zeros(0)
    kw = dict(lowpass_hz=None, highpass_hz=None)
    a = simulate(m, runtime_controller(body, fb, ob, mode="ZRoB", **kw), t_end=0.3, x0=x0, load=load)
    b = simulate(m, runtime_controller(body, fb, ob, mode="ZRmB", **kw), t_end=0.3, x0=x0, controller_x0=x0)
    assert np.abs(a["u"]).max() > 1.0
    np.testing.assert_allclose(b["u"], a["u"], rtol=0, atol=1e-9 * np.abs(a["u"]).max())
    # wrong initial estimate: the discrete observer error dies out at the designed rate
    c = simulate(m, runtime_controller(body, fb, ob, mode="ZRmB", t_on=np.inf, **kw), t_end=0.4, x0=x0)
    ctl = runtime_controller(body, fb, ob, mode="ZRmB", t_on=np.inf, **kw)
    ctl.reset()
    err0 = np.linalg.norm(x0)
    slow = np.max(ob.poles.real)
    for k, t in enumerate(c["t"]):
        ctl(t, c["y"][k], c["x"][k, :3], c["x"][k, 3:])
    err = np.linalg.norm(ctl.x_hat - c["x"][-1])
    assert err < 50 * err0 * np.exp(slow * c["t"][-1])


def test_voltage_saturation_never_exceeded(lqr_design):
    body, m, fb, ob = lqr_design
    ctl = runtime_controller(body, fb, ob, noise_std=1e-6, seed=4)
    out = simulate(m, ctl, t_end=0.5, x0=np.array([1e-3, 1e-4, 0, 0, 0, 0]))
    assert np.all(out["u"] <= 200.0) and np.all(out["u"] >= -200.0)
    assert np.isclose(np.abs(out["u"]).max(), 200.0)  # the limit was reached


def test_stroke_limit_blocks_further_extension():
    body, acts, fb = _stack_rig()
    ctl = runtime_controller(body, fb, mode="ZRoB", lowpass_hz=None, highpass_hz=None)
    g = elongation_row(body, 5, 15)
    q = 2.0 * acts[0].max_stroke * g / (g @ g)  # s1 elongated by twice its free stroke
    u_free = -fb.K @ np.concatenate([q[:2], np.zeros(2)])
    u = ctl(0.0, None, q, np.zeros(3))
    assert u_free[0] != 0
    expected0 = 0.0 if np.sign(u_free[0]) == 1 else np.clip(u_free[0], -1000, 1000)
    assert u[0] == pytest.approx(expected0)
    assert acts[0].max_force == pytest.approx(acts[0].force_per_volt * 1000.0)


def test_highpass_removes_static_deflection():
    body, m = _cantilever()
    fb = place_damping(m, [0])
    ctl = runtime_controller(body, fb, mode="ZRoB", lowpass_hz=None, highpass_hz=1.675)
    q = np.zeros(6)
    q[0] = 1e-7  # constant (static) deflection
    u = np.array([ctl(k * 1e-3, None, q, np.zeros(6))[0] for k in range(400)])
    u_first = -fb.K[0, 0] * q[0]
    assert u[0] == pytest.approx(0.0, abs=1e-12 + 1e-9 * abs(u_first))  # starts from rest: no static jump
    ctl2 = runtime_controller(body, fb, mode="ZRoB", lowpass_hz=None, highpass_hz=1.675)
    q_step = [np.zeros(6)] + [q] * 399
    u2 = np.array([ctl2(k * 1e-3, None, q_step[k], np.zeros(6))[0] for k in range(400)])
    # first-order high-pass step response: exp(-2 pi fc t)
    t = np.arange(400) * 1e-3
    ratio = u2[200] / u2[1]
    assert ratio == pytest.approx(np.exp(-2 * np.pi * 1.675 * (t[200] - t[1])), rel=1e-3)


def test_faults_produce_commanded_forces():
    body = _stack_body()
    acts = [StackActuator(f"s{i}", 2 + 8 * i, 8 + 8 * i) for i in range(4)]
    sens = [StackSensor(f"g{i}", 2 + 8 * i, 8 + 8 * i) for i in range(4)]
    m = modal_state_space(body, acts, sens)
    fb = place_damping(m, [0])
    signs = (1, -1, -1, 1)  # twisting pattern
    kw = dict(mode="ZRoB", lowpass_hz=None, highpass_hz=None)
    q = np.array([1e-5, 0, 0])
    fmax = 25e3
    harm = runtime_controller(body, fb, faults=[harmonic_fault(signs, force=fmax, frequency_hz=10.0, t_start=0.1)], **kw)
    for t in (0.1, 0.1125, 0.13, 0.2371):
        harm(t, None, q, np.zeros(3))
        np.testing.assert_allclose(harm.forces, np.array(signs) * fmax * np.sin(2 * np.pi * 10.0 * (t - 0.1)), atol=1e-6)
    harm(0.05, None, q, np.zeros(3))  # before the fault: control
    np.testing.assert_allclose(harm.u_prev, np.clip(-fb.K @ np.array([q[0], 0.0]), -1000, 1000))
    step = runtime_controller(body, fb, faults=[step_fault((0, 1, 0, -1), force=fmax, t_start=8.89)], **kw)
    step(8.0, None, q, np.zeros(3))
    before = step.u_prev.copy()
    step(8.89, None, q, np.zeros(3))
    np.testing.assert_allclose(step.forces[[1, 3]], [fmax, -fmax])
    np.testing.assert_allclose(step.u_prev[[0, 2]], before[[0, 2]])  # the others keep control
    stuck = runtime_controller(body, fb, faults=[stuck_fault((1, 0, 0, 0), t_start=0.5)], **kw)
    stuck(0.499, None, q, np.zeros(3))
    held = stuck.u_prev[0]
    stuck(0.6, None, 3 * q, np.zeros(3))
    assert stuck.u_prev[0] == held and stuck.u_prev[1] != 0 or held != 0
    dead = runtime_controller(body, fb, faults=[dead_fault((0, 0, 1, 0), t_start=0.0)], **kw)
    dead(0.1, None, q, np.zeros(3))
    assert dead.u_prev[2] == 0.0


def test_noise_is_seeded():
    body, m = _cantilever()
    fb = place_damping(m, [0, 1, 2])
    ob = luenberger_observer(m, feedback=fb)
    runs = []
    for seed in (1, 1, 2):
        ctl = runtime_controller(body, fb, ob, noise_std=1e-6, seed=seed)
        runs.append(simulate(m, ctl, t_end=0.05)["u"])
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.abs(runs[0] - runs[2]).max() > 0


@pytest.mark.benchmark
def test_runtime_call_cost(benchmark):
    body, m = _cantilever()
    fb = place_damping(m, [0, 1, 2])
    ob = luenberger_observer(m, feedback=fb)
    ctl = runtime_controller(body, fb, ob)
    y, q = np.zeros(3), np.zeros(6)
    benchmark(ctl, 0.0, y, q, q)


def test_scaled_saturation_keeps_the_command_direction(lqr_design):
    """saturation="scale": a command beyond the limits is scaled as a whole, so it stays
    parallel to the linear law -K x (ZRoB, no filters: x is the true state) and its
    largest entry sits at the limit; "clip" changes the direction."""
    body, m, fb, _ = lqr_design
    kw = dict(mode="ZRoB", lowpass_hz=None, highpass_hz=None)
    q = np.zeros(body.n_modes)
    qd = np.zeros(body.n_modes)
    q[list(fb.modes)] = [2e-3, -1e-3, 5e-4]
    qd[list(fb.modes)] = [0.3, 0.5, -0.2]
    linear = -fb.K @ np.concatenate([q[list(fb.modes)], qd[list(fb.modes)]])
    assert np.abs(linear).max() > 400.0  # well beyond the 200 V limit
    scaled = runtime_controller(body, fb, None, saturation="scale", **kw)(0.0, None, q, qd)
    clipped = runtime_controller(body, fb, None, **kw)(0.0, None, q, qd)
    np.testing.assert_allclose(scaled, linear * (200.0 / np.abs(linear).max()), rtol=1e-12)
    cos = clipped @ linear / np.linalg.norm(clipped) / np.linalg.norm(linear)
    assert cos < 0.999
    with pytest.raises(ValueError, match="saturation"):
        runtime_controller(body, fb, None, saturation="soft", **kw)


def test_output_lowpass_is_the_first_order_step_response(lqr_design):
    """A constant linear command u0 (inside the limits) through the command low-pass reaches
    ``u0 (1 - a^n)`` after n calls, a = exp(-2 pi f_c dt) (matched pole)."""
    body, m, fb, _ = lqr_design
    ctl = runtime_controller(body, fb, None, mode="ZRoB", lowpass_hz=None, highpass_hz=None, output_lowpass_hz=20.0)
    q = np.zeros(body.n_modes)
    qd = np.zeros(body.n_modes)
    qd[list(fb.modes)] = [0.002, -0.002, 0.001]
    u0 = -fb.K @ np.concatenate([q[list(fb.modes)], qd[list(fb.modes)]])
    assert 0 < np.abs(u0).max() < 200.0
    a = np.exp(-2 * np.pi * 20.0 * ctl.dt)
    for n in range(1, 31):
        u = ctl(n * ctl.dt, None, q, qd)
    np.testing.assert_allclose(u, u0 * (1 - a**30), rtol=1e-12)


def test_stroke_limit_cut_decays_through_output_lowpass():
    """With an output low-pass, a stack reaching its free stroke gets its command cut ahead
    of the low-pass: the voltage decays by the low-pass factor per period instead of
    stepping to 0 V. The step (e.g. 630 V -> 0 in one 1 ms period on carbody-alone) rang
    the stacks' own 420-476 Hz frequency response modes, whose stroke then crossed the limit
    every other period: a 500 Hz relay limit cycle that diverged the 600 s ZRmB run at 136 s."""
    body, acts, fb = _stack_rig()
    ctl = runtime_controller(body, fb, mode="ZRoB", lowpass_hz=None, highpass_hz=None, output_lowpass_hz=25.0)
    g = elongation_row(body, 5, 15)
    unit = g / (g @ g)
    inside = 0.5 * acts[0].max_stroke * unit
    beyond = 1.1 * acts[0].max_stroke * unit
    d = -fb.K[0, 2:]  # modal velocities giving s1 an outward (positive) command
    u_q = min(-fb.K[0, :2] @ inside[:2], -fb.K[0, :2] @ beyond[:2])
    qd = np.zeros(3)
    qd[:2] = (500.0 - u_q) / (d @ d) * d
    for k in range(200):  # the low-pass settles on the command, s1 inside its stroke
        u_in = ctl(k * 1e-3, None, inside, qd)
    assert u_in[0] > 1.0 and g @ beyond > 0
    u_cut = ctl(0.2, None, beyond, qd)
    a = np.exp(-2 * np.pi * 25.0 * 1e-3)
    assert u_cut[0] == pytest.approx(a * u_in[0], rel=1e-9)  # decays, no step to 0 V
    for k in range(1, 200):
        u_cut = ctl(0.2 + k * 1e-3, None, beyond, qd)
    assert 0.0 <= u_cut[0] < 1e-6 * u_in[0]  # and stays cut while beyond the stroke


def test_faulted_command_stroke_limit_is_a_gate_behind_the_output_lowpass():
    """A faulted command bypasses the output low-pass (a step fault is a step), and its stroke
    limit scales it by a gate that follows the cut through the same low-pass: beyond the free
    stroke the voltage falls by the low-pass factor per period, back inside it recovers the
    same way. A cut straight to 0 V set off a relay limit cycle on the car body's 420 Hz modes
    after metro-curve's fault 2 at 0.5 and 0.25 ms."""
    body, acts, fb = _stack_rig()
    ctl = runtime_controller(body, fb, mode="ZRoB", lowpass_hz=None, highpass_hz=None, output_lowpass_hz=25.0,
                             faults=(step_fault([1, 0], force=1e3, t_start=0.0),))
    g = elongation_row(body, 5, 15)
    unit = g / (g @ g)
    inside = 0.5 * acts[0].max_stroke * unit
    beyond = 1.1 * acts[0].max_stroke * unit
    zero = np.zeros(3)
    full = ctl(0.0, None, inside, zero)[0]
    assert full == pytest.approx(1e3 / ctl.gains[0], rel=1e-12) and g @ beyond > 0
    a = np.exp(-2 * np.pi * 25.0 * 1e-3)
    u = [ctl((1 + k) * 1e-3, None, beyond, zero)[0] for k in range(3)]
    np.testing.assert_allclose(u, full * a ** np.arange(1, 4), rtol=1e-12)  # decays, no step to 0 V
    back = [ctl((4 + k) * 1e-3, None, inside, zero)[0] for k in range(2)]
    g3 = a ** 3
    np.testing.assert_allclose(back, full * np.array([a * g3 + 1 - a, a * (a * g3 + 1 - a) + 1 - a]), rtol=1e-12)


def test_stroke_limit_without_output_lowpass_is_a_gate():
    """Without an output low-pass the stroke limit scales the command by a gate with the corner
    railflex.constants.STROKE_GATE_HZ: beyond the free stroke and pushing further the voltage
    falls by that factor per period (no step to 0 V); pulling back is not limited."""
    body, acts, fb = _stack_rig()
    ctl = runtime_controller(body, fb, mode="ZRoB", lowpass_hz=None, highpass_hz=None)
    g = elongation_row(body, 5, 15)
    beyond = 1.1 * acts[0].max_stroke * g / (g @ g)
    d = -fb.K[0, 2:]  # modal velocities giving s1 an outward (positive) command of 500 V
    qd = np.zeros(3)
    qd[:2] = (500.0 + fb.K[0, :2] @ beyond[:2]) / (d @ d) * d
    cmd = -fb.K @ np.concatenate([beyond[:2], qd[:2]])
    assert cmd[0] == pytest.approx(500.0) and g @ beyond > 0
    a = np.exp(-2 * np.pi * STROKE_GATE_HZ * 1e-3)
    u = [ctl(k * 1e-3, None, beyond, qd)[0] for k in range(3)]
    np.testing.assert_allclose(u, 500.0 * a ** np.arange(1, 4), rtol=1e-12)
    ctl.reset()
    u_back = ctl(0.0, None, beyond, -qd)[0]  # pulling back from beyond the stroke: not limited
    expected = -fb.K[0] @ np.concatenate([beyond[:2], -qd[:2]])
    assert expected < 0 and u_back == pytest.approx(np.clip(expected, -1000.0, 1000.0), rel=1e-12)



@pytest.mark.parametrize("observer_kind", ["luenberger", "lq"])
def test_the_sampled_observer_is_placed_once_per_design_and_period(lqr_design, observer_kind, monkeypatch):
    # the runtime controllers of one observer share its sampled gains (placed once per period);
    # the gains are those of placing them afresh, and an array changed in place is placed anew
    import railflex.control.runtime as rt

    body, m, fb, ob = lqr_design
    ob = ob if observer_kind == "luenberger" else lq_observer(m, [0, 1, 2])
    ob = replace(ob, C=ob.C.copy())  # a fresh cache, and its own C (changed below)
    calls = []
    for name in ("place_poles_robust", "_discrete_process_covariance"):
        real = getattr(rt, name)
        monkeypatch.setattr(rt, name, lambda *a, _real=real: calls.append(1) or _real(*a))
    first = runtime_controller(body, fb, ob)
    second = runtime_controller(body, fb, ob)
    assert len(calls) == 1
    for name in ("Ad", "Bd", "L_pred", "M_cur"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
        assert getattr(first, name) is not getattr(second, name)  # copies: the cache stays intact
    # the discrete observer's poles are the continuous design's mapped by exp(p dt)
    z = np.sort_complex(np.linalg.eigvals(second.Ad - second.L_pred @ ob.C))
    if observer_kind == "luenberger":
        np.testing.assert_allclose(z, np.sort_complex(np.exp(ob.poles * second.dt)), rtol=1e-9)
    other = runtime_controller(body, fb, ob, dt=5e-4)  # another period: placed for it
    assert len(calls) == 2 and not np.allclose(other.Ad, first.Ad)
    first.L_pred[:] = 0.0  # the controller's own copy
    np.testing.assert_array_equal(runtime_controller(body, fb, ob).L_pred, second.L_pred)
    assert len(calls) == 2
    ob.C[0, 0] *= 1.5  # an observer array changed in place: a new entry
    changed = runtime_controller(body, fb, ob)
    assert len(calls) == 3 and not np.allclose(changed.L_pred, second.L_pred)
    for dt in (0.0, -1e-3, float("nan")):
        with pytest.raises(InputError, match="dt"):
            rt.sampled_observer(ob, dt)
