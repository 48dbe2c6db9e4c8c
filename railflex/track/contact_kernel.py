"""The compiled (numba) wheel-rail contact kernel and its helpers, in one module.

The physics and conventions are documented in :mod:`railflex.track.contact` (the kernel) and
:mod:`railflex.track.strip_contact` (the strip method). Everything the compiled kernel calls
lives in this one file on purpose: numba's on-disk cache (``cache=True``) checks only the
source file of the cached function, so a kernel split over several files, or a C function
(:func:`_contact_cfunc`, the compiled run loop's entry) cached in another file than the code
it calls, keeps running the old code after an edit of the other file.
"""

from __future__ import annotations

import functools

import numba
import numpy as np

import railflex.numba_cache  # noqa: F401  (numba's disk cache: fresh after any railflex kernel change)
from railflex.compiled import KERNEL_SIGNATURE, ctx_f64, ctx_i64
from railflex.track.contact_geometry import FIELDS

_NF = len(FIELDS)
_HID_RAIL = 13  # hidden columns of the flexible track's rail state (after the sub-stepping's 13)
_RAIL_STATE = 32  # the rail state after its status and time (``rail`` of _wheelset_forces)
_RAIL_JAC = 12  # where the rail state's Jacobians start: committed (2 x 5), then pending (2 x 5)
HIDDEN_COLUMNS = _HID_RAIL + 2 + _RAIL_STATE
"""Columns of the contact's per-wheelset state (``hidden`` of :func:`_contact_kernel`)."""
SETT_RAIL_MOVING = 19
"""Index in the kernel's settings (:meth:`railflex.track.contact.ContactOptions.vector`) of the
flexible track's switch between rails moving in time (1) and deflected quasi-statically (0)."""
SETT_CREEP_THETA = 20
"""Index in the kernel's settings of the implicitness theta of the velocity-dependent contact
forces in a time step (0: explicit; 0.5: trapezoidal, :func:`_contact_kernel_into`)."""
SETT_DAMP_ONSET = 21
"""Index in the kernel's settings of the normal approach (m) over which the normal damping
grows from zero to d_n (:meth:`railflex.track.contact.ContactOptions.vector`)."""
FLAG_RAIL = 16
"""Flag bit: the flexible track's rail balance did not converge within the step's Newton steps."""
N_FLAGS = 5
"""The flag bits of the wheel outputs' ``flags`` column: 1, 2, 4, 8, :data:`FLAG_RAIL`."""
# field indices (railflex.track.contact_geometry.FIELDS)
_G0, _YR, _ZR, _YW, _GAM, _RAD, _A1, _B1, _CH, _C11, _C22, _C23, _VALID, _KA, _KB = range(15)
assert FIELDS[_VALID] == "VALID" and FIELDS[_KB] == "KB" and _NF == 15


@numba.njit(cache=True)
def _interp_row(arr, s0, ds, s, col):
    n = arr.shape[0]
    f = (s - s0) / ds
    if f <= 0.0:
        return arr[0, col]
    if f >= n - 1:
        return arr[n - 1, col]
    i = int(f)
    w = f - i
    return (1.0 - w) * arr[i, col] + w * arr[i + 1, col]


@numba.njit(cache=True, inline="always")
def _turned(c0, s0, x):
    """(cos, sin) of a0 + x from c0 = cos a0, s0 = sin a0: for |x| < 0.01 rad by the series of
    cos x and sin x to x^6 and x^7 (remainders below 3e-21), else by the functions."""
    if abs(x) < 0.01:
        x2 = x * x
        cx = 1.0 - 0.5 * x2 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0))
        sx = x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0)))
    else:
        cx = np.cos(x)
        sx = np.sin(x)
    return c0 * cx - s0 * sx, s0 * cx + c0 * sx


@numba.njit(cache=True)
def _frame(track, ds, s, o, t, lat, nrm):
    """The track's point ``o``, tangent ``t``, lateral ``lat`` and normal ``nrm`` at arc length
    ``s`` (:func:`railflex.track.contact.track_arrays`: x, y, z and the angles linear between
    the nodes, the angles' cosines and sines at the nodes; clamped beyond the ends). The
    angles' cosines and sines from the nodes' by the angle-addition theorem (:func:`_turned`:
    no trigonometric call on a track sampled finer than 0.01 rad per node)."""
    n = track.shape[0]
    f = s / ds
    if f <= 0.0:
        i = 0
        w = 0.0
    elif f >= n - 1:
        i = n - 2
        w = 1.0
    else:
        i = int(f)
        w = f - i
    j = i + 1  # (indices, not row views: a view's reference count costs more than the row)
    x = (1.0 - w) * track[i, 0] + w * track[j, 0]
    y = (1.0 - w) * track[i, 1] + w * track[j, 1]
    z = (1.0 - w) * track[i, 2] + w * track[j, 2]
    ch, sh = _turned(track[i, 6], track[i, 7], w * (track[j, 3] - track[i, 3]))
    ct, st = _turned(track[i, 8], track[i, 9], w * (track[j, 4] - track[i, 4]))
    cp, sp = _turned(track[i, 10], track[i, 11], w * (track[j, 5] - track[i, 5]))
    t[0] = ch * ct
    t[1] = sh * ct
    t[2] = st
    l0x, l0y, l0z = -sh, ch, 0.0
    # up0 = t x l0
    u0x = t[1] * l0z - t[2] * l0y
    u0y = t[2] * l0x - t[0] * l0z
    u0z = t[0] * l0y - t[1] * l0x
    lat[0] = cp * l0x + sp * u0x
    lat[1] = cp * l0y + sp * u0y
    lat[2] = cp * l0z + sp * u0z
    nrm[0] = -sp * l0x + cp * u0x
    nrm[1] = -sp * l0y + cp * u0y
    nrm[2] = -sp * l0z + cp * u0z
    smax = (track.shape[0] - 1) * ds
    ext = 0.0
    if s > smax:
        ext = s - smax
    elif s < 0.0:
        ext = s
    o[0] = x + ext * t[0]
    o[1] = y + ext * t[1]
    o[2] = z + ext * t[2]


@numba.njit(cache=True, inline="always")
def _grid_cell(x, x0, dx, n):
    """(cell index, weight in the cell, beyond the grid) of ``x`` on ``n`` >= 2 nodes
    ``x0 + k dx``; beyond the grid ``x`` is clamped to its end."""
    f = (x - x0) / dx
    beyond = False
    if f < 0.0:
        f = 0.0
        beyond = True
    elif f > n - 1:
        f = n - 1.0
        beyond = True
    i = int(f)
    if i > n - 2:
        i = n - 2
    return i, f - i, beyond


@numba.njit(cache=True)
def _bilinear(tab, src, p0, dp, psi0, dpsi, p, psi, patch, vals):
    """Bilinear lookup of one patch of ``src`` (the table itself or its strip data, same
    grid) weighted by the validity of ``tab``'s cells into ``vals``; returns (valid weight,
    flags: 1 lateral and 2 yaw beyond the grid)."""
    nu = tab.shape[1]
    nr = tab.shape[2]
    flags = 0
    i, wi, beyond = _grid_cell(p, p0, dp, nu)
    if beyond:
        flags |= 1
    if nr > 1:
        j, wj, beyond = _grid_cell(psi, psi0, dpsi, nr)
        if beyond:
            flags |= 2
        j1 = j + 1
    else:
        j = 0
        j1 = 0
        wj = 0.0
    for k in range(vals.shape[0]):
        vals[k] = 0.0
    wsum = 0.0
    for c in range(4):
        ii = i + (c & 1)
        jj = j if (c & 2) == 0 else j1
        w = (wi if (c & 1) else 1.0 - wi) * (wj if (c & 2) else 1.0 - wj)
        if tab[patch, ii, jj, _VALID] > 0.5 and w > 0.0:
            wsum += w
            for k in range(vals.shape[0]):
                vals[k] += w * src[patch, ii, jj, k]
    if wsum > 0.0:
        for k in range(vals.shape[0]):
            vals[k] /= wsum
    return wsum, flags


@numba.njit(cache=True)
def _table_lookup(tab, p0, dp, psi0, dpsi, p, psi, patch, vals):
    """Bilinear lookup of one patch with validity weighting; returns (valid weight, flags)."""
    return _bilinear(tab, tab, p0, dp, psi0, dpsi, p, psi, patch, vals)


