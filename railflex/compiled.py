"""Compiled force elements: how an external force law runs inside the compiled run loop.

A :class:`~railflex.mjcf.forces.ForceElement` whose ``apply`` is Python makes
:class:`~railflex.mjcf.simulate.Simulation` step in Python (a few hundred microseconds per
step for the metro vehicle). An element can instead provide a *compiled kernel*: a C-callable
function (``numba.cfunc``) with the fixed signature :data:`KERNEL_SIGNATURE`, and the state
arrays it works on. The compiled run loop (:func:`railflex.mjcf.kernel.run_loop`) calls it by
address before every ``mj_step``, exactly where the Python loop calls ``apply``; the Python
``apply`` stays the general path (linearisation, static equilibrium, elements without a
kernel) and must compute the same forces.

Protocol (optional, on top of :class:`~railflex.mjcf.forces.ForceElement`)
-------------------------------------------------------------------------
``compiled(vehicle) -> CompiledKernel | None``
    Called after ``bind`` when a run starts. Return None to use the Python path.

The kernel's C signature (:data:`KERNEL_SIGNATURE`)::

    void kernel(double t, double *qpos, double *qvel, double *xpos, double *xmat,
                double *qfrc, int64 nq, int64 nv, int64 nbody, int64 *context)

``qpos`` (nq), ``qvel`` (nv), ``xpos`` (nbody, 3), ``xmat`` (nbody, 9) are MuJoCo's arrays of
the current state (``xpos``/``xmat`` are current only with ``needs_kinematics``: the loop then
calls ``mj_kinematics`` first, as the Python loop does), ``qfrc`` (nv) is
``qfrc_applied`` with the built-in forces already in it: the kernel **adds** its share.
``context`` is the element's own table made by :func:`pack_arrays`; inside the kernel
:func:`ctx_f64` / :func:`ctx_i64` (``ndim`` 1-4) turn entry ``k`` back into an array view of
the element's state array (no copy: state written by the kernel persists in the element).

Outputs: ``CompiledKernel.outputs`` names 1-D float64 arrays (views of arrays the kernel
writes); the loop records them at every record step after the kernels ran, into
``Result.extra[name]`` -- the same signals the Python path records from ``outputs()``.
``after_chunk(t)`` (optional) is called in Python after each compiled chunk (e.g. to turn
accumulated flags into warnings).

Write the ``cfunc`` as a thin wrapper that only unpacks the context and calls an ordinary
``numba.njit`` function with the arrays (as the contact and the floor attachment do):
measured with numba 0.68, a cfunc that did the arithmetic itself after inlined
``ctx_f64`` calls lost some of its stores to ``qfrc``; the njit call keeps the usual code
generation.

Lifetime: the context holds raw addresses; the :class:`CompiledKernel` keeps references to
every packed array (``keep``), and the element must not replace those arrays while a run uses
them.

Controllers use the same mechanism: ``controller.compiled() -> CompiledController | None``
(:data:`CONTROLLER_SIGNATURE`, :func:`call_controller`), called by the run loop every
controller period; see :class:`CompiledController` and :mod:`railflex.control.compiled_runtime`
(the runtime controller, and a wrapper that pre-processes the signals and calls an inner
compiled controller by address).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from railflex.errors import ModelError

__all__ = ["KERNEL_SIGNATURE", "CompiledKernel", "pack_arrays", "ctx_f64", "ctx_i64", "address_f64",
           "address_i64", "bare", "call_kernel", "CONTROLLER_SIGNATURE", "CompiledController", "call_controller",
           "in_apply_order"]


def in_apply_order(elements) -> tuple:
    """Force elements in the order they are applied: those with ``needs_other_forces`` (they
    read the other elements' forces from ``qfrc_applied``, e.g. the sub-stepped wheel-rail
    contact) last; the given order otherwise (stable)."""
    return tuple(sorted(elements, key=lambda el: bool(getattr(el, "needs_other_forces", False))))


_f64p = types.CPointer(types.float64)
_i64p = types.CPointer(types.int64)

#: C signature of a compiled force-element kernel (see the module docstring)
KERNEL_SIGNATURE = types.void(types.float64, _f64p, _f64p, _f64p, _f64p, _f64p, types.int64, types.int64,
                              types.int64, _i64p)

_SLOT = 6  # context entries per array: address, ndim, shape (4)


def _check_address_and_context(kind: str, address, ctx) -> None:
    if not isinstance(address, int) or address == 0:
        raise ModelError(f"{kind}.address: expected a non-zero function address, got {address!r}")
    if not (isinstance(ctx, np.ndarray) and ctx.dtype == np.int64 and ctx.ndim == 1 and ctx.flags.c_contiguous):
        raise ModelError(f"{kind}.context: expected a contiguous 1-D int64 array from pack_arrays")


@dataclass(frozen=True)
class CompiledKernel:
    """A compiled force element, ready for the run loop.

    address : int, address of the C kernel (``numba.cfunc(KERNEL_SIGNATURE)(...).address``).
    context : (6 n,) int64 from :func:`pack_arrays`.
    outputs : ((name, 1-D float64 array), ...) recorded at every record step.
    needs_kinematics : the kernel reads ``xpos``/``xmat`` (the loop calls ``mj_kinematics``).
    after_chunk : optional ``f(t)`` called after each compiled chunk (t: time at its end, s).
    keep : objects kept alive while the kernel is in use (the packed arrays, the cfunc).
    """

    address: int
    context: np.ndarray
    outputs: tuple = ()
    needs_kinematics: bool = False
    after_chunk: Callable | None = None
    keep: tuple = field(default=(), repr=False)

    def __post_init__(self):
        _check_address_and_context("CompiledKernel", self.address, self.context)
        for name, arr in self.outputs:
            if not (isinstance(arr, np.ndarray) and arr.dtype == np.float64 and arr.ndim == 1
                    and arr.flags.c_contiguous):
                raise ModelError(f"CompiledKernel output '{name}': expected a contiguous 1-D float64 array")


def pack_arrays(*arrays) -> np.ndarray:
    """Context table of ``arrays`` (C-contiguous float64 or int64, 0-4 dimensions; 0-d arrays
    are stored as shape (1,)): per array its address, ndim and shape. The arrays themselves
    are referenced, not copied -- keep them alive (``CompiledKernel.keep``)."""
    ctx = np.zeros(_SLOT * len(arrays), np.int64)
    for k, a in enumerate(arrays):
        if not isinstance(a, np.ndarray) or a.dtype not in (np.float64, np.int64):
            raise ModelError(f"pack_arrays: array {k}: expected a float64 or int64 numpy array, got "
                             f"{getattr(a, 'dtype', type(a).__name__)}")
        if not a.flags.c_contiguous or a.ndim > 4:
            raise ModelError(f"pack_arrays: array {k}: expected C-contiguous with at most 4 dimensions")
        shape = a.shape if a.ndim else (1,)
        ctx[_SLOT * k] = a.ctypes.data
        ctx[_SLOT * k + 1] = len(shape)
        ctx[_SLOT * k + 2:_SLOT * k + 2 + len(shape)] = shape
    return ctx


@intrinsic
def address_f64(typingctx, addr):
    """int64 address -> float64 pointer (for ``numba.carray``)."""
    sig = _f64p(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.DoubleType().as_pointer())

    return sig, codegen


@intrinsic
def address_i64(typingctx, addr):
    """int64 address -> int64 pointer (for ``numba.carray``)."""
    sig = _i64p(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.IntType(64).as_pointer())

    return sig, codegen


@intrinsic
def bare(typingctx, a):
    """In compiled code: the array ``a`` (or every array of the tuple ``a``) as a view with no
    reference count (meminfo and parent NULL), same data, shape and strides. Hot loops rebind
    the arrays they were called with (``qpos = bare(qpos)``): numba counts references of
    arrays passed on to non-inlined functions with atomic operations, which cost 6-17 % of a
    vehicle step (perf); views without a meminfo skip them. Only for arrays that outlive the
    view's use, such as the function's own arguments (the caller holds them): never for an
    array allocated in the same function, which numba frees after its last use, leaving the
    view dangling."""
    def is_array(t):
        return isinstance(t, types.Array)

    if not (is_array(a) or (isinstance(a, types.BaseTuple) and all(is_array(t) for t in a))):
        return None

    def strip(context, builder, ty, val):
        ary = context.make_array(ty)(context, builder, value=val)
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        ary.parent = cgutils.get_null_value(ary.parent.type)
        return ary._getvalue()

    def codegen(context, builder, signature, args):
        if is_array(a):
            return strip(context, builder, a, args[0])
        vals = [strip(context, builder, t, builder.extract_value(args[0], i)) for i, t in enumerate(a)]
        return context.make_tuple(builder, a, vals)

    return a(a), codegen


def ctx_f64(ctx, k, ndim):  # pragma: no cover - replaced by the overload below in compiled code
    """Entry ``k`` of a context as a float64 array of ``ndim`` (literal 1-4) dimensions."""
    raise NotImplementedError("ctx_f64 is for compiled kernels only")


def ctx_i64(ctx, k, ndim):  # pragma: no cover - replaced by the overload below in compiled code
    """Entry ``k`` of a context as an int64 array of ``ndim`` (literal 1-4) dimensions."""
    raise NotImplementedError("ctx_i64 is for compiled kernels only")


def _make_overload(ptr_fn):
    def impl(ctx, k, ndim):
        if not isinstance(ndim, types.IntegerLiteral):
            raise numba.core.errors.TypingError("ctx_f64/ctx_i64: ndim must be a literal integer")
        n = ndim.literal_value
        if n == 1:
            return lambda ctx, k, ndim: numba.carray(ptr_fn(ctx[_SLOT * k]), (ctx[_SLOT * k + 2],))
        if n == 2:
            return lambda ctx, k, ndim: numba.carray(ptr_fn(ctx[_SLOT * k]), (ctx[_SLOT * k + 2], ctx[_SLOT * k + 3]))
        if n == 3:
            return lambda ctx, k, ndim: numba.carray(ptr_fn(ctx[_SLOT * k]), (ctx[_SLOT * k + 2], ctx[_SLOT * k + 3],
                                                                           ctx[_SLOT * k + 4]))
        if n == 4:
            return lambda ctx, k, ndim: numba.carray(ptr_fn(ctx[_SLOT * k]), (ctx[_SLOT * k + 2], ctx[_SLOT * k + 3],
                                                                           ctx[_SLOT * k + 4], ctx[_SLOT * k + 5]))
        raise numba.core.errors.TypingError("ctx_f64/ctx_i64: ndim must be 1-4")

    return impl


numba.extending.overload(ctx_f64, inline="always")(_make_overload(address_f64))
numba.extending.overload(ctx_i64, inline="always")(_make_overload(address_i64))


@intrinsic
def call_kernel(typingctx, fptr, t, qpos, qvel, xpos, xmat, qfrc, nq, nv, nbody, ctx):
    """Call the kernel at address ``fptr`` (int64) with :data:`KERNEL_SIGNATURE`; every
    pointer argument is passed as an int64 address."""
    i64 = types.int64
    sig = types.void(i64, types.float64, i64, i64, i64, i64, i64, i64, i64, i64, i64)

    def codegen(context, builder, signature, args):
        fp, tt, a_qpos, a_qvel, a_xpos, a_xmat, a_qfrc, a_nq, a_nv, a_nb, a_ctx = args
        dp = ir.DoubleType().as_pointer()
        ip = ir.IntType(64).as_pointer()
        i64t = ir.IntType(64)
        fnty = ir.FunctionType(ir.VoidType(), [ir.DoubleType(), dp, dp, dp, dp, dp, i64t, i64t, i64t, ip])
        f = builder.inttoptr(fp, fnty.as_pointer())
        builder.call(f, [tt, builder.inttoptr(a_qpos, dp), builder.inttoptr(a_qvel, dp),
                         builder.inttoptr(a_xpos, dp), builder.inttoptr(a_xmat, dp), builder.inttoptr(a_qfrc, dp),
                         a_nq, a_nv, a_nb, builder.inttoptr(a_ctx, ip)])
        return context.get_dummy_value()

    return sig, codegen


# --- compiled controllers ------------------------------------------------------------------
#: C signature of a compiled discrete controller (see :class:`CompiledController`)::
#:
#:     void controller(double t, double *y, int64 n_s, double *q, double *qd, int64 n_q,
#:                     double *stroke, int64 has_stroke, double *u, int64 n_act, int64 *context)
CONTROLLER_SIGNATURE = types.void(types.float64, _f64p, types.int64, _f64p, _f64p, types.int64, _f64p,
                                  types.int64, _f64p, types.int64, _i64p)


@dataclass(frozen=True)
class CompiledController:
    """A discrete controller that runs inside the compiled run loop (optional protocol).

    A controller object (``dt``, ``reset()``, ``__call__(t, sensors, modal_q, modal_qd)``, see
    :mod:`railflex.mjcf.simulate`) may also provide ``compiled() -> CompiledController | None``.
    :class:`~railflex.mjcf.simulate.Simulation` asks for it when a run starts (after ``reset``)
    and then calls the C function at ``address`` (:data:`CONTROLLER_SIGNATURE`) from the
    compiled loop every ``dt`` instead of the Python ``__call__``, with the same arguments:
    ``t`` (s), sensors ``y`` (n_s), modal ``q``, ``qd`` (n_q), and ``stroke`` (n_act, only
    read when ``has_stroke`` != 0: the actuators' elongations when ``q`` is a projection of
    another body's coordinates); it writes the voltages (n_act) to ``u`` (the loop clips them
    to the actuator limits and holds them, as the Python path does). It must compute exactly
    what ``__call__`` computes and update the controller's state arrays in place (packed in
    ``context`` with :func:`pack_arrays`), so that the Python object is consistent after a run
    and a run continued with ``reset=False`` (compiled or Python) goes on seamlessly.

    address : int, C function (``numba.cfunc(CONTROLLER_SIGNATURE)(...).address``).
    context : (6 n,) int64 from :func:`pack_arrays`.
    sizes : (n_s, n_q, n_act) the sizes of ``y``, ``q``/``qd`` and ``u`` the function expects
        (-1: any; the loop checks them against the vehicle before the run).
    prepare : optional ``f(n_calls)`` called in Python before each compiled block with the
        number of controller calls in it (e.g. to pre-draw that many noise samples from the
        controller's generator in the order the Python path draws them).
    keep : objects kept alive while in use (packed arrays, the cfunc, inner controllers).
    """

    address: int
    context: np.ndarray
    sizes: tuple[int, int, int] = (-1, -1, -1)
    prepare: Callable | None = None
    keep: tuple = field(default=(), repr=False)

    def __post_init__(self):
        _check_address_and_context("CompiledController", self.address, self.context)


@intrinsic
def call_controller(typingctx, fptr, t, y, n_s, q, qd, n_q, stroke, has_stroke, u, n_act, ctx):
    """Call the controller at address ``fptr`` (int64) with :data:`CONTROLLER_SIGNATURE`;
    every pointer argument is passed as an int64 address."""
    i64 = types.int64
    sig = types.void(i64, types.float64, i64, i64, i64, i64, i64, i64, i64, i64, i64, i64)

    def codegen(context, builder, signature, args):
        fp, tt, a_y, a_ns, a_q, a_qd, a_nq, a_st, a_hs, a_u, a_na, a_ctx = args
        dp = ir.DoubleType().as_pointer()
        ip = ir.IntType(64).as_pointer()
        i64t = ir.IntType(64)
        fnty = ir.FunctionType(ir.VoidType(), [ir.DoubleType(), dp, i64t, dp, dp, i64t, dp, i64t, dp, i64t, ip])
        f = builder.inttoptr(fp, fnty.as_pointer())
        builder.call(f, [tt, builder.inttoptr(a_y, dp), a_ns, builder.inttoptr(a_q, dp), builder.inttoptr(a_qd, dp),
                         a_nq, builder.inttoptr(a_st, dp), a_hs, builder.inttoptr(a_u, dp), a_na,
                         builder.inttoptr(a_ctx, ip)])
        return context.get_dummy_value()

    return sig, codegen
