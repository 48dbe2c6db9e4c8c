"""Guyan condensation, free-free modes, FRMs and the basic SID terms of reduce_model."""

from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from railflex.errors import InputError, ModelError
from railflex.flexbody.beam import STEEL, FrameBuilder, beam_line, hollow_rectangle
from railflex.flexbody.model import FEModel
from railflex.flexbody.reduction import NodalLoad, PairLoad, master_dofs, reduce_model, rigid_body_fields

SEC = hollow_rectangle(2.5, 0.4, 0.035)
L = 19.70


def _full_shapes(body, model):
    """Mode shapes at every FE DOF from a body that kept every node with 6 DOF."""
    idx = body.node_index(model.node_ids)
    V = np.zeros((model.n_dofs, body.n_modes))
    V.reshape(model.n_nodes, 6, -1)[:, :3] = body.Phi[idx]
    V.reshape(model.n_nodes, 6, -1)[:, 3:] = body.Psi[idx]
    return V


@pytest.fixture(scope="module")
def beam():
    return beam_line(L, 24, SEC, x0=-L / 2)


def _offset_beam():
    """Beam off the origin with an offset node rigidly attached (for com / inertia checks)."""
    fb = FrameBuilder()
    fb.add_node(1, (1.0, 0.3, -0.2))
    fb.add_line(1, (1.0 + L, 0.3, -0.2), 24, SEC, STEEL, first_new_id=2)
    return fb.build()


def test_orthonormality_rigid_modes_and_free_coupling(beam):
    body = reduce_model(beam, masters=None, n_modes=12, frm_loads=[NodalLoad(5, 2), (13, 1)], guyan=False)
    V = _full_shapes(body, beam)
    n = body.n_modes
    np.testing.assert_allclose(V.T @ (beam.M @ V), np.eye(n), atol=1e-9)
    KV = V.T @ (beam.K @ V)
    np.testing.assert_allclose(KV, np.diag(np.diag(KV)), atol=1e-6 * KV.max())
    np.testing.assert_allclose(np.diag(KV), np.diag(body.K_ee), rtol=1e-9)
    np.testing.assert_allclose(np.diag(body.D_ee), 2 * 0.02 * body.omega, rtol=1e-12)
    assert body.meta["n_rigid_modes"] == 6 and body.kinds.count("frm") == 2
    # the model itself has six rigid-body modes at ~0 Hz, and none is in the body
    w, _ = spla.eigsh(beam.K, 7, beam.M, sigma=-1.0)
    f = np.sort(np.sqrt(np.abs(w))) / (2 * np.pi)
    assert np.all(f[:6] < 1e-3) and f[6] > 8.0
    assert body.frequencies_hz.min() == pytest.approx(f[6], rel=1e-9)
    # free-free modes (and FRMs orthogonalised against the rigid modes): C_t = C_r0 = 0
    assert np.abs(body.C_t).max() < 1e-9 * np.sqrt(body.mass)
    assert np.abs(body.C_r0).max() < 1e-9 * np.sqrt(body.inertia.max())


def test_mass_com_inertia_closed_form():
    model = _offset_beam()
    body = reduce_model(model, masters=None, n_modes=4, guyan=False)
    rho, A = STEEL.rho, SEC.A
    m = rho * A * L
    c = np.array([1.0 + L / 2, 0.3, -0.2])
    assert body.mass == pytest.approx(m, rel=1e-12)
    np.testing.assert_allclose(body.com, c, atol=1e-12)
    # Ref: uniform slender rod + section rotary inertia, parallel-axis theorem about the origin
    J = np.zeros((3, 3))
    J[0, 0] = rho * L * SEC.Ip
    J[1, 1] = m * L**2 / 12 + rho * L * SEC.Iy
    J[2, 2] = m * L**2 / 12 + rho * L * SEC.Iz
    J += m * (c @ c * np.eye(3) - np.outer(c, c))
    np.testing.assert_allclose(body.inertia, J, rtol=1e-10, atol=1e-8 * J.max())
    # and equal to the FE mass matrix's rigid-body projection
    R = rigid_body_fields(model.coords, np.arange(model.n_dofs))
    np.testing.assert_allclose(R[:, 3:].T @ (model.M @ R[:, 3:]), body.inertia, rtol=1e-10)


