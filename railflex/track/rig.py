"""Minimal MuJoCo test rigs for the wheel-rail contact: a free wheelset and a bogie.

Independent of the vehicle assembly in :mod:`railflex.mjcf`: a :class:`Rig` has the small
part of the ``Vehicle`` interface that force elements use (``model``, ``body_id``,
``dof_address``, ``qpos0``, ``qvel0``), built with ``MjSpec``. :func:`run` steps it with force
elements the way the vehicle loop does (``mj_kinematics`` + ``mj_comPos``, clear
``qfrc_applied``, every element's ``apply``, ``mj_step``).

The bogie's primary suspension is :class:`PrimarySuspension`: linear spring-dampers (kx, ky, kz
per axle box, frame-fixed axes) between frame and wheelset at the two axle boxes of each
wheelset -- a force element too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

import railflex.numba_cache  # noqa: F401  (numba's disk cache: fresh after any railflex kernel change)
from railflex.compiled import in_apply_order
from railflex.errors import ModelError

__all__ = ["Rig", "WheelsetData", "free_wheelset_rig", "seated_pose", "bogie_rig", "PrimarySuspension", "run",
           "rolling_qvel"]


@dataclass(frozen=True)
class WheelsetData:
    """Rigid wheelset: mass (kg), principal inertia (kg m^2: roll, spin, yaw)."""

    mass_kg: float = 1500.0
    inertia: tuple[float, float, float] = (810.0, 120.0, 810.0)


class Rig:
    """A compiled MuJoCo model with the name lookups force elements need."""

    def __init__(self, spec, qpos0, qvel0):
        import mujoco

        self.spec = spec
        self.model = spec.compile()
        self.qpos0 = np.asarray(qpos0, dtype=float)
        self.qvel0 = np.asarray(qvel0, dtype=float)
        self._mj = mujoco

    def body_id(self, name: str) -> int:
        bid = self._mj.mj_name2id(self.model, self._mj.mjtObj.mjOBJ_BODY, name)
        if bid < 0:
            raise ModelError(f"rig: unknown body '{name}'")
        return int(bid)

    def dof_address(self, name: str) -> int:
        bid = self.body_id(name)
        return int(self.model.jnt_dofadr[self.model.body_jntadr[bid]])

    def qpos_address(self, name: str) -> int:
        bid = self.body_id(name)
        return int(self.model.jnt_qposadr[self.model.body_jntadr[bid]])

    def new_data(self):
        d = self._mj.MjData(self.model)
        d.qpos[:] = self.qpos0
        d.qvel[:] = self.qvel0
        return d


def _add_free(world, name, pos, mass, inertia):
    b = world.add_body()
    b.name = name
    b.pos = np.asarray(pos, dtype=float)
    b.mass = float(mass)
    b.ipos = np.zeros(3)
    b.iquat = np.array([1.0, 0.0, 0.0, 0.0])
    b.inertia = np.asarray(inertia, dtype=float)
    b.explicitinertial = True
    j = b.add_freejoint()
    j.name = f"{name}_free"
    return b


def _spec(dt):
    import mujoco

    spec = mujoco.MjSpec()
    spec.option.timestep = float(dt)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.gravity = np.array([0.0, 0.0, -9.81])
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    return spec


def _pose_on_track(geometry, s, height, lateral=0.0, yaw=0.0, roll=0.0):
    f = geometry.frame(s)
    o, t, l, n = f.position[0], f.tangent[0], f.lateral[0], f.normal[0]
    pos = o + lateral * l + height * n
    # body axes: x along the (yawed) tangent, y along the lateral, z normal; then rolled about x
    cy, sy = np.cos(yaw), np.sin(yaw)
    x_ax = cy * t + sy * l
    y_ax = -sy * t + cy * l
    z_ax = np.cross(x_ax, y_ax)
    if roll != 0.0:
        y_ax = np.cos(roll) * y_ax + np.sin(roll) * z_ax
        z_ax = np.cross(x_ax, y_ax)
    rot = np.column_stack([x_ax, y_ax, z_ax])
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, rot.ravel())
    return pos, q, t, rot


def free_wheelset_rig(geometry, *, s0: float, speed: float, height: float | None = None, radius: float,
                      lateral0: float = 0.0, yaw0: float = 0.0, wheelset: WheelsetData = WheelsetData(),
                      dt: float = 2e-4, contact=None) -> Rig:
    """One free wheelset ("wheelset_1") on ``geometry`` at arc length ``s0``, its centre
    offset ``lateral0`` (m, to the left of the track centre line, along the track's lateral
    axis) and yawed by ``yaw0`` (rad, about the track normal, nose to the left positive),
    moving at ``speed`` (m/s) and rolling (spin speed / radius).

    Either ``height`` (m: axle above the rail-top plane, no roll -- a centred wheelset on
    symmetric profiles) or ``contact`` (a :class:`~railflex.track.force_element.WheelRailContact`
    on ``geometry``): then the height and the roll of the start are solved so that the
    contact's normal forces carry the wheelset's weight with no roll moment
    (:func:`seated_pose`): a displaced or yawed wheelset starts in vertical equilibrium,
    without the start-up impact of a wheel put into its rail."""
    if (height is None) == (contact is None):
        raise ModelError("free_wheelset_rig: expected either height (m) or contact (a WheelRailContact), not both")
    roll = 0.0
    if contact is not None:
        height, roll = seated_pose(contact, s0=s0, lateral=lateral0, yaw=yaw0,
                                   load_n=wheelset.mass_kg * 9.81)
    spec = _spec(dt)
    pos, q, t, rot = _pose_on_track(geometry, s0, height, lateral0, yaw0, roll)
    _add_free(spec.worldbody, "wheelset_1", pos, wheelset.mass_kg, wheelset.inertia)
    qpos0 = np.concatenate([pos, q])
    qvel0 = np.concatenate([speed * t, [0.0, speed / radius, 0.0]])
    return Rig(spec, qpos0, qvel0)


def seated_pose(contact, *, s0: float, lateral: float = 0.0, yaw: float = 0.0, load_n: float,
                tol_n: float = 1e-3, max_iter: int = 30) -> tuple[float, float]:
    """(height (m), roll (rad)) of a wheelset at arc length ``s0``, centre offset ``lateral``
    (m) and yaw ``yaw`` (rad) on ``contact`` (a WheelRailContact, at rest: no creep, no
    damping) at which the contact forces carry ``load_n`` (N, along the track normal) with
    no moment about the wheelset's roll axis (both within ``tol_n``, N and N m): Newton
    iteration on the two residuals with finite-difference derivatives. The lateral force of
    a displaced wheelset (the profiles' gravitational stiffness) is not balanced: a free
    wheelset starts to slide back. Raises ModelError if it does not converge."""
    from railflex.track.contact_kernel import _contact_kernel

    geometry = contact.geometry
    sett = contact._sett.copy()
    sett[2] = 0.0  # no normal damping (at rest anyway)
    sett[9] = 0.0  # static forces: explicit normal force

    n = geometry.frame(s0).normal[0]

    def residual(z):
        pos, q, _, rot = _pose_on_track(geometry, s0, z[0], lateral, yaw, z[1])
        xpos = np.vstack([np.zeros(3), pos])
        xmat = np.vstack([np.eye(3).ravel(), rot.ravel()])
        qfrc = np.zeros(6)
        out = np.zeros((2, contact.out.shape[1]))
        _contact_kernel(contact._tab, contact._strips, contact._ccoef, contact._tpar, contact.track.track,
                        contact.track.ds, contact.track.irr,
                        contact.track.irr_s0, contact.track.irr_ds, sett, xpos, xmat, np.zeros(6),
                        np.array([1], dtype=np.int64), np.array([0], dtype=np.int64), np.array([float(s0)]),
                        qfrc, out, np.zeros((0, 19)), np.zeros((0, 13)), 0.0)
        return np.array([qfrc[:3] @ n - load_n, qfrc[3]])

    h0, _ = contact.static_state(0.5 * load_n)
    z = np.array([h0, 0.0])
    # start with both wheels touching: lower until the pair carries some load
    for _ in range(60):
        if residual(z)[0] > -0.99 * load_n:
            break
        z[0] -= 2e-4
    steps = np.array([1e-7, 1e-7])
    for _ in range(max_iter):
        r = residual(z)
        if abs(r[0]) < tol_n and abs(r[1]) < tol_n:
            return float(z[0]), float(z[1])
        J = np.column_stack([(residual(z + np.eye(2)[k] * steps[k]) - r) / steps[k] for k in range(2)])
        try:
            dz = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError as exc:
            raise ModelError(f"seated_pose: singular contact stiffness at lateral {lateral} m, yaw {yaw} rad") from exc
        dz = np.clip(dz, -2e-4, 2e-4)  # within the Hertz range per step
        z = z + dz
    raise ModelError(f"seated_pose: no vertical equilibrium found at lateral {lateral} m, yaw {yaw} rad "
                     f"(residual {residual(z)})")


def bogie_rig(geometry, *, s0: float, speed: float, height: float, radius: float,
              wheelbase_m: float = 2.5, frame_mass_kg: float = 2600.0,
              frame_inertia=(1700.0, 1500.0, 3000.0), frame_height_above_axle_m: float = 0.1,
              body_load_n: float = 0.0, wheelset: WheelsetData = WheelsetData(),
              dt: float = 2e-4) -> Rig:
    """A bogie: frame ("frame") and two wheelsets ("wheelset_1" leading, "wheelset_2"), all
    free bodies, placed centred on the track around arc length ``s0`` and moving at ``speed``.
    ``body_load_n`` is carried by a point mass fixed on the frame (body_load / g)."""
    spec = _spec(dt)
    qpos, qvel = [], []
    fpos, fq, ft, frot = _pose_on_track(geometry, s0, height + frame_height_above_axle_m)
    extra = body_load_n / 9.81
    _add_free(spec.worldbody, "frame", fpos, frame_mass_kg + extra, frame_inertia)
    qpos += [fpos, fq]
    qvel += [speed * ft, np.zeros(3)]
    for k, ds in enumerate((0.5 * wheelbase_m, -0.5 * wheelbase_m)):
        pos, q, t, rot = _pose_on_track(geometry, s0 + ds, height)
        _add_free(spec.worldbody, f"wheelset_{k + 1}", pos, wheelset.mass_kg, wheelset.inertia)
        qpos += [pos, q]
        qvel += [speed * t, [0.0, speed / radius, 0.0]]
    return Rig(spec, np.concatenate(qpos), np.concatenate(qvel))


class PrimarySuspension:
    """Linear primary suspension between a frame and its wheelsets (a ForceElement).

    At each axle box (wheelset x = +-half wheelbase in the frame, y = +-lateral_m) a spring
    with stiffness (kx, ky, kz) N/m and dampers (cx, cy, cz) N s/m along the frame axes connects
    the frame point to the wheelset's axle point (the wheelset spin does not enter: the axle box
    point is the wheelset origin plus lateral_m along the axle).
    """

    def __init__(self, name: str = "primary", *, frame: str = "frame",
                 wheelsets=("wheelset_1", "wheelset_2"), wheelbase_m: float = 2.5, lateral_m: float = 1.0,
                 stiffness=(1.0e7, 5.0e6, 1.2e6), damping=(0.0, 0.0, 1.5e4),
                 preload_n: float = 0.0, frame_height_above_axle_m: float = 0.1):
        self.name = name
        self.frame = frame
        self.wheelsets = tuple(wheelsets)
        self.wheelbase = wheelbase_m
        self.lateral = lateral_m
        self.k = np.asarray(stiffness, dtype=float)
        self.c = np.asarray(damping, dtype=float)
        self.preload = preload_n
        self.hz = frame_height_above_axle_m
        self._force = np.zeros((len(self.wheelsets), 2, 3))

    def bind(self, vehicle) -> None:
        self._fb = vehicle.body_id(self.frame)
        self._fd = vehicle.dof_address(self.frame)
        self._wb = [vehicle.body_id(w) for w in self.wheelsets]
        self._wd = [vehicle.dof_address(w) for w in self.wheelsets]
        self._model = vehicle.model

    def apply(self, vehicle, data, t: float) -> None:
        _primary_kernel(data.xpos, data.xmat, data.qvel, self._fb, self._fd,
                        np.asarray(self._wb, dtype=np.int64), np.asarray(self._wd, dtype=np.int64),
                        self.wheelbase, self.lateral, self.hz, self.k, self.c, self.preload,
                        data.qfrc_applied, self._force)

    def outputs(self):
        return {f"{self.name}.force": self._force.ravel().copy()}


@numba.njit(cache=True)
def _add_wrench(qfrc, dof, xpos_b, R, p, f, sign):
    r0, r1, r2 = p[0] - xpos_b[0], p[1] - xpos_b[1], p[2] - xpos_b[2]
    f0, f1, f2 = sign * f[0], sign * f[1], sign * f[2]
    t0 = r1 * f2 - r2 * f1
    t1 = r2 * f0 - r0 * f2
    t2 = r0 * f1 - r1 * f0
    qfrc[dof] += f0
    qfrc[dof + 1] += f1
    qfrc[dof + 2] += f2
    qfrc[dof + 3] += R[0] * t0 + R[3] * t1 + R[6] * t2
    qfrc[dof + 4] += R[1] * t0 + R[4] * t1 + R[7] * t2
    qfrc[dof + 5] += R[2] * t0 + R[5] * t1 + R[8] * t2


@numba.njit(cache=True)
def _primary_kernel(xpos, xmat, qvel, fb, fd, wbs, wds, wheelbase, lateral, hz, k, c, preload,
                    qfrc, force_out):
    Rf = xmat[fb].reshape(3, 3)
    xf = xpos[fb]
    vf = qvel[fd:fd + 3]
    wf = Rf @ qvel[fd + 3:fd + 6]
    for kk in range(wbs.shape[0]):
        wb, wd = wbs[kk], wds[kk]
        Rw = xmat[wb].reshape(3, 3)
        xw = xpos[wb]
        vw = qvel[wd:wd + 3]
        ww = Rw @ qvel[wd + 3:wd + 6]
        axle = Rw[:, 1].copy()
        xs = 0.5 * wheelbase if kk == 0 else -0.5 * wheelbase
        w_ns = ww - np.dot(ww, axle) * axle
        for j in range(2):
            sg = 1.0 if j == 0 else -1.0
            pf = xf + Rf @ np.array([xs, sg * lateral, -hz])
            pw = xw + sg * lateral * axle
            vpf = vf + np.cross(wf, pf - xf)
            vpw = vw + np.cross(w_ns, pw - xw)
            d = Rf.T @ (pw - pf)
            dv = Rf.T @ (vpw - vpf)
            fl = -k * d - c * dv
            fl[2] -= preload  # the spring carries the frame: pushes the wheelset down
            f = Rf @ fl
            force_out[kk, j, :] = fl
            _add_wrench(qfrc, wd, xw, xmat[wb], pw, f, 1.0)
            _add_wrench(qfrc, fd, xf, xmat[fb], pf, f, -1.0)


def run(rig: Rig, elements, *, t_end: float, record_every: int = 10, data=None):
    """Step ``rig`` with ``elements`` to ``t_end`` (s). Returns (times (m,), qpos (m, nq),
    qvel (m, nv), outputs dict name -> (m, len)) sampled every ``record_every`` steps."""
    import mujoco

    model = rig.model
    d = rig.new_data() if data is None else data
    for el in elements:
        el.bind(rig)
    n = int(round(t_end / model.opt.timestep))
    times, qp, qv = [], [], []
    outs: dict[str, list] = {}
    # the wheel-rail contact after the other elements: its sub-stepped normal force takes the
    # wheelsets' other forces from qfrc_applied (as in the vehicle's loop)
    ordered = in_apply_order(elements)
    for step in range(n):
        mujoco.mj_kinematics(model, d)
        mujoco.mj_comPos(model, d)
        d.qfrc_applied[:] = 0.0
        for el in ordered:
            el.apply(rig, d, d.time)
        if step % record_every == 0:
            times.append(d.time)
            qp.append(d.qpos.copy())
            qv.append(d.qvel.copy())
            for el in elements:
                for k, v in el.outputs().items():
                    outs.setdefault(k, []).append(v)
        mujoco.mj_step(model, d)
    return (np.array(times), np.array(qp), np.array(qv), {k: np.array(v) for k, v in outs.items()})


def rolling_qvel(model, qpos, velocity, *, wheelsets, radius: float) -> np.ndarray:
    """qvel for a model at ``qpos`` whose free bodies all move with ``velocity`` (3,) m/s
    (world) and whose ``wheelsets`` (body names) roll without slip on wheels of ``radius`` (m):
    angular velocity (z x v) / r in world axes, given in body axes as MuJoCo's free joints
    expect. Other joints (modal, slide, hinge) get zero velocity."""
    import mujoco

    v = np.asarray(velocity, dtype=float)
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    qvel = np.zeros(model.nv)
    wheel_ids = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in wheelsets}
    if -1 in wheel_ids:
        raise ModelError(f"rolling_qvel: unknown wheelset body in {list(wheelsets)}")
    omega = np.cross([0.0, 0.0, 1.0], v) / radius
    for j in range(model.njnt):
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
            continue
        b = model.jnt_bodyid[j]
        dof = model.jnt_dofadr[j]
        qvel[dof:dof + 3] = v
        if b in wheel_ids:
            qvel[dof + 3:dof + 6] = data.xmat[b].reshape(3, 3).T @ omega
    return qvel
