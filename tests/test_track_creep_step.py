"""The trapezoidal creep step (ContactOptions(creep_step="trapezoidal"), the default).

MuJoCo's semi-implicit Euler takes the velocity-dependent contact forces (creep, normal
damping) at its velocity, which stands for the half step before the step's time. The kernel
corrects them to the step's mean velocity with their velocity Jacobian J: (M - h J / 2) dv =
h F. References: J against central differences of the kernel's own forces, and the motion of
a free wheelset against the same motion at a 40 times shorter step.
"""

import mujoco
import numpy as np
import pytest

from railflex.errors import InputError, ModelError
from railflex.track import (
    ContactOptions,
    WheelRailContact,
    default_contact_table,
    straight_track,
)
from railflex.track.contact_kernel import SETT_CREEP_THETA, _wheelset_forces
from railflex.track.rig import WheelsetData, free_wheelset_rig, run

WEIGHT = WheelsetData().mass_kg * 9.81


@pytest.fixture(scope="module")
def track():
    return straight_track(150.0)


def _contact(track, creep_step="trapezoidal", **law):
    return WheelRailContact("wr", ["wheelset_1"], track, table=default_contact_table(), warn=False,
                            settings=ContactOptions(creep_step=creep_step, **law))


def _forces(contact, data, qv, jac):
    b = contact._bids[0]
    out = np.zeros((2, contact.out.shape[1]))
    fe = np.zeros(6)
    _wheelset_forces(contact._tab, contact._strips, contact._ccoef, contact._tpar, contact.track.track,
                     contact.track.ds, contact.track.irr, contact.track.irr_s0, contact.track.irr_ds, contact._sett,
                     data.xpos[b].copy(), data.xmat[b].copy(), qv.copy(), contact.s_state.copy(), 0, out, fe,
                     np.zeros(0), np.zeros(21), np.zeros(contact._tab.shape[3]),
                     np.zeros(max(contact._strips.shape[3], 1)), np.zeros(6), 3, np.zeros(12), 0, jac)
    return fe


@pytest.mark.parametrize("slip, lateral_velocity", [(0.0, 0.0), (3e-3, 0.02)])
def test_velocity_jacobian_equals_central_differences(track, slip, lateral_velocity):
    # a yawed, displaced wheelset rolling at 20 m/s on the tread: nearly free rolling (linear
    # creep), and with 0.3 % spin slip and 20 mm/s sideways (Polach's saturation: tangent and
    # the normal force's share through the normal damping)
    contact = _contact(track)
    _, radius = contact.static_state(WEIGHT / 2)
    rig = free_wheelset_rig(track, s0=5.0, speed=20.0, radius=radius, lateral0=1e-3, yaw0=1e-3, dt=1e-3,
                            contact=contact)
    contact.bind(rig)
    data = mujoco.MjData(rig.model)
    data.qpos[:] = rig.qpos0
    data.qvel[:] = rig.qvel0
    data.qvel[4] *= 1.0 + slip
    data.qvel[1] += lateral_velocity
    mujoco.mj_kinematics(rig.model, data)
    u = data.qvel[:6].copy()
    jac = np.zeros(72)  # the Jacobian, then the kernel's scratch
    _forces(contact, data, u, jac)
    jac = jac[:36].reshape(6, 6)
    fd = np.zeros((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1e-5
        fd[:, j] = (_forces(contact, data, u + e, np.zeros(0)) - _forces(contact, data, u - e, np.zeros(0))) / 2e-5
    # measured 4e-4 and 7e-5 of the largest entry (what is left out: the creepages' reference
    # speed, of the order of the creepage); without the normal force's share 0.12 and 0.33
    assert np.abs(jac - fd).max() < 2e-3 * np.abs(fd).max()
    assert np.abs(fd).max() > 5e4  # N s/m: the creep damping is there


def _lateral_motion(track, dt, creep_step, law, t_end=0.6):
    contact = _contact(track, creep_step, **law)
    _, radius = contact.static_state(WEIGHT / 2)
    rig = free_wheelset_rig(track, s0=5.0, speed=20.0, radius=radius, lateral0=1e-3, yaw0=1e-3, dt=dt,
                            contact=contact)
    _, qpos, qvel, _ = run(rig, [contact], t_end=t_end, record_every=round(1e-3 / dt))
    return qpos[:, 1], qvel[:, 4]


@pytest.mark.parametrize("law", [{}, {"saturation": "fastsim"}, {"method": "strip"}],
                         ids=["polach-hertz", "fastsim", "strip"])
def test_free_wheelset_is_closer_to_the_fine_step(track, law):
    # a free wheelset started 1 mm off centre and 1 mrad yawed at 20 m/s oscillates on its
    # profiles (about 5 mm peak to peak in 0.6 s): lateral displacement and spin speed at 1 ms
    # against 25 us. Measured: explicit 2.05e-4 m and 0.0146 rad/s, trapezoidal 0.91e-4 m and
    # 0.0076 rad/s; both first order in the step (the semi-implicit Euler's own error remains).
    # FASTSIM / the strip method (their Jacobian by the secant, 23-39 % off): explicit 2.09e-4 /
    # 2.04e-4 m and 0.0139 / 0.0087 rad/s, trapezoidal 0.77e-4 / 0.68e-4 m and 0.0040 / 0.0018
    y_ref, w_ref = _lateral_motion(track, 2.5e-5, "trapezoidal", law)
    err = {}
    for creep_step in ("explicit", "trapezoidal"):
        y, w = _lateral_motion(track, 1e-3, creep_step, law)
        n = min(len(y), len(y_ref))
        err[creep_step] = (np.abs(y[:n] - y_ref[:n]).max(), np.abs(w[:n] - w_ref[:n]).max())
    assert np.ptp(y_ref) > 4e-3
    assert err["trapezoidal"][0] < 0.6 * err["explicit"][0], err
    assert err["trapezoidal"][1] < 0.7 * err["explicit"][1], err


def test_creep_step_settings_and_checks(track):
    assert ContactOptions().creep_step == "trapezoidal"
    assert ContactOptions().vector(timestep=1e-3)[SETT_CREEP_THETA] == 0.5
    assert ContactOptions(creep_step="explicit").vector()[SETT_CREEP_THETA] == 0.0
    assert ContactOptions(normal="substep").vector()[SETT_CREEP_THETA] == 0.5  # each sub-step too
    with pytest.raises(InputError, match="creep_step"):
        ContactOptions(creep_step="implicit")
    # continuous-time evaluations (equilibrium, linearisation) take the forces at the state
    contact = _contact(track)
    with contact.continuous_context():
        assert contact._sett[SETT_CREEP_THETA] == 0.0
    assert contact._sett[SETT_CREEP_THETA] == 0.5
    # the correction needs the wheelset's block of MuJoCo's mass matrix: a free body without damping
    _, radius = contact.static_state(WEIGHT / 2)
    rig = free_wheelset_rig(track, s0=5.0, speed=20.0, radius=radius, dt=1e-3, contact=contact)
    rig.model.dof_damping[0] = 10.0
    with pytest.raises(ModelError, match="creep_step='explicit'"):
        contact.bind(rig)
    _contact(track, "explicit").bind(rig)  # the explicit step does not need it