def test_guyan_converges_with_more_masters(beam):
    full = reduce_model(beam, masters=None, n_modes=8, guyan=False).frequencies_hz
    errs = []
    for step in (6, 3, 2):
        ids = beam.node_ids[::step]
        body = reduce_model(beam, masters=master_dofs(beam, six_dof=ids), n_modes=8)
        f = body.frequencies_hz
        assert np.all(f >= full * (1 - 1e-9))  # Rayleigh-Ritz: Guyan frequencies are upper bounds
        errs.append(np.abs(f / full - 1).max())
        assert body.meta["reduction"] == "guyan"
    assert errs[0] > errs[1] > errs[2]
    assert errs[-1] < 0.02
    # 3-DOF masters on one line cannot carry the rotation about it: a clear error
    with pytest.raises(ModelError, match="rigid-body motion"):
        reduce_model(beam, masters=master_dofs(beam, three_dof=beam.node_ids), n_modes=4)


def test_three_dof_masters_off_axis():
    from railflex.flexbody.reference import beam_carbody_model

    model = beam_carbody_model()
    full = reduce_model(model, masters=None, n_modes=6, guyan=False).frequencies_hz
    off_axis = [i for i in model.node_ids if i > 100]  # flange, spring, floor nodes (rigidly tied)
    body = reduce_model(model, masters=master_dofs(model, three_dof=model.node_ids[:25], six_dof=off_axis[:2]) | master_dofs(model, three_dof=off_axis[2:]), n_modes=6)
    assert body.meta["n_rigid_modes"] == 6
    err = np.abs(body.frequencies_hz / full - 1)
    assert err.max() < 0.02  # torsion: the rotational inertia is condensed away
    assert err[[0, 1, 3, 4]].max() < 1e-4  # bending: translations carry the mass
    assert body.has_rotation.sum() == 2


def test_implicit_guyan_equals_explicit(beam):
    masters = master_dofs(beam, six_dof=beam.node_ids[::3])
    loads = [PairLoad(5, 6), NodalLoad(13, 2)]
    a = reduce_model(beam, masters=masters, n_modes=8, frm_loads=loads, guyan_method="explicit")
    b = reduce_model(beam, masters=masters, n_modes=8, frm_loads=loads, guyan_method="implicit")
    np.testing.assert_allclose(b.frequencies_hz, a.frequencies_hz, rtol=1e-8)
    # the same subspace: each shape of b is (up to sign) the shape of a
    for j in range(a.n_modes):
        x = np.concatenate([a.Phi[:, :, j].ravel(), a.Psi[:, :, j].ravel()])
        y = np.concatenate([b.Phi[:, :, j].ravel(), b.Psi[:, :, j].ravel()])
        assert abs(x @ y) / (np.linalg.norm(x) * np.linalg.norm(y)) > 1 - 1e-8


def _static_elastic(model, f):
    """Elastic static deflection of a free body under a self-equilibrated load (3-2-1 support,
    then the rigid-body part removed M-orthogonally): the full-FE reference."""
    R = rigid_body_fields(model.coords, np.arange(model.n_dofs))
    Rm = R @ np.linalg.inv(np.linalg.cholesky(R.T @ (model.M @ R))).T
    fixed = [0, 1, 2, 3, 6 * 24 + 1, 6 * 24 + 2]  # node 1: ux uy uz rx; node 25: uy uz
    free = np.setdiff1d(np.arange(model.n_dofs), fixed)
    u = np.zeros(model.n_dofs)
    u[free] = spla.spsolve(model.K.tocsc()[free][:, free], f[free])
    return u - Rm @ (Rm.T @ (model.M @ u))


