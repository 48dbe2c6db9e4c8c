"""Compiled (numba) implementation of :class:`railflex.control.runtime.RuntimeController`.

:func:`compile_runtime` returns a :class:`railflex.compiled.CompiledController` that the
compiled run loop (:func:`railflex.mjcf.kernel.run_loop`) calls every controller period
instead of the Python ``__call__``: the same signal chain step by step (measurement noise,
sensor low-pass, current-estimator observer or true modal states, state high-pass,
u = -K x, switch-on time, "scale" saturation, output low-pass, faults, voltage limits,
stroke limit, observer time update), on the controller's own state arrays (``_x_bar``,
``_x_hat``, ``_y_lp``, ``_x_prev``, ``_x_hp``, ``_u_prev``, ``_u_cmd``, ``_last``,
``_flags``, ``_stuck``, ``_stuck_set``, ``_gate``), which it updates in place: after a compiled run
the Python object holds the same state as after the same calls in Python, so a run can be
continued either way.

The results equal the Python path's to round-off (sums in loop order instead of BLAS;
``sin`` of the harmonic fault from libm instead of numpy), tests/test_control_compiled.py.

Noise: the Python path draws ``rng.standard_normal(n_s)`` once per call (ZRmB only). Here the
``prepare(n_calls)`` hook draws ``rng.standard_normal((n_calls, n_s))`` from the same
generator before each compiled block -- the same numbers in the same order (numpy's
``Generator`` fills arrays sequentially), so the generator's state after the block is the
same as well. Faults (harmonic, step, stuck, dead) are compiled as a table.

:func:`compile_statespace` compiles :class:`railflex.control.runtime.StateSpaceController`
(u = C x + D_y y, "scale" saturation, voltage and stroke limits, x <- Ad x + Byd y + Bud u) on
its own state arrays (``_x``, ``_u_prev``, ``_last``, ``_gate``); with faults it returns None (the
Python path runs).

:func:`compile_zeroed` does the same for :class:`railflex.control.zeroed.ZeroedController`
(static offsets, sensor transform, basis map, plant stroke rows) around a compiled inner
controller.
"""

from __future__ import annotations

import functools

import numba
import numpy as np

import railflex.numba_cache  # noqa: F401  (numba's disk cache: fresh after any railflex kernel change)
from railflex.compiled import (
    CONTROLLER_SIGNATURE,
    CompiledController,
    call_controller,
    ctx_f64,
    ctx_i64,
    pack_arrays,
)
from railflex.errors import InputError

__all__ = ["compile_runtime", "compile_zeroed", "compile_statespace", "runtime_step", "statespace_step", "FAULT_KINDS"]

FAULT_KINDS = ("harmonic", "step", "stuck", "dead")

# ipar entries of the runtime context
_ZROB, _REDUCED, _USE_LP, _USE_HP, _USE_OUT, _SCALE, _STROKE, _NOISE = range(8)
# par entries
_A_LP, _A_HP, _A_OUT, _T_ON, _A_GATE = range(5)


@numba.njit(cache=True, inline="always")
def _row_dot(A, i, x):
    """A[i, :] . x"""
    acc = 0.0
    for k in range(x.shape[0]):
        acc += A[i, k] * x[k]
    return acc


@numba.njit(cache=True, inline="always")
def _scale_into_limits(u, vmin, vmax, na):
    """Scale the command vector u (na,) as a whole so that every entry lies within
    [vmin, vmax] (the "scale" saturation: the modal force keeps its direction)."""
    fac = np.inf
    for j in range(na):
        if u[j] > 0:
            rt = vmax[j] / u[j]
        elif u[j] < 0:
            rt = vmin[j] / u[j]
        else:
            rt = np.inf
        if rt < fac:
            fac = rt
    fac = min(1.0, fac)
    for j in range(na):
        u[j] = u[j] * fac


@numba.njit(cache=True, inline="always")
def _pushes_beyond(v, s, max_stroke):
    """The stroke ``s`` is at or beyond ``max_stroke`` and the command ``v`` pushes further."""
    return abs(s) >= max_stroke and ((v > 0 and s > 0) or (v < 0 and s < 0))


@numba.njit(cache=True, inline="always")
def _gated(gate, j, v, s, max_stroke, a):
    """``v`` scaled by the stroke-limit gate ``gate[j]``, updated first (railflex.control.runtime.stroke_gate)."""
    target = 0.0 if _pushes_beyond(v, s, max_stroke) else 1.0
    gate[j] = a * gate[j] + (1.0 - a) * target
    return gate[j] * v


