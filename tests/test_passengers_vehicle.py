"""Passengers on the metro car body in the full vehicle: coupling check and the occupancy trend."""

import mujoco
import numpy as np
import pytest

pytest.importorskip("railflex.carbody.metro")

from railflex.flexbody.library import load_body  # noqa: E402
from railflex.mjcf.build import BuildOptions  # noqa: E402
from railflex.mjcf.equilibrium import physical_vehicle  # noqa: E402
from railflex.mjcf.linearize import linearize  # noqa: E402
from railflex.mjcf.parameters import metro_params  # noqa: E402
from railflex.passengers.models import apparent_mass_laplace  # noqa: E402
from railflex.passengers.occupancy import Occupancy, placements  # noqa: E402
from railflex.passengers.study import occupancy_study, reference_shapes, track_modes  # noqa: E402
from railflex.passengers.vehicle import build_occupied_vehicle  # noqa: E402

OPTS = BuildOptions(gravity=False)


@pytest.fixture(scope="module")
def metro():
    return metro_params(), load_body("metro-carbody")


def _point_jacobian(v, nodes):
    """Vertical velocity of floor nodes per generalised velocity, (P, nv), from MuJoCo's mj_jac
    for the rigid car body plus the modal shapes (nominal pose, R = I)."""
    m = physical_vehicle(v).model  # the physical mass matrix, as in linearize()
    d = mujoco.MjData(m)
    d.qpos[:] = v.qpos0
    mujoco.mj_forward(m, d)
    idx = v.body.node_index(nodes)
    J = np.zeros((len(nodes), m.nv))
    jacp = np.zeros((3, m.nv))
    bid = m.body("carbody").id
    for r, i in enumerate(idx):
        point = d.xpos[bid] + d.xmat[bid].reshape(3, 3) @ v.body.coords[i]
        mujoco.mj_jac(m, d, jacp, None, point, bid)
        J[r] = jacp[2]
        J[r, v.mode_dadr] = v.body.Phi[i, 2, :]
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return J, M


def test_loaded_eigenvalue_solves_the_impedance_coupling(metro):
    """Independent check of the attachment: the loaded vehicle's bending eigenvalue s* makes
    det(I + H(s*) diag(M_i(s*))) vanish, with H the empty vehicle's floor-acceleration
    receptance (MuJoCo point Jacobians) and M_i the passengers' apparent masses."""
    params, body = metro
    pls = placements(body, Occupancy(60.0))
    empty = build_occupied_vehicle(params, body, (), options=OPTS)
    v0 = empty.vehicle
    A0 = linearize(v0)
    nv = v0.model.nv
    J, M = _point_jacobian(v0, [p.node for p in pls])
    B = np.zeros((A0.shape[0], len(pls)))
    B[nv:2 * nv] = np.linalg.solve(M, J.T)
    C = J @ A0[nv:2 * nv]
    D = J @ B[nv:2 * nv]

    loaded = build_occupied_vehicle(params, body, pls, options=OPTS)
    refs = reference_shapes(empty, A0)
    mo = track_modes(loaded, refs)["bending"]
    w = 2 * np.pi * mo.frequency_hz
    s_star = complex(-mo.damping_ratio * w, w * np.sqrt(1 - mo.damping_ratio**2))

    def smallest_sv(s):
        H = C @ np.linalg.solve(s * np.eye(A0.shape[0]) - A0, B) + D
        Mi = np.array([apparent_mass_laplace(p.passenger, s) for p in pls])
        sv = np.linalg.svd(np.eye(len(pls)) + H * Mi[None, :], compute_uv=False)
        return sv[-1] / sv[0]

    assert smallest_sv(s_star) < 1e-6
    assert smallest_sv(s_star * 1.03) > 3e-3


@pytest.fixture(scope="module")
def study(metro):
    params, body = metro
    return occupancy_study(params, body, loads=(0.0, 40.0, 100.0), options=OPTS)