@numba.njit(cache=True)
def _fastsim(a, b, xi_x, xi_y, spin, nforce, mu, gmod, c11, c22, c23, nx, ny):
    """Kalker's FASTSIM (simplified theory, Kalker 1982) on an nx x ny grid of the ellipse;
    flexibilities L1 = 8a/(3 G c11), L2 = 8a/(3 G c22), L3 = pi a sqrt(a/b)/(4 G c23) so that
    the linear limit is Kalker's linear theory; parabolic pressure 2N/(pi a b)(1 - x^2/a^2 -
    y^2/b^2). Rolling in -x (leading edge x = +a). Returns (F_x, F_y) on the wheel (N)."""
    l1 = 8.0 * a / (3.0 * gmod * c11)
    l2 = 8.0 * a / (3.0 * gmod * c22)
    l3 = np.pi * a * np.sqrt(a / b) / (4.0 * gmod * c23)
    dy = 2.0 * b / ny
    # pressure scale so that the discrete pressure integrates to N exactly
    psum = 0.0
    for j in range(ny):
        y = -b + (j + 0.5) * dy
        aj = a * np.sqrt(max(1.0 - (y / b) ** 2, 0.0))
        dx = 2.0 * aj / nx
        for i in range(nx):
            xm = aj - (i + 0.5) * dx
            psum += max(1.0 - (xm / a) ** 2 - (y / b) ** 2, 0.0) * dx * dy
    p0 = nforce / psum if psum > 0.0 else 0.0
    fx = 0.0
    fy = 0.0
    for j in range(ny):
        y = -b + (j + 0.5) * dy
        aj = a * np.sqrt(max(1.0 - (y / b) ** 2, 0.0))
        dx = 2.0 * aj / nx
        px = 0.0
        py = 0.0
        for i in range(nx):
            xm = aj - (i + 0.5) * dx
            # traction at the element centre: half a step of elastic increment from the
            # previous element's end state (exact for the linear adhesion profile)
            hx = px - 0.5 * dx * (xi_x / l1 - spin * y / l3)
            hy = py - 0.5 * dx * (xi_y / l2 + spin * (xm + 0.25 * dx) / l3)
            bound = mu * p0 * max(1.0 - (xm / a) ** 2 - (y / b) ** 2, 0.0)
            pt = np.sqrt(hx * hx + hy * hy)
            if pt > bound and pt > 0.0:
                hx *= bound / pt
                hy *= bound / pt
            fx += hx * dx * dy
            fy += hy * dx * dy
            # end of the element: the second half step from the centre state
            px = hx - 0.5 * dx * (xi_x / l1 - spin * y / l3)
            py = hy - 0.5 * dx * (xi_y / l2 + spin * (xm - 0.25 * dx) / l3)
            pt = np.sqrt(px * px + py * py)
            xe = xm - 0.5 * dx
            bound = mu * p0 * max(1.0 - (xe / a) ** 2 - (y / b) ** 2, 0.0)
            if pt > bound and pt > 0.0:
                px *= bound / pt
                py *= bound / pt
    return fx, fy


@numba.njit(cache=True)
def _scratch_layout(tab, strips, nocol):
    """The one layout of the contact kernel's scratch block: fe, fo, u, v, dx (6 each), pos (3),
    rot, rd (9 each) from 0 to 51, then the starts of ofirst (2 nocol), work (21), vals (the
    table's fields), sbuf (the strip data, at least 1), sres (6), rail (:data:`_RAIL_STATE`: a
    stateless flexible track's rail state, the layout of ``hidden[:, _HID_RAIL + 2:]``), and the
    block's end."""
    o_first = 51
    o_work = o_first + 2 * nocol
    o_vals = o_work + 21
    o_sbuf = o_vals + tab.shape[3]
    o_sres = o_sbuf + max(strips.shape[3], 1)
    o_rail = o_sres + 6
    return o_first, o_work, o_vals, o_sbuf, o_sres, o_rail, o_rail + _RAIL_STATE + 120


@numba.njit(cache=True)
def scratch_size(tab, strips, nocol):
    """Length of the float64 scratch of :func:`_contact_kernel_into` (the kernel's small work
    arrays, carved from one block, :func:`_scratch_layout`)."""
    return _scratch_layout(tab, strips, nocol)[6]


@numba.njit(cache=True)
def _contact_kernel(tab, strips, ccoef, tpar, track, tds, irr, irr_s0, irr_ds, sett,
                    xpos, xmat, qvel, body_ids, dof_adr, s_state, qfrc, out, wmass, hidden, t):
    """Adds the contact forces of the wheelsets to ``qfrc`` and writes the outputs (see
    :mod:`railflex.track.contact`). sett[9]: sub-stepped contact, omega h_sub of the sub-steps
    (0: explicit), sett[10]: the step h (s), sett[11:14]: gravity, sett[20]: the creep step's
    theta (:data:`SETT_CREEP_THETA`; 0.5: trapezoidal, with h and wmass); wmass (nw, 19): mass, the
    3x3 body-frame inertia and its inverse of each wheelset; hidden (nw, 13): each wheelset's
    sub-stepping state (the last step's sub-step count, 0: none; the sub-steps' end velocity;
    the chord velocity given to MuJoCo) and, with at least :data:`HIDDEN_COLUMNS` columns, its
    flexible track's rail state (see :func:`_contact_kernel_into`); ``t``: the time (s).
    Allocates its scratch: the compiled run loops call :func:`_contact_kernel_into` with a
    scratch block of their context."""
    scratch = np.zeros(scratch_size(tab, strips, out.shape[1]))
    _contact_kernel_into(tab, strips, ccoef, tpar, track, tds, irr, irr_s0, irr_ds, sett, xpos, xmat, qvel,
                         body_ids, dof_adr, s_state, qfrc, out, wmass, hidden, scratch, t)


