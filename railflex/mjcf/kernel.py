"""Compiled (numba) hot path: body and attachment-point kinematics, built-in force laws,
generalised forces (2.25), and the run loop that calls ``mj_step`` without Python overhead.

Everything here works on flat arrays prepared by :mod:`railflex.mjcf.build` (the ``tables``
tuple, see :data:`TABLE_FIELDS`). State conventions are MuJoCo's: a free joint has
``qpos = (x, quat_wxyz)`` and ``qvel = (v_world, omega_local)``; its generalised force is
``(F_world, torque_local about the body origin)``.

Kinematics of a point with body-frame rest position ``r`` and (flexible) shapes
``Phi`` (3, n), ``Psi`` (3, n) on a body with pose ``(x, R)``, velocity ``(v, omega)``:
``p = x + R (r + Phi q)``, ``v_p = v + omega x R (r + Phi q) + R Phi q'``,
frame ``R (I + (Psi q)~)``, angular velocity ``omega + R Psi q'`` (2.1-2.5, first order in
q). A force ``F`` and moment ``L`` (world) at that point give ``F`` and
``(r + Phi q) x R^T F + R^T L`` on the rigid DOFs and ``Phi^T R^T F + Psi^T R^T L`` on the
modal DOFs (2.25).
"""

from __future__ import annotations

import ctypes
import functools
import os

import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

import railflex.numba_cache  # noqa: F401  (numba's disk cache: fresh after any railflex kernel change)
from railflex.compiled import address_f64, bare, call_controller, call_kernel

__all__ = ["TABLE_FIELDS", "compute_forces", "piezo_forces", "held_mean", "run_loop", "mj_step_address", "mj_function_address", "make_work",
           "floor_kinematics", "record_state", "record_outputs", "native_loop"]

TABLE_FIELDS = (
    # bodies (slot 0 = world)
    "b_kind", "b_qadr", "b_dadr", "b_presc", "b_nom",
    # flexible body
    "m_qadr", "m_dadr",
    # points
    "pt_body", "pt_r", "pt_phi", "pt_psi",
    # bushings
    "bu_a", "bu_b", "bu_E", "bu_k", "bu_d", "bu_kr", "bu_dr", "bu_F0", "bu_d0",
    # links
    "li_a", "li_b", "li_k", "li_d", "li_L0", "li_F0",
    # series spring-dampers
    "se_a", "se_b", "se_axis", "se_k", "se_d", "se_d0",
    # bump stops
    "bs_a", "bs_b", "bs_axis", "bs_c", "bs_x", "bs_f", "bs_n", "bs_d0",
    # anti-roll bars
    "ar_p", "ar_axis", "ar_k", "ar_d0",
    # prescribed point forces
    "pf_pt",
)


@numba.njit(cache=True, inline="always")
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@numba.njit(cache=True)
def _quat_mat(qw, qx, qy, qz, R):
    R[0, 0] = 1 - 2 * (qy * qy + qz * qz)
    R[0, 1] = 2 * (qx * qy - qz * qw)
    R[0, 2] = 2 * (qx * qz + qy * qw)
    R[1, 0] = 2 * (qx * qy + qz * qw)
    R[1, 1] = 1 - 2 * (qx * qx + qz * qz)
    R[1, 2] = 2 * (qy * qz - qx * qw)
    R[2, 0] = 2 * (qx * qz - qy * qw)
    R[2, 1] = 2 * (qy * qz + qx * qw)
    R[2, 2] = 1 - 2 * (qx * qx + qy * qy)


@numba.njit(cache=True)
def body_states(qpos, qvel, presc, b_kind, b_qadr, b_dadr, b_presc, b_nom, X, R, V, W):
    """Pose and velocity of every body slot: X (nb,3), R (nb,3,3), V (nb,3), W (nb,3) world."""
    nb = b_kind.shape[0]
    for b in range(nb):
        k = b_kind[b]
        if k == 0:
            for i in range(3):
                X[b, i] = b_nom[b, i]
                V[b, i] = 0.0
                W[b, i] = 0.0
                for j in range(3):
                    R[b, i, j] = 1.0 if i == j else 0.0
        elif k == 1:
            a = b_qadr[b]
            d = b_dadr[b]
            X[b, 0] = qpos[a]
            X[b, 1] = qpos[a + 1]
            X[b, 2] = qpos[a + 2]
            qw, qx, qy, qz = qpos[a + 3], qpos[a + 4], qpos[a + 5], qpos[a + 6]
            nrm = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
            _quat_mat(qw / nrm, qx / nrm, qy / nrm, qz / nrm, R[b])
            V[b, 0] = qvel[d]
            V[b, 1] = qvel[d + 1]
            V[b, 2] = qvel[d + 2]
            w0 = qvel[d + 3]
            w1 = qvel[d + 4]
            w2 = qvel[d + 5]
            for i in range(3):
                W[b, i] = R[b, i, 0] * w0 + R[b, i, 1] * w1 + R[b, i, 2] * w2
        else:  # prescribed (kinematic track input): (y, z, roll, y', z', roll')
            p = b_presc[b]
            X[b, 0] = b_nom[b, 0]
            X[b, 1] = b_nom[b, 1] + presc[p, 0]
            X[b, 2] = b_nom[b, 2] + presc[p, 1]
            c = np.cos(presc[p, 2])
            s = np.sin(presc[p, 2])
            R[b, 0, 0] = 1.0
            R[b, 0, 1] = 0.0
            R[b, 0, 2] = 0.0
            R[b, 1, 0] = 0.0
            R[b, 1, 1] = c
            R[b, 1, 2] = -s
            R[b, 2, 0] = 0.0
            R[b, 2, 1] = s
            R[b, 2, 2] = c
            V[b, 0] = 0.0
            V[b, 1] = presc[p, 3]
            V[b, 2] = presc[p, 4]
            W[b, 0] = presc[p, 5]
            W[b, 1] = 0.0
            W[b, 2] = 0.0