def test_frm_reproduces_static_actuator_deflection():
    from railflex.flexbody.reference import beam_carbody_model

    model = beam_carbody_model()
    acts = model.node_sets["actuators"]
    a, b = acts[4], acts[5]  # the mid-car actuator
    ia, ib = model.node_index([a, b])
    f = np.zeros(model.n_dofs)
    f[6 * ib] += 1.0
    f[6 * ia] -= 1.0
    u = _static_elastic(model, f)
    ref = u[6 * ib] - u[6 * ia]  # elongation of the actuator under its own unit force pair
    loads = [PairLoad(acts[2 * i], acts[2 * i + 1], (1.0, 0.0, 0.0)) for i in range(6)]

    def elongation(body):
        q = np.linalg.solve(body.K_ee, body.Phi[body.node_index([b])[0], 0] - body.Phi[body.node_index([a])[0], 0])
        pa, pb = body.Phi[body.node_index([a])[0], 0], body.Phi[body.node_index([b])[0], 0]
        return (pb - pa) @ q

    with_frm = reduce_model(model, masters=None, n_modes=15, frm_loads=loads, guyan=False)
    without = reduce_model(model, masters=None, n_modes=15, guyan=False)
    assert elongation(with_frm) == pytest.approx(ref, rel=1e-3)
    assert elongation(without) < 0.5 * ref  # the eigenmodes alone miss most of the local flexibility


def test_dependent_frm_dropped(beam):
    body = reduce_model(beam, masters=None, n_modes=6, frm_loads=[(5, 2), (5, 2), PairLoad(5, 6)], guyan=False)
    assert body.meta["frm_dropped"] == ["node 5 dof 2"]
    assert body.kinds.count("frm") == 2


def test_error_cases(beam):
    with pytest.raises(ModelError, match="masters"):
        reduce_model(beam, masters={999: (0, 1, 2)}, n_modes=3)
    with pytest.raises(InputError, match="masters"):
        reduce_model(beam, masters={1: (3, 4)}, n_modes=3)
    with pytest.raises(InputError, match="n_modes"):
        reduce_model(beam, masters=None, n_modes=0)
    with pytest.raises(InputError, match="omega0_hz"):
        reduce_model(beam, masters=None, n_modes=3, frm_loads=[(5, 2)], omega0_hz=20.0, guyan=False)
    with pytest.raises(InputError, match="damping_ratio"):
        reduce_model(beam, masters=None, n_modes=3, damping_ratio=-0.1)
    # indefinite stiffness
    bad = replace(beam, K=(beam.K - 1e3 * sp.identity(beam.n_dofs)).tocsr())
    with pytest.raises(ModelError, match="indefinite|positive semi-definite"):
        reduce_model(bad, masters=None, n_modes=3, guyan=False)
    # non-symmetric, size mismatch, missing units: rejected by the FEModel itself
    K = beam.K.tolil()
    K[0, 1] += 1e6
    with pytest.raises(ModelError, match="symmetric"):
        FEModel(node_ids=beam.node_ids, coords=beam.coords, K=K.tocsr(), M=beam.M)
    with pytest.raises(ModelError, match="expected shape"):
        FEModel(node_ids=beam.node_ids[:-1], coords=beam.coords[:-1], K=beam.K, M=beam.M)
    with pytest.raises(ModelError, match="units"):
        FEModel(node_ids=beam.node_ids, coords=beam.coords, K=beam.K, M=beam.M, units={"length": "m"})
    # a mechanism: an unconnected node
    fb = FrameBuilder()
    fb.add_node(1, (0, 0, 0))
    fb.add_line(1, (2, 0, 0), 4, SEC, STEEL, first_new_id=2)
    fb.add_node(50, (5, 0, 0))
    fb.add_mass(50, 1.0, (1, 1, 1))
    with pytest.raises(ModelError, match="mechanism|zero-energy|singular"):
        reduce_model(fb.build(), masters=None, n_modes=3, guyan=False)


def test_node_positions_match_a_plain_lookup():
    # railflex.flexbody.model.node_positions (FEModel.node_index, FlexibleBody.node_index): the
    # positions of ids in an unsorted id list, any order and repeats, unknown ids reported
    from types import SimpleNamespace

    from railflex.flexbody.model import node_positions

    rng = np.random.default_rng(5)
    ids = rng.permutation(np.arange(1000, 3000, 7))
    owner = SimpleNamespace(node_ids=ids)
    want = rng.choice(ids, 50)
    idx, missing = node_positions(owner, np.r_[want, want[:3]])
    lookup = {int(v): i for i, v in enumerate(ids)}
    assert idx.tolist() == [lookup[int(v)] for v in np.r_[want, want[:3]]] and missing == []
    _, missing = node_positions(owner, [ids[0], 1001, 999999])
    assert missing == [1001, 999999]
    assert node_positions(SimpleNamespace(node_ids=np.zeros(0, np.int64)), [3])[1] == [3]
