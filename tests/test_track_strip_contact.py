"""Non-elliptic (strip) contact against Kalker's linear theory and a half-space normal solution.

References:

- Hertz limit: a 1:40 cone on a rail crown of 300 mm radius (a quadratic gap): the strip
  method must reproduce the Hertz ellipse (Johnson, Contact Mechanics, 1985, 3.4) and
  Kalker's linear creep forces F_x = -G a b c11 xi_x, F_y = -G a b (c22 xi_y + sqrt(ab) c23
  phi) (Kalker 1967), written here in closed form from railflex.track.hertz. Tolerance 1.5 %:
  measured +0.25 % on F_x, +0.8 % on F_y, -0.5 % on the half width (B/A = 1.53); the strips
  without the Hertz correction (method "strip-uncorrected": aspect ratio sqrt(B/A)) +5.7 /
  +5.9 / +9 %.
- Wide patches: the normal contact of new S1002 on UIC60 1:40 solved on the elastic half
  space (Kalker's NORM principle: uniform pressure elements with Love's influence
  coefficients, Johnson eq. 3.25, active set, total load prescribed) -- itself checked against
  Hertz to 0.1 % here --, with FASTSIM (Kalker 1982) in its linear limit on that patch, each
  row with its own rolling radius (the rigid slip), flexibility of the equivalent ellipse.
  Measured (50 kN, free rolling at V / r0) at 0 / 0.5 / 1 / 2 / 3 mm: widths 19.0 / 18.5 /
  17.0 / 9.5 / 6.5 mm (strip 20.0 / 19.0 / 13.0 / 6.5 / 6.5, Hertz 17.7 / 5.5 / 5.6 / 5.8 /
  6.1); F_x 808 / 3631 / 5778 / 9911 / 14096 N (strip 923 / 4189 / 6976 / 10528 / 13639:
  +14 / +15 / +21 / +6.2 / -3.2 %; Hertz -2472 / 7319 / 8319 / 10680 / 13760: wrong sign /
  +102 / +44 / +7.8 / -2.4 %; the strips without the Hertz correction 341 / 4109 / 7025 /
  11664 / 16204: -58 / +13 / +22 / +18 / +15 %). Tolerances: widths within 25 % at 0-1 mm,
  35 % at 2-3 mm (where the half-space patch is wider than Hertz's, 9.5 against 5.8 mm at
  2 mm); F_x at least 3x closer to the reference than Hertz at 0 and 0.5 mm, within 22 % at
  1 mm and 7 % at 2-3 mm; the Hertz index above 0.3 at 0-1 mm, below it at 2-3 mm. The tangential
  part of this reference shares FASTSIM's simplified theory (an exact tangential reference is
  CONTACT's); what it checks is the patch and load distribution, where the two methods differ.
"""

import numpy as np
import pytest

from railflex.errors import InputError
from railflex.track.contact import WHEEL_OUTPUTS, ContactOptions, track_arrays, wheelset_contact
from railflex.track.contact_geometry import FIELDS, build_contact_table
from railflex.track.force_element import default_contact_table
from railflex.track.geometry import straight_track
from railflex.track.hertz import hertz_ellipse, kalker_coefficients
from railflex.track.profiles import Profile, incline_rail, s1002, uic60

COL = {k: i for i, k in enumerate(WHEEL_OUTPUTS)}
F = {k: i for i, k in enumerate(FIELDS)}


def _love(x, y, a, b):
    """Integral of 1/r over the rectangle |x'| < a, |y'| < b seen from (x, y) (Love 1929)."""
    def f(xx, yy):
        r = np.sqrt(xx * xx + yy * yy)
        return xx * np.log(yy + r) + yy * np.log(xx + r)
    return f(x + a, y + b) - f(x + a, y - b) - f(x - a, y + b) + f(x - a, y - b)


def _half_space(xs, ys, gap, load, e_star, iterations=60):
    """Pressure (ny, nx) and approach of the frictionless normal contact of two elastic half
    spaces with the undeformed separation ``gap`` (ny, nx) on a uniform grid, carrying ``load``."""
    dx, dy = xs[1] - xs[0], ys[1] - ys[0]
    X, Y = (v.ravel() for v in np.meshgrid(xs, ys))
    C = _love(X[:, None] - X[None, :], Y[:, None] - Y[None, :], dx / 2, dy / 2) / (np.pi * e_star)
    g = gap.ravel()
    active = g <= np.partition(g, 10)[10]
    for _ in range(iterations):
        idx = np.flatnonzero(active)
        n = idx.size
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = C[np.ix_(idx, idx)]
        M[:n, n] = -1.0
        M[n, :n] = dx * dy
        sol = np.linalg.solve(M, np.concatenate([-g[idx], [load]]))
        p = np.zeros(g.size)
        p[idx] = sol[:n]
        sep = C @ p + g - sol[n]
        neg, pen = p < 0, ~active & (sep < -1e-12)
        if not neg.any() and not pen.any():
            return p.reshape(gap.shape), sol[n]
        active = (active & ~neg) | pen
    raise AssertionError("half-space solution: active set did not settle")