@numba.njit(cache=True, fastmath=True)
def point_states(qpos, qvel, vmid, presc, tab, X, R, V, W, RL, P, PV, PR, PW, PVm, PWm):
    """Attachment-point kinematics (module docstring). RL (np,3): deformed body-frame position.
    With ``vmid`` (nv,; empty: none) also the points' velocities PVm, PWm for that second
    velocity at the same pose (the velocity of the plain dampers, :func:`mid_velocity`; the
    bodies' rigid velocities from ``vmid`` as :func:`body_states` takes them from ``qvel``:
    free bodies from the velocity, prescribed ones their motion now), formed in the same
    modal sums.

    Modal sums are only formed for points on the flexible body (slot 1, the car body).
    """
    b_kind, b_dadr, b_presc, m_qadr, m_dadr = tab[0], tab[2], tab[3], tab[5], tab[6]
    pt_body, pt_r, pt_phi, pt_psi = tab[7], tab[8], tab[9], tab[10]
    nm = m_qadr.shape[0]
    npt = pt_body.shape[0]
    mid = vmid.shape[0] > 0
    for p in range(npt):
        b = pt_body[p]
        r0 = pt_r[p, 0]
        r1 = pt_r[p, 1]
        r2 = pt_r[p, 2]
        u0 = u1 = u2 = 0.0
        t0 = t1 = t2 = 0.0
        d0 = d1 = d2 = 0.0
        um0 = um1 = um2 = 0.0
        dm0 = dm1 = dm2 = 0.0
        if b == 1:
            # two loops, not one (measured, compute_forces in one process, old and new alternating):
            # one loop over an alias of qvel when there is no mid velocity, 15 % slower on the beam
            # vehicle (5.6 against 4.8 us); one loop with the caller passing qvel as the second
            # velocity (two call sites), 8 % slower (beam 5.5 against 5.1 us, metro 5.8 against 5.4)
            if mid:
                for k in range(nm):
                    qk = qpos[m_qadr[k]]
                    vk = qvel[m_dadr[k]]
                    wk = vmid[m_dadr[k]]
                    f0 = pt_phi[p, 0, k]
                    f1 = pt_phi[p, 1, k]
                    f2 = pt_phi[p, 2, k]
                    g0 = pt_psi[p, 0, k]
                    g1 = pt_psi[p, 1, k]
                    g2 = pt_psi[p, 2, k]
                    r0 += f0 * qk
                    r1 += f1 * qk
                    r2 += f2 * qk
                    u0 += f0 * vk
                    u1 += f1 * vk
                    u2 += f2 * vk
                    t0 += g0 * qk
                    t1 += g1 * qk
                    t2 += g2 * qk
                    d0 += g0 * vk
                    d1 += g1 * vk
                    d2 += g2 * vk
                    um0 += f0 * wk
                    um1 += f1 * wk
                    um2 += f2 * wk
                    dm0 += g0 * wk
                    dm1 += g1 * wk
                    dm2 += g2 * wk
            else:
                for k in range(nm):
                    qk = qpos[m_qadr[k]]
                    vk = qvel[m_dadr[k]]
                    f0 = pt_phi[p, 0, k]
                    f1 = pt_phi[p, 1, k]
                    f2 = pt_phi[p, 2, k]
                    g0 = pt_psi[p, 0, k]
                    g1 = pt_psi[p, 1, k]
                    g2 = pt_psi[p, 2, k]
                    r0 += f0 * qk
                    r1 += f1 * qk
                    r2 += f2 * qk
                    u0 += f0 * vk
                    u1 += f1 * vk
                    u2 += f2 * vk
                    t0 += g0 * qk
                    t1 += g1 * qk
                    t2 += g2 * qk
                    d0 += g0 * vk
                    d1 += g1 * vk
                    d2 += g2 * vk
        RL[p, 0] = r0
        RL[p, 1] = r1
        RL[p, 2] = r2
        for i in range(3):
            Ri0 = R[b, i, 0]
            Ri1 = R[b, i, 1]
            Ri2 = R[b, i, 2]
            P[p, i] = X[b, i] + Ri0 * r0 + Ri1 * r1 + Ri2 * r2
            PV[p, i] = V[b, i] + Ri0 * u0 + Ri1 * u1 + Ri2 * u2
            PW[p, i] = W[b, i] + Ri0 * d0 + Ri1 * d1 + Ri2 * d2
            # frame R (I + th~)
            PR[p, i, 0] = Ri0 + Ri1 * t2 - Ri2 * t1
            PR[p, i, 1] = Ri1 - Ri0 * t2 + Ri2 * t0
            PR[p, i, 2] = Ri2 + Ri0 * t1 - Ri1 * t0
        w0 = W[b, 0]
        w1 = W[b, 1]
        w2 = W[b, 2]
        rw0 = P[p, 0] - X[b, 0]
        rw1 = P[p, 1] - X[b, 1]
        rw2 = P[p, 2] - X[b, 2]
        PV[p, 0] += w1 * rw2 - w2 * rw1
        PV[p, 1] += w2 * rw0 - w0 * rw2
        PV[p, 2] += w0 * rw1 - w1 * rw0
        if not mid:
            continue
        # the body's rigid velocity at vmid
        kind = b_kind[b]
        v0 = v1 = v2 = 0.0
        w0 = w1 = w2 = 0.0
        if kind == 1:
            d = b_dadr[b]
            v0 = vmid[d]
            v1 = vmid[d + 1]
            v2 = vmid[d + 2]
            o0 = vmid[d + 3]
            o1 = vmid[d + 4]
            o2 = vmid[d + 5]
            w0 = R[b, 0, 0] * o0 + R[b, 0, 1] * o1 + R[b, 0, 2] * o2
            w1 = R[b, 1, 0] * o0 + R[b, 1, 1] * o1 + R[b, 1, 2] * o2
            w2 = R[b, 2, 0] * o0 + R[b, 2, 1] * o1 + R[b, 2, 2] * o2
        elif kind != 0:  # prescribed: the motion at the step's time, as body_states
            q = b_presc[b]
            v1 = presc[q, 3]
            v2 = presc[q, 4]
            w0 = presc[q, 5]
        PVm[p, 0] = v0 + R[b, 0, 0] * um0 + R[b, 0, 1] * um1 + R[b, 0, 2] * um2 + w1 * rw2 - w2 * rw1
        PVm[p, 1] = v1 + R[b, 1, 0] * um0 + R[b, 1, 1] * um1 + R[b, 1, 2] * um2 + w2 * rw0 - w0 * rw2
        PVm[p, 2] = v2 + R[b, 2, 0] * um0 + R[b, 2, 1] * um1 + R[b, 2, 2] * um2 + w0 * rw1 - w1 * rw0
        PWm[p, 0] = w0 + R[b, 0, 0] * dm0 + R[b, 0, 1] * dm1 + R[b, 0, 2] * dm2
        PWm[p, 1] = w1 + R[b, 1, 0] * dm0 + R[b, 1, 1] * dm1 + R[b, 1, 2] * dm2
        PWm[p, 2] = w2 + R[b, 2, 0] * dm0 + R[b, 2, 1] * dm1 + R[b, 2, 2] * dm2