def test_occupancy_trend_as_in_the_seed(study):
    r0, r40, r100 = study.rows
    for key in ("bending", "distortion", "torsion"):
        f0, f100 = r0.modes[key].frequency_hz, r100.modes[key].frequency_hz
        assert f100 < f0 and f100 > 0.85 * f0  # frequencies fall, slightly
        z0, z40, z100 = (r.modes[key].damping_ratio for r in (r0, r40, r100))
        assert z0 < z40 < z100 and z100 > 1.5 * z0  # damping rises strongly
        assert min(r.modes[key].mac for r in study.rows) > 0.9
    rise = {k: r100.modes[k].damping_ratio - r0.modes[k].damping_ratio for k in ("bending", "distortion", "torsion")}
    assert rise["bending"] > 2 * max(rise["distortion"], rise["torsion"])  # most for vertical bending
    assert r100.modes["bending"].damping_ratio == pytest.approx(0.304, abs=0.05)  # seed Tab 7.3: 30.4 %


def test_rigid_mass_lowers_frequencies_much_more_and_adds_no_damping(study):
    m0, m100 = study.rows[0], study.rows[-1]
    g0, g100 = study.rigid_rows[0], study.rigid_rows[-1]
    for key in ("bending", "distortion", "torsion"):
        assert g0.modes[key].frequency_hz == pytest.approx(m0.modes[key].frequency_hz, rel=1e-6)
        drop_models = m0.modes[key].frequency_hz - m100.modes[key].frequency_hz
        drop_rigid = g0.modes[key].frequency_hz - g100.modes[key].frequency_hz
        assert drop_rigid > 1.5 * drop_models
        # no added damping: a rigid mass only reshapes the mode (torsion MAC ~0.87 at 100 %, which
        # moves a little suspension damping into it); the models add >10x more
        rise_rigid = g100.modes[key].damping_ratio - g0.modes[key].damping_ratio
        rise_models = m100.modes[key].damping_ratio - m0.modes[key].damping_ratio
        assert rise_rigid < 0.1 * rise_models
    assert g100.modes["bending"].damping_ratio <= g0.modes["bending"].damping_ratio + 1e-3
    # bending: rigid lumping ~ sqrt(m / (m + m_load)) of the modal mass picture, far below the models
    assert g100.modes["bending"].frequency_hz < 0.8 * m0.modes["bending"].frequency_hz


def test_concentrated_loads_as_in_the_seed(study):
    """Tab 7.3-7.5 pattern for vertical bending (all positions move in it): the same 40 % load
    damps it most mid-car and least at the car ends. (Distortion and torsion depend on where
    the car body's shapes move the floor; see the report.)"""
    mid, ends = study.distribution_rows
    uniform = study.rows[1]
    assert (mid.distribution, ends.distribution, uniform.load_percent) == ("mid", "ends", 40.0)
    z = {r.distribution: r.modes["bending"].damping_ratio for r in (mid, ends, uniform)}
    assert z["mid"] > z["uniform"] > z["ends"]
    f = {r.distribution: r.modes["bending"].frequency_hz for r in (mid, ends, uniform)}
    assert f["mid"] < f["uniform"] < f["ends"]
    assert mid.load_kg == pytest.approx(0.4 * 18830.0)


