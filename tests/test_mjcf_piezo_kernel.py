"""Piezo actuators in the compiled force kernel (BuildOptions.piezo="kernel") against the
MuJoCo tendon/motor path: the same forces, recorded signals and linearisation."""

import time

import numpy as np
import pytest

from railflex.actuators import piezo
from railflex.errors import ModelError
from railflex.flexbody.library import load_body
from railflex.mjcf.build import BuildOptions, build_vehicle
from railflex.mjcf.cli import seed_beam_body
from railflex.mjcf.linearize import linearize
from railflex.mjcf.parameters import beam_params, metro_params
from railflex.mjcf.simulate import Simulation
from railflex.mjcf.track_input import KinematicTrack


class _Feedback:
    """Direct velocity feedback of the stack elongation rates, u = -gain (G qd) (clipped by
    the Simulation), plus a sine of ``amplitude`` V on the first actuator: exercises controller,
    hold and clipping. The loop must stay stable: an unstable one saturating from side to side
    at the sample rate amplifies the paths' round-off (1e-14) to the tolerance within a second.
    On the metro vehicle gains of 1.5e4-3e4 V s/m do that since the controller samples the
    velocity at the step's time (kernel.mid_velocity: the extrapolation doubles the sampled
    velocity of the modes near the sample rate's Nyquist frequency); 5e3 is stable."""

    def __init__(self, G, gain, dt, amplitude=50.0):
        self.G, self.gain, self.dt, self.amplitude = G, gain, dt, amplitude

    def reset(self):
        pass

    def __call__(self, t, sensors, modal_q, modal_qd):
        u = -self.gain * (self.G @ modal_qd)
        u[0] += self.amplitude * np.sin(2 * np.pi * 7.0 * t)
        return u


def _pair(params, body, acts, sens, **opts):
    return [build_vehicle(params, body, options=BuildOptions(piezo=p, **opts), actuators=acts, sensors=sens)
            for p in ("tendon", "kernel")]


def _track(params, duration):
    s = np.linspace(-60.0, 60.0 + 40.0 * duration, 4001)
    z = 2e-3 * np.sin(2 * np.pi * s / 23.0) + 1e-3 * np.sin(2 * np.pi * s / 7.3)
    return KinematicTrack(speed=30.0, s=s, vertical=z, lateral=0.5 * z)


def _assert_same(r_t, r_k):
    def close(a, b):
        scale = max(np.max(np.abs(a)), 1e-300)
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-7 * scale)

    for name in ("qpos", "qvel", "floor_acc", "element_forces", "voltage", "actuator_force", "actuator_stroke",
                 "sensors"):
        close(getattr(r_t, name), getattr(r_k, name))
    assert r_t.actuator_names == r_k.actuator_names and r_t.sensor_names == r_k.sensor_names


@pytest.fixture(scope="module")
def beam_pair():
    params = beam_params()
    body = seed_beam_body(n_modes=15)
    ids = body.node_ids
    acts = (piezo.StackActuator("st1", int(ids[6]), int(ids[10]), include_stiffness=True),
            piezo.StackActuator("st2", int(ids[14]), int(ids[18])),
            piezo.PatchActuator("pa1", int(ids[20]), int(ids[24])))
    sens = (piezo.StackSensor("ss1", int(ids[6]), int(ids[10])), piezo.PatchSensor("ps1", int(ids[20]), int(ids[24])))
    return _pair(params, body, acts, sens), params


def test_kernel_piezo_has_no_tendons_and_the_same_linearisation(beam_pair):
    (vt, vk), _ = beam_pair
    assert vt.model.nu == 3 and vt.model.ntendon >= 3
    assert vk.model.nu == 0 and vk.model.ntendon == vt.model.ntendon - 3
    assert vk.piezo_kernel and not vt.piezo_kernel
    # static equilibrium (stack stiffness k_st g g^T is in both) and the linearisation (4.9)
    np.testing.assert_allclose(vk.qpos0, vt.qpos0, rtol=0, atol=1e-12)
    At, Ak = linearize(vt), linearize(vk)
    np.testing.assert_allclose(Ak, At, rtol=0, atol=1e-6 * np.max(np.abs(At)))


def test_kernel_forces_equal_mujoco_tendon_motor_forces(beam_pair):
    """Generalised forces of the kernel path = MuJoCo's qfrc_actuator + tendon spring force."""
    import mujoco

    (vt, vk), _ = beam_pair
    rng = np.random.default_rng(3)
    qpos = vt.qpos0.copy()
    qpos[vt.mode_qadr] += 1e-4 * rng.standard_normal(vt.n_modes)
    u = np.array([120.0, -80.0, 45.0])
    d = mujoco.MjData(vt.model)
    d.qpos[:] = qpos
    d.ctrl[:] = u
    mujoco.mj_forward(vt.model, d)
    d0 = mujoco.MjData(vt.model)
    d0.qpos[:] = qpos
    d0.ctrl[:] = 0.0
    saved = vt.model.tendon_stiffness.copy()
    vt.model.tendon_stiffness[:3] = 0.0  # the piezo tendons come first
    try:
        mujoco.mj_forward(vt.model, d0)
    finally:
        vt.model.tendon_stiffness[:] = saved
    ref = d.qfrc_actuator + d.qfrc_passive - d0.qfrc_passive
    assert np.max(np.abs(ref)) > 0
    q0 = np.zeros(vk.model.nv)
    f_k = vk.kernel_forces(qpos, q0, vk.aux0, ctrl=u)[0] - vt.kernel_forces(qpos, q0, vt.aux0)[0]
    # the two vehicles' static equilibria and preloads are solved separately (Newton iterations
    # with threaded linear algebra): the rest of their kernel forces cancels to round-off in
    # most runs, but one clean-clone suite run left 5e-8 of the largest force
    np.testing.assert_allclose(f_k[vk.mode_dadr], ref[vt.mode_dadr], rtol=1e-10, atol=1e-6 * np.max(np.abs(ref)))