@numba.njit(cache=True, inline="always")
def _damped_bushing(bu_d, bu_dr, e):
    return (bu_d[e, 0] != 0.0 or bu_d[e, 1] != 0.0 or bu_d[e, 2] != 0.0 or bu_dr[e, 0] != 0.0
            or bu_dr[e, 1] != 0.0 or bu_dr[e, 2] != 0.0)


@numba.njit(cache=True, inline="always")
def mid_velocity(qvel, qvel_before, out):
    """``out = qvel + (qvel - qvel_before) / 2``: the velocity at the step's time t_n.

    MuJoCo's semi-implicit Euler keeps its velocities at the half steps (:func:`held_mean`):
    ``qvel`` is v(t_n - h/2), ``qvel_before`` the last step's, v(t_n - 3h/2). A damper force
    c v evaluated with ``qvel`` lags by h/2, which for a spring-damper k, c at the angular
    frequency w acts as a stiffness change c w^2 h / 2: at 1 ms the metro's primary dampers (6
    kN s/m on 1.1 MN/m) at the car body's 9 Hz bending, 0.9 %, and metro-curve's floor Wk came
    out 1.0 % above a 0.125 ms run (0.17 % with the primary dampers removed). The linear
    extrapolation to t_n is second order; it is used by the plain dampers (bushings, links),
    not by the series spring-dampers, whose exact update over the step takes the velocity of
    its middle, which ``qvel`` is (``element_forces``). The controllers sample the modal
    velocities at t_n the same way (full-state feedback on metro-straight at 1 ms: Wk 1.0 % off
    a 0.125 ms run with ``qvel``, 0.26 % with this)."""
    for i in range(qvel.shape[0]):
        out[i] = qvel[i] + 0.5 * (qvel[i] - qvel_before[i])


@numba.njit(cache=True)
def _frame(PR, p, E, Ra):
    for i in range(3):
        for j in range(3):
            Ra[i, j] = PR[p, i, 0] * E[0, j] + PR[p, i, 1] * E[1, j] + PR[p, i, 2] * E[2, j]


