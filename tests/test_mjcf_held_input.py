"""Held (zero-order-hold) actuator voltages in MuJoCo's semi-implicit Euler step
(railflex.mjcf.kernel.held_mean) against the exact sampled-data response of the linearised
vehicle (matrix exponential of [A B; 0 0]); the dampers' velocity at the step's time
(railflex.mjcf.kernel.mid_velocity) against its exact response to a smooth track input.

The semi-implicit Euler's velocities sit at the half steps, so the force of step n stands for
the impulse over [t_n - h/2, t_n + h/2]; a voltage that switches at t_n must enter that step
with the mean of its values before and after. Applying the new value alone (the loops before
held_mean) put each change h/2 early: on this problem 2.8-14 % RMS error in the modal
responses at 1 ms, against 0.03-0.42 % with the mean.
"""

import mujoco
import numpy as np
import pytest
import scipy.linalg as sla
from scipy.signal import lsim

from railflex.errors import InputError
from railflex.mjcf.native import native_simulation, passive_callback
from railflex.mjcf.simulate import Simulation
from railflex.ride import track_state_space
from railflex.scenarios import beam_vehicle
from railflex.scenarios.runner import resolve_config


@pytest.fixture(scope="module")
def beam():
    cfg = resolve_config("beam-vehicle")
    design = beam_vehicle.build_design(cfg, "nominal")
    vehicle, _ = beam_vehicle.case_vehicle(cfg, design, "observer")
    return vehicle, track_state_space(vehicle)


class _Sequence:
    """A 'controller' that holds the rows of U, one per period dt."""

    def __init__(self, U, dt):
        self.U, self.dt, self.k = U, dt, 0

    def reset(self):
        self.k = 0

    def __call__(self, t, y, q, qd):
        u = self.U[self.k]
        self.k += 1
        return u


def _voltages(n, n_act, seed=3):
    rng = np.random.default_rng(seed)
    U = np.zeros((n, n_act))
    U[:, :2] = rng.uniform(-300.0, 300.0, (n, 2))  # within the stacks' limits: no clipping
    return U


def _exact_zoh(ss, U, T, steps_per_hold):
    """Tangent states at the steps of the exact response to U held over periods T."""
    n, na = ss.A.shape[0], ss.B_ctrl.shape[1]
    M = np.zeros((n + na, n + na))
    M[:n, :n] = ss.A * (T / steps_per_hold)
    M[:n, n:] = ss.B_ctrl * (T / steps_per_hold)
    E = sla.expm(M)
    Ad, Bd = E[:n, :n], E[:n, n:]
    x, out = np.zeros(n), []
    for u in U:
        for _ in range(steps_per_hold):
            out.append(x.copy())
            x = Ad @ x + Bd @ u
    return np.array(out)


def _modal_errors(vehicle, ss, qpos, X):
    """Relative RMS error of the car body's modal coordinates below 50 Hz (omega h <= 0.3,
    where the explicit step's own frequency error stays small) that respond (here the modes
    at 8.3, 22.8 and 44.5 Hz; the others are too stiff for a 1 ms step or not excited)."""
    qs = qpos[:, vehicle.mode_qadr] - vehicle.qpos0[vehicle.mode_qadr]
    qr = X[:, np.asarray(vehicle.mode_dadr)]
    rms = np.sqrt(np.mean(qr ** 2, axis=0))
    use = (np.asarray(vehicle.body.frequencies_hz) < 50.0) & (rms > 1e-3 * rms.max())
    assert use.sum() >= 3
    return np.sqrt(np.mean((qs[:, use] - qr[:, use]) ** 2, axis=0)) / rms[use]


