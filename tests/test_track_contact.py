"""Contact kernel: static load, Kalker linear creep force, Polach saturation, no NaN."""

import numpy as np
import pytest

from railflex.track.contact import WHEEL_OUTPUTS, ContactOptions, track_arrays, wheelset_contact
from railflex.track.contact_geometry import FIELDS, build_contact_table
from railflex.track.geometry import straight_track
from railflex.track.profiles import s1002, uic60

COL = {k: i for i, k in enumerate(WHEEL_OUTPUTS)}


@pytest.fixture(scope="module")
def setup():
    tab = build_contact_table(s1002(), uic60(), rail_inclination="1:40", n_psi=5)
    return tab, track_arrays(straight_track(200.0))


def _state(z, y=0.0, vx=10.0, spin=None, vy=0.0, r=0.46):
    xpos = np.array([[0, 0, 0], [50.0, y, z]])
    xmat = np.tile(np.eye(3).ravel(), (2, 1))
    qvel = np.array([vx, vy, 0, 0, vx / r if spin is None else spin, 0])
    return xpos, xmat, qvel


def _run(tab, tr, sett, xpos, xmat, qvel):
    qfrc = np.zeros(6)
    out = np.zeros((2, len(WHEEL_OUTPUTS)))
    wheelset_contact(tab, tr, sett, xpos, xmat, qvel, np.array([1]), np.array([0]), np.array([50.0]), qfrc, out)
    return qfrc, out


def _centre_fields(tab):
    return dict(zip(FIELDS, tab.interpolate(tab.p_nominal, 0.0)[0, 0]))


def test_static_load_from_penetration(setup):
    tab, tr = setup
    f = _centre_fields(tab)
    q_wheel = 60e3
    dn = (q_wheel / (f["CH"] * np.cos(f["GAM"]))) ** (2 / 3)
    z = tab.dims.nominal_radius_m - f["G0"] - dn / np.cos(f["GAM"])
    xpos, xmat, qvel = _state(z, spin=10.0 / f["RAD"])
    qfrc, out = _run(tab, tr, ContactOptions(normal_damping=0.0), xpos, xmat, qvel)
    np.testing.assert_allclose(out[:, COL["Q"]], q_wheel, rtol=2e-3)
    assert qfrc[2] == pytest.approx(2 * q_wheel, rel=2e-3)
    assert qfrc[1] == pytest.approx(0.0, abs=1.0)  # symmetric: lateral forces cancel
    assert np.all(out[:, COL["flags"]] == 0)


def test_longitudinal_creep_force_is_kalker_linear_then_saturates(setup):
    tab, tr = setup
    f = _centre_fields(tab)
    dn = (60e3 / (f["CH"] * np.cos(f["GAM"]))) ** (2 / 3)
    z = tab.dims.nominal_radius_m - f["G0"] - dn / np.cos(f["GAM"])
    xi = 1e-4
    v = 10.0
    xpos, xmat, qvel = _state(z, vx=v, spin=v * (1 - xi) / f["RAD"])
    _, out = _run(tab, tr, ContactOptions(saturation="none", normal_damping=0.0), xpos, xmat, qvel)
    a, b = f["A1"] * np.sqrt(dn), f["B1"] * np.sqrt(dn)
    fx_ref = -tab.shear_modulus * a * b * f["C11"] * out[0, COL["xi_x"]]
    assert out[0, COL["xi_x"]] == pytest.approx(xi, rel=0.05)
    qfrc, out2 = _run(tab, tr, ContactOptions(saturation="none", normal_damping=0.0), xpos, xmat, qvel)
    assert qfrc[0] == pytest.approx(2 * fx_ref, rel=0.02)
    # large creepage with Polach: force tends to mu N
    xpos, xmat, qvel = _state(z, vx=v, spin=v * (1 - 0.05) / f["RAD"])
    sett = ContactOptions(friction=0.3, normal_damping=0.0)
    qfrc, out = _run(tab, tr, sett, xpos, xmat, qvel)
    n_total = out[0, COL["N_tread"]] + out[1, COL["N_tread"]]
    assert abs(qfrc[0]) == pytest.approx(0.3 * n_total, rel=0.05)
    assert abs(qfrc[0]) < 0.3 * n_total


def test_outside_table_is_flagged_and_finite(setup):
    tab, tr = setup
    for y, z in [(0.05, 0.455), (0.0, 0.3), (0.0, 1.0)]:
        xpos, xmat, qvel = _state(z, y=y)
        qfrc, out = _run(tab, tr, ContactOptions(), xpos, xmat, qvel)
        assert np.all(np.isfinite(qfrc)) and np.all(np.isfinite(out))
    xpos, xmat, qvel = _state(0.455, y=0.05)
    _, out = _run(tab, tr, ContactOptions(), xpos, xmat, qvel)
    assert np.all(out[:, COL["flags"]].astype(int) & 1)
    xpos, xmat, qvel = _state(0.3)
    _, out = _run(tab, tr, ContactOptions(), xpos, xmat, qvel)
    assert np.all(out[:, COL["flags"]].astype(int) & 4)  # deep penetration flagged