@numba.njit(cache=True, inline="always")
def _stroke_limited(v, s, max_stroke):
    """0 V when the stroke ``s`` is at or beyond ``max_stroke`` and ``v`` pushes further, else ``v``."""
    if _pushes_beyond(v, s, max_stroke):
        return 0.0
    return v


@numba.njit(cache=True)
def runtime_step(t, y, q, qd, stroke, has_stroke, u, ipar, par, modes, K, C_r, D_r, C_o, D_o, M_cur, Ad, Bd,
                 vmin, vmax, gains, max_stroke, stroke_rows, noise_std, noise_buf, f_kind, f_signs, f_par,
                 x_bar, x_hat, y_lp, x_prev, x_hp, u_prev, u_cmd, last, flags, stuck, stuck_set, gate,
                 w_y, w_x, w_u, w_st):
    """One period of the runtime controller (module docstring); writes the voltages to ``u``."""
    r = modes.shape[0]
    n2 = 2 * r
    na = u.shape[0]
    ns = w_y.shape[0]
    x = w_x
    if ipar[_ZROB] != 0:
        for i in range(r):
            x[i] = q[modes[i]]
            x[r + i] = qd[modes[i]]
    else:
        if ipar[_REDUCED] != 0:
            for i in range(r):
                x[i] = q[modes[i]]
                x[r + i] = qd[modes[i]]
            for j in range(ns):
                w_y[j] = _row_dot(C_r, j, x) + _row_dot(D_r, j, u_prev)
        else:
            for j in range(ns):
                w_y[j] = y[j]
        if ipar[_NOISE] != 0:
            row = flags[2]
            for j in range(ns):
                w_y[j] = w_y[j] + noise_std[j] * noise_buf[row, j]
            flags[2] = row + 1
        if ipar[_USE_LP] != 0:
            a = par[_A_LP]
            if flags[0] != 0:
                for j in range(ns):
                    y_lp[j] = a * y_lp[j] + (1.0 - a) * w_y[j]
            else:
                for j in range(ns):
                    y_lp[j] = w_y[j]
                flags[0] = 1
            for j in range(ns):
                w_y[j] = y_lp[j]
        # current estimator: x_hat = x_bar + M (y - C x_bar - D u_prev)
        for j in range(ns):
            w_y[j] = w_y[j] - _row_dot(C_o, j, x_bar) - _row_dot(D_o, j, u_prev)
        for i in range(n2):
            x_hat[i] = x_bar[i] + _row_dot(M_cur, i, w_y)
            x[i] = x_hat[i]
    if ipar[_USE_HP] != 0:
        a = par[_A_HP]
        if flags[1] == 0:
            for i in range(n2):
                x_prev[i] = x[i]
            flags[1] = 1
        for i in range(n2):
            x_hp[i] = a * (x_hp[i] + x[i] - x_prev[i])
            x_prev[i] = x[i]
            x[i] = x_hp[i]
    if t >= par[_T_ON]:
        for j in range(na):
            u[j] = -_row_dot(K, j, x)
    else:
        for j in range(na):
            u[j] = 0.0
    for j in range(na):
        last[j] = u[j]
    if ipar[_SCALE] != 0:
        _scale_into_limits(u, vmin, vmax, na)
    # actuator strokes (w_st) for the stroke limit; w_u[j] = 1 for an actuator under a fault
    if ipar[_STROKE] != 0:
        for j in range(na):
            if has_stroke != 0:
                w_st[j] = stroke[j]
            else:
                sj = 0.0
                for k in range(stroke_rows.shape[1]):
                    sj += stroke_rows[j, k] * q[k]
                w_st[j] = sj
    for j in range(na):
        w_u[j] = 0.0
    if ipar[_USE_OUT] != 0:
        a = par[_A_OUT]
        for j in range(na):
            v = min(max(u[j], vmin[j]), vmax[j])
            if ipar[_STROKE] != 0:  # stroke limit ahead of the output low-pass: a cut decays, no voltage step
                v = _stroke_limited(v, w_st[j], max_stroke[j])
            v = a * u_cmd[j] + (1.0 - a) * v
            u[j] = v
            u_cmd[j] = v
    # faults
    for i in range(f_kind.shape[0]):
        t_start = f_par[i, 2]
        if not (t_start <= t < f_par[i, 3]):
            continue
        kind = f_kind[i]
        if kind == 2 and stuck_set[i] == 0:
            for j in range(na):
                stuck[i, j] = u_prev[j] if np.isnan(f_par[i, 4]) else f_par[i, 4]
            stuck_set[i] = 1
        for j in range(na):
            sg = f_signs[i, j]
            if sg == 0.0:
                continue
            w_u[j] = 1.0
            if kind == 0:
                force = sg * f_par[i, 0] * np.sin(2 * np.pi * f_par[i, 1] * (t - t_start))
                u[j] = force / gains[j]
            elif kind == 1:
                u[j] = sg * f_par[i, 0] / gains[j]
            elif kind == 2:
                u[j] = stuck[i, j]
            else:
                u[j] = 0.0
    for j in range(na):
        u[j] = min(max(u[j], vmin[j]), vmax[j])
    if ipar[_STROKE] != 0:  # the commands that bypass the output low-pass (faults; all without one): gated
        for j in range(na):
            if ipar[_USE_OUT] == 0 or w_u[j] != 0.0:
                u[j] = _gated(gate, j, u[j], w_st[j], max_stroke[j], par[_A_GATE])
            else:
                gate[j] = 1.0
    if ipar[_ZROB] == 0:
        for i in range(n2):
            x_bar[i] = _row_dot(Ad, i, x_hat) + _row_dot(Bd, i, u)
    for j in range(na):
        u_prev[j] = u[j]