@pytest.mark.parametrize("period_steps", [1, 2])
def test_held_voltages_follow_the_exact_sampled_response(beam, period_steps):
    vehicle, ss = beam
    h = float(vehicle.model.opt.timestep)
    T = period_steps * h
    n = 400 // period_steps
    U = _voltages(n, len(vehicle.actuators))
    res = Simulation(vehicle).run(n * T, controller=_Sequence(U, T), record_every=1)
    err = _modal_errors(vehicle, ss, res.qpos, _exact_zoh(ss, U, T, period_steps))
    # measured 0.03-0.21 % (1-step holds), 0.04-0.42 % (2-step); the new value alone gave 2.8-14 %
    assert np.all(err < 6e-3), err


def test_sampled_continuous_forces_are_not_held(beam):
    """actuator_forces are point values of a continuous signal at t_n (no mean): a smooth
    force follows the exact linear response (lsim on a 10x finer grid, linear interpolation)."""
    vehicle, ss = beam
    h = float(vehicle.model.opt.timestep)
    n = 400
    fv = np.asarray(vehicle.act_fv, float)

    def forces(t):
        f = np.zeros(len(vehicle.actuators))
        f[0] = 2e3 * np.sin(2 * np.pi * 13.0 * t)
        f[1] = 1.5e3 * np.sin(2 * np.pi * 31.0 * t + 0.4) * (1.0 - np.exp(-t / 0.02))
        return f

    res = Simulation(vehicle).run(n * h, actuator_forces=forces, record_every=1)
    tt = np.linspace(0.0, n * h, 10 * n + 1)
    volts = np.array([forces(t) / fv for t in tt])
    n_x = ss.A.shape[0]
    _, _, X = lsim((ss.A, ss.B_ctrl, np.eye(n_x), np.zeros((n_x, len(fv)))), volts, tt)
    err = _modal_errors(vehicle, ss, res.qpos, X[:-1:10][:n])
    assert np.all(err < 6e-3), err  # measured 0.07-0.22 %; the same forces held: 3.4-6.8 %