@numba.njit(cache=True, fastmath=True)
def element_forces(tab, P, PV, PR, PW, PVm, PWm, mid, aux, FP, LP, aux_rate, out, h, S3, V3):
    """Forces of all built-in elements at the point states. FP/LP (np,3) world point forces
    and moments (accumulated), aux_rate (nse,) series-element state rates, out: recorded
    element outputs (bushing force on b in its frame (3 each), link tension, series force,
    bump-stop force, anti-roll-bar link force). With ``mid`` the damped bushings and links take
    the point velocities PVm, PWm (:func:`mid_velocity`, :func:`point_states`), everything
    else PV, PW."""
    (b_kind, b_qadr, b_dadr, b_presc, b_nom, m_qadr, m_dadr, pt_body, pt_r, pt_phi, pt_psi,
     bu_a, bu_b, bu_E, bu_k, bu_d, bu_kr, bu_dr, bu_F0, bu_d0,
     li_a, li_b, li_k, li_d, li_L0, li_F0,
     se_a, se_b, se_axis, se_k, se_d, se_d0,
     bs_a, bs_b, bs_axis, bs_c, bs_x, bs_f, bs_n, bs_d0,
     ar_p, ar_axis, ar_k, ar_d0, pf_pt, _m_c_ex) = tab
    Ra = S3[0]
    Rb = S3[1]
    dp = V3[0]
    dv = V3[1]
    tmp = V3[2]
    f = V3[3]
    m = V3[4]
    o = 0
    for e in range(bu_a.shape[0]):
        a = bu_a[e]
        b = bu_b[e]
        _frame(PR, a, bu_E[e], Ra)
        for i in range(3):
            dp[i] = P[b, i] - P[a, i]
        Vq, Wq = (PVm, PWm) if mid and _damped_bushing(bu_d, bu_dr, e) else (PV, PW)
        _cross(Wq[a], dp, tmp)
        for i in range(3):
            dv[i] = Vq[b, i] - Vq[a, i] - tmp[i]
        for j in range(3):
            d = Ra[0, j] * dp[0] + Ra[1, j] * dp[1] + Ra[2, j] * dp[2] - bu_d0[e, j]
            vel = Ra[0, j] * dv[0] + Ra[1, j] * dv[1] + Ra[2, j] * dv[2]
            f[j] = -(bu_F0[e, j] + bu_k[e, j] * d + bu_d[e, j] * vel)
            out[o + j] = f[j]
        o += 3
        for i in range(3):
            Fw = Ra[i, 0] * f[0] + Ra[i, 1] * f[1] + Ra[i, 2] * f[2]
            FP[b, i] += Fw
            FP[a, i] -= Fw
        if bu_kr[e, 0] + bu_kr[e, 1] + bu_kr[e, 2] + bu_dr[e, 0] + bu_dr[e, 1] + bu_dr[e, 2] > 0.0:
            _frame(PR, b, bu_E[e], Rb)
            # relative rotation Ra^T Rb ~ I + th~
            for j in range(3):
                j1 = (j + 1) % 3
                j2 = (j + 2) % 3
                # th_j = 0.5 (Rrel[j2, j1] - Rrel[j1, j2]), Rrel = Ra^T Rb
                r21 = Ra[0, j2] * Rb[0, j1] + Ra[1, j2] * Rb[1, j1] + Ra[2, j2] * Rb[2, j1]
                r12 = Ra[0, j1] * Rb[0, j2] + Ra[1, j1] * Rb[1, j2] + Ra[2, j1] * Rb[2, j2]
                th = 0.5 * (r21 - r12)
                wr = (Ra[0, j] * (Wq[b, 0] - Wq[a, 0]) + Ra[1, j] * (Wq[b, 1] - Wq[a, 1])
                      + Ra[2, j] * (Wq[b, 2] - Wq[a, 2]))
                m[j] = -(bu_kr[e, j] * th + bu_dr[e, j] * wr)
            for i in range(3):
                Lw = Ra[i, 0] * m[0] + Ra[i, 1] * m[1] + Ra[i, 2] * m[2]
                LP[b, i] += Lw
                LP[a, i] -= Lw
    for e in range(li_a.shape[0]):
        a = li_a[e]
        b = li_b[e]
        for i in range(3):
            dp[i] = P[b, i] - P[a, i]
            dv[i] = (PVm[b, i] - PVm[a, i]) if mid and li_d[e] != 0.0 else (PV[b, i] - PV[a, i])
        L = np.sqrt(dp[0] ** 2 + dp[1] ** 2 + dp[2] ** 2)
        Ld = (dp[0] * dv[0] + dp[1] * dv[1] + dp[2] * dv[2]) / L
        T = li_F0[e] + li_k[e] * (L - li_L0[e]) + li_d[e] * Ld
        out[o] = T
        o += 1
        for i in range(3):
            Fw = -T * dp[i] / L
            FP[b, i] += Fw
            FP[a, i] -= Fw
    for e in range(se_a.shape[0]):
        # Maxwell element, state = force T: T' = k delta' - T k / d (railflex.mjcf.elements)
        a = se_a[e]
        b = se_b[e]
        ddot = 0.0
        for i in range(3):
            dp[i] = P[b, i] - P[a, i]
        _cross(PW[a], dp, dv)
        for i in range(3):
            n_i = PR[a, i, 0] * se_axis[e, 0] + PR[a, i, 1] * se_axis[e, 1] + PR[a, i, 2] * se_axis[e, 2]
            tmp[i] = n_i
            ddot += n_i * (PV[b, i] - PV[a, i] - dv[i])
        if h > 0.0:
            # exact update over the step with delta' held: applied force = end-of-step force
            ex = np.exp(-se_k[e] / se_d[e] * h)
            T = aux[e] * ex + se_d[e] * ddot * (1.0 - ex)
            aux_rate[e] = T  # the loop stores it as the next state
        else:
            T = aux[e]
            aux_rate[e] = se_k[e] * ddot - aux[e] * se_k[e] / se_d[e]
        out[o] = T
        o += 1
        for i in range(3):
            FP[b, i] -= T * tmp[i]
            FP[a, i] += T * tmp[i]
    for e in range(bs_a.shape[0]):
        a = bs_a[e]
        b = bs_b[e]
        delta = -bs_d0[e]
        for i in range(3):
            n_i = PR[a, i, 0] * bs_axis[e, 0] + PR[a, i, 1] * bs_axis[e, 1] + PR[a, i, 2] * bs_axis[e, 2]
            tmp[i] = n_i
            delta += n_i * (P[b, i] - P[a, i])
        pen = abs(delta) - bs_c[e]
        F = 0.0
        if pen > 0.0:
            nt = bs_n[e]
            j = 0
            while j < nt - 2 and bs_x[e, j + 1] < pen:
                j += 1
            slope = (bs_f[e, j + 1] - bs_f[e, j]) / (bs_x[e, j + 1] - bs_x[e, j])
            F = bs_f[e, j] + slope * (pen - bs_x[e, j])
            if delta < 0.0:
                F = -F
        out[o] = F
        o += 1
        for i in range(3):
            FP[b, i] -= F * tmp[i]
            FP[a, i] += F * tmp[i]
    for e in range(ar_p.shape[0]):
        al = ar_p[e, 0]
        bl = ar_p[e, 1]
        arr = ar_p[e, 2]
        br = ar_p[e, 3]
        dl = 0.0
        dr = 0.0
        for i in range(3):
            n_i = PR[al, i, 0] * ar_axis[e, 0] + PR[al, i, 1] * ar_axis[e, 1] + PR[al, i, 2] * ar_axis[e, 2]
            tmp[i] = n_i
            dl += n_i * (P[bl, i] - P[al, i])
            dr += n_i * (P[br, i] - P[arr, i])
        T = ar_k[e] * (dl - dr - ar_d0[e])
        out[o] = T
        o += 1
        for i in range(3):
            FP[bl, i] -= T * tmp[i]
            FP[al, i] += T * tmp[i]
            FP[br, i] += T * tmp[i]
            FP[arr, i] -= T * tmp[i]


@numba.njit(cache=True, fastmath=True)
def generalised_forces(tab, R, RL, FP, LP, qfrc):
    """Map point forces/moments (world) to generalised forces (2.25), added to qfrc."""
    b_kind = tab[0]
    b_dadr = tab[2]
    m_dadr = tab[6]
    pt_body = tab[7]
    pt_phi = tab[9]
    pt_psi = tab[10]
    nm = m_dadr.shape[0]
    for p in range(pt_body.shape[0]):
        b = pt_body[p]
        if b_kind[b] != 1:
            continue
        d = b_dadr[b]
        F0 = FP[p, 0]
        F1 = FP[p, 1]
        F2 = FP[p, 2]
        L0 = LP[p, 0]
        L1 = LP[p, 1]
        L2 = LP[p, 2]
        # body-frame components R^T F, R^T L
        Fl0 = R[b, 0, 0] * F0 + R[b, 1, 0] * F1 + R[b, 2, 0] * F2
        Fl1 = R[b, 0, 1] * F0 + R[b, 1, 1] * F1 + R[b, 2, 1] * F2
        Fl2 = R[b, 0, 2] * F0 + R[b, 1, 2] * F1 + R[b, 2, 2] * F2
        Ll0 = R[b, 0, 0] * L0 + R[b, 1, 0] * L1 + R[b, 2, 0] * L2
        Ll1 = R[b, 0, 1] * L0 + R[b, 1, 1] * L1 + R[b, 2, 1] * L2
        Ll2 = R[b, 0, 2] * L0 + R[b, 1, 2] * L1 + R[b, 2, 2] * L2
        qfrc[d] += F0
        qfrc[d + 1] += F1
        qfrc[d + 2] += F2
        r0 = RL[p, 0]
        r1 = RL[p, 1]
        r2 = RL[p, 2]
        # torque about the body origin in body axes: (r + Phi q) x R^T F + R^T L
        qfrc[d + 3] += r1 * Fl2 - r2 * Fl1 + Ll0
        qfrc[d + 4] += r2 * Fl0 - r0 * Fl2 + Ll1
        qfrc[d + 5] += r0 * Fl1 - r1 * Fl0 + Ll2
        if b == 1:
            moment = L0 != 0.0 or L1 != 0.0 or L2 != 0.0  # most points carry none: skip the psi terms
            for k in range(nm):
                g = pt_phi[p, 0, k] * Fl0 + pt_phi[p, 1, k] * Fl1 + pt_phi[p, 2, k] * Fl2
                if moment:
                    g += pt_psi[p, 0, k] * Ll0
                    g += pt_psi[p, 1, k] * Ll1
                    g += pt_psi[p, 2, k] * Ll2
                qfrc[m_dadr[k]] += g