def _runtime_cfunc_body(t, y, n_s, q, qd, n_q, stroke, has_stroke, u, n_act, ctx):
    runtime_step(t, numba.carray(y, (n_s,)), numba.carray(q, (n_q,)), numba.carray(qd, (n_q,)),
                 numba.carray(stroke, (n_act,)), has_stroke, numba.carray(u, (n_act,)),
                 ctx_i64(ctx, 0, 1), ctx_f64(ctx, 1, 1), ctx_i64(ctx, 2, 1), ctx_f64(ctx, 3, 2), ctx_f64(ctx, 4, 2),
                 ctx_f64(ctx, 5, 2), ctx_f64(ctx, 6, 2), ctx_f64(ctx, 7, 2), ctx_f64(ctx, 8, 2), ctx_f64(ctx, 9, 2),
                 ctx_f64(ctx, 10, 2), ctx_f64(ctx, 11, 1), ctx_f64(ctx, 12, 1), ctx_f64(ctx, 13, 1),
                 ctx_f64(ctx, 14, 1), ctx_f64(ctx, 15, 2), ctx_f64(ctx, 16, 1), ctx_f64(ctx, 17, 2),
                 ctx_i64(ctx, 18, 1), ctx_f64(ctx, 19, 2), ctx_f64(ctx, 20, 2),
                 ctx_f64(ctx, 21, 1), ctx_f64(ctx, 22, 1), ctx_f64(ctx, 23, 1), ctx_f64(ctx, 24, 1),
                 ctx_f64(ctx, 25, 1), ctx_f64(ctx, 26, 1), ctx_f64(ctx, 27, 1), ctx_f64(ctx, 28, 1),
                 ctx_i64(ctx, 29, 1), ctx_f64(ctx, 30, 2), ctx_i64(ctx, 31, 1), ctx_f64(ctx, 32, 1),
                 ctx_f64(ctx, 33, 1), ctx_f64(ctx, 34, 1), ctx_f64(ctx, 35, 1), ctx_f64(ctx, 36, 1))


@functools.lru_cache(maxsize=1)
def _runtime_cfunc():
    """:func:`_runtime_cfunc_body` as a C function (compiled on first use, cached on disk)."""
    return numba.cfunc(CONTROLLER_SIGNATURE, cache=True)(_runtime_cfunc_body)


def _mat(a, shape) -> np.ndarray:
    return np.zeros(shape) if a is None else np.ascontiguousarray(a, dtype=float)


_NOISE_SLOT = 17