@numba.njit(cache=True)
def _contact_kernel_into(tab, strips, ccoef, tpar, track, tds, irr, irr_s0, irr_ds, sett,
                         xpos, xmat, qvel, body_ids, dof_adr, s_state, qfrc, out, wmass, hidden, scratch, t):
    """:func:`_contact_kernel` with its work arrays carved from ``scratch`` (at least
    :func:`scratch_size` long): no allocation per call, and views of a context block (no
    atomic reference counting, unlike arrays allocated here) -- measured: the reference counting of the
    small arrays allocated per call took about a sixth of a metro step.

    Flexible track (sett[14] = 1; pads sett[15:19]): with the step h = sett[10] > 0, sett[19] =
    1 and a rail state in ``hidden[:, 13:27]`` (status, time of the pending state, the rails'
    displacements at the last step, 4, this step's, 4, and the step before the last, 4) the
    rails move in time (BDF2); the pending state is committed when a later time is evaluated (an evaluation at the
    same time recomputes from the same state), and the first evaluation, one after a reset
    (status 0) or at an earlier time starts from the quasi-static deflection. Otherwise
    (sett[19] = 0: continuous-time evaluations; no state) the rails are deflected
    quasi-statically."""
    wh = 0.0
    hstep = 0.0
    nw = body_ids.shape[0]
    if sett.shape[0] >= 14 and wmass.shape[0] >= nw and hidden.shape[0] >= nw:
        wh = sett[9]
        hstep = sett[10]
    substep = wh > 0.0 and hstep > 0.0
    nocol = out.shape[1]
    o_first, o_work, o_vals, o_sbuf, o_sres, o_rail, end = _scratch_layout(tab, strips, nocol)
    flex = sett.shape[0] >= 20 and sett[14] > 0.5
    dyn = (flex and sett[SETT_RAIL_MOVING] > 0.5 and sett[10] > 0.0 and hidden.shape[0] >= nw
           and hidden.shape[1] >= HIDDEN_COLUMNS)
    scratch[:end] = 0.0
    fe = scratch[0:6]
    fo = scratch[6:12]
    u = scratch[12:18]
    v = scratch[18:24]
    dx = scratch[24:30]
    pos = scratch[30:33]
    rot = scratch[33:42]
    rd = scratch[42:o_first]
    ofirst = scratch[o_first:o_work]  # (2, nocol) row-major
    nomass = scratch[o_work:o_work]
    work = scratch[o_work:o_vals]  # seven 3-vectors
    vals = scratch[o_vals:o_sbuf]
    ns_buf = strips.shape[3] if (sett[8] > 0.5 and strips.shape[3] >= 3) else 1
    sbuf = scratch[o_sbuf:o_sbuf + ns_buf]
    sres = scratch[o_sres:o_rail]
    o_jac = o_rail + _RAIL_STATE
    rail = scratch[o_rail:o_jac]
    jac = scratch[o_jac:o_jac + 72]  # the Jacobian (36) and _patch_jacobian's scratch (36)
    amat = scratch[o_jac + 72:o_jac + 108]
    rhs = scratch[o_jac + 108:o_jac + 114]
    dvel = scratch[o_jac + 114:end]
    theta = 0.0
    if sett.shape[0] > SETT_CREEP_THETA and hstep > 0.0 and wmass.shape[0] >= nw:
        theta = sett[SETT_CREEP_THETA]
    nojac = scratch[o_rail:o_rail]
    for iw in range(nw):
        rmode = 0
        if dyn:
            rail = hidden[iw, _HID_RAIL + 2:_HID_RAIL + 2 + _RAIL_STATE]
            st = hidden[iw, _HID_RAIL]
            tp = hidden[iw, _HID_RAIL + 1]
            if st > 0.5 and t < tp:
                st = 0.0  # time went backwards: start afresh
            if st > 1.5 and t > tp:  # commit: the pending state becomes the last step's
                for k in range(4):
                    rail[8 + k] = rail[k]
                    rail[k] = rail[4 + k]
                for k in range(10):
                    rail[_RAIL_JAC + k] = rail[_RAIL_JAC + 10 + k]
            rmode = 1 if st > 0.5 else 2
        elif flex:
            rmode = 2
        b = body_ids[iw]
        dof = dof_adr[iw]
        for k in range(6):
            u[k] = qvel[dof + k]
        if not substep:
            for k in range(9):
                rot[k] = xmat[b, k]
            implicit = theta > 0.0 and wmass[iw, 0] > 0.0
            if implicit:
                jac[:] = 0.0
            _wheelset_forces(tab, strips, ccoef, tpar, track, tds, irr, irr_s0, irr_ds, sett, xpos[b], rot, u,
                             s_state, iw, out, fe, nomass, work, vals, sbuf, sres, 3, rail, rmode,
                             jac if implicit else nojac)
            if implicit:
                # the velocity-dependent forces (creep, normal damping) at the velocity u + theta dv
                # of the step instead of MuJoCo's u (the half step's before: semi-implicit Euler),
                # linearised with their Jacobian J = dF/du: (M - theta h J) dv = h (F_o + F), and
                # the correction theta J dv added (MuJoCo's step then moves the wheelset by this dv)
                _other_forces(wmass[iw], u, qfrc, dof, sett, fo)
                if _implicit_step(wmass[iw], jac, theta, hstep, fo, fe, amat, rhs, dvel):
                    for i in range(6):
                        c = 0.0
                        for j in range(6):
                            c += jac[6 * i + j] * dvel[j]
                        fe[i] += theta * c
            for k in range(6):
                qfrc[dof + k] += fe[k]
            if dyn:
                if rmode == 2:  # the quasi-static start is the last two steps' state too (at rest)
                    for k in range(4):
                        rail[k] = rail[4 + k]
                        rail[8 + k] = rail[4 + k]
                    for k in range(10):
                        rail[_RAIL_JAC + k] = rail[_RAIL_JAC + 10 + k]
                hidden[iw, _HID_RAIL] = 2.0
                hidden[iw, _HID_RAIL + 1] = t
            continue
        wm = wmass[iw]
        m = wm[0]
        # the wheelset's velocity at the step's start: the sub-steps' end velocity of the last
        # step if MuJoCo's velocity is still the chord it was given (plus any change since),
        # else MuJoCo's (MuJoCo's semi-implicit step moves a body by its chord velocity)
        fresh = hidden[iw, 0] < 0.5
        for k in range(6):
            if abs(u[k] - hidden[iw, 7 + k]) > 1e-3 * (1.0 + abs(hidden[iw, 7 + k])):
                fresh = True
        for k in range(6):
            v[k] = u[k] if fresh else hidden[iw, 1 + k] + u[k] - hidden[iw, 7 + k]
            dx[k] = 0.0
        # the wheelset's other generalised forces over the step: railflex's forces already in
        # qfrc, gravity and the gyroscopic term of MuJoCo's free-joint bias (omega x I omega)
        _other_forces(wm, u, qfrc, dof, sett, fo)
        ns = 1
        isub = 0
        flags = 0
        while isub < ns:
            # the sub-step's pose: position + dx, orientation R exp(dtheta) (body frame)
            for k in range(3):
                pos[k] = xpos[b, k] + dx[k]
            _rotvec(dx[3], dx[4], dx[5], rd)
            for a in range(3):
                for c in range(3):
                    rot[3 * a + c] = (xmat[b, 3 * a] * rd[c] + xmat[b, 3 * a + 1] * rd[3 + c]
                                      + xmat[b, 3 * a + 2] * rd[6 + c])
            # the arc length: three Newton steps from the last step's, one from the last sub-step's
            implicit = theta > 0.0 and wm[0] > 0.0
            if implicit:
                jac[:] = 0.0
            om2 = _wheelset_forces(tab, strips, ccoef, tpar, track, tds, irr, irr_s0, irr_ds, sett, pos, rot, v,
                                   s_state, iw, out, fe, wm, work, vals, sbuf, sres, 3 if isub == 0 else 1, rail, 0,
                                   jac if implicit else nojac)
            if isub == 0:
                ns = int(np.ceil(hstep * np.sqrt(om2) / wh))
                if ns < 1:
                    ns = 1
                elif ns > 64:
                    ns = 64
                for r in range(2):
                    for k in range(nocol):
                        ofirst[r * nocol + k] = out[2 * iw + r, k]
            hs = hstep / ns
            for r in range(2):
                flags |= int(out[2 * iw + r, 11])
            # symplectic Euler on the wheelset alone: M dv = hs (F_o + F_contact), with the
            # trapezoidal creep step (M - theta hs J) dv = hs (F_o + F_contact)
            if implicit and _implicit_step(wm, jac, theta, hs, fo, fe, amat, rhs, dvel):
                for k in range(6):
                    v[k] += dvel[k]
            else:
                for k in range(3):
                    v[k] += hs * (fo[k] + fe[k]) / m
                g3 = fo[3] + fe[3]
                g4 = fo[4] + fe[4]
                g5 = fo[5] + fe[5]
                for a in range(3):
                    v[3 + a] += hs * (wm[10 + 3 * a] * g3 + wm[11 + 3 * a] * g4 + wm[12 + 3 * a] * g5)
            for k in range(6):
                dx[k] += hs * v[k]
            isub += 1
        # the force that makes MuJoCo's step land on the sub-stepped pose: its new velocity is
        # the chord dx / h, M (dx / h - u) / h = F_o + F
        hidden[iw, 0] = ns
        for k in range(6):
            hidden[iw, 1 + k] = v[k]
            hidden[iw, 7 + k] = dx[k] / hstep
        for k in range(3):
            qfrc[dof + k] += m * (dx[k] / hstep - u[k]) / hstep - fo[k]
        for a in range(3):
            mk = 0.0
            for c in range(3):
                mk += wm[1 + 3 * a + c] * (dx[3 + c] / hstep - u[3 + c])
            qfrc[dof + 3 + a] += mk / hstep - fo[3 + a]
        # outputs: at the step's start (the recorded time, as the state), the flags of all sub-steps
        for r in range(2):
            for k in range(nocol):
                out[2 * iw + r, k] = ofirst[r * nocol + k]
            out[2 * iw + r, 11] = flags


@numba.njit(cache=True, inline="always")
def _gen_vec(R, rx, ry, rz, f0, f1, f2, h0, h1, h2, out, o):
    """out[o:o+6] = (f, R^T (r x f + h)): a world force f at r (and a moment h) as generalised
    forces of a free joint (linear world, angular body); equally the row that maps MuJoCo's
    velocity to f . v_p + h . omega (v_p the point's velocity, omega the world angular velocity)."""
    t0 = ry * f2 - rz * f1 + h0
    t1 = rz * f0 - rx * f2 + h1
    t2 = rx * f1 - ry * f0 + h2
    out[o] = f0
    out[o + 1] = f1
    out[o + 2] = f2
    out[o + 3] = R[0] * t0 + R[3] * t1 + R[6] * t2
    out[o + 4] = R[1] * t0 + R[4] * t1 + R[7] * t2
    out[o + 5] = R[2] * t0 + R[5] * t1 + R[8] * t2