@numba.njit(cache=True)
def compute_forces(tab, qpos, qvel, vmid, aux, presc, pforce, qfrc, aux_rate, out, work, h):
    """Overwrite ``qfrc`` (nv,) with the built-in generalised forces at (qpos, qvel, aux).

    presc (n_presc, 6): prescribed body motions now; pforce (n_pf, 3): prescribed point
    forces (world, N) now; out: element outputs; work: tuple of scratch arrays from
    :func:`make_work`; h: 0 for the continuous right-hand side (aux_rate = state rates),
    else the time step (series elements return their end-of-step force in aux_rate).
    ``vmid`` (nv,): the velocity of the plain dampers (bushings, links), in a time step the
    :func:`mid_velocity`; empty: ``qvel`` (continuous-time evaluations).
    """
    X, R, V, W, RL, P, PV, PR, PW, FP, LP, S3, V3, PVm, PWm = work
    body_states(qpos, qvel, presc, tab[0], tab[1], tab[2], tab[3], tab[4], X, R, V, W)
    point_states(qpos, qvel, vmid, presc, tab, X, R, V, W, RL, P, PV, PR, PW, PVm, PWm)
    mid = vmid.shape[0] > 0
    FP[:, :] = 0.0
    LP[:, :] = 0.0
    pf_pt = tab[44]
    for j in range(pf_pt.shape[0]):
        for i in range(3):
            FP[pf_pt[j], i] += pforce[j, i]
    element_forces(tab, P, PV, PR, PW, PVm, PWm, mid, aux, FP, LP, aux_rate, out, h, S3, V3)
    qfrc[:] = 0.0
    generalised_forces(tab, R, RL, FP, LP, qfrc)
    # explicit share of the modal damping (the rest is MuJoCo joint damping, implicit)
    m_dadr = tab[6]
    c_ex = tab[45]
    for k in range(m_dadr.shape[0]):
        qfrc[m_dadr[k]] -= c_ex[k] * qvel[m_dadr[k]]



@numba.njit(cache=True, inline="always")
def held_mean(ctrl_before, ctrl, out):
    """``out = (ctrl_before + ctrl) / 2``: the voltages a step integrates when ``ctrl`` is held
    from the step's start time t_n on and ``ctrl_before`` was held up to it (zero-order hold).

    MuJoCo's semi-implicit Euler, v_{n+1} = v_n + h a(q_n, v_n, f_n), q_{n+1} = q_n + h v_{n+1},
    keeps its velocities at the half steps: the force of step n stands for the impulse over
    [t_n - h/2, t_n + h/2]. A held input that switches at t_n has there the mean of the values
    before and after; the new value alone would apply every change h/2 early, a loop delay
    short by half a step that depends on the step (at 1 ms metro-straight's observer Wk came
    out 3.2 % off a 0.125 ms run, 0.35 % with the mean). With the mean a free mass under a held
    force is integrated exactly (tests/test_mjcf_held_input.py). Where the voltages did not
    change, ``out`` equals ``ctrl`` bit for bit. Inputs that are point values of a continuous
    signal at t_n (``Simulation.run(actuator_forces=...)`` without ``hold_forces``) are not
    held: the run passes them with ``ctrl_before = ctrl``."""
    for j in range(ctrl.shape[0]):
        out[j] = 0.5 * (ctrl_before[j] + ctrl[j])

@numba.njit(cache=True, fastmath=True)
def piezo_forces(qpos, m_qadr, m_dadr, ctrl, act_G, act_fv, act_k, qfrc):
    """Add the piezo actuators' generalised modal forces to ``qfrc`` (nv,): per actuator the
    elongation ``s = g . q`` and ``g (f_v U - k_st s)`` (2.45, 4.9; ``act_G`` (n_act, n) rows
    g, ``act_fv`` N/V, ``act_k`` N/m, ``ctrl`` (n_act,) V) -- what a fixed tendon with a
    motor and tendon stiffness gives in MuJoCo, without its position kinematics."""
    nm = m_qadr.shape[0]
    for j in range(act_G.shape[0]):
        st = 0.0
        for k in range(nm):
            st += act_G[j, k] * qpos[m_qadr[k]]
        f = act_fv[j] * ctrl[j] - act_k[j] * st
        for k in range(nm):
            qfrc[m_dadr[k]] += act_G[j, k] * f


def make_work(n_bodies: int, n_points: int):
    """Scratch arrays for :func:`compute_forces`."""
    nb, npt = n_bodies, n_points
    return (np.zeros((nb, 3)), np.zeros((nb, 3, 3)), np.zeros((nb, 3)), np.zeros((nb, 3)),
            np.zeros((npt, 3)), np.zeros((npt, 3)), np.zeros((npt, 3)), np.zeros((npt, 3, 3)),
            np.zeros((npt, 3)), np.zeros((npt, 3)), np.zeros((npt, 3)), np.zeros((2, 3, 3)), np.zeros((8, 3)),
            np.zeros((npt, 3)), np.zeros((npt, 3)))


