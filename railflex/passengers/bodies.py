"""Passengers as MuJoCo bodies and the force law that ties them to a support point.

Each :class:`~railflex.passengers.models.Passenger` becomes one or two MuJoCo bodies with a
vertical slide joint (world z):

- the *base* bodies sit on the support through a spring-damper ``(k_s, d_s)`` computed by
  :func:`support_forces` from the support point's motion (the car-body floor node with the
  exact attachment kinematics, :class:`FloorAttachment`, or a prescribed platform,
  :mod:`railflex.passengers.platform`): ``m1`` (single, series), ``m1`` and ``m2``
  (parallel) or the seat mass ``m0`` (with a seat cushion);
- *child* bodies hang on a base through MuJoCo's own joint spring and damper (slide joint
  ``stiffness``/``damping``, the latter integrated implicitly): ``m2`` on ``m1`` (series),
  ``m1`` and ``m2`` on the seat mass ``m0`` (cushion);
- the unsprung mass ``m0`` of a seated model without cushion moves with the floor: it is not a
  MuJoCo body but a rigid mass lumped onto the car body
  (:func:`railflex.passengers.lumping.lump_masses`) or ``m0 a`` on a platform.

Passenger bodies carry ``gravcomp = 1``: their weight is not in the model (the vehicle's static
equilibrium is that of the empty car), which leaves the linear dynamics unchanged.

Only vertical: the models describe the vertical apparent mass (seed 7.1-7.2), so a passenger
has no horizontal DOF and adds no horizontal inertia; its bodies keep their nominal world x, y
(the support force acts along world z at the moving floor point). Large car-body roll (cant)
or lateral offsets therefore are outside the model's scope.

Speed: :class:`FloorAttachment` also provides a compiled kernel (:meth:`FloorAttachment.compiled`,
protocol of :mod:`railflex.compiled`), so a vehicle with passengers runs in the compiled
loop of :class:`railflex.mjcf.simulate.Simulation` (metro, 45 passengers, 137 DOF: 42 us per
1 ms step instead of 174 us in the Python loop; both give the same results, tests/test_mjcf_compiled.py).

Public names: :class:`PassengerBodies`, :func:`add_passenger_bodies`, :func:`support_forces`,
:class:`FloorAttachment`.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numba
import numpy as np

import railflex.numba_cache  # noqa: F401  (numba's disk cache: fresh after any railflex kernel change)
from railflex.compiled import KERNEL_SIGNATURE, CompiledKernel, ctx_f64, ctx_i64, pack_arrays
from railflex.errors import ModelError
from railflex.passengers.models import Passenger

__all__ = ["PassengerBodies", "add_passenger_bodies", "support_forces", "FloorAttachment"]

_BODY_HEIGHT = 0.9  # m, drawing height of a passenger's centre above the floor (no dynamics)


@dataclass(frozen=True)
class PassengerBodies:
    """Bodies added for a list of passengers (names only; ids are resolved after compiling).

    base_joints : (nb,) slide-joint names of the base bodies; base_owner : (nb,) passenger index
    of each base; k_support, d_support : (nb,) N/m, N s/m of the support spring-damper;
    joints : every slide-joint name added; rigid_mass : (n_passengers,) kg moving rigidly with
    the support (m0 of seated models without cushion); total_mass : (n_passengers,) kg.
    """

    base_joints: tuple[str, ...]
    base_owner: np.ndarray
    k_support: np.ndarray
    d_support: np.ndarray
    joints: tuple[str, ...]
    rigid_mass: np.ndarray
    total_mass: np.ndarray


def _mass_body(parent, name: str, pos, mass: float):
    b = parent.add_body()
    b.name = name
    b.pos = np.asarray(pos, float)
    b.mass = float(mass)
    r = 0.15
    b.inertia = np.full(3, 0.4 * mass * r * r)
    b.explicitinertial = True
    b.gravcomp = 1.0
    g = b.add_geom()
    g.type = mujoco.mjtGeom.mjGEOM_SPHERE
    g.size = np.array([r, 0.0, 0.0])
    g.rgba = np.array([0.9, 0.7, 0.2, 0.8])
    g.contype = 0
    g.conaffinity = 0
    g.mass = 0.0
    g.density = 0.0
    return b


def _slide(body, name: str, stiffness: float = 0.0, damping: float = 0.0):
    j = body.add_joint()
    j.type = mujoco.mjtJoint.mjJNT_SLIDE
    j.name = name
    j.axis = np.array([0.0, 0.0, 1.0])
    j.stiffness = np.array([float(stiffness), 0.0, 0.0])
    j.damping = np.array([float(damping), 0.0, 0.0])
    return j


def add_passenger_bodies(spec: mujoco.MjSpec, passengers: Sequence[Passenger], positions, *,
                         prefix: str = "passenger") -> PassengerBodies:
    """Add the passengers' bodies to ``spec.worldbody`` (see the module docstring).

    Parameters
    ----------
    spec : MjSpec to edit (compile it afterwards).
    passengers : n passengers.
    positions : (n, 3) m, world position of each support point at the nominal pose.
    prefix : name prefix; passenger ``i`` owns bodies ``{prefix}{i}_m0/_m1/_m2``.
    """
    pos = np.asarray(positions, float).reshape(-1, 3)
    if pos.shape[0] != len(passengers):
        raise ModelError(f"positions: expected ({len(passengers)}, 3), got {np.shape(positions)}")
    world = spec.worldbody
    base_joints, owner, ks, ds, joints = [], [], [], [], []
    rigid, total = [], []
    lift = np.array([0.0, 0.0, _BODY_HEIGHT])
    for i, p in enumerate(passengers):
        tag = f"{prefix}{i}"
        total.append(p.total_mass)
        if p.cushion is not None:
            seat = _mass_body(world, f"{tag}_m0", pos[i] + 0.5 * lift, p.m0)
            jn = _slide(seat, f"{tag}_m0_z").name
            base_joints.append(jn)
            owner.append(i)
            ks.append(p.cushion.stiffness)
            ds.append(p.cushion.damping)
            joints.append(jn)
            for j, (m, k, d) in enumerate(zip(p.m, p.k, p.d), start=1):
                b = _mass_body(seat, f"{tag}_m{j}", (0.0, 0.1 * (j - 1.5), 0.5 * _BODY_HEIGHT), m)
                joints.append(_slide(b, f"{tag}_m{j}_z", k, d).name)
            rigid.append(0.0)
            continue
        rigid.append(p.m0)
        if p.topology == "series":
            b1 = _mass_body(world, f"{tag}_m1", pos[i] + 0.6 * lift, p.m[0])
            j1 = _slide(b1, f"{tag}_m1_z").name
            b2 = _mass_body(b1, f"{tag}_m2", (0.0, 0.0, 0.6 * _BODY_HEIGHT), p.m[1])
            j2 = _slide(b2, f"{tag}_m2_z", p.k[1], p.d[1]).name
            base_joints.append(j1)
            owner.append(i)
            ks.append(p.k[0])
            ds.append(p.d[0])
            joints += [j1, j2]
        else:  # single / parallel: every sprung mass on the support
            for j, (m, k, d) in enumerate(zip(p.m, p.k, p.d), start=1):
                b = _mass_body(world, f"{tag}_m{j}", pos[i] + lift + (0.0, 0.1 * (j - 1), 0.0), m)
                jn = _slide(b, f"{tag}_m{j}_z").name
                base_joints.append(jn)
                owner.append(i)
                ks.append(k)
                ds.append(d)
                joints.append(jn)
    return PassengerBodies(
        base_joints=tuple(base_joints), base_owner=np.asarray(owner, np.int64), k_support=np.asarray(ks, float),
        d_support=np.asarray(ds, float), joints=tuple(joints), rigid_mass=np.asarray(rigid, float),
        total_mass=np.asarray(total, float),
    )


def support_forces(z_support, vz_support, z_base, vz_base, k, d) -> np.ndarray:
    """Force (N, up positive) of the support spring-damper on each base body, (nb,).

    ``F = k (z_support - z_base) + d (vz_support - vz_base)``: the support exerts ``+F`` on the
    base and receives ``-F``. Positions are measured from the unstretched (nominal) state, m.
    """
    return k * (z_support - z_base) + d * (vz_support - vz_base)


def _quat_mat(q) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, float))
    return R.reshape(3, 3)


def _attachment_cfunc_body(t, qpos_p, qvel_p, xpos, xmat, qfrc_p, nq, nv, nbody, ctx):
    """C entry of the compiled floor attachment: unpack the context (layout in
    :meth:`FloorAttachment.compiled`) and call :func:`_attachment_forces`."""
    _attachment_forces(numba.carray(qpos_p, (nq,)), numba.carray(qvel_p, (nv,)), numba.carray(qfrc_p, (nv,)),
                       ctx_i64(ctx, 0, 1), ctx_i64(ctx, 1, 1), ctx_i64(ctx, 2, 1), ctx_i64(ctx, 3, 1),
                       ctx_i64(ctx, 4, 1), ctx_f64(ctx, 5, 2), ctx_f64(ctx, 6, 3), ctx_f64(ctx, 7, 1),
                       ctx_f64(ctx, 8, 1), ctx_f64(ctx, 9, 1), ctx_f64(ctx, 10, 1))


@numba.njit(cache=True)
def _attachment_forces(qpos, qvel, qf, adr, qadr, dadr, mq, md, r, phi, zref, ks, ds, force):
    """Compiled :meth:`FloorAttachment.apply` (the same law, written out per base body):
    adds the support forces to ``qf``, stores them in ``force``. adr = (car-body qpos
    address, car-body dof address)."""
    cq = adr[0]
    cd = adr[1]
    w0, x0, y0, z0 = qpos[cq + 3], qpos[cq + 4], qpos[cq + 5], qpos[cq + 6]
    # mju_quat2Mat
    R = np.empty((3, 3))
    q00, q01, q02, q03 = w0 * w0, w0 * x0, w0 * y0, w0 * z0
    q11, q12, q13 = x0 * x0, x0 * y0, x0 * z0
    q22, q23, q33 = y0 * y0, y0 * z0, z0 * z0
    R[0, 0] = q00 + q11 - q22 - q33
    R[1, 1] = q00 - q11 + q22 - q33
    R[2, 2] = q00 - q11 - q22 + q33
    R[0, 1] = 2 * (q12 - q03)
    R[0, 2] = 2 * (q13 + q02)
    R[1, 0] = 2 * (q12 + q03)
    R[1, 2] = 2 * (q23 - q01)
    R[2, 0] = 2 * (q13 - q02)
    R[2, 1] = 2 * (q23 + q01)
    wl0, wl1, wl2 = qvel[cd + 3], qvel[cd + 4], qvel[cd + 5]
    ww = np.empty(3)
    for i in range(3):
        ww[i] = R[i, 0] * wl0 + R[i, 1] * wl1 + R[i, 2] * wl2
    nm = mq.shape[0]
    fsum = 0.0
    t0 = t1 = t2 = 0.0
    for b in range(qadr.shape[0]):
        rl0, rl1, rl2 = r[b, 0], r[b, 1], r[b, 2]
        u0 = u1 = u2 = 0.0
        for k in range(nm):
            qk = qpos[mq[k]]
            vk = qvel[md[k]]
            rl0 += phi[b, 0, k] * qk
            rl1 += phi[b, 1, k] * qk
            rl2 += phi[b, 2, k] * qk
            u0 += phi[b, 0, k] * vk
            u1 += phi[b, 1, k] * vk
            u2 += phi[b, 2, k] * vk
        # world offset Rl and its z rate: v_z + (w x Rl)_z + (R u)_z
        g0 = R[0, 0] * rl0 + R[0, 1] * rl1 + R[0, 2] * rl2
        g1 = R[1, 0] * rl0 + R[1, 1] * rl1 + R[1, 2] * rl2
        g2 = R[2, 0] * rl0 + R[2, 1] * rl1 + R[2, 2] * rl2
        z = qpos[cq + 2] + g2
        vz = qvel[cd + 2] + (ww[0] * g1 - ww[1] * g0) + (R[2, 0] * u0 + R[2, 1] * u1 + R[2, 2] * u2)
        F = ks[b] * ((z - zref[b]) - qpos[qadr[b]]) + ds[b] * (vz - qvel[dadr[b]])
        force[b] = F
        qf[dadr[b]] += F
        fsum += F
        f0 = -F * R[2, 0]
        f1 = -F * R[2, 1]
        f2 = -F * R[2, 2]
        t0 += rl1 * f2 - rl2 * f1
        t1 += rl2 * f0 - rl0 * f2
        t2 += rl0 * f1 - rl1 * f0
        for k in range(nm):
            qf[md[k]] += phi[b, 0, k] * f0 + phi[b, 1, k] * f1 + phi[b, 2, k] * f2
    qf[cd + 2] -= fsum
    qf[cd + 3] += t0
    qf[cd + 4] += t1
    qf[cd + 5] += t2


@functools.lru_cache(maxsize=1)
def _attachment_cfunc():
    """:func:`_attachment_cfunc_body` as a C kernel (compiled on first use, cached on disk)."""
    return numba.cfunc(KERNEL_SIGNATURE, cache=True)(_attachment_cfunc_body)


class FloorAttachment:
    """Passengers standing (or seated) on car-body floor nodes: a ForceElement.

    The support point of base ``b`` is the floor node of its passenger with the exact
    attachment kinematics of :mod:`railflex.mjcf.kernel` (2.1-2.5, first order in q):
    ``p = x + R (r + Phi q)``, ``v_p = v + omega x R (r + Phi q) + R Phi q'``. The support force
    ``F`` (:func:`support_forces`, along world z) acts up on the base and as ``f = -F e_z`` at
    ``p`` on the car body: ``f`` on the translation, ``(r + Phi q) x R^T f`` on the rotation
    (body frame, about the frame origin) and ``Phi^T R^T f`` on the modal coordinates (2.25).

    Parameters
    ----------
    name : element name.
    bodies : :class:`PassengerBodies` of :func:`add_passenger_bodies`.
    nodes : (n_passengers,) floor node id of each passenger (kept nodes of ``vehicle.body``).
    """

    def __init__(self, name: str, bodies: PassengerBodies, nodes) -> None:
        self.name = name
        self.bodies = bodies
        self.nodes = np.asarray(nodes, np.int64)
        self._force = np.zeros(len(bodies.base_joints))

    def bind(self, vehicle) -> None:
        m = vehicle.model
        body = vehicle.body
        if body is None:
            raise ModelError(f"{self.name}: passengers need the car body's FE nodes (vehicle without FlexibleBody)")
        try:
            jid = [m.joint(n).id for n in self.bodies.base_joints]
        except KeyError as exc:
            raise ModelError(f"{self.name}: passenger joint missing in the compiled model ({exc})") from None
        self._qadr = m.jnt_qposadr[jid].astype(np.int64)
        self._dadr = m.jnt_dofadr[jid].astype(np.int64)
        idx = body.node_index(self.nodes)[self.bodies.base_owner]
        self._r = np.asarray(body.coords[idx], float)
        nm = vehicle.n_modes
        self._phi = np.asarray(body.Phi[idx], float) if nm else np.zeros((len(idx), 3, 0))
        self._mq = np.asarray(vehicle.mode_qadr, np.int64)
        self._md = np.asarray(vehicle.mode_dadr, np.int64)
        self._cq = vehicle.qpos_address("carbody")
        self._cd = vehicle.dof_address("carbody")
        z0, _, _, _ = self._support(vehicle.qpos0, vehicle.qvel0)
        self._z_ref = z0 - np.asarray(vehicle.qpos0)[self._qadr]
        self._force = np.zeros(len(self._qadr))

    def _support(self, qpos, qvel):
        x = qpos[self._cq:self._cq + 3]
        R = _quat_mat(qpos[self._cq + 3:self._cq + 7])
        v = qvel[self._cd:self._cd + 3]
        w = R @ qvel[self._cd + 3:self._cd + 6]
        q, qd = qpos[self._mq], qvel[self._md]
        rl = self._r + self._phi @ q
        Rl = rl @ R.T
        p = x + Rl
        vp = v + np.cross(w, Rl) + (self._phi @ qd) @ R.T
        return p[:, 2], vp[:, 2], rl, R

    def apply(self, vehicle, data, t: float) -> None:
        qpos, qvel = data.qpos, data.qvel
        z, vz, rl, R = self._support(qpos, qvel)
        F = support_forces(z - self._z_ref, vz, qpos[self._qadr], qvel[self._dadr],
                           self.bodies.k_support, self.bodies.d_support)
        self._force[:] = F
        qf = data.qfrc_applied
        np.add.at(qf, self._dadr, F)
        f_local = -F[:, None] * R[2][None, :]  # R^T (0, 0, -F) for each base, (nb, 3)
        qf[self._cd + 2] -= F.sum()
        qf[self._cd + 3:self._cd + 6] += np.cross(rl, f_local).sum(axis=0)
        if self._mq.size:
            qf[self._md] += np.einsum("bjn,bj->n", self._phi, f_local)

    def outputs(self) -> Mapping[str, np.ndarray]:
        return {f"{self.name}.support_force": self._force.copy()}

    def compiled(self, vehicle):
        """The compiled kernel of :meth:`apply` for the run loop (:mod:`railflex.compiled`);
        call after :meth:`bind`."""

        fn = _attachment_cfunc()
        c = np.ascontiguousarray
        arrays = (np.array([self._cq, self._cd], np.int64), c(self._qadr, np.int64), c(self._dadr, np.int64),
                  c(self._mq, np.int64), c(self._md, np.int64), c(self._r, float), c(self._phi, float),
                  c(self._z_ref, float), c(self.bodies.k_support, float), c(self.bodies.d_support, float),
                  self._force)
        return CompiledKernel(address=int(fn.address), context=pack_arrays(*arrays),
                              outputs=((f"{self.name}.support_force", self._force),), keep=(fn, arrays))