def compile_runtime(c) -> CompiledController | None:
    """The compiled form of RuntimeController ``c`` (module docstring), or None when it reads
    the modal coordinates without knowing their number (ZRoB or ``sensor_source="reduced_c"``
    built without ``stroke_rows``): then the Python path runs."""
    n2 = c._n_states
    na = c.K.shape[0]
    ns = c.C_r.shape[0]
    zrob = c.mode == "ZRoB"
    n_q = c.n_body_modes if c.n_body_modes is not None else -1
    if n_q < 0 and (zrob or c.sensor_source == "reduced_c"):
        return None  # reads q without knowing its size (no stroke_rows given): the Python path
    noise = (not zrob) and c.noise_std is not None
    ipar = np.zeros(8, np.int64)
    ipar[_ZROB] = zrob
    ipar[_REDUCED] = c.sensor_source == "reduced_c"
    ipar[_USE_LP] = c.a_lp is not None
    ipar[_USE_HP] = c.a_hp is not None
    ipar[_USE_OUT] = c.a_out is not None
    ipar[_SCALE] = c.saturation == "scale"
    ipar[_STROKE] = c.stroke_rows is not None
    ipar[_NOISE] = noise
    par = np.array([c.a_lp or 0.0, c.a_hp or 0.0, c.a_out or 0.0, c.t_on, c.a_gate])
    nf = len(c.faults)
    f_kind = np.array([FAULT_KINDS.index(f.kind) for f in c.faults], np.int64)
    f_signs = np.array([f.signs for f in c.faults], float).reshape(nf, na)
    f_par = np.array([[f.force, f.frequency_hz, f.t_start, f.t_end, np.nan if f.voltage is None else f.voltage]
                      for f in c.faults], float).reshape(nf, 5)
    stroke_rows = _mat(c.stroke_rows, (na, 0))
    noise_std = np.zeros(ns) if c.noise_std is None else np.ascontiguousarray(c.noise_std, dtype=float)
    noise_buf = np.zeros((1, ns))
    arrays = [ipar, par, np.ascontiguousarray(c.modes, np.int64), np.ascontiguousarray(c.K),
              _mat(c.C_r, (ns, n2)), _mat(c.D_r, (ns, na)), _mat(c.C_o, (ns, n2)), _mat(c.D_o, (ns, na)),
              _mat(c.M_cur, (n2, ns)), _mat(c.Ad, (n2, n2)), _mat(c.Bd, (n2, na)),
              np.ascontiguousarray(c.voltage_min), np.ascontiguousarray(c.voltage_max),
              np.ascontiguousarray(c.gains), np.ascontiguousarray(c.max_stroke), stroke_rows, noise_std, noise_buf,
              f_kind, f_signs, f_par,
              c._x_bar, c._x_hat, c._y_lp, c._x_prev, c._x_hp, c._u_prev, c._u_cmd, c._last, c._flags,
              c._stuck, c._stuck_set, c._gate, np.zeros(ns), np.zeros(n2), np.zeros(na), np.zeros(na)]
    ctx = pack_arrays(*arrays)
    keep = [arrays, c]
    prepare = None
    if noise:
        def prepare(n_calls: int) -> None:
            buf = arrays[_NOISE_SLOT]
            if n_calls > buf.shape[0]:
                buf = np.zeros((int(n_calls), ns))
                arrays[_NOISE_SLOT] = buf  # keeps it alive
                ctx[6 * _NOISE_SLOT:6 * _NOISE_SLOT + 6] = pack_arrays(buf)
            buf[:n_calls] = c.rng.standard_normal((int(n_calls), ns))
            c._flags[2] = 0

    fn = _runtime_cfunc()
    keep.append(fn)
    reads_y = not zrob and c.sensor_source == "measured"
    return CompiledController(address=int(fn.address), context=ctx, sizes=(ns if reads_y else -1, n_q, na),
                              prepare=prepare, keep=tuple(keep))


# --- ZeroedController ------------------------------------------------------------------------
# ipar: has_y0, has_T, has_q0, has_basis, has_stroke_rows, inner fn, inner ctx,
#       addresses of w_y, w_q, w_qd, w_st, n_y (inner), n_q (inner), address of w_u


@numba.njit(cache=True)
def zeroed_step(t, y, q, qd, u, ipar, y0, T, q0, basis, stroke_rows, w_y0, w_y, w_q0, w_q, w_qd, w_st, w_u):
    """Offsets, sensor transform and basis map of ZeroedController, then the inner controller."""
    ns = y.shape[0]
    for j in range(ns):
        w_y0[j] = y[j] - y0[j] if ipar[0] != 0 else y[j]
    if ipar[1] != 0:
        for i in range(T.shape[0]):
            w_y[i] = _row_dot(T, i, w_y0)
    else:
        for j in range(ns):
            w_y[j] = w_y0[j]
    nq = q.shape[0]
    for k in range(nq):
        w_q0[k] = q[k] - q0[k] if ipar[2] != 0 else q[k]
    has_stroke = 0
    if ipar[3] != 0:
        if ipar[4] != 0:
            for j in range(stroke_rows.shape[0]):
                w_st[j] = _row_dot(stroke_rows, j, w_q0)
            has_stroke = 1
        for i in range(basis.shape[0]):
            w_q[i] = _row_dot(basis, i, w_q0)
            w_qd[i] = _row_dot(basis, i, qd)
    else:
        for k in range(nq):
            w_q[k] = w_q0[k]
            w_qd[k] = qd[k]
    na = u.shape[0]
    call_controller(ipar[5], t, ipar[7], ipar[11], ipar[8], ipar[9], ipar[12], ipar[10], has_stroke, ipar[13], na,
                    ipar[6])
    for j in range(na):
        u[j] = w_u[j]