@numba.njit(cache=True)
def floor_kinematics(qpos, qvel, qacc, cb_qadr, cb_dadr, m_qadr, m_dadr, fp_r, fp_phi, pos, vel, acc, S, T):
    """World position, velocity and acceleration (rigid + elastic) of car-body points.

    fp_r (nf,3) rest positions (body frame), fp_phi (nf,3,n) shapes; outputs (nf,3);
    S (3,3), T (8,3) scratch.
    ``a = a_o + R (alpha x r' + omega x (omega x r') + 2 omega x Phi q' + Phi q'')`` with
    body-frame omega, alpha and ``r' = r + Phi q``.
    """
    a = cb_qadr
    d = cb_dadr
    R = S
    qw, qx, qy, qz = qpos[a + 3], qpos[a + 4], qpos[a + 5], qpos[a + 6]
    nrm = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    _quat_mat(qw / nrm, qx / nrm, qy / nrm, qz / nrm, R)
    w = qvel[d + 3:d + 6]
    al = qacc[d + 3:d + 6]
    nm = m_qadr.shape[0]
    r = T[0]
    u = T[1]
    ua = T[2]
    t1 = T[3]
    t2 = T[4]
    t3 = T[5]
    loc_v = T[6]
    loc_a = T[7]
    for p in range(fp_r.shape[0]):
        # the modal sums, each modal coordinate read once for the three components
        s0, s1, s2 = fp_r[p, 0], fp_r[p, 1], fp_r[p, 2]
        v0 = v1 = v2 = 0.0
        a0 = a1 = a2 = 0.0
        for k in range(nm):
            qk = qpos[m_qadr[k]]
            vk = qvel[m_dadr[k]]
            ak = qacc[m_dadr[k]]
            f0 = fp_phi[p, 0, k]
            f1 = fp_phi[p, 1, k]
            f2 = fp_phi[p, 2, k]
            s0 += f0 * qk
            s1 += f1 * qk
            s2 += f2 * qk
            v0 += f0 * vk
            v1 += f1 * vk
            v2 += f2 * vk
            a0 += f0 * ak
            a1 += f1 * ak
            a2 += f2 * ak
        r[0], r[1], r[2] = s0, s1, s2
        u[0], u[1], u[2] = v0, v1, v2
        ua[0], ua[1], ua[2] = a0, a1, a2
        _cross(w, r, t1)
        for i in range(3):
            loc_v[i] = t1[i] + u[i]
        _cross(al, r, t2)
        _cross(w, t1, t3)
        _cross(w, u, t1)
        for i in range(3):
            loc_a[i] = t2[i] + t3[i] + 2.0 * t1[i] + ua[i]
        for i in range(3):
            pos[p, i] = qpos[a + i] + R[i, 0] * r[0] + R[i, 1] * r[1] + R[i, 2] * r[2]
            vel[p, i] = qvel[d + i] + R[i, 0] * loc_v[0] + R[i, 1] * loc_v[1] + R[i, 2] * loc_v[2]
            acc[p, i] = qacc[d + i] + R[i, 0] * loc_a[0] + R[i, 1] * loc_a[1] + R[i, 2] * loc_a[2]


@intrinsic
def _call_void_pp(typingctx, fptr, a, b):
    """Call the C function ``void f(void*, void*)`` at address ``fptr`` (int64) with the
    addresses ``a``, ``b``: MuJoCo's ``mj_step(m, d)`` from compiled code. The address is
    a run-time argument, so the calling function can be cached on disk."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        fp, x, y = args
        i8p = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i8p])
        f = builder.inttoptr(fp, fnty.as_pointer())
        builder.call(f, [builder.inttoptr(x, i8p), builder.inttoptr(y, i8p)])
        return context.get_dummy_value()

    return sig, codegen


@functools.lru_cache(maxsize=8)
def mj_function_address(name: str) -> int:
    """Address of MuJoCo's C function ``name`` (``void f(const mjModel*, mjData*)``, e.g.
    ``mj_step``, ``mj_kinematics``) in the shared library the bindings use (0 if absent)."""
    import mujoco

    libdir = os.path.dirname(mujoco.__file__)
    names = [f for f in os.listdir(libdir) if f.startswith("libmujoco.so")]
    if not names:  # pragma: no cover - platform without the bundled shared library
        return 0
    lib = ctypes.CDLL(os.path.join(libdir, sorted(names)[-1]))
    return int(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value)


def mj_step_address() -> int:
    """Address of MuJoCo's C ``mj_step`` (0 if absent)."""
    return mj_function_address("mj_step")


