"""The flexible track (``ContactOptions(track="flexible")``): a massless rail under each wheel on
lateral and vertical pads (stiffness and damping), in series with the Hertz contact.

References: statics of springs in series (the rail's deflection carries the wheel's force, the
wheel sinks by that deflection) and the linear vibration of a wheelset on Hertz springs in
series with Kelvin pads (eigen-solution of the linearised equations, written out here from
the model's definition, not from the kernel).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from railflex.errors import InputError
from railflex.track import WHEEL_OUTPUTS, WheelRailContact, default_contact_table, straight_track
from railflex.track.contact import ContactOptions
from railflex.track.contact_geometry import FIELDS
from railflex.track.rig import WheelsetData, free_wheelset_rig, run, seated_pose

WHEELSET = WheelsetData()
WEIGHT = WHEELSET.mass_kg * 9.81
COL = {k: i for i, k in enumerate(WHEEL_OUTPUTS)}


@pytest.fixture(scope="module")
def table():
    return default_contact_table()


def _contact(table, **options):
    return WheelRailContact("wr", ["wheelset_1"], straight_track(150.0), table=table, warn=False,
                            settings=ContactOptions(**options))


def _nominal(table):
    """Contact angle and Hertz constant of the centred wheel's tread patch."""
    f = dict(zip(FIELDS, table.interpolate(table.p_nominal, 0.0)[0, 0]))
    return f["GAM"], f["CH"]


def test_options_name_the_bad_field():
    with pytest.raises(InputError, match="ContactOptions.track"):
        ContactOptions(track="elastic")
    with pytest.raises(InputError, match="rail_vertical_stiffness"):
        ContactOptions(track="flexible", rail_vertical_stiffness=0.0)
    with pytest.raises(InputError, match="rail_lateral_damping"):
        ContactOptions(track="flexible", rail_lateral_damping=-1.0)
    with pytest.raises(InputError, match="normal='substep'"):
        ContactOptions(track="flexible", normal="substep")


def test_the_wheel_sinks_by_the_rails_deflection_under_its_load(table):
    # a centred wheelset at rest: each wheel's normal force N (contact angle gamma) loads its
    # rail with N sin(gamma) outwards and N cos(gamma) = W / 2 down; the pads deflect by those
    # over their stiffnesses, and for the same Hertz penetration the wheel sits lower by
    # r_z + tan(gamma) r_y (springs in series)
    ky, kz = 3.0e7, 6.0e7
    rigid = _contact(table, friction=0.0)
    flexible = _contact(table, friction=0.0, track="flexible", rail_lateral_stiffness=ky,
                        rail_vertical_stiffness=kz)
    h_rigid, _ = seated_pose(rigid, s0=5.0, load_n=WEIGHT)
    h_flex, _ = seated_pose(flexible, s0=5.0, load_n=WEIGHT)
    gam, _ = _nominal(table)
    q = WEIGHT / 2
    r_z, r_y = q / kz, q * np.tan(gam) / ky
    assert h_rigid - h_flex == pytest.approx(r_z + np.tan(gam) * r_y, rel=2e-3)
    assert h_rigid - h_flex > 1e-4  # 0.12 mm: more than the Hertz approach itself
    # the deflections the contact reports: pad balance (rail_y towards the track's left)
    rig = free_wheelset_rig(flexible.geometry, s0=5.0, speed=0.0, radius=0.46, contact=flexible, dt=1e-4)
    _, _, _, out = run(rig, [flexible], t_end=1e-4, record_every=1)
    w = out["wr.wheels"][0].reshape(2, -1)
    assert w[:, COL["Q"]].sum() == pytest.approx(WEIGHT, rel=1e-6)
    np.testing.assert_allclose(w[:, COL["rail_z"]], -w[:, COL["Q"]] / kz, rtol=1e-6)
    # lateral: N sin(gamma) = Q tan(gamma) at the contact angle reported (left rail left, right rail right)
    r_y_out = w[:, COL["Q"]] * np.tan(w[:, COL["gamma_tread"]]) / ky
    np.testing.assert_allclose(w[:, COL["rail_y"]], [r_y_out[0], -r_y_out[1]], rtol=1e-6)
    assert r_y_out[0] == pytest.approx(r_y, rel=5e-3)