def test_irregularities_shift_the_rails(setup):
    # a constant rail offset (both rails up 2 mm, 1.5 mm to the left) moved with the wheelset
    # leaves the contact state unchanged: checks the signs of the rail derivation in the kernel
    from railflex.track.irregularities import Irregularities

    tab, _ = setup
    s = np.linspace(0, 200, 401)
    one = np.ones_like(s)
    irr = Irregularities(s, 2e-3 * one, 1.5e-3 * one, 0 * one, 0 * one)
    tr_irr = track_arrays(straight_track(200.0), irr)
    _, tr = setup
    f = _centre_fields(tab)
    dn = (50e3 / (f["CH"] * np.cos(f["GAM"]))) ** (2 / 3)
    z = tab.dims.nominal_radius_m - f["G0"] - dn / np.cos(f["GAM"])
    sett = ContactOptions(normal_damping=0.0)
    _, ref = _run(tab, tr, sett, *_state(z, spin=10.0 / f["RAD"]))
    _, moved = _run(tab, tr_irr, sett, *_state(z + 2e-3, y=1.5e-3, spin=10.0 / f["RAD"]))
    np.testing.assert_allclose(moved[:, COL["Q"]], ref[:, COL["Q"]], rtol=1e-6)
    np.testing.assert_allclose(moved[:, COL["u"]], ref[:, COL["u"]], atol=1e-9)
    # cross-level: left rail up 1 mm, right down 1 mm, wheelset unmoved -> left wheel loaded more
    irr2 = Irregularities(s, 0 * one, 0 * one, 2e-3 * one, 0 * one)
    _, tilted = _run(tab, track_arrays(straight_track(200.0), irr2), sett, *_state(z, spin=10.0 / f["RAD"]))
    assert tilted[0, COL["Q"]] > ref[0, COL["Q"]] > tilted[1, COL["Q"]]


def test_profiles_that_never_touch_raise():
    from railflex.errors import ModelError

    with pytest.raises(ModelError, match="never touch"):
        build_contact_table(s1002(), uic60(), gauge_m=1.75)


def test_flange_forces_satisfy_nadal_relation(setup):
    # a wheelset pressed against the left rail, yawed towards it (angle of attack): on the
    # flanging wheel, Y/Q must equal (tan g - m)/(1 + m tan g) with m = F_lat / N (the
    # tangential force up the flange over the normal force) -- Nadal's force balance; with
    # saturated creep m reaches mu and Y/Q the Nadal limit
    from railflex.comfort.derailment import nadal_limit

    tab, tr = setup
    f = _centre_fields(tab)
    sett = ContactOptions(friction=0.3, normal_damping=0.0)
    aoa = 0.03  # rad, heading towards the left rail
    c, s = np.cos(aoa), np.sin(aoa)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    y_flange = 0.0075
    # lower the wheelset until the flanging wheel carries a realistic load
    for z in np.linspace(0.462, 0.455, 300):
        xpos = np.array([[0, 0, 0], [50.0, y_flange, z]])
        xmat = np.vstack([np.eye(3).ravel(), rot.ravel()])
        v = 10.0
        qvel = np.array([v, 0, 0, 0, v / f["RAD"], 0])
        qfrc, out = _run(tab, tr, sett, xpos, xmat, qvel)
        if out[0, COL["N_flange"]] > 40e3:
            break
    row = out[0]
    assert row[COL["N_flange"]] > 40e3 and row[COL["N_tread"]] == 0.0  # single flange contact
    gam = row[COL["gamma_flange"]]
    m = row[COL["F_lat"]] / row[COL["N_flange"]]
    assert m > 0  # friction pushes the wheel up the flange (positive angle of attack)
    yq = row[COL["Y"]] / row[COL["Q"]]
    assert yq == pytest.approx((np.tan(gam) - m) / (1 + m * np.tan(gam)), rel=1e-3, abs=1e-3)
    assert np.hypot(row[COL["F_long"]], row[COL["F_lat"]]) <= 0.3 * row[COL["N_flange"]] * 1.0001
    assert yq >= nadal_limit(gam, 0.3) - 1e-3


def test_overturned_wheelset_gives_finite_forces(setup):
    tab, tr = setup
    xpos = np.array([[0, 0, 0], [50.0, 0.0, 0.3]])
    # axle along the track normal
    rot = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    xmat = np.vstack([np.eye(3).ravel(), rot.ravel()])
    qfrc, out = _run(tab, tr, ContactOptions(), xpos, xmat, np.array([10.0, 0, 0, 0, 20.0, 0]))
    assert np.all(np.isfinite(qfrc)) and np.all(np.isfinite(out))
    assert np.all(out[:, COL["flags"]].astype(int) & 2)