@numba.njit(cache=True, nogil=True)
def run_loop(step_addr, mp, dp, n, dt, qpos, qvel, qacc, qfrc, aux, presc_seq, pf_seq, tab, work, el_out, aux_rate,
         rec_every, rec_i0, s0, t0, ctrl, act_G, act_fv, act_k, sen_C, cb_qadr, cb_dadr, fp_r, fp_phi,
         r_t, r_qpos, r_qvel, r_fpos, r_fvel, r_facc, r_el, r_volt, r_aforce, r_stroke, r_sens,
         ten_length, ten_velocity, nl_id, nl_k, nl_d, nl_Ls,
         kin_addr, ext_fn, ext_ctx, mj_addr, mj_dims, ext_oaddr, ext_olen, r_ext, piezo_on,
         ctl_addr, ctl_every, ctl_k0, ctl_t0, ctl_y, ctl_q, ctl_qd, ctl_u, vmin, vmax, ctrl_before, qvel_before):
    """The compiled run loop: ``run_loop(mj_step_address(), m._address, d._address, n, dt,
    qpos, qvel, qacc, qfrc_applied, aux, presc_seq, pf_seq, tab, work, el_out, aux_rate,
    rec_every, rec_i0, s0, t0, ctrl, ...)`` runs ``n`` steps; before each step it writes the
    built-in generalised forces to ``qfrc_applied``, then (if ``kin_addr``) calls
    ``mj_kinematics`` and the compiled force-element kernels ``ext_fn`` (addresses, contexts
    ``ext_ctx``; :mod:`railflex.compiled`; ``mj_addr`` = addresses of qpos, qvel, xpos,
    xmat, qfrc_applied, ``mj_dims`` = nq, nv, nbody), which add to it; after the step it
    advances the series-element states and records every ``rec_every``-th step
    (:func:`record_state` before it, :func:`record_outputs` after it: the element outputs
    computed before the step, which ``mj_step`` leaves alone, and those at ``ext_oaddr`` of
    length ``ext_olen`` into ``r_ext``). Returns the next record
    index. ``piezo_on`` (bool): the piezo actuator forces (:func:`piezo_forces`, voltages
    ``ctrl``) are added to the built-in forces (``BuildOptions(piezo="kernel")``); otherwise
    ``ctrl`` is MuJoCo's ``data.ctrl`` driving tendon motors. Compiled controller
    (:class:`railflex.compiled.CompiledController`): with ``ctl_addr`` = (function,
    context, addresses of ``ctl_y``, ``ctl_q``, ``ctl_qd``, ``ctl_u``) and ``ctl_addr[0] != 0``,
    at every step ``s0 + s`` that is a multiple of ``ctl_every`` (before the forces) the loop
    forms ``y = sen_C q``, ``q``, ``qd`` (modal), calls it at ``t = ctl_t0 + (ctl_k0 + s0 + s) dt``
    (``ctl_t0 = 0``, ``ctl_k0`` = the run's first step index: exactly ``k dt``, as the native
    engine) and
    writes ``clip(u, vmin, vmax)`` to ``ctrl`` (held until the next call). ``ctrl_before``
    (n_act,): the voltages held during the step before the first one (updated in place: after
    the loop, those of its last step); every step integrates :func:`held_mean` of the voltages
    held before and from its start (in MuJoCo's ``ctrl`` for the step, for tendon motors).
    ``qvel_before`` (nv,): the velocity of the step before the first one (updated in place: after
    the loop, that of its last step); the plain dampers take :func:`mid_velocity`, and so does
    the controller's ``qd``. Runs
    without the GIL: independent simulations can run in parallel threads."""
    # views without reference counts for the calls in the loop (railflex.compiled.bare)
    qpos, qvel, qacc, qfrc, aux, presc_seq, pf_seq, tab, work, el_out, aux_rate = bare(
        (qpos, qvel, qacc, qfrc, aux, presc_seq, pf_seq)) + (bare(tab), bare(work)) + bare((el_out, aux_rate))
    ctrl, act_G, act_fv, act_k, sen_C, fp_r, fp_phi = bare((ctrl, act_G, act_fv, act_k, sen_C, fp_r, fp_phi))
    r_t, r_qpos, r_qvel, r_fpos, r_fvel, r_facc, r_el, r_volt, r_aforce, r_stroke, r_sens = bare(
        (r_t, r_qpos, r_qvel, r_fpos, r_fvel, r_facc, r_el, r_volt, r_aforce, r_stroke, r_sens))
    ten_length, ten_velocity, nl_id, nl_k, nl_d, nl_Ls = bare((ten_length, ten_velocity, nl_id, nl_k, nl_d, nl_Ls))
    ext_fn, ext_ctx, mj_addr, mj_dims, ext_oaddr, ext_olen, r_ext = bare(
        (ext_fn, ext_ctx, mj_addr, mj_dims, ext_oaddr, ext_olen, r_ext))
    ctl_addr, ctl_y, ctl_q, ctl_qd, ctl_u, vmin, vmax = bare((ctl_addr, ctl_y, ctl_q, ctl_qd, ctl_u, vmin, vmax))
    ctrl_before, qvel_before = bare((ctrl_before, qvel_before))
    ctrl_step = np.empty(ctrl.shape[0])  # the voltages the step integrates (held_mean)
    vmid = np.empty(qvel.shape[0])  # the dampers' velocity (mid_velocity)
    m_qadr = tab[5]
    m_dadr = tab[6]
    nm = m_qadr.shape[0]
    ri = rec_i0
    nrec = r_t.shape[0]
    fk_S = np.empty((3, 3))
    fk_T = np.empty((8, 3))
    fk_q = np.empty(nm)
    ctl_fn = ctl_addr[0]
    n_act = ctl_u.shape[0]
    n_s = ctl_y.shape[0]
    for s in range(n):
        mid_velocity(qvel, qvel_before, vmid)
        if ctl_fn != 0 and (s0 + s) % ctl_every == 0:
            for k in range(nm):
                ctl_q[k] = qpos[m_qadr[k]]
                ctl_qd[k] = vmid[m_dadr[k]]
            for j in range(n_s):
                y = 0.0
                for k in range(nm):
                    y += sen_C[j, k] * ctl_q[k]
                ctl_y[j] = y
            call_controller(ctl_fn, ctl_t0 + (ctl_k0 + s0 + s) * dt, ctl_addr[2], n_s, ctl_addr[3], ctl_addr[4], nm,
                            ctl_addr[5], 0, ctl_addr[5], n_act, ctl_addr[1])
            for j in range(n_act):
                v = ctl_u[j]
                if v < vmin[j]:
                    v = vmin[j]
                if v > vmax[j]:
                    v = vmax[j]
                ctrl[j] = v
        compute_forces(tab, qpos, qvel, vmid, aux, presc_seq[s], pf_seq[s], qfrc, aux_rate, el_out, work, dt)
        held_mean(ctrl_before, ctrl, ctrl_step)
        if piezo_on:
            piezo_forces(qpos, m_qadr, m_dadr, ctrl_step, act_G, act_fv, act_k, qfrc)
        else:  # tendon motors: MuJoCo's ctrl takes the step's voltages, the held ones come back after it
            _swap(ctrl, ctrl_step)
        if ext_fn.shape[0] > 0:
            if kin_addr != 0:
                _call_void_pp(kin_addr, mp, dp)
            te = t0 + s * dt
            for j in range(ext_fn.shape[0]):
                call_kernel(ext_fn[j], te, mj_addr[0], mj_addr[1], mj_addr[2], mj_addr[3], mj_addr[4],
                            mj_dims[0], mj_dims[1], mj_dims[2], ext_ctx[j])
        record = ((s0 + s) % rec_every == 0) and ri < nrec
        if record:
            record_state(ri, t0 + s * dt, qpos, qvel, r_t, r_qpos, r_qvel)
        for i in range(qvel.shape[0]):
            qvel_before[i] = qvel[i]
        _call_void_pp(step_addr, mp, dp)
        if not piezo_on:
            _swap(ctrl, ctrl_step)
        for j in range(ctrl.shape[0]):
            ctrl_before[j] = ctrl[j]
        # series spring-dampers: their end-of-step force is the next state
        for e in range(aux.shape[0]):
            aux[e] = aux_rate[e]
        if record:
            record_outputs(ri, el_out, ext_oaddr, ext_olen, ten_length, ten_velocity, nl_id, nl_k, nl_d, nl_Ls, qacc,
                           m_qadr, m_dadr, cb_qadr, cb_dadr, fp_r, fp_phi, ctrl, act_G, act_fv, act_k, sen_C,
                           r_qpos, r_qvel, r_el, r_ext, r_fpos, r_fvel, r_facc, r_volt, r_aforce, r_stroke, r_sens,
                           fk_S, fk_T, fk_q)
            ri += 1
    return ri


@numba.njit(cache=True, inline="always")
def _swap(a, b):
    for j in range(a.shape[0]):
        a[j], b[j] = b[j], a[j]


@numba.njit(cache=True, nogil=True)
def record_state(ri, t, qpos, qvel, r_t, r_qpos, r_qvel):
    """Record ``ri``, before the step: its time and the state at the step start."""
    r_t[ri] = t
    r_qpos[ri, :] = qpos
    r_qvel[ri, :] = qvel