@numba.njit(cache=True)
def _patch_jacobian(jac, R, rx, ry, rz, tw, ey0, ey1, ey2, en0, en1, en2, kx, ky, ksp, kn, s00, s01, s11, fxn, fyn,
                    g):
    """Adds one patch's velocity Jacobian of the generalised forces to ``jac`` (6x6 row-major,
    with respect to MuJoCo's free-joint velocity: linear in the world, angular in the body frame
    R, row-major). The patch at r = (rx, ry, rz) from the wheelset's centre, its frame t = ``tw``,
    e_y, e_n; the linear laws f_x = kx v_p.t, f_y = ky v_p.e_y + ksp omega.e_n (v_p: the
    material point's velocity, omega the world angular velocity), the normal damping kn v_p.e_n,
    the saturation's Jacobian ((s00, s01), (s01, s11)) on (f_x, f_y) and the creep forces'
    derivatives (fxn, fyn) with respect to the normal force. The Jacobian is the sum over the
    three force directions d of (generalised force of a unit force along d) x (the row of d's
    force rate): three outer products. ``g`` (36): scratch."""
    t0, t1, t2 = tw[0], tw[1], tw[2]
    # the rows: the force rates along t, e_y, e_n per unit v_p (3) and omega (3)
    _gen_vec(R, rx, ry, rz, s00 * kx * t0 + s01 * ky * ey0 + fxn * kn * en0,
             s00 * kx * t1 + s01 * ky * ey1 + fxn * kn * en1, s00 * kx * t2 + s01 * ky * ey2 + fxn * kn * en2,
             s01 * ksp * en0, s01 * ksp * en1, s01 * ksp * en2, g, 0)
    _gen_vec(R, rx, ry, rz, s01 * kx * t0 + s11 * ky * ey0 + fyn * kn * en0,
             s01 * kx * t1 + s11 * ky * ey1 + fyn * kn * en1, s01 * kx * t2 + s11 * ky * ey2 + fyn * kn * en2,
             s11 * ksp * en0, s11 * ksp * en1, s11 * ksp * en2, g, 6)
    _gen_vec(R, rx, ry, rz, kn * en0, kn * en1, kn * en2, 0.0, 0.0, 0.0, g, 12)
    # the columns: the generalised forces of unit forces along t, e_y, e_n
    _gen_vec(R, rx, ry, rz, t0, t1, t2, 0.0, 0.0, 0.0, g, 18)
    _gen_vec(R, rx, ry, rz, ey0, ey1, ey2, 0.0, 0.0, 0.0, g, 24)
    _gen_vec(R, rx, ry, rz, en0, en1, en2, 0.0, 0.0, 0.0, g, 30)
    for i in range(6):
        a0 = g[18 + i]
        a1 = g[24 + i]
        a2 = g[30 + i]
        for j in range(6):
            jac[6 * i + j] += a0 * g[j] + a1 * g[6 + j] + a2 * g[12 + j]


@numba.njit(cache=True)
def _other_forces(wm, u, qfrc, dof, sett, fo):
    """A free wheelset's generalised forces other than the contact's into ``fo`` (6): railflex's
    forces already in ``qfrc``, gravity (sett[11:14]) and the gyroscopic term omega x I omega
    of MuJoCo's free-joint bias; ``wm``: mass, body-frame inertia (3x3) and its inverse, ``u``
    the velocity."""
    m = wm[0]
    i0 = wm[1] * u[3] + wm[2] * u[4] + wm[3] * u[5]
    i1 = wm[4] * u[3] + wm[5] * u[4] + wm[6] * u[5]
    i2 = wm[7] * u[3] + wm[8] * u[4] + wm[9] * u[5]
    fo[0] = qfrc[dof] + m * sett[11]
    fo[1] = qfrc[dof + 1] + m * sett[12]
    fo[2] = qfrc[dof + 2] + m * sett[13]
    fo[3] = qfrc[dof + 3] - (u[4] * i2 - u[5] * i1)
    fo[4] = qfrc[dof + 4] - (u[5] * i0 - u[3] * i2)
    fo[5] = qfrc[dof + 5] - (u[3] * i1 - u[4] * i0)


@numba.njit(cache=True)
def _implicit_step(wm, jac, theta, h, fo, fe, a, b, dv):
    """The velocity change ``dv`` (6) of a free wheelset over a step h under the forces fo + fe
    with the velocity-dependent ones at u + theta dv: (M - theta h J) dv = h (fo + fe), M the
    mass matrix (``wm``: mass, body-frame inertia), J = ``jac`` (6x6 row-major); ``a`` (36),
    ``b`` (6): scratch. False (dv untouched) if the matrix is singular."""
    th = theta * h
    for i in range(6):
        b[i] = h * (fo[i] + fe[i])
        for j in range(6):
            a[6 * i + j] = -th * jac[6 * i + j]
    for i in range(3):
        a[7 * i] += wm[0]
        for j in range(3):
            a[6 * (3 + i) + 3 + j] += wm[1 + 3 * i + j]
    return _solve6(a, b, dv)


@numba.njit(cache=True)
def _solve6(a, b, x):
    """x = A^-1 b for a 6x6 row-major A (overwritten) by Gaussian elimination with partial
    pivoting; False (x untouched) if A is singular to working precision."""
    for k in range(6):
        x[k] = b[k]
    for c in range(6):
        p = c
        for r in range(c + 1, 6):
            if abs(a[6 * r + c]) > abs(a[6 * p + c]):
                p = r
        if not abs(a[6 * p + c]) > 1e-300:
            return False
        if p != c:
            for j in range(6):
                a[6 * c + j], a[6 * p + j] = a[6 * p + j], a[6 * c + j]
            x[c], x[p] = x[p], x[c]
        for r in range(c + 1, 6):
            f = a[6 * r + c] / a[6 * c + c]
            if f != 0.0:
                for j in range(c, 6):
                    a[6 * r + j] -= f * a[6 * c + j]
                x[r] -= f * x[c]
    for c in range(5, -1, -1):
        acc = x[c]
        for j in range(c + 1, 6):
            acc -= a[6 * c + j] * x[j]
        x[c] = acc / a[6 * c + c]
    return True


_MAXP = 4  # patches per wheelset: tread and flange of each wheel
_QS_ITER = 6  # Newton steps of the quasi-static rail balance (from the undeflected rail)
_OUT_RAIL = 18  # WHEEL_OUTPUTS: rail_y, rail_z
_RAIL_FD = 1e-7  # m: the difference step of the flexible track's Jacobian
_RAIL_TOL_V = 1e-6  # m/s: a rail's Newton iteration ends when the next step is predicted below this times h
_RAIL_QUAD = 1e5  # 1/m: that prediction, |next step| <= _RAIL_QUAD |step|^2 (measured on metro-curve:
#                   median 4e3, 95th percentile 4e4: Newton's quadratic convergence)
_DYN_ITER = 8  # at most this many Newton steps per time step
_RAIL_BACK = 6  # at most this many halvings of a Newton step that raised the residual
_STRIP_ITER = 8  # fixed-point iterations of the strip method's effective curvature
@numba.njit(cache=True)
def _rotvec(a, b, c, r):
    """Rotation matrix (row-major, 9) of the rotation vector (a, b, c) (Rodrigues)."""
    th = np.sqrt(a * a + b * b + c * c)
    if th < 1e-12:
        s1 = 1.0
        s2 = 0.5
    else:
        s1 = np.sin(th) / th
        s2 = (1.0 - np.cos(th)) / (th * th)
    r[0] = 1.0 - s2 * (b * b + c * c)
    r[1] = -s1 * c + s2 * a * b
    r[2] = s1 * b + s2 * a * c
    r[3] = s1 * c + s2 * a * b
    r[4] = 1.0 - s2 * (a * a + c * c)
    r[5] = -s1 * a + s2 * b * c
    r[6] = -s1 * b + s2 * a * c
    r[7] = s1 * a + s2 * b * c
    r[8] = 1.0 - s2 * (a * a + b * b)


