"""Piezo actuators and sensors in the MuJoCo vehicle against railflex.actuators.piezo rows."""

import mujoco
import numpy as np
import pytest

from railflex.actuators import piezo
from railflex.errors import InputError, ModelError
from railflex.mjcf.beam_body import free_free_beam_body
from railflex.mjcf.build import BuildOptions, build_vehicle
from railflex.mjcf.equilibrium import physical_vehicle
from railflex.mjcf.linearize import linearize
from railflex.mjcf.parameters import beam_params
from railflex.mjcf.simulate import Simulation


def _patch_vehicle():
    params = beam_params()
    body = free_free_beam_body(mass=params.carbody.mass, n_modes=4)
    ids = body.node_ids
    acts = (piezo.PatchActuator("pa1", int(ids[8]), int(ids[12])), piezo.PatchActuator("pa2", int(ids[18]), int(ids[22])))
    sens = (piezo.PatchSensor("ps1", int(ids[8]), int(ids[12])), piezo.PatchSensor("ps2", int(ids[25]), int(ids[30]), output="charge"))
    # the MuJoCo tendon/motor path (data.ctrl); the kernel path equals it (test_mjcf_piezo_kernel.py)
    v = build_vehicle(params, body, options=BuildOptions(mode="carbody_alone", gravity=False, piezo="tendon"),
                      actuators=acts, sensors=sens)
    return v, body, acts, sens


@pytest.fixture(scope="module")
def patch_vehicle():
    return _patch_vehicle()


def test_actuator_generalised_force_equals_input_vector(patch_vehicle):
    """At rest, a voltage U gives modal accelerations M_ee^-1 b U with b from piezo.input_vector (9.5)."""
    v, body, acts, _ = patch_vehicle
    m = physical_vehicle(v).model  # the physical modal mass M_ee (not the step-matched one)
    d = mujoco.MjData(m)
    d.qpos[:] = v.qpos0
    U = np.array([150.0, -80.0])
    d.ctrl[:] = U
    mujoco.mj_forward(m, d)
    B = piezo.input_matrix(body, acts)
    np.testing.assert_allclose(d.qacc[v.mode_dadr], np.linalg.solve(body.M_ee, B @ U), rtol=1e-5, atol=1e-12)
    # self-equilibrated moments: no rigid-body acceleration
    assert np.max(np.abs(d.qacc[:6])) < 1e-9


class _Recorder:
    """Constant-voltage controller that records its calls (controller protocol)."""

    def __init__(self, dt, u):
        self.dt, self.u, self.calls = dt, np.asarray(u, float), []

    def reset(self):
        self.calls = []

    def __call__(self, t, sensors, modal_q, modal_qd):
        self.calls.append((t, np.array(sensors), np.array(modal_q)))
        return self.u


def test_controller_protocol_sensors_and_recorded_signals(patch_vehicle):
    v, body, acts, sens = patch_vehicle
    ctrl = _Recorder(2e-3, [300.0, -500.0])  # 300 V beyond the patch limit of 200 V: clipped
    res = Simulation(v).run(0.2, controller=ctrl)
    assert len(ctrl.calls) == 100
    np.testing.assert_allclose([c[0] for c in ctrl.calls], 2e-3 * np.arange(100), atol=1e-12)
    C = piezo.output_matrix(body, sens)
    for t, y, q in ctrl.calls[::10]:
        np.testing.assert_allclose(y, C @ q, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(res.sensors, res.modal_q @ C.T, rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(res.voltage[-1], [200.0, -200.0])
    G = np.vstack([piezo.element_row(body, a) for a in acts])
    np.testing.assert_allclose(res.actuator_stroke, res.modal_q @ G.T, rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(res.actuator_force[-1], [a.gain * u for a, u in zip(acts, (200.0, -200.0))])
    assert np.max(np.abs(res.modal_q[-1])) > 0


def test_force_injection_applies_exact_forces(patch_vehicle):
    v, body, acts, _ = patch_vehicle
    res = Simulation(v).run(0.05, actuator_forces=lambda t: np.array([25.0, -10.0]))
    np.testing.assert_allclose(res.actuator_force[-1], [25.0, -10.0], rtol=1e-12)
    with pytest.raises(InputError, match="multiple of the time step"):
        Simulation(v).run(0.01, controller=_Recorder(1.5e-3, [0, 0]))


def test_stack_stiffness_term_of_4_9_in_the_linearisation():
    """A stack with include_stiffness adds k_st g g^T to the modal stiffness (4.9)."""
    from railflex.mjcf.cli import seed_beam_body

    params = beam_params()
    body = seed_beam_body(n_modes=15)
    ids = body.node_ids
    act = piezo.StackActuator("st", int(ids[10]), int(ids[14]), include_stiffness=True)
    g = piezo.elongation_row(body, act.node_m, act.node_n)
    assert np.max(np.abs(g)) > 0  # the axial mode couples on the beam axis
    opts = BuildOptions(mode="carbody_alone", gravity=False)
    v1 = build_vehicle(params, body, options=opts, actuators=(act,))
    v0 = build_vehicle(params, body, options=opts)
    A1, A0 = linearize(v1), linearize(v0)
    nv = v1.model.nv
    idx = v1.mode_dadr
    dK = -(A1[nv:2 * nv, :nv] - A0[nv:2 * nv, :nv])[np.ix_(idx, idx)]
    np.testing.assert_allclose(dK, act.stack.stiffness * np.outer(g, g), rtol=1e-4, atol=1e-6 * act.stack.stiffness * np.max(g**2))


def test_piezo_needs_flexible_body():
    params = beam_params()
    body = free_free_beam_body(mass=params.carbody.mass, n_modes=3)
    with pytest.raises(ModelError, match="flexible"):
        build_vehicle(params, body, options=BuildOptions(rigid=True), actuators=(piezo.PatchActuator("p", 2, 4),))


def test_mjcf_export_with_piezo_tendons_and_motors(patch_vehicle, tmp_path):
    v = patch_vehicle[0]
    path = tmp_path / "piezo.xml"
    v.to_xml(path)
    m = mujoco.MjModel.from_xml_path(str(path))
    assert (m.nu, m.ntendon, m.nv) == (v.model.nu, v.model.ntendon, v.model.nv)