def _zeroed_cfunc_body(t, y, n_s, q, qd, n_q, stroke, has_stroke, u, n_act, ctx):
    zeroed_step(t, numba.carray(y, (n_s,)), numba.carray(q, (n_q,)), numba.carray(qd, (n_q,)),
                numba.carray(u, (n_act,)), ctx_i64(ctx, 0, 1), ctx_f64(ctx, 1, 1), ctx_f64(ctx, 2, 2),
                ctx_f64(ctx, 3, 1), ctx_f64(ctx, 4, 2), ctx_f64(ctx, 5, 2), ctx_f64(ctx, 6, 1), ctx_f64(ctx, 7, 1),
                ctx_f64(ctx, 8, 1), ctx_f64(ctx, 9, 1), ctx_f64(ctx, 10, 1), ctx_f64(ctx, 11, 1), ctx_f64(ctx, 12, 1))


@functools.lru_cache(maxsize=1)
def _zeroed_cfunc():
    return numba.cfunc(CONTROLLER_SIGNATURE, cache=True)(_zeroed_cfunc_body)


def compile_zeroed(z, inner: CompiledController) -> CompiledController:
    """The compiled form of ZeroedController ``z`` around the compiled inner controller."""
    in_s, in_q, na = inner.sizes
    if na < 0:
        raise InputError("ZeroedController.compiled: the inner compiled controller must give its number of actuators")
    T = _mat(z.T, (0, 0))
    basis = _mat(z.basis, (0, 0))
    ns = z.y0.size if z.y0 is not None else T.shape[1] if z.T is not None else in_s
    nq = z.q0.size if z.q0 is not None else basis.shape[1] if z.basis is not None else in_q
    if ns < 0 or nq < 0:
        return None  # sizes unknown: the Python path
    n_y = T.shape[0] if z.T is not None else ns
    n_qi = basis.shape[0] if z.basis is not None else nq
    if z.T is not None and ns != T.shape[1]:
        raise InputError(f"ZeroedController.T: expected {ns} columns (the sensors), got {T.shape[1]}")
    if z.basis is not None and nq != basis.shape[1]:
        raise InputError(f"ZeroedController.basis: expected {nq} columns (the plant modes), got {basis.shape[1]}")
    if in_s >= 0 and n_y != in_s:
        raise InputError(f"ZeroedController: the inner controller expects {in_s} sensor signals, got {n_y}")
    if in_q >= 0 and n_qi != in_q:
        raise InputError(f"ZeroedController: the inner controller expects {in_q} modal coordinates, got {n_qi}")
    y0 = np.zeros(ns) if z.y0 is None else np.ascontiguousarray(z.y0, dtype=float).reshape(ns)
    q0 = np.zeros(nq) if z.q0 is None else np.ascontiguousarray(z.q0, dtype=float).reshape(nq)
    stroke_rows = _mat(z.stroke_rows, (0, 0))
    if z.basis is not None and z.stroke_rows is not None and stroke_rows.shape != (na, nq):
        raise InputError(f"ZeroedController.stroke_rows: expected shape ({na}, {nq}), got {stroke_rows.shape}")
    w = dict(w_y0=np.zeros(ns), w_y=np.zeros(n_y), w_q0=np.zeros(nq), w_q=np.zeros(n_qi),
             w_qd=np.zeros(n_qi), w_st=np.zeros(na), w_u=np.zeros(na))
    ipar = np.array([z.y0 is not None, z.T is not None, z.q0 is not None, z.basis is not None,
                     z.basis is not None and z.stroke_rows is not None, inner.address, inner.context.ctypes.data,
                     w["w_y"].ctypes.data, w["w_q"].ctypes.data, w["w_qd"].ctypes.data, w["w_st"].ctypes.data,
                     w["w_y"].size, n_qi, w["w_u"].ctypes.data], np.int64)
    arrays = (ipar, y0, T, q0, basis, stroke_rows, w["w_y0"], w["w_y"], w["w_q0"], w["w_q"], w["w_qd"], w["w_st"],
              w["w_u"])
    ctx = pack_arrays(*arrays)
    fn = _zeroed_cfunc()
    return CompiledController(address=int(fn.address), context=ctx, sizes=(ns, nq, na), prepare=inner.prepare,
                              keep=(arrays, inner, z, fn))