def test_beam_vehicle_controlled_run_identical(beam_pair):
    (vt, vk), params = beam_pair
    trk = _track(params, 0.6)
    res = []
    for v in (vt, vk):
        G = v.act_G
        res.append(Simulation(v).run(0.6, controller=_Feedback(G, 2e5, 2e-3), track_input=trk, record_every=2))
    assert np.max(np.abs(res[0].voltage)) > 10.0  # the controller acts
    _assert_same(*res)
    # fault path: prescribed actuator forces, and the Python loop of the kernel path
    f = lambda t: np.array([30.0, -20.0, 5.0]) * np.sin(40.0 * t)  # noqa: E731
    r_t = Simulation(vt).run(0.2, actuator_forces=f, track_input=trk)
    r_k = Simulation(vk).run(0.2, actuator_forces=f, track_input=trk)
    _assert_same(r_t, r_k)
    sim = Simulation(vk)
    sim._element_kernels = lambda: None  # force the Python loop
    r_py = sim.run(0.2, actuator_forces=f, track_input=trk)
    _assert_same(r_t, r_py)


def test_bad_piezo_option():
    with pytest.raises(ModelError, match="piezo"):
        BuildOptions(piezo="motor")


@pytest.fixture(scope="module")
def metro_pair():
    body = load_body("metro-carbody")
    ids = body.node_set("actuators")
    acts = tuple(piezo.StackActuator(f"a{i + 1}", int(m), int(n), include_stiffness=(i % 2 == 0))
                 for i, (m, n) in enumerate(zip(ids[0::2], ids[1::2])))
    sids = body.node_set("sensors")
    sens = tuple(piezo.StackSensor(f"s{i + 1}", int(m), int(n)) for i, (m, n) in enumerate(zip(sids[0::2], sids[1::2])))
    params = metro_params()
    return _pair(params, body, acts, sens), params


def test_metro_vehicle_controlled_run_identical(metro_pair):
    (vt, vk), params = metro_pair
    assert len(vt.actuators) >= 6
    trk = _track(params, 0.5)
    res = [Simulation(v).run(0.5, controller=_Feedback(v.act_G, 5e3, 1e-3, 2000.0), track_input=trk,
                             record_every=2) for v in (vt, vk)]
    peak = np.max(np.abs(res[0].voltage), axis=0)
    assert peak[0] == 1000.0 and np.all(peak[1:] > 1.0)  # the sine's stack clipped, the feedback acting on all
    _assert_same(*res)
    np.testing.assert_allclose(vk.qpos0, vt.qpos0, rtol=0, atol=1e-12)
    At, Ak = linearize(vt), linearize(vk)
    np.testing.assert_allclose(Ak, At, rtol=0, atol=1e-6 * np.max(np.abs(At)))


def _us_per_step(v, duration):
    sim = Simulation(v)
    sim.run(0.05, record_every=5)  # compile / warm-up
    c0 = time.process_time()
    r = sim.run(duration, record_every=5)
    return (time.process_time() - c0) / r.steps * 1e6


@pytest.mark.benchmark
def test_metro_piezo_kernel_speed(metro_pair):
    """CPU us per passive step of the metro vehicle with its stacks: tendon vs kernel path."""
    (vt, vk), _ = metro_pair
    t_t = min(_us_per_step(vt, 2.0) for _ in range(2))
    t_k = min(_us_per_step(vk, 2.0) for _ in range(2))
    print(f"metro piezo: tendon {t_t:.1f} us/step, kernel {t_k:.1f} us/step")
    assert t_k < t_t


def test_mjcf_export_of_the_kernel_path_has_the_tendons_and_motors(beam_pair, tmp_path):
    """The exported file keeps the piezo as tendons + motors (for viewing): it compiles to
    the tendon path's actuator set, and a voltage gives the same modal forces as the tendon
    path's export (both carry the MJCF text's rounding of the coefficients, ~1e-6)."""
    import mujoco

    (vt, vk), _ = beam_pair
    path = tmp_path / "kernel.xml"
    vk.to_xml(path)
    m = mujoco.MjModel.from_xml_path(str(path))
    assert (m.nu, m.ntendon, m.nv) == (vt.model.nu, vt.model.ntendon, vt.model.nv)
    assert vk.model.nu == 0  # the built model itself has none
    vt.to_xml(tmp_path / "tendon.xml")
    m_t = mujoco.MjModel.from_xml_path(str(tmp_path / "tendon.xml"))
    u = np.array([100.0, -60.0, 30.0])
    forces = []
    for model in (m, m_t):
        d = mujoco.MjData(model)
        d.ctrl[:] = u
        mujoco.mj_forward(model, d)
        forces.append(d.qfrc_actuator[vt.mode_dadr])
    assert np.max(np.abs(forces[1])) > 0
    np.testing.assert_allclose(forces[0], forces[1], rtol=1e-12, atol=1e-12 * np.max(np.abs(forces[1])))