@numba.njit(cache=True)
def _wheelset_forces(tab, strips, ccoef, tpar, track, tds, irr, irr_s0, irr_ds, sett, xp, R, qv, s_state, iw,
                     out, fe, wm, work, vals, sbuf, sres, newton, rail, rmode, jac):
    """One wheelset's contact forces at the pose (xp, R: position, row-major rotation) and
    velocity ``qv`` (MuJoCo's free-joint velocity: linear in the world, angular in the body
    frame): generalised forces into ``fe`` (6), outputs into rows 2 iw, 2 iw + 1 of ``out``;
    ``work`` (21: seven 3-vectors), ``vals``, ``sbuf``, ``sres``: scratch (see :func:`_contact_kernel`);
    ``newton``: iterations of the arc-length projection from ``s_state[iw]``. Returns the
    largest patch normal frequency squared (1/s^2) if ``wm`` (mass, inertia, inverse
    inertia) is given, else 0. ``rail`` (:data:`_RAIL_STATE`), ``rmode``: the flexible track's
    rail state (:func:`_contact_kernel_into`): rmode 0 rigid rails; 1 the rails' displacements
    (left y, z, right y, z) at the last step in rail[0:4] and at the step before in rail[8:12],
    this step's written to rail[4:8]; each side's balance Jacobian (dF_y/dq_y, dF_z/dq_y,
    dF_y/dq_z, dF_z/dq_z, valid) as committed in rail[12:22], this step's written to
    rail[22:32]; 2 quasi-static (pads without their damping), written to rail[4:8] (its
    Jacobians marked invalid: they lack the pads' and the creep's BDF2 velocity terms).
    ``jac`` (72, or empty): in its first 36 the Jacobian of ``fe`` with respect to ``qv`` of the
    velocity-dependent forces (creep, normal damping; row-major, added; the rest is scratch):
    Polach's saturation by its tangent, FASTSIM and the strip method by their secant (the
    force's magnitude over Kalker's linear law's; 23-39 % off central differences, measured);
    the creepages' dependence on the reference speed (of the order of the creepage) and the
    flexible track's rail velocity are left out."""
    ky, cyd, kz, czd = sett[15], sett[16], sett[17], sett[18]
    hrail = sett[10]
    p0, dp, psi0, dpsi, pnom, roff, bd, r0, gmod = (tpar[0], tpar[1], tpar[2], tpar[3], tpar[4],
                                                   tpar[5], tpar[6], tpar[7], tpar[8])
    mu, vmin, dn, ka, ks, sat, maxpen, lead = (sett[0], sett[1], sett[2], sett[3], sett[4], sett[5], sett[6],
                                               sett[7])
    strip = sett[8] > 0.5 and strips.shape[3] >= 3
    donset = sett[SETT_DAMP_ONSET]
    scorr = sett[8] < 1.5  # 1: strip with the Hertz correction, 2: without
    sdy = tpar[9]
    o = work[0:3]
    t = work[3:6]
    lat = work[6:9]
    nrm = work[9:12]
    tw = work[12:15]
    latw = work[15:18]
    nrmw = work[18:21]
    length = (track.shape[0] - 1) * tds
    om2max = 0.0
    px, py, pz = xp[0], xp[1], xp[2]
    ey0, ey1, ey2 = R[1], R[4], R[7]  # body y axis = axle
    vx, vy, vz = qv[0], qv[1], qv[2]
    wl0, wl1, wl2 = qv[3], qv[4], qv[5]
    wx = R[0] * wl0 + R[1] * wl1 + R[2] * wl2
    wy = R[3] * wl0 + R[4] * wl1 + R[5] * wl2
    wz = R[6] * wl0 + R[7] * wl1 + R[8] * wl2
    # arc length by Newton projection in plan
    s = s_state[iw]
    for _ in range(newton):
        _frame(track, tds, s, o, t, lat, nrm)
        hx, hy = t[0], t[1]
        nh = np.sqrt(hx * hx + hy * hy)
        s += ((px - o[0]) * hx + (py - o[1]) * hy) / nh
    s_state[iw] = s
    _frame(track, tds, s, o, t, lat, nrm)
    # the "left" wheel (sigma = +1) is the one on the track's left: orient the axle so
    if ey0 * lat[0] + ey1 * lat[1] + ey2 * lat[2] < 0.0:
        ey0, ey1, ey2 = -ey0, -ey1, -ey2
    ftot0 = 0.0
    ftot1 = 0.0
    ftot2 = 0.0
    tq0 = 0.0
    tq1 = 0.0
    tq2 = 0.0
    for side in range(2):
        sg = 1.0 if side == 0 else -1.0
        # the wheel's own axle point A (datum plane) and its own track cross-section s_w
        ax0 = px + sg * bd * ey0
        ax1 = py + sg * bd * ey1
        ax2 = pz + sg * bd * ey2
        # one projection step from the centre's frame (the wheel's axle point is within b of
        # the centre: the error is b |sin(yaw)| times the track's curvature and heading change)
        sw = s + sg * bd * (ey0 * t[0] + ey1 * t[1]) / np.sqrt(t[0] * t[0] + t[1] * t[1])
        _frame(track, tds, sw, o, tw, latw, nrmw)
        flags = 0
        if sw < 0.0 or sw > length:
            flags = 8
        irr_z = _interp_row(irr, irr_s0, irr_ds, sw, side)
        irr_y = _interp_row(irr, irr_s0, irr_ds, sw, 2 + side)
        # w: perpendicular to the axle, in the plane of the axle and the track normal (up)
        ne = nrmw[0] * ey0 + nrmw[1] * ey1 + nrmw[2] * ey2
        w0, w1, w2 = nrmw[0] - ne * ey0, nrmw[1] - ne * ey1, nrmw[2] - ne * ey2
        wn = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        if wn < 1e-6:  # axle along the track normal (wheelset turned over): no defined wheel
            w0, w1, w2 = nrmw[0], nrmw[1], nrmw[2]
            flags |= 2
        else:
            w0, w1, w2 = w0 / wn, w1 / wn, w2 / wn
        if ne > 1.0:
            ne = 1.0
        elif ne < -1.0:
            ne = -1.0
        roll = np.arcsin(ne)
        # g: forward, perpendicular to axle and w (the wheel's rolling direction at its bottom)
        g0 = ey1 * w2 - ey2 * w1
        g1 = ey2 * w0 - ey0 * w2
        g2 = ey0 * w1 - ey1 * w0
        et = ey0 * tw[0] + ey1 * tw[1] + ey2 * tw[2]  # -sin(yaw relative to the track)
        gt = g0 * tw[0] + g1 * tw[1] + g2 * tw[2]
        wt = w0 * tw[0] + w1 * tw[1] + w2 * tw[2]
        rn = np.sqrt(gt * gt + wt * wt)
        cb = gt / rn if rn > 1e-6 else 1.0
        sb = -wt / rn if rn > 1e-6 else 0.0
        syaw = -et
        cyaw = np.sqrt(max(1.0 - syaw * syaw, 0.0))
        vt = vx * tw[0] + vy * tw[1] + vz * tw[2]
        vref = abs(vt)
        if vref < vmin:
            vref = vmin
        dx = ax0 - r0 * w0 - o[0]
        dy = ax1 - r0 * w1 - o[1]
        dz = ax2 - r0 * w2 - o[2]
        dlat = dx * latw[0] + dy * latw[1] + dz * latw[2]
        dup = dx * nrmw[0] + dy * nrmw[1] + dz * nrmw[2]
        psi = sg * roll
        row = 2 * iw + side
        # the rail's displacement (qy along latw, qz along nrmw) on a flexible track, from its
        # pad balance g(q) = -F_wheel(q) - K q - C q' = 0 (massless rail) by Newton steps with
        # the Jacobian dF/dq by differences (passes: base, +y, +z). rmode 1: BDF2 in time,
        # q' = (1.5 q - 2 q0 + 0.5 q1) / h from the last two steps' q0, q1, starting from their
        # extrapolation 2 q0 - q1 with the last step's Jacobian (chord steps: one pass each);
        # a Jacobian is kept while the steps shrink tenfold, else taken afresh by differences,
        # and the iteration ends when the next step is predicted below _RAIL_TOL_V h: from
        # the contraction of the last two steps with a carried Jacobian, from Newton's
        # quadratic rate with a fresh one (at most _DYN_ITER steps; measured on metro-curve at
        # 1 ms: 5.4 passes per wheel and step with a fresh Jacobian every step, 3.7 with the
        # carried one). rmode 2 (quasi-static, C = 0): _QS_ITER full Newton
        # steps from the undeflected rail (a fixed count: the force is a smooth function of the
        # pose). Then the force at the result (phase 3). Rigid (rmode 0): that pass only.
        qy = 0.0
        qz = 0.0
        qy0 = 0.0
        qz0 = 0.0
        qy1 = 0.0
        qz1 = 0.0
        phase = 3
        if rmode == 1:
            qy0 = rail[2 * side]
            qz0 = rail[2 * side + 1]
            qy1 = rail[8 + 2 * side]
            qz1 = rail[9 + 2 * side]
            qy = 2.0 * qy0 - qy1  # start: extrapolated from the last two steps
            qz = 2.0 * qz0 - qz1
            phase = 0
        elif rmode == 2:
            phase = 0
        niter = 0
        fresh_jac = True
        carried = False  # the Jacobian is the last step's (the contraction is then measured)
        last_step = 0.0
        jac_step = 0.0
        gy = 0.0
        gz = 0.0
        gprev = 0.0
        nback = 0
        dqy = 0.0
        dqz = 0.0
        fby = 0.0
        fbz = 0.0
        fyy = 0.0
        fzy = 0.0
        fyz = 0.0
        fzz = 0.0
        jo = _RAIL_JAC + 5 * side
        if rmode == 1 and rail[jo + 4] > 0.5:
            fyy, fzy, fyz, fzz = rail[jo], rail[jo + 1], rail[jo + 2], rail[jo + 3]
            fresh_jac = False
            carried = True
        while True:
            final = phase == 3
            ey_q = _RAIL_FD if phase == 1 else 0.0
            ez_q = _RAIL_FD if phase == 2 else 0.0
            vqy = 0.0
            vqz = 0.0
            if rmode == 1:
                vqy = (1.5 * (qy + ey_q) - 2.0 * qy0 + 0.5 * qy1) / hrail
                vqz = (1.5 * (qz + ez_q) - 2.0 * qz0 + 0.5 * qz1) / hrail
            pf = sg * (dlat - irr_y - (qy + ey_q)) - roff
            hh = dup - irr_z - (qz + ez_q)
            fqy = 0.0
            fqz = 0.0
            if final:
                for k in range(out.shape[1]):
                    out[row, k] = 0.0
                out[row, 16] = -1.0  # Hertz index: not evaluated (Hertz method)
            nbest = -1.0
            for patch in range(2):
                wv, fl = _table_lookup(tab, p0, dp, psi0, dpsi, pf, psi, patch, vals)
                if final:
                    flags |= fl
                if wv <= 0.0:
                    continue
                gam = vals[_GAM]
                rad = vals[_RAD]
                cg, sgm = np.cos(gam), np.sin(gam)
                dv = -(vals[_G0] + hh)
                cth = 1.0
                sth = 0.0
                if lead > 0.5 and rn > 1e-6:
                    # slope of the wheel radius along the axle (outwards) at the contact,
                    # dr/du = -sg tan(gam - psi) (psi: roll, mrad: second order in psi)
                    cps = 1.0 - 0.5 * psi * psi
                    rprime = -sg * (sgm * cps - cg * psi) / (cg * cps + sgm * psi)
                    arg = rprime * et / rn
                    # the locus lies at most ~RAD arg^2 / 2 below the axle-plane section
                    if dv + rad * arg * arg <= 0.0:
                        continue
                    # contact on the yawed wheel: the wheel surface normal is perpendicular to the
                    # rail (t): -cos(th) w.t + sin(th) g.t = r' e_axle.t (contact locus)
                    if arg > 0.9:
                        arg = 0.9
                    elif arg < -0.9:
                        arg = -0.9
                    # theta = asin(arg) - atan2(-w.t, g.t), as sine and cosine without trig calls
                    c0 = np.sqrt(1.0 - arg * arg)
                    sth = arg * cb - c0 * sb
                    cth = c0 * cb + arg * sb
                    # the locus point lies below the axle-plane point at the same lateral position
                    # (linear profile about the contact): the vertical gap shrinks by the drop
                    den = cyaw + rprime * sth * syaw
                    if den > 0.1:
                        dv -= rad * (1.0 - cth) + rprime * rad * sth * syaw * cth / den
                if dv <= 0.0:
                    continue
                dnrm = dv * cg
                if dnrm > maxpen and final:
                    flags |= 4
                # contact frame: e_x = t, e_n = -sg sin(g) lat + cos(g) nrm, e_y = sg cos(g) lat + sin(g) nrm
                en0 = -sg * sgm * latw[0] + cg * nrmw[0]
                en1 = -sg * sgm * latw[1] + cg * nrmw[1]
                en2 = -sg * sgm * latw[2] + cg * nrmw[2]
                ey_0 = sg * cg * latw[0] + sgm * nrmw[0]
                ey_1 = sg * cg * latw[1] + sgm * nrmw[1]
                ey_2 = sg * cg * latw[2] + sgm * nrmw[2]
                # the contact point: the material point of the undeformed wheel at the contact's
                # axial coordinate u and rolling radius RAD, at the angle th about the axle (0:
                # straight below the axle; lead: ahead of it), so that free rolling is
                # omega = V / RAD and the material velocity has no normal component
                uu = sg * (bd + vals[_YW])
                rx = uu * ey0 + rad * (sth * g0 - cth * w0)
                ry = uu * ey1 + rad * (sth * g1 - cth * w1)
                rz = uu * ey2 + rad * (sth * g2 - cth * w2)
                vpx = vx + wy * rz - wz * ry - vqy * latw[0] - vqz * nrmw[0]
                vpy = vy + wz * rx - wx * rz - vqy * latw[1] - vqz * nrmw[1]
                vpz = vz + wx * ry - wy * rx - vqy * latw[2] - vqz * nrmw[2]
                vn = vpx * en0 + vpy * en1 + vpz * en2
                # the damping grows with the approach up to donset: the force is continuous at
                # first contact (the plain Kelvin-Voigt law jumps there by d_n v_n)
                dnr = dn if dnrm >= donset else dn * dnrm / donset
                nforce = vals[_CH] * dnrm * np.sqrt(dnrm) - dnr * vn
                if nforce < 0.0:
                    nforce = 0.0
                nforce *= wv
                sq = np.sqrt(dnrm)
                a = vals[_A1] * sq
                bb = vals[_B1] * sq
                xi_x = (vpx * tw[0] + vpy * tw[1] + vpz * tw[2]) / vref
                xi_y = (vpx * ey_0 + vpy * ey_1 + vpz * ey_2) / vref
                # spin about the normal of the right-handed frame (e_x, e_y, e_x x e_y) = sg e_n
                spin = sg * (wx * en0 + wy * en1 + wz * en2) / vref
                gab = gmod * a * bb
                fx = -gab * vals[_C11] * xi_x
                fy = -gab * (vals[_C22] * xi_y + np.sqrt(a * bb) * vals[_C23] * spin)
                flin = np.sqrt(fx * fx + fy * fy)
                fxl = fx
                fyl = fy
                s00 = 1.0  # the saturation's Jacobian d(fx, fy)/d(fx, fy)_linear (symmetric)
                s01 = 0.0
                s11 = 1.0
                sxn = 0.0  # d(fx, fy)/dN = sxn (fx, fy)_linear (Polach: the normal force in the saturation)
                fnorm = nforce
                hidx = -1.0
                half_width = bb
                if strip:
                    # non-elliptic patch: strips of the interpenetration region, FASTSIM on each
                    _strip_lookup(tab, strips, p0, dp, psi0, dpsi, pf, psi, patch, sbuf)
                    om = (wx * ey0 + wy * ey1 + wz * ey2) / vref
                    corr = scorr and vals[_KA] > 0.0 and vals[_KB] > 0.0 and ccoef.shape[1] >= 7
                    _strip_patch(sbuf, sdy, dv, bb, rad, gam, nforce, xi_x, xi_y, spin, om, mu, gmod, tpar[10],
                                 vals[_KA], vals[_KB], corr, ccoef, sat < 0.5 or mu <= 0.0, sres)
                    fx, fy, fnorm = sres[0], sres[1], sres[2]
                    rx += sres[3] * ey_0
                    ry += sres[3] * ey_1
                    rz += sres[3] * ey_2
                    hidx = sres[4]
                    half_width = sres[5]
                elif sat > 1.5 and nforce > 0.0:
                    fx, fy = _fastsim(a, bb, xi_x, xi_y, spin, nforce, mu, gmod, vals[_C11],
                                      vals[_C22], vals[_C23], 12, 12)
                elif sat > 0.5 and flin > 0.0 and nforce > 0.0 and mu > 0.0:
                    eps = np.pi * flin / (4.0 * mu * nforce)
                    fsat = 2.0 * mu * nforce / np.pi * (ka * eps / (1.0 + (ka * eps) ** 2) + np.arctan(ks * eps))
                    sc = fsat / flin
                    fx *= sc
                    fy *= sc
                    if jac.shape[0] > 0:
                        # F = sc(|F_lin|) F_lin: dF/dF_lin = sc I + (fsat' - sc) F_lin F_lin^T / |F_lin|^2
                        ke = ka * eps
                        dfs = 0.5 * (ka * (1.0 - ke * ke) / (1.0 + ke * ke) ** 2 + ks / (1.0 + (ks * eps) ** 2))
                        q = (dfs - sc) / (flin * flin)
                        s00 = sc + q * fxl * fxl
                        s01 = q * fxl * fyl
                        s11 = sc + q * fyl * fyl
                        # fsat(N, eps(N)): dfsat/dN = fsat / N - 2 mu / pi g'(eps) eps, g' = 2 dfs
                        sxn = (fsat / nforce - 4.0 * mu / np.pi * dfs * eps) / flin
                elif sat > 0.5 and (nforce <= 0.0 or mu <= 0.0):  # includes FASTSIM with N = 0
                    fx = 0.0
                    fy = 0.0
                if jac.shape[0] > 0 and (strip or sat > 1.5):
                    sc = np.sqrt(fx * fx + fy * fy) / flin if flin > 0.0 else 0.0
                    s00 = sc
                    s11 = sc
                elif jac.shape[0] > 0 and sat > 0.5 and (nforce <= 0.0 or mu <= 0.0):
                    s00 = 0.0
                    s11 = 0.0
                f0 = fnorm * en0 + fx * tw[0] + fy * ey_0
                f1 = fnorm * en1 + fx * tw[1] + fy * ey_1
                f2 = fnorm * en2 + fx * tw[2] + fy * ey_2
                if rmode > 0:  # the wheel's force along the rail's axes
                    fqy += f0 * latw[0] + f1 * latw[1] + f2 * latw[2]
                    fqz += f0 * nrmw[0] + f1 * nrmw[1] + f2 * nrmw[2]
                if not final:
                    continue
                ftot0 += f0
                ftot1 += f1
                ftot2 += f2
                tq0 += ry * f2 - rz * f1
                tq1 += rz * f0 - rx * f2
                tq2 += rx * f1 - ry * f0
                if jac.shape[0] > 0:
                    _patch_jacobian(jac, R, rx, ry, rz, tw, ey_0, ey_1, ey_2, en0, en1, en2,
                                    -gab * vals[_C11] / vref, -gab * vals[_C22] / vref,
                                    -gab * np.sqrt(a * bb) * vals[_C23] * sg / vref,
                                    -dnr * wv if nforce > 0.0 else 0.0, s00, s01, s11, sxn * fxl, sxn * fyl,
                                    jac[36:72])
                if wm.shape[0] > 0 and nforce > 0.0:
                    # the patch's normal frequency squared: dN/d(approach) = 1.5 CH sqrt(delta) over
                    # the wheelset's apparent mass along the normal at the contact point
                    c0 = ry * en2 - rz * en1
                    c1 = rz * en0 - rx * en2
                    c2 = rx * en1 - ry * en0
                    j3 = R[0] * c0 + R[3] * c1 + R[6] * c2
                    j4 = R[1] * c0 + R[4] * c1 + R[7] * c2
                    j5 = R[2] * c0 + R[5] * c1 + R[8] * c2
                    q = (en0 * en0 + en1 * en1 + en2 * en2) / wm[0]
                    q += j3 * (wm[10] * j3 + wm[11] * j4 + wm[12] * j5)
                    q += j4 * (wm[13] * j3 + wm[14] * j4 + wm[15] * j5)
                    q += j5 * (wm[16] * j3 + wm[17] * j4 + wm[18] * j5)
                    om2 = 1.5 * vals[_CH] * wv * np.sqrt(dnrm) * q
                    if om2 > om2max:
                        om2max = om2
                out[row, 0] += f0 * nrmw[0] + f1 * nrmw[1] + f2 * nrmw[2]
                out[row, 1] += -sg * (f0 * latw[0] + f1 * latw[1] + f2 * latw[2])
                out[row, 2 + patch] = nforce
                out[row, 4 + patch] = gam
                if nforce > nbest:
                    nbest = nforce
                    out[row, 6] = xi_x
                    out[row, 7] = xi_y
                    out[row, 8] = spin
                    out[row, 13] = fx
                    out[row, 14] = fy
                    out[row, 16] = hidx
                    out[row, 17] = half_width
                    out[row, 15] = rad * (sth * gt - cth * wt)  # lead: ahead of the axle point at u
            if final:
                break
            if phase == 0:
                # the residual g at the base point; a Newton step that raised it is halved
                # (backtracking: the table's kinks can make the iteration cycle)
                gy = -fqy - ky * qy - cyd * vqy  # (vq: the BDF2 velocity at q, 0 unless rmode 1)
                gz = -fqz - kz * qz - czd * vqz
                gnorm = abs(gy) + abs(gz)
                if niter > 0 and gnorm > gprev and nback < _RAIL_BACK:
                    dqy *= 0.5
                    dqz *= 0.5
                    qy -= dqy
                    qz -= dqz
                    nback += 1
                    if carried:  # the carried Jacobian misled: a fresh one at the accepted point
                        carried = False
                        fresh_jac = True
                    continue
                gprev = gnorm
                nback = 0
                fby = fqy
                fbz = fqz
                if fresh_jac:
                    phase = 1
                    continue
            elif phase == 1:
                fyy = (fqy - fby) / _RAIL_FD
                fzy = (fqz - fbz) / _RAIL_FD
                phase = 2
                continue
            else:
                fyz = (fqy - fby) / _RAIL_FD
                fzz = (fqz - fbz) / _RAIL_FD
                carried = False
            # the step (dF/dq + K + C / h) dq = g
            cy = ky
            cz = kz
            if rmode == 1:
                cy += 1.5 * cyd / hrail
                cz += 1.5 * czd / hrail
            a11 = fyy + cy
            a22 = fzz + cz
            det = a11 * a22 - fyz * fzy
            dqy = 0.0
            dqz = 0.0
            if det > 0.0:  # (never otherwise: K + C / h dominates; then no step)
                dqy = (a22 * gy - fyz * gz) / det
                dqz = (a11 * gz - fzy * gy) / det
            qy += dqy
            qz += dqz
            niter += 1
            if rmode == 1:
                # the next step is predicted below _RAIL_QUAD |this step| |the step with the
                # current Jacobian| (Newton: quadratic); the Jacobian is kept (chord steps)
                # while the steps shrink tenfold
                step = abs(dqy) + abs(dqz)
                tol = _RAIL_TOL_V * hrail
                if carried:
                    # chord steps with the last step's Jacobian contract linearly: the next step is
                    # about r times this one, r = this step / the last (measured after two steps)
                    if niter == 1:
                        done = step <= 0.1 * tol
                        fresh_jac = False
                    else:
                        r = step / last_step if last_step > 0.0 else 0.0
                        done = r < 0.5 and step * r <= (1.0 - r) * tol
                        fresh_jac = r > 0.1
                else:
                    if fresh_jac:
                        jac_step = step
                    done = _RAIL_QUAD * step * jac_step <= tol
                    fresh_jac = niter > 1 and step > 0.1 * last_step
                if not done and niter >= _DYN_ITER:
                    done = True
                    flags |= FLAG_RAIL
                last_step = step
            else:
                done = niter >= _QS_ITER
                fresh_jac = True
            phase = 3 if done else 0
        if rmode > 0:
            rail[4 + 2 * side] = qy
            rail[5 + 2 * side] = qz
            jp = _RAIL_JAC + 10 + 5 * side
            rail[jp] = fyy
            rail[jp + 1] = fzy
            rail[jp + 2] = fyz
            rail[jp + 3] = fzz
            rail[jp + 4] = 1.0 if rmode == 1 else 0.0
            out[row, _OUT_RAIL] = qy
            out[row, _OUT_RAIL + 1] = qz
        out[row, 9] = pf - pnom
        out[row, 10] = hh
        out[row, 11] = flags
        out[row, 12] = sw

    # generalised forces (torque to body-local axes: R^T tau)
    fe[0] = ftot0
    fe[1] = ftot1
    fe[2] = ftot2
    fe[3] = R[0] * tq0 + R[3] * tq1 + R[6] * tq2
    fe[4] = R[1] * tq0 + R[4] * tq1 + R[7] * tq2
    fe[5] = R[2] * tq0 + R[5] * tq1 + R[8] * tq2
    return om2max