def _bounce_reference(table, kz, cz, ky, cy, dn, v0, times):
    """The wheelset's vertical displacement u(t) (up) after a vertical velocity v0 at the static
    equilibrium, from the linearised equations of the model: per wheel the normal approach
    d = -cos(g) u + e.r (e = (-s sin g, cos g) in the rail's (lateral, up) axes, s = +-1),
    N = k_H d + d_n d', the massless rail C r' + K r = -N e; m u'' = 2 N cos(g). The start is
    the contact's: its first evaluation deflects the rails quasi-statically (pads without
    damping, the rail at rest under d_n), K r0 = -e (k_H e.r0 - d_n cos(g) v0)."""
    gam, ch = _nominal(table)
    n0 = WEIGHT / 2 / np.cos(gam)
    kh = 1.5 * ch * np.sqrt((n0 / ch) ** (2.0 / 3.0))
    e = np.array([-np.sin(gam), np.cos(gam)])  # left wheel; the right one mirrors it (same u)
    c = np.diag([cy, cz])
    k = np.diag([ky, kz])
    m_r = c + dn * np.outer(e, e)
    # state x = (u, u', r_y, r_z): r' = M^-1 (-K r - e (k_H d - d_n cos(g) u'))
    a = np.zeros((4, 4))
    a[0, 1] = 1.0
    d_of_x = np.array([-np.cos(gam), 0.0, e[0], e[1]])  # d as a function of x
    rdot = np.linalg.solve(m_r, -np.hstack([np.zeros((2, 2)), k]) - np.outer(e, kh * d_of_x)
                           + np.outer(e, [0.0, dn * np.cos(gam), 0.0, 0.0]))
    a[2:, :] = rdot
    # N = k_H d + d_n (-cos(g) u' + e.r')
    n_row = kh * d_of_x + dn * (np.array([0.0, -np.cos(gam), 0.0, 0.0]) + e @ rdot)
    a[1, :] = 2.0 * np.cos(gam) * n_row / WHEELSET.mass_kg
    r0 = np.linalg.solve(k + kh * np.outer(e, e), e * dn * np.cos(gam) * v0)
    x0 = np.array([0.0, v0, r0[0], r0[1]])
    return np.array([(expm(a * t) @ x0)[0] for t in times]), np.linalg.eigvals(a)


def test_wheelset_bounce_on_the_flexible_track_follows_the_linear_model(table):
    # friction 0 (no creep forces); a small vertical velocity at the seated pose; 40 ms at
    # 20 us against the linearised series Hertz-pad model (its eigen-solution). Measured: within
    # 0.04 % of the largest displacement (the Hertz law's curvature over 1 um of its ~50 um);
    # with the time step (the rails in time by BDF2): 0.1 ms 0.19 %, 0.5 ms 1.3 %, 1 ms 4.0 %
    kz, cz, ky, cy, dn = 1.0e8, 1.5e5, 4.0e7, 1.0e5, 1.0e5
    v0 = -5e-4
    flexible = _contact(table, friction=0.0, track="flexible", rail_lateral_stiffness=ky,
                        rail_lateral_damping=cy, rail_vertical_stiffness=kz, rail_vertical_damping=cz,
                        normal_damping=dn)
    rig = free_wheelset_rig(flexible.geometry, s0=5.0, speed=0.0, radius=0.46, contact=flexible, dt=2e-5)
    data = rig.new_data()
    data.qvel[2] = v0
    t, qpos, _, _ = run(rig, [flexible], t_end=0.04, record_every=5, data=data)
    u = qpos[:, 2] - qpos[0, 2]
    u_lin, eig = _bounce_reference(table, kz, cz, ky, cy, dn, v0, t)
    # the oscillating mode: ~80 Hz, heavily damped (the pads), not the Hertz springs' ~300 Hz
    osc = eig[np.abs(eig.imag) > 1.0]
    f_hz = abs(osc[0].imag) / (2 * np.pi)
    zeta = -osc[0].real / abs(osc[0])
    assert 40.0 < f_hz < 120.0 and zeta > 0.15  # 54 Hz, 23 % damping
    scale = np.max(np.abs(u_lin))
    assert np.max(np.abs(u - u_lin)) < 3e-3 * scale
    # the comparison discriminates: on rigid rails the response is another one
    rigid = _contact(table, friction=0.0, normal_damping=dn)
    rig_r = free_wheelset_rig(rigid.geometry, s0=5.0, speed=0.0, radius=0.46, contact=rigid, dt=2e-5)
    data_r = rig_r.new_data()
    data_r.qvel[2] = v0
    _, qpos_r, _, _ = run(rig_r, [rigid], t_end=0.04, record_every=5, data=data_r)
    assert np.max(np.abs(qpos_r[:, 2] - qpos_r[0, 2] - u_lin)) > 0.3 * scale