def test_cli_json_rows(metro, capsys):
    import json

    from railflex.cli import main

    assert main(["occupancy", "--loads", "0", "100", "--no-concentrated", "--no-rigid", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [r["load_percent"] for r in rows] == [0.0, 100.0]
    keys = {"load_percent", "bending_hz", "bending_damping", "distortion_hz", "distortion_damping", "torsion_hz",
            "torsion_damping"}
    assert keys <= set(rows[0])
    assert rows[1]["bending_damping"] > rows[0]["bending_damping"]


def test_seated_passengers_mass_bookkeeping(metro):
    from railflex.passengers.models import SeatCushion

    params, body = metro
    seats = tuple(int(n) for n in body.node_sets["floor_points"])
    occ = Occupancy(50.0, seated_nodes=seats, seated_share=0.3)
    ov = build_occupied_vehicle(params, body, placements(body, occ), options=OPTS)
    m = ov.vehicle.model
    in_bodies = sum(m.body_mass[m.body(j[:-2]).id] for j in ov.bodies.joints)
    # seated m0 (no cushion) lumped rigidly; standing 2-DOF model mass is 0.968 of the static mass
    assert ov.lumped_mass == pytest.approx(0.11 * 0.3 * 9415.0)
    assert in_bodies + ov.lumped_mass == pytest.approx(0.7 * 9415.0 * 0.968 + 0.3 * 9415.0)
    assert ov.vehicle.body.mass == pytest.approx(body.mass + ov.lumped_mass)
    ov_c = build_occupied_vehicle(params, body, placements(body, Occupancy(50.0, seated_nodes=seats, seated_share=0.3,
                                                                            cushion=SeatCushion(6e4, 600.0))),
                                  options=OPTS)
    assert ov_c.lumped_mass == 0.0 and len(ov_c.bodies.joints) == len(ov.bodies.joints) + len(seats)


def test_time_simulation_rests_in_equilibrium_and_runs_stably(metro):
    from railflex.mjcf.simulate import Simulation
    from railflex.mjcf.track_input import harmonic_track

    params, body = metro
    ov = build_occupied_vehicle(params, body, placements(body, Occupancy(100.0)))  # gravity on
    sim = Simulation(ov.vehicle, force_elements=ov.externals)
    rest = sim.run(0.5)
    assert np.abs(rest.floor_acc).max() < 1e-6  # passengers' weight compensated, vehicle preloaded
    track = harmonic_track(20.0, wavelength=2.5, amplitude=1e-3, length=200.0)  # 8 Hz at 20 m/s
    res = sim.run(1.0, track_input=track)
    assert np.all(np.isfinite(res.qpos)) and np.abs(res.floor_acc).max() < 50.0
    assert np.abs(res.extra["passengers.support_force"]).max() > 1.0


@pytest.mark.slow
def test_full_study_damping_rises_with_every_load_step(metro):
    params, body = metro
    st = occupancy_study(params, body, options=OPTS, rigid=False, concentrated=())
    for key in ("bending", "distortion", "torsion"):
        z = np.array([r.modes[key].damping_ratio for r in st.rows])
        f = np.array([r.modes[key].frequency_hz for r in st.rows])
        assert np.all(np.diff(z) > 0)
        assert f[-1] < f[0] and f.max() <= f[0] + 1e-9


@pytest.mark.slow
def test_gravity_preload_changes_little(metro):
    params, body = metro
    a = occupancy_study(params, body, loads=(100.0,), concentrated=(), rigid=False, options=OPTS).rows[0]
    b = occupancy_study(params, body, loads=(100.0,), concentrated=(), rigid=False, options=BuildOptions()).rows[0]
    for key in ("bending", "distortion", "torsion"):
        assert b.modes[key].frequency_hz == pytest.approx(a.modes[key].frequency_hz, abs=0.02)
        assert BuildOptions().gravity and not OPTS.gravity
        assert b.modes[key].damping_ratio == pytest.approx(a.modes[key].damping_ratio, abs=0.002)


def test_two_rigid_mass_paths_agree_for_vertical_bending(metro):
    """Rigid point masses through the modal re-solution (lump_masses, 3-D masses) and rigid
    vertical masses on stiff springs through the floor attachment: independent paths; vertical
    bending (vertical floor motion) must agree, and neither adds damping."""
    params, body = metro
    empty = build_occupied_vehicle(params, body, (), options=OPTS)
    refs = reference_shapes(empty)
    z0 = track_modes(empty, refs)["bending"]
    pls = placements(body, Occupancy(100.0))
    a = track_modes(build_occupied_vehicle(params, body, pls, passengers="rigid", options=OPTS), refs)["bending"]
    b = track_modes(build_occupied_vehicle(params, body, pls, passengers="rigid-vertical", options=OPTS), refs)["bending"]
    assert b.frequency_hz == pytest.approx(a.frequency_hz, rel=2e-3)
    assert a.frequency_hz < 0.8 * z0.frequency_hz
    assert max(a.damping_ratio, b.damping_ratio) <= z0.damping_ratio + 1e-3