@numba.njit(cache=True)
def _strip_lookup(tab, strips, p0, dp, psi0, dpsi, p, psi, patch, buf):
    """Bilinear lookup of one patch's strip data (weighted by the cells' validity, as
    :func:`_table_lookup`) into ``buf`` (3 n)."""
    _bilinear(tab, strips, p0, dp, psi0, dpsi, p, psi, patch, buf)


@numba.njit(cache=True)
def _strip_patch(buf, sdy, dv, b_hertz, rad, gam_c, nforce, xi_x, xi_y, spin, om, mu, gmod, e_star, ka_c, kb_c,
                 corr, ccoef, linear, res):
    """Strip method on one patch (see the module docstring).

    buf: the patch's strips (vertical gap above G0, radius - RAD, contact angle; n each) on
    the offsets -n//2 .. n//2 times ``sdy`` (rail frame); dv: vertical penetration (m, the
    upper bound of the gap level); b_hertz: the Hertz half width (m, for the index); nforce:
    the patch's normal force (N); xi_x, xi_y, spin: creepages at the contact point; om: wheel
    spin / rolling speed (1/m); e_star: E* (Pa); ka_c, kb_c: the table's Hertz curvatures at
    the contact point (1/m); corr: the Hertz correction of the strips
    (:mod:`railflex.track.strip_contact`; ccoef columns 4-6). res <- (F_x, F_y, F_n (contact
    frame of the contact point, N), load centroid along e_y (m), Hertz index, half width (m))."""
    ns = buf.shape[0] // 3
    mid = ns // 2
    cgc = np.cos(gam_c)
    for k in range(res.shape[0]):
        res[k] = 0.0
    if nforce <= 0.0 or dv <= 0.0:
        return
    # the gap level glim that bounds the patch: each strip a line contact of half-length
    # a_k = kap sqrt(2 r_k (glim - g_k) / cos(gamma)) and load c (glim - g_k) w_k, the strips'
    # loads summing to the patch's N. c = 2 E*, kap = 1 (method "strip-uncorrected") is exact
    # for a circular Hertz contact only: a quadratic gap A x^2 + B y^2 gives the interpenetration
    # ratio a/b = sqrt(B/A), not Hertz's. Corrected (ANALYN's idea, Sichani, Enblom & Berg,
    # Vehicle System Dynamics 52, 2014: correct the interpenetration patch so that an elliptic
    # gap gives Hertz's semi-axes): c = 2 E* c_H(B/A), kap = (a/b)_H(B/A) / sqrt(B/A) from
    # Hertz's solution (ccoef columns 4-6), with B the patch's own effective lateral curvature
    # B = glim / b_e^2, b_e = 3 sum_k (glim - g_k) w_k / (4 glim) (= B exactly for a quadratic
    # gap), found by a fixed-point iteration from the table's curvature at the contact point
    kap = 1.0
    cload = 2.0 * e_star
    beff = kb_c
    for _ in range(_STRIP_ITER if corr else 1):
        if corr:
            lr = np.log(max(beff, 1e-12) / ka_c)
            kap = np.interp(lr, ccoef[:, 4], ccoef[:, 5])
            cload = 2.0 * e_star * np.interp(lr, ccoef[:, 4], ccoef[:, 6])
        # the strips' load sum L(g) = c sum_k (g - g_k)^+ w_k is convex, increasing and piecewise
        # linear: Newton's iteration from above reaches its root in a few steps
        glim = dv * cgc
        for _ in range(60):
            load = 0.0
            slope = 0.0
            for k in range(ns):
                d = glim - buf[k] * cgc
                if d > 0.0:
                    w_k = sdy / np.cos(buf[2 * ns + k])
                    load += d * w_k
                    slope += w_k
            if slope <= 0.0:
                break
            step = (cload * load - nforce) / (cload * slope)
            glim -= step
            if abs(step) <= 1e-12 * max(glim, 1e-9):
                break
        if not corr or glim <= 0.0:
            break
        area = 0.0
        for k in range(ns):
            d = glim - buf[k] * cgc
            if d > 0.0:
                area += d * sdy / np.cos(buf[2 * ns + k])
        b_e = 0.75 * area / glim
        bnew = glim / (b_e * b_e)
        if abs(bnew / beff - 1.0) < 1e-4:
            break
        beff = bnew
    s_aw = 0.0
    a_eq = 0.0
    width = 0.0
    for k in range(ns):
        d = glim - buf[k] * cgc
        if d > 0.0:
            a2 = 2.0 * kap * kap * (rad + buf[ns + k]) * d / cgc
            w_k = sdy / np.cos(buf[2 * ns + k])
            s_aw += a2 * w_k
            if a2 > a_eq * a_eq:
                a_eq = np.sqrt(a2)
            width += w_k
    if s_aw <= 0.0:
        return
    b_eq = 0.5 * width
    lg = np.log(a_eq / b_eq)
    c11 = np.interp(lg, ccoef[:, 0], ccoef[:, 1])
    c22 = np.interp(lg, ccoef[:, 0], ccoef[:, 2])
    c23 = np.interp(lg, ccoef[:, 0], ccoef[:, 3])
    l1 = 8.0 * a_eq / (3.0 * gmod * c11)
    l2 = 8.0 * a_eq / (3.0 * gmod * c22)
    l3 = np.pi * a_eq * np.sqrt(a_eq / b_eq) / (4.0 * gmod * c23)
    sgc = np.sin(gam_c)
    fx = 0.0
    fy = 0.0
    fn = 0.0
    ycs = 0.0
    nx = 8
    for k in range(ns):
        d = glim - buf[k] * cgc
        if d <= 0.0:
            continue
        a2 = 2.0 * kap * kap * (rad + buf[ns + k]) * d / cgc
        a_k = np.sqrt(a2)
        gk = buf[2 * ns + k]
        w_k = sdy / np.cos(gk)
        nk = nforce * a2 * w_k / s_aw
        dg = gk - gam_c
        cd = np.cos(dg)
        sd = np.sin(dg)
        # the strip's normal e_n,k = cos(dg) e_n - sin(dg) e_y, its lateral e_y,k = cos(dg) e_y + sin(dg) e_n
        fn += nk * cd
        fy -= nk * sd
        ycs += nk * (k - mid) * sdy / cgc
        pk = 2.0 * nk / (np.pi * a_k * w_k)  # peak of the strip's elliptic pressure
        sxk = xi_x - om * buf[ns + k]  # local longitudinal creepage: the strip's own rolling radius
        spk = spin - om * (np.sin(gk) - sgc)
        dx = 2.0 * a_k / nx
        px = 0.0
        py = 0.0
        tx = 0.0
        ty = 0.0
        for i in range(nx):
            xm = a_k - (i + 0.5) * dx
            hx = px - 0.5 * dx * sxk / l1
            hy = py - 0.5 * dx * (xi_y / l2 + spk * (xm + 0.25 * dx) / l3)
            if not linear:
                bound = mu * pk * np.sqrt(max(1.0 - (xm / a_k) ** 2, 0.0))
                pt = np.sqrt(hx * hx + hy * hy)
                if pt > bound and pt > 0.0:
                    hx *= bound / pt
                    hy *= bound / pt
            tx += hx * dx
            ty += hy * dx
            px = hx - 0.5 * dx * sxk / l1
            py = hy - 0.5 * dx * (xi_y / l2 + spk * (xm - 0.25 * dx) / l3)
            if not linear:
                xe = xm - 0.5 * dx
                bound = mu * pk * np.sqrt(max(1.0 - (xe / a_k) ** 2, 0.0))
                pt = np.sqrt(px * px + py * py)
                if pt > bound and pt > 0.0:
                    px *= bound / pt
                    py *= bound / pt
        fx += tx * w_k
        fy += ty * w_k * cd
        fn += ty * w_k * sd
    yc = ycs / nforce
    res[0] = fx
    res[1] = fy
    res[2] = fn
    res[3] = yc
    res[4] = max(abs(b_eq / b_hertz - 1.0), abs(yc) / b_hertz) if b_hertz > 0.0 else 0.0
    res[5] = b_eq