# --- StateSpaceController --------------------------------------------------------------------
@numba.njit(cache=True)
def statespace_step(t, y, q, stroke, has_stroke, u, ipar, par, Ad, Byd, Bud, C, D_y, vmin, vmax, max_stroke,
                    stroke_rows, x, u_prev, last, gate, w_x):
    """One period of StateSpaceController (module docstring); writes the voltages to ``u``."""
    n = x.shape[0]
    na = u.shape[0]
    ns = y.shape[0]
    if t >= par[0]:
        for j in range(na):
            u[j] = _row_dot(C, j, x) + _row_dot(D_y, j, y)
    else:
        for j in range(na):
            u[j] = 0.0
    for j in range(na):
        last[j] = u[j]
    if ipar[0] != 0:  # scale
        _scale_into_limits(u, vmin, vmax, na)
    for j in range(na):
        u[j] = min(max(u[j], vmin[j]), vmax[j])
    if ipar[1] != 0:  # stroke limit
        for j in range(na):
            if has_stroke != 0:
                s = stroke[j]
            else:
                s = 0.0
                for k in range(stroke_rows.shape[1]):
                    s += stroke_rows[j, k] * q[k]
            u[j] = _gated(gate, j, u[j], s, max_stroke[j], par[1])
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += Ad[i, k] * x[k]
        for k in range(ns):
            acc += Byd[i, k] * y[k]
        for k in range(na):
            acc += Bud[i, k] * u[k]
        w_x[i] = acc
    for i in range(n):
        x[i] = w_x[i]
    for j in range(na):
        u_prev[j] = u[j]


def _statespace_cfunc_body(t, y, n_s, q, qd, n_q, stroke, has_stroke, u, n_act, ctx):
    statespace_step(t, numba.carray(y, (n_s,)), numba.carray(q, (n_q,)), numba.carray(stroke, (n_act,)), has_stroke,
                    numba.carray(u, (n_act,)), ctx_i64(ctx, 0, 1), ctx_f64(ctx, 1, 1), ctx_f64(ctx, 2, 2),
                    ctx_f64(ctx, 3, 2), ctx_f64(ctx, 4, 2), ctx_f64(ctx, 5, 2), ctx_f64(ctx, 6, 2),
                    ctx_f64(ctx, 7, 1), ctx_f64(ctx, 8, 1), ctx_f64(ctx, 9, 1), ctx_f64(ctx, 10, 2),
                    ctx_f64(ctx, 11, 1), ctx_f64(ctx, 12, 1), ctx_f64(ctx, 13, 1), ctx_f64(ctx, 14, 1),
                    ctx_f64(ctx, 15, 1))


@functools.lru_cache(maxsize=1)
def _statespace_cfunc():
    return numba.cfunc(CONTROLLER_SIGNATURE, cache=True)(_statespace_cfunc_body)


def compile_statespace(c) -> CompiledController | None:
    """The compiled form of StateSpaceController ``c``, or None when it has faults (Python path)."""
    if c.faults:
        return None
    na, ns = c.C.shape[0], c.Byd.shape[1]
    n_q = c.n_body_modes if c.n_body_modes is not None else -1
    if c.stroke_rows is not None and n_q < 0:
        return None
    ipar = np.array([c.saturation == "scale", c.stroke_rows is not None], np.int64)
    par = np.array([c.t_on, c.a_gate])
    arrays = [ipar, par, np.ascontiguousarray(c.Ad), np.ascontiguousarray(c.Byd), np.ascontiguousarray(c.Bud),
              np.ascontiguousarray(c.C), np.ascontiguousarray(c.D_y), np.ascontiguousarray(c.voltage_min),
              np.ascontiguousarray(c.voltage_max), np.ascontiguousarray(c.max_stroke),
              _mat(c.stroke_rows, (na, 0)), c._x, c._u_prev, c._last, c._gate, np.zeros(c._x.size)]
    ctx = pack_arrays(*arrays)
    fn = _statespace_cfunc()
    return CompiledController(address=int(fn.address), context=ctx, sizes=(ns, n_q, na), keep=(arrays, c, fn))