def _kernel(tab, z, *, y=0.0, method="hertz", saturation="none", V=2.0, spin_radius=None):
    r = spin_radius or tab.dims.nominal_radius_m
    out = np.zeros((2, len(WHEEL_OUTPUTS)))
    wheelset_contact(tab, track_arrays(straight_track(200.0)),
                     ContactOptions(normal_damping=0.0, method=method, saturation=saturation),
                     np.vstack([np.zeros(3), [50.0, y, z]]), np.vstack([np.eye(3).ravel()] * 2),
                     np.array([V, 0.0, 0.0, 0.0, V / r, 0.0]), np.array([1]), np.array([0]), np.array([50.0]),
                     np.zeros(6), out)
    return out[0]


def _seat(tab, load, y=0.0):
    """Centre height at which the left wheel carries ``load`` (N) by Hertz."""
    r0 = tab.dims.nominal_radius_m
    lo, hi = r0 - 3e-3, r0 + 3e-3
    for _ in range(60):
        z = 0.5 * (lo + hi)
        o = _kernel(tab, z, y=y)
        lo, hi = (z, hi) if o[COL["N_tread"]] + o[COL["N_flange"]] > load else (lo, z)
    return 0.5 * (lo + hi)


def test_half_space_reference_reproduces_hertz():
    tab = default_contact_table()
    A, B, load = 1.087, 1.667, 50e3
    xs, ys = np.arange(-8e-3, 8.01e-3, 5e-4), np.arange(-6e-3, 6.01e-3, 4e-4)
    X, Y = np.meshgrid(xs, ys)
    p, delta = _half_space(xs, ys, A * X ** 2 + B * Y ** 2, load, tab.e_star)
    a, b, d_hertz, p0 = hertz_ellipse(A, B, load, e_star=tab.e_star)
    assert delta == pytest.approx(d_hertz, rel=2e-3)
    assert p.max() == pytest.approx(p0, rel=1e-2)


@pytest.fixture(scope="module")
def crown():
    y = np.arange(-0.07, 0.06, 1e-4)
    wheel = Profile("cone 1:40", "wheel", y, -y / 40)
    yr = np.arange(-0.036, 0.036 + 1e-9, 1e-4)
    ay = np.minimum(np.abs(yr), 0.03)
    zr = 0.3 - np.sqrt(0.3 ** 2 - ay ** 2) + np.maximum(np.abs(yr) - 0.03, 0.0) * 4.0
    return build_contact_table(wheel, Profile("crown R300", "rail", yr, zr), rail_inclination="vertical", n_psi=3)


def test_strip_method_in_the_hertz_limit(crown):
    tab = crown
    c = tab.interpolate(tab.p_nominal, 0.0)[0, 0]
    z = tab.dims.nominal_radius_m - c[F["G0"]] - 1e-4
    xi = 1e-4
    for method in ("hertz", "strip"):
        o = _kernel(tab, z, method=method, V=10.0, spin_radius=c[F["RAD"]] / (1 - xi))
        n = o[COL["N_tread"]]
        assert o[COL["N_flange"]] == 0.0 and n > 50e3
        a, b, _, _ = hertz_ellipse(c[F["KA"]], c[F["KB"]], n, e_star=tab.e_star)
        c11, c22, c23, _ = kalker_coefficients(a / b, tab.poisson)
        gab = tab.shear_modulus * a * b
        fx = -gab * c11 * o[COL["xi_x"]]
        fy = -gab * (c22 * o[COL["xi_y"]] + np.sqrt(a * b) * c23 * o[COL["spin"]])
        tol = 1e-2 if method == "hertz" else 0.015
        assert o[COL["F_long"]] == pytest.approx(fx, rel=tol)
        assert o[COL["F_lat"]] == pytest.approx(fy, rel=tol)
        assert o[COL["patch_half_width"]] == pytest.approx(b, rel=tol)
    assert 0.0 <= o[COL["patch_index"]] < 0.02  # measured 0.005 (uncorrected strips: 0.09)
    # saturated: FASTSIM on the strips against FASTSIM on the Hertz ellipse (measured +3.5 %,
    # uncorrected +5.6 %)
    hz = _kernel(tab, z, method="hertz", saturation="fastsim", V=10.0, spin_radius=c[F["RAD"]] / (1 - 3e-3))
    st = _kernel(tab, z, method="strip", saturation="fastsim", V=10.0, spin_radius=c[F["RAD"]] / (1 - 3e-3))
    assert st[COL["F_long"]] == pytest.approx(hz[COL["F_long"]], rel=0.05)
    # the uncorrected strips (aspect ratio sqrt(B/A)) stay selectable: 5-9 % off here
    o = _kernel(tab, z, method="strip-uncorrected", V=10.0, spin_radius=c[F["RAD"]] / (1 - xi))
    a, b, _, _ = hertz_ellipse(c[F["KA"]], c[F["KB"]], o[COL["N_tread"]], e_star=tab.e_star)
    assert 1.05 < o[COL["patch_half_width"]] / b < 1.15


