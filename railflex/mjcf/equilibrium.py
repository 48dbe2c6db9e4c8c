"""Continuous-time right-hand side, its finite-difference Jacobian, static preloads.

:func:`accelerations` evaluates ``qacc`` and the series-element rates at any state with all
forces (MuJoCo's own -- gravity, modal joint springs, tendons, actuators -- plus the
compiled kernel and external :class:`~railflex.mjcf.forces.ForceElement` s).
:func:`state_jacobian` differentiates it by central differences on MuJoCo's tangent space
(free joints: world translation, body-frame rotation), giving ``A`` of ``x' = A x`` with
``x = (dq, v, aux)``. :func:`solve_preloads` makes the vehicle start at rest (seed 9.2:
static equilibrium on perfect track) and returns the settled copy of the vehicle. Neither
changes the vehicle it is given: what they vary (gravity, joint damping, preloads, tendon
spring lengths) they vary on copies of the MuJoCo model and of the kernel tables.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses

import mujoco
import numpy as np

from railflex.compiled import in_apply_order
from railflex.errors import ModelError
from railflex.mjcf.elements import Bushing, Link
from railflex.mjcf.kernel import TABLE_FIELDS

__all__ = ["accelerations", "physical_vehicle", "state_jacobian", "static_equilibrium", "solve_preloads"]

_BUSHING_PRELOAD = TABLE_FIELDS.index("bu_F0")
_LINK_PRELOAD = TABLE_FIELDS.index("li_F0")


def accelerations(vehicle, data, qpos, qvel, aux, *, t=0.0, presc=None, pforce=None, ctrl=None, externals=()):
    """``(qacc (nv,), aux_rate (n_series,))`` at the given state (data is overwritten): the
    continuous-time right-hand side (externals in their ``continuous_context()`` if they have
    one, applied in :func:`railflex.compiled.in_apply_order`)."""
    model = vehicle.model
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    data.time = t
    kernel_piezo = vehicle.piezo_kernel
    if ctrl is not None and not kernel_piezo:
        data.ctrl[:] = ctrl
    if kernel_piezo:
        qfrc, rate, _ = vehicle.kernel_forces(qpos, qvel, aux, presc, pforce, ctrl=ctrl)
    else:
        qfrc, rate, _ = vehicle.kernel_forces(qpos, qvel, aux, presc, pforce)
    data.qfrc_applied[:] = qfrc
    if externals:
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        with contextlib.ExitStack() as stack:
            for el in externals:  # the continuous force law (e.g. of a sub-stepped contact)
                if hasattr(el, "continuous_context"):
                    stack.enter_context(el.continuous_context())
            for el in in_apply_order(externals):
                el.apply(vehicle, data, t)
    mujoco.mj_forward(model, data)
    return data.qacc.copy(), rate


def _perturbed(model, qpos, dq):
    out = qpos.copy()
    mujoco.mj_integratePos(model, out, dq, 1.0)
    return out


def physical_vehicle(vehicle):
    """The vehicle with the physical continuous-time model: a copy whose modal joints carry
    the physical modal mass and (with the kernel's explicit share) the physical damping, i.e.
    without the numerical stiff-mode damping and the step matching of the build
    (:mod:`railflex.mjcf.build`), and every joint's armature without the step's implicit
    damping folded into it (:func:`railflex.mjcf.parts.fold_implicit_damping`). The vehicle
    itself when there is nothing to restore."""
    m = vehicle.model
    folded = bool(vehicle.damping_folded)
    if not vehicle.n_modes and not (folded and np.any(m.dof_damping)):
        return vehicle
    out = dataclasses.replace(vehicle, model=copy.copy(m), damping_folded=False)
    if folded:  # the step's implicit damping out of the armature (parts.fold_implicit_damping)
        out.model.dof_armature[:] = m.dof_armature - m.opt.timestep * m.dof_damping
        out.model.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    if not vehicle.n_modes:
        _check_armature_effective(m, out.model)
        return out
    # joint damping = the physical damping less the kernel's explicit share
    out.model.dof_damping[out.mode_dadr] = out.physical_mode_damping - out.explicit_mode_damping
    out.model.dof_armature[out.mode_dadr] = out.physical_mode_mass
    _check_armature_effective(m, out.model)
    return out


def _check_armature_effective(before: mujoco.MjModel, after: mujoco.MjModel) -> None:
    """Refuse an armature change on a "simple" DOF (``dof_simplenum > 0``, e.g. a free body's):
    MuJoCo (4.0) builds those DOFs' mass matrix from ``dof_M0``, fixed at compile time, so a
    changed ``dof_armature`` would be ignored there without a word (measured: a slide joint's
    acceleration did not change until ``mj_setConst``). The modal joints are not simple."""
    changed = (after.dof_armature != before.dof_armature) & (before.dof_simplenum > 0)
    if np.any(changed):
        raise ModelError(f"physical model: the armature of DOFs {np.flatnonzero(changed).tolist()} would change, "
                         "but MuJoCo keeps the mass of these simple DOFs from compile time (dof_M0): "
                         "give them their armature in the spec")


def state_jacobian(vehicle, qpos, qvel, aux, *, eps=1e-6, physical_damping=True, externals=(), presc=None):
    """A (2 nv + n_series, 2 nv + n_series) of ``d/dt (dq, v, aux)`` at the given state.

    With ``physical_damping`` the numerical stiff-mode damping and the step matching of the
    modal mass and damping of the build are removed (see :mod:`railflex.mjcf.build`; on a copy
    of the model): A is the physical continuous-time system.
    """
    if physical_damping:
        vehicle = physical_vehicle(vehicle)
    model = vehicle.model
    data = mujoco.MjData(model)
    nv = model.nv
    ns = vehicle.n_series
    n = 2 * nv + ns
    A = np.zeros((n, n))
    A[:nv, nv:2 * nv] = np.eye(nv)
    for j in range(n):
        cols = []
        for s in (1.0, -1.0):
            dq = np.zeros(nv)
            v = np.array(qvel, float).copy()
            a = np.array(aux, float).copy()
            h = eps
            if j < nv:
                dq[j] = s * h
            elif j < 2 * nv:
                h = eps * 10
                v[j - nv] += s * h
            else:
                h = eps * 10
                a[j - 2 * nv] += s * h
            qp = _perturbed(model, np.asarray(qpos, float), dq)
            acc, rate = accelerations(vehicle, data, qp, v, a, externals=externals, presc=presc)
            cols.append((acc, rate, h))
        (a1, r1, h), (a2, r2, _) = cols
        A[nv:2 * nv, j] = (a1 - a2) / (2 * h)
        if ns:
            A[2 * nv:, j] = (r1 - r2) / (2 * h)
    return A


def static_equilibrium(vehicle, qpos, aux, *, tol=1e-9, max_iter=20, externals=(), fixed_dofs=()):
    """Newton iteration on ``qacc(qpos, 0) = 0`` (series elements relaxed). Returns (qpos, aux).
    ``fixed_dofs``: dof indices held at their start values (supports). On the physical model
    (:func:`physical_vehicle`), as its Jacobian: the build's modal armature holds the step's
    implicit damping, which would scale ``qacc`` but not the Jacobian."""
    vehicle = physical_vehicle(vehicle)
    model = vehicle.model
    fixed = np.asarray(fixed_dofs, np.int64)
    data = mujoco.MjData(model)
    nv = model.nv
    qpos = np.array(qpos, float)
    aux = np.array(aux, float)
    zero = np.zeros(nv)

    def relax(qp, ax):
        return np.zeros_like(ax)  # series spring-dampers carry no static force

    for _ in range(max_iter):
        aux = relax(qpos, aux)
        acc, _ = accelerations(vehicle, data, qpos, zero, aux, externals=externals)
        acc[fixed] = 0.0
        if np.max(np.abs(acc)) < tol:
            break
        A = state_jacobian(vehicle, qpos, zero, aux, externals=externals)
        K = A[nv:2 * nv, :nv]
        if ns := vehicle.n_series:
            # series elements at rest: aux follows delta, so use the q-derivative with aux relaxed
            K = K + A[nv:2 * nv, 2 * nv:] @ _aux_sensitivity(vehicle, A, nv, ns)
        if fixed.size:
            K[fixed, :] = 0.0
            K[:, fixed] = 0.0
            K[fixed, fixed] = 1.0
        # least squares: neutral directions (e.g. wheel spin in mode "free") stay put
        dq, *_ = np.linalg.lstsq(K, -acc, rcond=1e-12)
        qpos = _perturbed(model, qpos, dq)
        if np.max(np.abs(dq)) < 1e-13:  # converged to round-off (stiff pseudo-modes: qacc noise)
            break
    else:
        raise ModelError(f"vehicle '{vehicle.params.name}': static equilibrium did not converge (|qacc| = {np.max(np.abs(acc)):.3g})")
    return qpos, relax(qpos, aux)


def _aux_sensitivity(vehicle, A, nv, ns):
    # aux_rate = (k/d)(delta(q) - x) = 0  ->  dx/dq = -(d rate/dx)^-1 d rate/dq
    Rx = A[2 * nv:, 2 * nv:]
    Rq = A[2 * nv:, :nv]
    return -np.linalg.solve(Rx, Rq)


def _free_wheelsets(vehicle) -> tuple[str, ...]:
    if vehicle.options.mode != "free":
        return ()
    return tuple(f"wheelset_{i + 1}" for i in range(4))


def _native_tensions(vehicle, qpos) -> np.ndarray:
    if vehicle.nl_id.size == 0:
        return np.zeros(0)
    data = mujoco.MjData(vehicle.model)
    data.qpos[:] = qpos
    mujoco.mj_forward(vehicle.model, data)
    return vehicle.native_link_forces(data)


def solve_preloads(vehicle, *, tol=1e-7, max_iter=12, externals=()):
    """The vehicle with static preloads so that on perfect track it is at rest in its nominal pose.

    Fixed-point iteration: solve the static equilibrium (the vehicle sags), set the preload
    of every Bushing and Link with ``solve_preload`` to its elastic force there, restart
    from the nominal rigid pose (keeping the static modal deflection) and repeat until the
    rigid bodies stay within ``tol`` (m, rad) of nominal. The car body keeps its static
    elastic deflection. Returns a settled copy of ``vehicle`` (its own kernel tables with the
    preloads, a model copy with the native links' spring lengths, ``qpos0`` and ``aux0`` the
    equilibrium); ``vehicle`` itself is not changed.
    ``externals``: bound ForceElements taking part (the wheel-rail contact in mode "free").
    An external may offer ``seat(vehicle, qpos) -> qpos`` (start pose, e.g. wheelsets on the
    rails) and ``static_context()`` (a context manager active during the solution, e.g. the
    contact on perfect rails: the seed's start on perfect track).
    """
    # private, writeable copies of the tables; the working vehicle holds read-only views of them
    tables = tuple(np.array(t) for t in vehicle.tables)
    work = dataclasses.replace(vehicle, model=copy.copy(vehicle.model), tables=tuple(t.view() for t in tables))
    with contextlib.ExitStack() as stack:
        for el in externals:  # e.g. the contact on perfect rails (see WheelRailContact.static_context)
            if hasattr(el, "static_context"):
                stack.enter_context(el.static_context())
        qpos0, aux0 = _solve_preloads(work, tables, tol=tol, max_iter=max_iter, externals=externals)
    return dataclasses.replace(work, qpos0=qpos0, aux0=aux0, settled=True)


def _solve_preloads(vehicle, T, *, tol, max_iter, externals):
    """(qpos0, aux0) of the equilibrium; writes the preloads into the writeable tables ``T``
    behind ``vehicle.tables`` and the native links' spring lengths into ``vehicle.model``."""
    model = vehicle.model
    qpos_nom = vehicle.qpos0.copy()
    bu_elems = [e for e in vehicle.elements if isinstance(e, Bushing)]
    li_elems = [e for e in vehicle.elements if isinstance(e, Link) and e.name not in vehicle.native_links]
    bu_F0, li_F0 = T[_BUSHING_PRELOAD], T[_LINK_PRELOAD]
    start, aux = qpos_nom.copy(), vehicle.aux0
    for el in externals:  # e.g. the wheel-rail contact seats the free wheelsets on the rails
        if hasattr(el, "seat"):
            start = el.seat(vehicle, start)
    qpos_nom = start.copy()
    # free wheelsets are the supports of the linear load distribution (the contact is far from
    # linear at gravity * eps)
    fixed = [vehicle.dof_address(n) + j for n in _free_wheelsets(vehicle) for j in range(6)] if externals else []
    # 0. linear load distribution: equilibrium under gravity * eps (geometry stays linear),
    #    preloads = forces / eps; avoids self-stress from the large-sag geometry
    eps = 1e-4
    g_saved = model.opt.gravity.copy()
    model.opt.gravity[:] = g_saved * eps
    try:
        q_lin, aux_lin = static_equilibrium(vehicle, start, aux, tol=5e-11, externals=externals, fixed_dofs=fixed)
        _, _, out = vehicle.kernel_forces(q_lin, np.zeros(model.nv), aux_lin)
        t_lin = _native_tensions(vehicle, q_lin)
    finally:
        model.opt.gravity[:] = g_saved
    o = 0
    for i, e in enumerate(bu_elems):
        if e.solve_preload:
            bu_F0[i] = -out[o:o + 3] / eps
        o += 3
    for i, e in enumerate(li_elems):
        if e.solve_preload:
            li_F0[i] = out[o] / eps
        o += 1
    if vehicle.nl_id.size:
        model.tendon_lengthspring[vehicle.nl_id] -= (t_lin / eps / vehicle.nl_k)[:, None]
    if vehicle.n_modes:
        start[vehicle.mode_qadr] = q_lin[vehicle.mode_qadr] / eps
    for _ in range(max_iter):
        q1, aux = static_equilibrium(vehicle, start, aux, externals=externals)
        dev = np.zeros(model.nv)
        mujoco.mj_differentiatePos(model, dev, 1.0, qpos_nom, q1)
        if vehicle.n_modes:
            dev[vehicle.mode_dadr] = 0.0
        for name in _free_wheelsets(vehicle):  # positioned by the external contact, not by preloads
            a = vehicle.dof_address(name)
            dev[a:a + 6] = 0.0
        _, _, out = vehicle.kernel_forces(q1, np.zeros(model.nv), aux)
        t_native_eq = _native_tensions(vehicle, q1)
        if np.max(np.abs(dev)) < tol:
            break
        start = qpos_nom.copy()
        if vehicle.n_modes:
            start[vehicle.mode_qadr] = q1[vehicle.mode_qadr]
        for name in _free_wheelsets(vehicle):
            a = vehicle.qpos_address(name)
            start[a:a + 7] = q1[a:a + 7]
        # preload so that the equilibrium forces act at the target pose (nominal rigid + q_s)
        _, _, out_t = vehicle.kernel_forces(start, np.zeros(model.nv), aux)
        if vehicle.nl_id.size:
            # native tendon links: the spring length carries the preload, T = k (L - Ls)
            dT = t_native_eq - _native_tensions(vehicle, start)
            model.tendon_lengthspring[vehicle.nl_id] -= (dT / vehicle.nl_k)[:, None]
        o = 0
        for i, e in enumerate(bu_elems):
            if e.solve_preload:
                bu_F0[i] = bu_F0[i] + out_t[o:o + 3] - out[o:o + 3]
            o += 3
        for i, e in enumerate(li_elems):
            if e.solve_preload:
                li_F0[i] = li_F0[i] + out[o] - out_t[o]
            o += 1
    else:
        raise ModelError(f"vehicle '{vehicle.params.name}': preload iteration did not converge (deviation {np.max(np.abs(dev)):.3g})")
    return q1, aux