def test_an_evaluation_at_the_same_time_does_not_move_the_rail_twice(table):
    import mujoco

    flexible = _contact(table, track="flexible")
    rig = free_wheelset_rig(flexible.geometry, s0=5.0, speed=10.0, radius=0.46, contact=flexible, dt=5e-4)
    data = rig.new_data()
    data.qvel[2] = -0.01
    _, _, _, _ = run(rig, [flexible], t_end=0.01, record_every=1, data=data)
    mujoco.mj_kinematics(rig.model, data)
    mujoco.mj_comPos(rig.model, data)

    def forces():
        data.qfrc_applied[:] = 0.0
        flexible.apply(rig, data, data.time)
        return data.qfrc_applied.copy(), flexible.out[:, COL["rail_z"]].copy()

    f1, r1 = forces()
    f2, r2 = forces()  # again at the same time: the same state, the same forces
    np.testing.assert_array_equal(f1, f2)
    np.testing.assert_array_equal(r1, r2)
    hidden = flexible._hidden.copy()
    data.time += 5e-4  # a later time commits the pending state: the rail moves on
    data.qpos[2] -= 1e-6
    mujoco.mj_kinematics(rig.model, data)
    _, r3 = forces()
    assert not np.array_equal(r3, r2)
    assert not np.array_equal(flexible._hidden, hidden)


@pytest.mark.parametrize("law", [{}, {"saturation": "fastsim"}, {"method": "strip"}])
def test_the_rail_balance_holds_whatever_jacobian_the_last_step_left(table, law):
    # the rails' Newton steps start with the last step's Jacobian (chord steps) and take one by
    # differences when the steps do not contract tenfold: a carried Jacobian off by a factor of
    # three, or zero, must end at the same balance as a fresh one, for each creep force law
    # (Polach, FASTSIM, the strip method's non-elliptic patches). Reference: the balance
    # itself, -F_wheel - K q - C q' = 0 with q' by BDF2, from the outputs (the wheel's forces
    # along the rail's axes) and the committed rail state
    import mujoco

    from railflex.track.contact_kernel import _HID_RAIL, _RAIL_JAC, FLAG_RAIL

    ky, cy, kz, cz, dt = 4.0e7, 1.0e5, 1.0e8, 1.5e5, 1e-3
    flexible = _contact(table, track="flexible", rail_lateral_stiffness=ky, rail_lateral_damping=cy,
                        rail_vertical_stiffness=kz, rail_vertical_damping=cz, **law)
    rig = free_wheelset_rig(flexible.geometry, s0=5.0, speed=15.0, radius=0.46, contact=flexible, dt=dt,
                            lateral0=2e-3, yaw0=2e-3)
    data = rig.new_data()
    data.qvel[1] = 0.05  # lateral creep: the rails' lateral balance has the creep's BDF2 term
    run(rig, [flexible], t_end=0.05, record_every=1, data=data)
    data.time += dt
    data.qpos[1] += dt * data.qvel[1]
    mujoco.mj_kinematics(rig.model, data)
    mujoco.mj_comPos(rig.model, data)
    state = flexible._hidden.copy()
    r = _HID_RAIL + 2
    pending = [r + _RAIL_JAC + 10 + 5 * side for side in range(2)]  # committed by this later time
    assert np.all(state[0, [p + 4 for p in pending]] == 1.0)  # both sides carry a Jacobian

    def balance(scale):
        flexible._hidden[:] = state
        for p in pending:
            if scale is None:
                flexible._hidden[0, p + 4] = 0.0  # none carried: by differences at once
            else:
                flexible._hidden[0, p:p + 4] *= scale
        data.qfrc_applied[:] = 0.0
        flexible.apply(rig, data, data.time)
        w = flexible.out
        assert not np.any(w[:, COL["flags"]].astype(int) & FLAG_RAIL)
        q = w[:, [COL["rail_y"], COL["rail_z"]]]
        q0 = state[0, r + 4:r + 8].reshape(2, 2)  # the last step's rail displacements (pending
        q1 = state[0, r:r + 4].reshape(2, 2)  # until this later time), then the one before
        v = (1.5 * q - 2.0 * q0 + 0.5 * q1) / dt
        sg = np.array([1.0, -1.0])
        fy = -sg * w[:, COL["Y"]]  # the wheel's force along the rail's lateral axis
        g = np.column_stack([-fy - ky * q[:, 0] - cy * v[:, 0], -w[:, COL["Q"]] - kz * q[:, 1] - cz * v[:, 1]])
        return q, g

    q_fresh, g_fresh = balance(None)
    assert np.max(np.abs(q_fresh)) > 5e-5 and abs(q_fresh[0, 0]) > 1e-6  # loaded, both directions
    # the iteration ends when the next step is predicted below 1 um/s x h = 1 nm: the residual
    # is then below (K + 1.5 C / h + the contact's stiffness, ~1.5e9 N/m) x 1 nm; measured
    # 0.11 N at most, the rail displacements within 1.2e-10 m of each other
    assert np.max(np.abs(g_fresh)) < 0.5
    for scale in (1.0, 3.0, 1.0 / 3.0, 0.0):
        q, g = balance(scale)
        assert np.max(np.abs(g)) < 0.5, scale  # N, against wheel loads of 7 kN
        np.testing.assert_allclose(q, q_fresh, rtol=0, atol=1e-9)