@pytest.fixture(scope="module")
def wide():
    return default_contact_table()


@pytest.mark.parametrize("u_mm", [0.0, 0.5, 1.0, 2.0, 3.0])
def test_wide_patch_against_the_half_space_reference(wide, u_mm):
    tab = wide
    load, r0, u = 50e3, tab.dims.nominal_radius_m, u_mm * 1e-3
    # reference: the gap of the two profiles, vertical (tread contact angles below 5 deg), plus
    # the wheel's curvature in the rolling direction
    wheel, rail = s1002(), incline_rail(uic60(), "1:40")
    p = tab.p_nominal + u
    y = np.arange(-0.045, 0.045, 5e-4) + p
    gap = rail.z_at(y) - wheel.z_at(y - p)
    near = gap - gap.min() < 2.5e-4
    y, gap, r = y[near], gap[near] - gap.min(), r0 + wheel.z_at(y[near] - p)
    xs = np.arange(-8e-3, 8.01e-3, 5e-4)
    rows = np.arange(y.size)[:, None]
    pres, _ = _half_space(xs, y, gap[rows] + xs[None, :] ** 2 / (2 * r[rows]), load, tab.e_star)
    touch = pres > 0
    in_patch = touch.any(axis=1)
    width = in_patch.sum() * 5e-4
    half_len = np.where(in_patch, (touch * (xs[None, :] + 1e3)).max(axis=1) - 1e3 + 2.5e-4, 0.0)
    a_eq, b_eq = half_len.max(), width / 2
    c11 = kalker_coefficients(a_eq / b_eq, tab.poisson)[0]
    fx_ref = -np.sum(2 * half_len ** 2 * (1 - r / r0) * 5e-4) * 3 * tab.shear_modulus * c11 / (8 * a_eq)
    z = _seat(tab, load, y=u)
    hz, st = _kernel(tab, z, y=u), _kernel(tab, z, y=u, method="strip")
    assert 2 * st[COL["patch_half_width"]] == pytest.approx(width, rel=0.25 if u_mm <= 1 else 0.35)
    if u_mm <= 1:
        assert st[COL["patch_index"]] > 0.3  # outside the Hertz assumptions
    else:
        assert st[COL["patch_index"]] < 0.3  # Hertz holds (its F_x within 8 % here)
    if 0 < u_mm <= 1:
        assert 2 * hz[COL["patch_half_width"]] < 0.4 * width  # the Hertz ellipse: a third of the width
    err_strip, err_hertz = abs(st[COL["F_long"]] - fx_ref), abs(hz[COL["F_long"]] - fx_ref)
    if u_mm < 1:
        assert err_strip < err_hertz / 3
    elif u_mm == 1:
        assert st[COL["F_long"]] == pytest.approx(fx_ref, rel=0.22)
    else:
        assert st[COL["F_long"]] == pytest.approx(fx_ref, rel=0.07)


def test_method_is_checked():
    with pytest.raises(InputError, match="ContactOptions.method"):
        ContactOptions(method="kik")
    assert ContactOptions(method="strip-uncorrected").vector()[8] == 2.0


def test_strip_method_runs_a_free_wheelset(wide):
    from railflex.track import WheelRailContact
    from railflex.track.rig import free_wheelset_rig, run

    track = straight_track(60.0)
    contact = WheelRailContact("wr", ["wheelset_1"], track, table=wide, settings=ContactOptions(method="strip"))
    _, radius = contact.static_state(1500 * 9.81 / 2)
    rig = free_wheelset_rig(track, s0=5.0, speed=5.0, radius=radius, lateral0=0.002, dt=5e-4, contact=contact)
    t, qpos, qvel, out = run(rig, [contact], t_end=1.0, record_every=10)
    w = out["wr.wheels"].reshape(len(t), 2, -1)
    assert np.all(np.isfinite(w)) and contact.flag_counts.sum() == 0
    assert w[:, :, COL["Q"]].sum(axis=1) == pytest.approx(np.full(len(t), 1500 * 9.81), rel=0.05)
    assert np.all(w[:, :, COL["patch_index"]] >= 0.0)