@numba.njit(cache=True, nogil=True)
def record_outputs(ri, el_out, ext_oaddr, ext_olen, ten_length, ten_velocity, nl_id, nl_k, nl_d, nl_Ls, qacc,
                   m_qadr, m_dadr, cb_qadr, cb_dadr, fp_r, fp_phi, ctrl, act_G, act_fv, act_k, sen_C,
                   r_qpos, r_qvel, r_el, r_ext, r_fpos, r_fvel, r_facc, r_volt, r_aforce, r_stroke, r_sens, fk_S, fk_T,
                   fk_q):
    """Record ``ri``, after the step (whose start state :func:`record_state` put in ``r_qpos[ri]``,
    ``r_qvel[ri]``): the built-in element outputs ``el_out`` of the step, then the native tendon
    links' forces (MuJoCo's tendon state, which ``mj_step`` computed at the step start), the
    outputs of the compiled force-element kernels (addresses ``ext_oaddr``, lengths
    ``ext_olen``), the floor kinematics with the step's ``qacc``, the actuators' stroke, held
    voltage ``ctrl`` and force, and the sensors (``fk_S``, ``fk_T``, ``fk_q`` (n_modes,): scratch).
    The reference loop (:func:`run_loop`) and the
    native loop (:func:`native_loop`) both record through this one function."""
    nk = el_out.shape[0]
    nm = m_qadr.shape[0]
    r_el[ri, :nk] = el_out
    for j in range(nl_id.shape[0]):  # native tendon links (state of the step start)
        tid = nl_id[j]
        r_el[ri, nk + j] = nl_k[j] * (ten_length[tid] - nl_Ls[j]) + nl_d[j] * ten_velocity[tid]
    o = 0
    for j in range(ext_oaddr.shape[0]):
        src = numba.carray(address_f64(ext_oaddr[j]), (ext_olen[j],))
        for i in range(ext_olen[j]):
            r_ext[ri, o + i] = src[i]
        o += ext_olen[j]
    floor_kinematics(r_qpos[ri], r_qvel[ri], qacc, cb_qadr, cb_dadr, m_qadr, m_dadr, fp_r, fp_phi,
                     r_fpos[ri], r_fvel[ri], r_facc[ri], fk_S, fk_T)
    q = fk_q  # the modal coordinates of the step start, gathered once
    for k in range(nm):
        q[k] = r_qpos[ri, m_qadr[k]]
    for j in range(act_G.shape[0]):
        st = 0.0
        for k in range(nm):
            st += act_G[j, k] * q[k]
        r_stroke[ri, j] = st
        r_volt[ri, j] = ctrl[j]
        r_aforce[ri, j] = act_fv[j] * ctrl[j] - act_k[j] * st
    for j in range(sen_C.shape[0]):
        y = 0.0
        for k in range(nm):
            y += sen_C[j, k] * q[k]
        r_sens[ri, j] = y


@numba.njit(cache=True, nogil=True)
def native_loop(step_addr, mp, dp, n, dt, t0, s0, rec_every, rec_i0, qpos, qvel, qacc, el_out, ext_oaddr, ext_olen,
                ten_length, ten_velocity, nl_id, nl_k, nl_d, nl_Ls, m_qadr, m_dadr, cb_qadr, cb_dadr, fp_r, fp_phi,
                ctrl, act_G, act_fv, act_k, sen_C, r_t, r_qpos, r_qvel, r_el, r_ext, r_fpos, r_fvel, r_facc, r_volt,
                r_aforce, r_stroke, r_sens):
    """``n`` plain ``mj_step`` calls of a native model (:mod:`railflex.mjcf.native`: the forces and
    the controller run inside the step, in the passive callback) recording what :func:`run_loop`
    records, through the same :func:`record_state` / :func:`record_outputs`: ``el_out`` and
    ``ctrl`` are the callback's blocks of ``data.userdata``. Step ``s0 + s`` is recorded when it
    is a multiple of ``rec_every``, at time ``t0 + s dt``. Returns the next record index. Runs
    without the GIL (a ThreadPoolExecutor runs independent native models in parallel).
    :mod:`railflex.mjcf.native_run` is the Python side. Lives here, beside the recording
    helpers, so numba's disk cache (which checks a function's own file) sees their changes."""
    # views without reference counts for the calls in the loop (railflex.compiled.bare)
    qpos, qvel, qacc, el_out, ext_oaddr, ext_olen, ten_length, ten_velocity = bare(
        (qpos, qvel, qacc, el_out, ext_oaddr, ext_olen, ten_length, ten_velocity))
    nl_id, nl_k, nl_d, nl_Ls, m_qadr, m_dadr, fp_r, fp_phi = bare((nl_id, nl_k, nl_d, nl_Ls, m_qadr, m_dadr, fp_r,
                                                                   fp_phi))
    ctrl, act_G, act_fv, act_k, sen_C = bare((ctrl, act_G, act_fv, act_k, sen_C))
    r_t, r_qpos, r_qvel, r_el, r_ext, r_fpos, r_fvel, r_facc, r_volt, r_aforce, r_stroke, r_sens = bare(
        (r_t, r_qpos, r_qvel, r_el, r_ext, r_fpos, r_fvel, r_facc, r_volt, r_aforce, r_stroke, r_sens))
    ri = rec_i0
    nrec = r_t.shape[0]
    fk_S = np.empty((3, 3))
    fk_T = np.empty((8, 3))
    fk_q = np.empty(m_qadr.shape[0])
    for s in range(n):
        record = ((s0 + s) % rec_every == 0) and ri < nrec
        if record:
            record_state(ri, t0 + s * dt, qpos, qvel, r_t, r_qpos, r_qvel)
        _call_void_pp(step_addr, mp, dp)
        if record:
            record_outputs(ri, el_out, ext_oaddr, ext_olen, ten_length, ten_velocity, nl_id, nl_k, nl_d, nl_Ls, qacc,
                           m_qadr, m_dadr, cb_qadr, cb_dadr, fp_r, fp_phi, ctrl, act_G, act_fv, act_k, sen_C,
                           r_qpos, r_qvel, r_el, r_ext, r_fpos, r_fvel, r_facc, r_volt, r_aforce, r_stroke, r_sens,
                           fk_S, fk_T, fk_q)
            ri += 1
    return ri