def test_normal_force_is_continuous_at_first_contact(setup):
    """The normal damping grows with the approach (ContactOptions.damping_onset_m): a wheelset
    coming down on the rail at 0.1 m/s has a normal force that starts from zero at first
    contact and, beyond the onset, is Hertz plus the full d_n v_n. The plain Kelvin-Voigt law
    (onset 0) jumps by d_n v_n at first contact (seen on metro-curve at a flange-root patch:
    the flexible track's rail balance then has no root)."""
    tab, tr = setup
    f = _centre_fields(tab)
    z_touch = tab.dims.nominal_radius_m - f["G0"]  # the tread's first contact (vertical approach 0)
    vz, dn, onset = -0.1, 1.0e5, 1.0e-5

    def normal(approach, onset_m):
        xpos, xmat, qvel = _state(z_touch - approach / np.cos(f["GAM"]), spin=10.0 / f["RAD"])
        qvel[2] = vz
        _, out = _run(tab, tr, ContactOptions(normal_damping=dn, damping_onset_m=onset_m, lead=False), xpos, xmat,
                      qvel)
        return out[0, COL["N_tread"]]

    vn = -vz * np.cos(f["GAM"])  # approach velocity along the patch normal (m/s)
    jump = dn * vn  # the plain law's force at first contact
    assert normal(-1e-9, onset) == 0.0 and normal(-1e-9, 0.0) == 0.0
    assert normal(1e-9, onset) < 1e-3 * jump  # 1 nm in: a few N, not 10 kN
    assert normal(1e-9, 0.0) == pytest.approx(jump, rel=0.02)
    for approach in (0.25 * onset, 0.5 * onset):  # the damping share grows linearly up to the onset
        hertz = f["CH"] * approach**1.5
        assert normal(approach, onset) == pytest.approx(hertz + jump * approach / onset, rel=0.02)
    for approach in (1.5 * onset, 6e-5):  # beyond it: the Kelvin-Voigt law itself
        assert normal(approach, onset) == normal(approach, 0.0)
    with pytest.raises(Exception, match="damping_onset_m"):
        ContactOptions(damping_onset_m=-1e-6)


def test_the_kernels_track_frame_is_the_one_of_the_interpolated_angles():
    # the kernel's frame takes the angles' cosines and sines from the nodes' by the angle-addition
    # theorem (a series for small increments); reference: the trigonometric functions of the
    # linearly interpolated heading, pitch and roll, the frame built as in the kernel's
    # definition (t = (cos h cos p, sin h cos p, sin p), lateral and normal rolled about t)
    from railflex.track.contact_kernel import _frame
    from railflex.track.geometry import seed_curve

    rng = np.random.default_rng(3)
    for tr in (track_arrays(seed_curve()), track_arrays(seed_curve(radius_m=250.0), origin_s_m=30.0)):
        tab = tr.track.copy()
        coarse = tab.copy()  # per-node steps of 0.02-0.05 rad: the functions' branch
        coarse[:, 3:6] += np.cumsum(rng.uniform(0.02, 0.05, size=(tab.shape[0], 3)), axis=0)
        coarse[:, 6:12] = np.column_stack([f(coarse[:, 3 + k // 2]) for k, f in
                                           enumerate([np.cos, np.sin] * 3)])
        for track in (tab, coarse):
            s_grid = np.arange(track.shape[0]) * tr.ds
            for s in np.concatenate([rng.uniform(0, s_grid[-1], 200), [-3.0, 0.0, s_grid[-1], s_grid[-1] + 2.0]]):
                o, t, lat, nrm = (np.zeros(3) for _ in range(4))
                _frame(track, tr.ds, s, o, t, lat, nrm)
                h, p, r = (np.interp(s, s_grid, track[:, k]) for k in (3, 4, 5))
                t_ref = np.array([np.cos(h) * np.cos(p), np.sin(h) * np.cos(p), np.sin(p)])
                l0 = np.array([-np.sin(h), np.cos(h), 0.0])
                u0 = np.cross(t_ref, l0)
                tol = 2e-15 * (1.0 + max(abs(h), abs(p), abs(r)))  # the reference's angle round-off
                np.testing.assert_allclose(t, t_ref, rtol=0, atol=tol)
                np.testing.assert_allclose(lat, np.cos(r) * l0 + np.sin(r) * u0, rtol=0, atol=tol)
                np.testing.assert_allclose(nrm, -np.sin(r) * l0 + np.cos(r) * u0, rtol=0, atol=tol)
                ext = min(s, 0.0) + max(s - s_grid[-1], 0.0)
                o_ref = np.array([np.interp(s, s_grid, track[:, k]) for k in range(3)]) + ext * t_ref
                np.testing.assert_allclose(o, o_ref, rtol=0, atol=1e-12 * (1.0 + np.abs(o_ref).max()))