def _contact_cfunc_body(t, qpos, qvel, xpos, xmat, qfrc, nq, nv, nbody, ctx):
    scal = ctx_f64(ctx, 3, 1)
    out = ctx_f64(ctx, 9, 2)
    _contact_kernel_into(ctx_f64(ctx, 0, 4), ctx_f64(ctx, 12, 4), ctx_f64(ctx, 13, 2), ctx_f64(ctx, 1, 1),
                         ctx_f64(ctx, 2, 2), scal[0], ctx_f64(ctx, 4, 2),
                         scal[1], scal[2], ctx_f64(ctx, 5, 1), numba.carray(xpos, (nbody, 3)),
                         numba.carray(xmat, (nbody, 9)), numba.carray(qvel, (nv,)), ctx_i64(ctx, 6, 1),
                         ctx_i64(ctx, 7, 1), ctx_f64(ctx, 8, 1), numba.carray(qfrc, (nv,)), out, ctx_f64(ctx, 14, 2),
                         ctx_f64(ctx, 15, 2), ctx_f64(ctx, 16, 1), t)
    bits = 0
    for r in range(out.shape[0]):
        bits |= int(out[r, 11])
    if bits != 0:
        count = ctx_i64(ctx, 10, 1)
        first = ctx_f64(ctx, 11, 1)
        for k in range(N_FLAGS):
            if bits & (1 << k):
                if count[k] == 0:
                    first[k] = t
                count[k] += 1


@functools.lru_cache(maxsize=1)
def _contact_cfunc():
    """The contact kernel as a C function of :data:`railflex.compiled.KERNEL_SIGNATURE`
    (compiled on first use, cached on disk)."""
    return numba.cfunc(KERNEL_SIGNATURE, cache=True)(_contact_cfunc_body)