def test_held_forces_equal_held_voltages(beam):
    """``hold_forces=True`` (the FMU's force inputs, held over communication steps) holds the
    forces like a controller's voltages: the same run as the voltages force / gain."""
    vehicle, _ = beam
    h = float(vehicle.model.opt.timestep)
    U = _voltages(100, len(vehicle.actuators), seed=7)
    fv = np.asarray(vehicle.act_fv, float)
    ref = Simulation(vehicle).run(len(U) * 2 * h, controller=_Sequence(U, 2 * h), record_every=1)
    held = Simulation(vehicle).run(len(U) * 2 * h, actuator_forces=lambda t: U[int(round(t / h)) // 2] * fv,
                                   hold_forces=True, record_every=1)
    sampled = Simulation(vehicle).run(len(U) * 2 * h, actuator_forces=lambda t: U[int(round(t / h)) // 2] * fv,
                                      record_every=1)
    scale = np.abs(ref.modal_q - ref.modal_q[0]).max()  # the response (not the static deflection)
    np.testing.assert_allclose(held.modal_q, ref.modal_q, rtol=0, atol=1e-9 * scale)
    assert np.abs(sampled.modal_q - ref.modal_q).max() > 1e-2 * scale  # point samples: each change h/2 early
    with pytest.raises(InputError, match="hold_forces"):
        Simulation(vehicle).run(0.01, hold_forces=True)


@pytest.mark.parametrize("forward", [False, True])
def test_native_step_holds_voltages_written_between_steps(beam, forward):
    """Voltages a user writes into the native model's data between steps are held from that
    step on like a controller's (the reference loop with the same sequence, to 1e-9), also
    when the host evaluates the model again at the same time (``mj_forward`` before each
    ``mj_step``, as viewers and sensor readers do: 1e-4 off before the callback's view of
    userdata covered its held blocks)."""
    vehicle, _ = beam
    h = float(vehicle.model.opt.timestep)
    U = _voltages(60, len(vehicle.actuators), seed=5)
    sim = Simulation(vehicle)
    ref = sim.run(len(U) * 2 * h, controller=_Sequence(U, 2 * h), record_every=1)
    nm = native_simulation(sim, len(U) * 2 * h)
    d = nm.new_data()
    qpos = []
    with passive_callback():
        for k in range(2 * len(U)):
            if k % 2 == 0:
                nm.voltages(d)[:] = U[k // 2]
            if forward:
                mujoco.mj_forward(nm.model, d)
            qpos.append(d.qpos.copy())
            mujoco.mj_step(nm.model, d)
    qpos = np.array(qpos)
    scale = np.abs(ref.qpos[:, vehicle.mode_qadr]).max()
    np.testing.assert_allclose(qpos[:, vehicle.mode_qadr], ref.qpos[:, vehicle.mode_qadr], rtol=0, atol=1e-9 * scale)


class _WheelsetLift:
    """Kinematic track input: wheelset 1 (and half of it wheelset 2) lifted by a smooth
    6 Hz sine that starts from rest, z(t) = A sin(w t) (1 - exp(-t / tau))^2, with z'."""

    A, F, TAU = 2e-3, 6.0, 0.05

    def __init__(self, n_wheelsets):
        self.n = n_wheelsets

    def z(self, t):
        t = np.asarray(t, float)
        s, w = 1.0 - np.exp(-t / self.TAU), 2 * np.pi * self.F
        z = self.A * np.sin(w * t) * s ** 2
        dz = self.A * (w * np.cos(w * t) * s ** 2 + np.sin(w * t) * 2 * s * np.exp(-t / self.TAU) / self.TAU)
        return z, dz

    def wheelset_motion(self, t, wheelset_x):
        out = np.zeros((len(t), self.n, 6))
        z, dz = self.z(t)
        out[:, 0, 1], out[:, 0, 4] = z, dz
        out[:, 1, 1], out[:, 1, 4] = 0.5 * z, 0.5 * dz
        return out


def test_dampers_take_the_velocity_at_the_step_time(beam):
    """The bushings' and links' dampers take the velocity extrapolated to the step's time
    (kernel.mid_velocity), not MuJoCo's velocity half a step before: the bogie and the car
    body's first modes under a smooth track input at 1 ms against the exact response of the
    linearised vehicle (lsim of its track input on a 40x finer grid). Measured: bogie bounce
    0.091 %, first modes 0.053 % and 0.16 % relative RMS error (0.5 ms: 0.027, 0.023, 0.15 %:
    second order down to the linearisation's own floor); with the half-step-old velocity
    0.59 %, 0.62 %, 0.48 % (0.5 ms: 0.27, 0.31, 0.28 %: first order)."""
    vehicle, ss = beam
    m = vehicle.model
    h = float(m.opt.timestep)
    joint = m.body_jntadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "bogie_1")]
    dof, qadr = m.jnt_dofadr[joint], m.jnt_qposadr[joint]
    inp = _WheelsetLift(vehicle.n_prescribed)
    T = 1.0
    tt = np.linspace(0.0, T, 40001)
    z, dz = inp.z(tt)
    U = np.zeros((len(tt), ss.B_track.shape[1]))  # (y, z, roll, y', z', roll') per wheelset
    U[:, 1], U[:, 4], U[:, 7], U[:, 10] = z, dz, 0.5 * z, 0.5 * dz
    n_x = ss.A.shape[0]
    _, _, X = lsim((ss.A, ss.B_track, np.eye(n_x), np.zeros((n_x, U.shape[1]))), U, tt)
    n = int(round(T / h))
    res = Simulation(vehicle).run(T, track_input=inp, record_every=1)
    X = X[np.round(np.arange(n) * h / (tt[1] - tt[0])).astype(int)]

    def rel(sim, ref):
        return np.sqrt(np.mean((sim - ref) ** 2)) / np.sqrt(np.mean(ref ** 2))

    bogie = rel(res.qpos[:n, qadr + 2] - vehicle.qpos0[qadr + 2], X[:, dof + 2])
    modes = [rel(res.qpos[:n, vehicle.mode_qadr[k]] - vehicle.qpos0[vehicle.mode_qadr[k]], X[:, vehicle.mode_dadr[k]])
             for k in range(2)]
    assert bogie < 2e-3 and modes[0] < 2e-3 and modes[1] < 3e-3, (bogie, modes)


class _ModalVelocityFeedback:
    """u = -g G_low qd: stack elongation-rate feedback on the modes below 50 Hz (the stiffer
    ones left out, so that the exact sampled loop stays stable), sampled every step."""

    def __init__(self, vehicle, gain):
        low = np.asarray(vehicle.body.frequencies_hz) < 50.0
        self.K = gain * np.asarray(vehicle.act_G, float) * low[None, :] / np.asarray(vehicle.act_fv, float)[:, None]
        self.dt = float(vehicle.model.opt.timestep)

    def reset(self):
        pass

    def __call__(self, t, y, q, qd):
        return -self.K @ qd


def test_controller_samples_the_velocity_at_the_step_time(beam):
    """A controller's modal velocities are sampled at the step's time (Simulation.velocity,
    kernel.mid_velocity), not half a step before: velocity feedback that changes the first
    mode's response by 28 % under the smooth track lift, at 1 ms, against the exact sampled
    loop of the linearised vehicle (state sampled at t_n, voltages held, the plant's response
    by the matrix exponential on 40 sub-steps). Measured: first mode 0.051 % relative RMS
    error; with the half-step-old velocity 0.42 %."""
    vehicle, ss = beam
    m = vehicle.model
    h, nv = float(m.opt.timestep), m.nv
    ctl = _ModalVelocityFeedback(vehicle, 2e8)
    inp = _WheelsetLift(vehicle.n_prescribed)
    T = 1.0
    n = int(round(T / h))
    res = Simulation(vehicle).run(T, track_input=inp, controller=ctl, record_every=1)
    free = Simulation(vehicle).run(T, track_input=inp, record_every=1)
    n_x, n_w = ss.A.shape[0], ss.B_track.shape[1]
    sub = 40
    M = np.zeros((n_x + n_w + ss.B_ctrl.shape[1],) * 2)
    M[:n_x, :n_x] = ss.A * (h / sub)
    M[:n_x, n_x:n_x + n_w] = ss.B_track * (h / sub)
    M[:n_x, n_x + n_w:] = ss.B_ctrl * (h / sub)
    E = sla.expm(M)
    Phi, G_w, G_u = E[:n_x, :n_x], E[:n_x, n_x:n_x + n_w], E[:n_x, n_x + n_w:]
    dadr = np.asarray(vehicle.mode_dadr)
    tm = (np.arange(n * sub) + 0.5) * (h / sub)  # the track input at the sub-steps' midpoints
    z, dz = inp.z(tm)
    W = np.zeros((n * sub, n_w))
    W[:, 1], W[:, 4], W[:, 7], W[:, 10] = z, dz, 0.5 * z, 0.5 * dz
    x, X = np.zeros(n_x), np.zeros((n, n_x))
    for k in range(n):
        X[k] = x
        u = ctl(k * h, None, None, x[nv:2 * nv][dadr])
        for j in range(sub):
            x = Phi @ x + G_w @ W[k * sub + j] + G_u @ u
    ref = X[:, dadr[0]]
    q = res.qpos[:n, vehicle.mode_qadr[0]] - vehicle.qpos0[vehicle.mode_qadr[0]]
    q_free = free.qpos[:n, vehicle.mode_qadr[0]] - vehicle.qpos0[vehicle.mode_qadr[0]]
    rms = np.sqrt(np.mean(ref ** 2))
    assert np.sqrt(np.mean((q_free - q) ** 2)) > 0.2 * rms  # the feedback acts
    assert np.sqrt(np.mean((q - ref) ** 2)) < 1.5e-3 * rms
