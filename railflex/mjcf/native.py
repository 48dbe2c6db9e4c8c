"""The flexible vehicle inside MuJoCo's own step: a native passive-force callback.

:func:`native_model` turns a built :class:`~railflex.mjcf.build.Vehicle` (with its force
elements, track input, prescribed point forces and compiled controller) into a
:class:`NativeModel`: a copy of the MuJoCo model whose ``mj_step`` computes every railflex
force itself. While :func:`passive_callback` is installed (a context manager that always
restores the previous callback), plain ``mujoco.mj_step(model, data)`` -- from Python, from
``mujoco.rollout``'s threads, from a viewer loop -- gives railflex's dynamics::

    nm = native_model(vehicle, duration=2.0, track_input=trk, controller=ctl)
    data = nm.new_data()
    with passive_callback():
        for _ in range(nm.n_steps):
            mujoco.mj_step(nm.model, data)

Mechanism (measured choice, see :mod:`railflex.tuning.bench` ``native_*``): one numba
``cfunc`` registered with ``mujoco.set_mjcb_passive``. MuJoCo calls it inside ``mj_passive``
(after the position and velocity stages, so ``xpos``/``xmat`` are current) with the raw
``mjModel*``/``mjData*``; it adds the generalised forces the reference loop
(:func:`railflex.mjcf.kernel.run_loop`) writes to ``qfrc_applied`` -- built-in elements
(2.25), explicit modal damping, piezo stacks (2.45), compiled force-element kernels (the
wheel-rail contact, the passengers' floor coupling) and the compiled runtime controller
(called every controller period, voltages clipped and held) -- to ``qfrc_passive``.
The forces are the reference loop's to round-off: the sum ``(passive + F) - bias`` instead of
``(passive - bias) + F`` (tests/test_native_step.py).

Where things live:

- per model (read-only, shared by every ``MjData``): the kernel tables, the track input and
  point forces tabulated per step over ``duration`` (step ``k = round(time / dt)``), the
  addresses of the element kernels and the controller. The model finds them through its
  numeric field ``railflex_native`` = (magic, address of the context table);
- per ``MjData`` (``userdata``, ``nuserdata`` = :attr:`NativeModel.layout` size): the series
  spring-dampers' states, the held voltages, the last step's velocity (the dampers' mid-step
  velocity, :func:`railflex.mjcf.kernel.mid_velocity`), the controller bookkeeping and all
  scratch arrays. Built-in forces are therefore thread-safe: many ``MjData`` of one model can step
  in parallel threads (``mujoco.rollout``);
- per force element / controller (their own state arrays, as in the reference loop): the
  wheel-rail contact's arc lengths and outputs, the controller's filter/observer states.
  A model with contact or controller must be stepped by one ``MjData`` at a time; batches
  use one :class:`NativeModel` per run (:func:`railflex.mjcf.native_batch.rollout_batch`).

Series elements commit their end-of-step state, and the held voltages and the velocity their
values of the last step, when the callback next sees a later time (a repeated evaluation at
the same time, e.g. ``mj_forward`` then ``mj_step``, recomputes from the same state); time
going backwards, or fresh ``userdata`` (``mj_resetData``), starts from the vehicle's ``aux0``
(and the dampers from ``qvel``).

Why a callback in this process (and the engine plugin for model files): the callback reuses
the numba kernels of the
reference loop unchanged (the same code, hence agreement to round-off: beam vehicle 3 s
controlled, qpos 1.2e-15 and qvel 4.9e-12 relative to their largest values; metro vehicle on
the wheel-rail contact 1 s, controlled, 1.7e-15 / 1.3e-13; kinematic metro vehicle 1.5e-15 /
3.6e-12, tests/test_native_step.py),
and measured on a shared 2-core machine (``railflex bench --quick``, CPU time, side by side)
the native step is faster than the reference loop: controlled beam vehicle 9.7-10.4 us per
1 ms step instead of 13.2-14.4 (96-103x real time instead of 69-76x; MuJoCo itself 4.6-5.1 us,
railflex forces 4.2-5.2 us, controller 0.05-0.9 us), controlled metro vehicle on the contact
16.3-18.7 us per 0.5 ms step instead of 20.7-23.7 (27-31x instead of 21-24x) -- the reference
loop records floor kinematics and element forces every recorded step, the native loop
qpos/qvel only. Its limits -- lifted by the engine plugin of
:mod:`railflex.mjcf.plugin_export`, which links these same kernels into a MuJoCo plugin
library with per-``mjData`` state and writes a model file another process loads with it:

- the callback is global to the process (``mujoco.set_mjcb_passive``): models without the
  ``railflex_native`` numeric are left alone, but another library's passive callback cannot
  be active at the same time;
- the :class:`NativeModel` must outlive every use of its model (the model holds the raw
  address of its context), and the context lives in this process;
- the wheel-rail contact and the controllers keep their state per element/controller object,
  so a model with them is stepped by one ``MjData`` at a time (batches: one model per run);
- multi-stage integrators (RK4) would evaluate the held forces per stage (refused).

Public names: :class:`NativeModel`, :func:`native_model`, :func:`native_simulation`,
:func:`passive_callback`, :func:`native_callback`, :data:`NUMERIC_NAME`, :data:`FLAG_BEYOND_TABLE`,
:data:`FLAG_CONTROLLER_EXHAUSTED`.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numba
import numpy as np
from numba import types

import railflex.numba_cache  # noqa: F401  (numba's disk cache: fresh after any railflex kernel change)
from railflex.actuators import piezo
from railflex.compiled import (
    address_f64,
    address_i64,
    call_controller,
    call_kernel,
    ctx_f64,
    ctx_i64,
    in_apply_order,
    pack_arrays,
)
from railflex.errors import InputError, ModelError
from railflex.mjcf import kernel
from railflex.mjcf.native_layout import struct_offsets

__all__ = [
    "FLAG_BEYOND_TABLE",
    "FLAG_CONTROLLER_EXHAUSTED",
    "NUMERIC_NAME",
    "NativeModel",
    "native_callback",
    "native_model",
    "native_simulation",
    "passive_callback",
]

NUMERIC_NAME = "railflex_native"
MAGIC = 7.0e300 + 12345.0e285  # first value of the numeric: marks a railflex native model

# ipar entries (int64 context table 46)
(_NQ, _NV, _NBODY, _NSE, _NACT, _NS, _NM, _NB, _NPT, _NOUT, _NSTEPS, _NPRESC, _NPF, _CTL_FN, _CTL_CTX,
 _CTL_EVERY, _PIEZO, _NEXT, _OFF_TIME, _OFF_QPOS, _OFF_QVEL, _OFF_XPOS, _OFF_XMAT, _OFF_QFRC, _OFF_USER,
 _CTL_MAXCALLS, _U_AUX, _U_RATE, _U_CTRL, _U_QFRC, _U_OUT, _U_WORK, _U_CY, _U_CQ, _U_CQD, _U_CU,
 _U_CB, _U_VEL, _U_END, _N_IPAR) = range(40)
# header of userdata: have_pending, t_pending, last controller step, controller calls, flags,
# voltages set by reset_data (kept by the first evaluation: the user may write them before it)
_H_PENDING, _H_TIME, _H_CTL_STEP, _H_CTL_CALLS, _H_FLAGS, _H_VOLT_SET = range(6)
_HEADER = 8
FLAG_BEYOND_TABLE = 1  #: the run went past the tabulated track input (last row held)
FLAG_CONTROLLER_EXHAUSTED = 2  #: more controller calls than prepared (voltages held)


@dataclass(frozen=True)
class UserdataLayout:
    """Offsets (in mjtNum) of the per-data blocks in ``userdata``; ``size`` = ``nuserdata``."""

    aux: int
    rate: int
    ctrl: int
    qfrc: int
    out: int
    work: int
    ctl_y: int
    ctl_q: int
    ctl_qd: int
    ctl_u: int
    ctl_held: int
    vel_held: int
    size: int


def _layout(nv: int, n_series: int, n_act: int, n_out: int, nb: int, npt: int, n_s: int, nm: int) -> UserdataLayout:
    sizes = [("aux", n_series), ("rate", n_series), ("ctrl", n_act), ("qfrc", nv), ("out", n_out),
             ("work", sum(a.size for a in kernel.make_work(nb, npt))),  # carved in _callback_core
             ("ctl_y", n_s), ("ctl_q", nm), ("ctl_qd", nm), ("ctl_u", n_act),
             ("ctl_held", 3 * n_act),  # held before the step, in the last evaluation, the step's (held_mean)
             ("vel_held", 3 * nv)]  # qvel of the step before, of the last evaluation, the dampers' (mid_velocity)
    off, pos = {}, _HEADER
    for name, n in sizes:
        off[name] = pos
        pos += max(n, 0)
    return UserdataLayout(size=pos, **off)


@dataclass(eq=False)
class NativeModel:
    """A vehicle whose MuJoCo model computes railflex's forces inside ``mj_step`` (module
    docstring). Keep this object alive while its ``model`` is used.

    model : the MuJoCo model (a recompiled copy of ``vehicle.model`` with the numeric field and
        ``nuserdata``; every model array equal to the vehicle's).
    vehicle : the source vehicle; dt : s; n_steps : tabulated steps (``duration / dt``).
    layout : :class:`UserdataLayout`; context : the int64 context table.
    """

    model: mujoco.MjModel
    vehicle: object
    dt: float
    n_steps: int
    layout: UserdataLayout
    context: np.ndarray
    force_elements: tuple = ()
    controller: object = None
    track_input: object = None
    point_forces: object = None
    initial_voltages: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    keep: tuple = field(default=(), repr=False)

    def new_data(self) -> mujoco.MjData:
        """MjData at the vehicle's initial state (t = 0, series states ``aux0``)."""
        data = mujoco.MjData(self.model)
        self.reset_data(data)
        return data

    def reset_data(self, data: mujoco.MjData) -> None:
        """Back to the initial state: MuJoCo state, userdata, force-element states. The callback
        leaves this model alone meanwhile (``mj_forward`` then gives MuJoCo's own forces only):
        its mark in the model's numeric is cleared for the call, so the process-global callback
        stays installed for the models other threads are stepping."""
        v = self.vehicle
        mujoco.mj_resetData(self.model, data)
        data.qpos[:] = v.qpos0
        data.qvel[:] = v.qvel0
        num = self.model.numeric_data
        mark = num[0]
        num[0] = 0.0
        try:
            mujoco.mj_forward(self.model, data)
        finally:
            num[0] = mark
        for el in self.force_elements:
            if hasattr(el, "reset"):
                el.reset(data)
        lay, n_act = self.layout, self.initial_voltages.shape[0]
        data.userdata[lay.ctrl:lay.ctrl + n_act] = self.initial_voltages  # voltages(data) may change them now
        data.userdata[_H_VOLT_SET] = 1.0

    def series_state(self, data) -> np.ndarray:
        """(n_series,) current series spring-damper forces (committed at the last step start)."""
        lay = self.layout
        return data.userdata[lay.aux:lay.rate].copy()

    def voltages(self, data) -> np.ndarray:
        """(n_act,) voltages held now (written by the controller in the step, or by the user)."""
        lay = self.layout
        return data.userdata[lay.ctrl:lay.qfrc]

    def flags(self, data) -> int:
        """Bits :data:`FLAG_BEYOND_TABLE`, :data:`FLAG_CONTROLLER_EXHAUSTED` seen in ``data``."""
        return int(data.userdata[_H_FLAGS])


_TEMPLATES: OrderedDict = OrderedDict()  # (id(model), nuserdata) -> (model, fingerprint, recompiled template)
_TEMPLATES_LOCK = threading.Lock()
_TEMPLATES_KEPT = 8


def _fingerprint(model: mujoco.MjModel) -> bytes:
    """A digest of the model's MJB bytes (every array and option)."""
    buf = np.empty(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return hashlib.blake2b(buf, digest_size=16).digest()


def _recompiled(vehicle, nuserdata: int) -> mujoco.MjModel:
    """``vehicle.model`` recompiled with the numeric field and ``nuserdata`` (:func:`_compile`),
    or a copy of the one made before for the same model and size while the model's MJB bytes
    are unchanged (a tuning loop builds a native model per evaluation: recompiling and checking
    took 5 ms of each; the copy and the digest about 0.4 ms)."""
    src = vehicle.model
    key = (id(src), int(nuserdata))
    fp = _fingerprint(src)
    with _TEMPLATES_LOCK:
        hit = _TEMPLATES.get(key)
        if hit is not None and hit[0] is src and hit[1] == fp:
            _TEMPLATES.move_to_end(key)
            return copy.copy(hit[2])
    model = _compile(vehicle, nuserdata)
    with _TEMPLATES_LOCK:
        _TEMPLATES[key] = (src, fp, copy.copy(model))
        _TEMPLATES.move_to_end(key)
        while len(_TEMPLATES) > _TEMPLATES_KEPT:
            _TEMPLATES.popitem(last=False)
    return model


def _compile(vehicle, nuserdata: int) -> mujoco.MjModel:
    """``vehicle.model`` recompiled with the numeric field and ``nuserdata``; every array that
    railflex changes after compiling (damping shares, native-link spring lengths) is copied
    from ``vehicle.model``, and all others are checked equal."""
    src = vehicle.model
    spec = vehicle.spec.copy()
    if len(spec.numerics) != 0:
        raise ModelError("native model: the vehicle's spec already has numeric fields (expected none)")
    spec.nuserdata = int(nuserdata)
    num = spec.add_numeric()
    num.name = NUMERIC_NAME
    num.data = [0.0, 0.0]
    try:
        model = spec.compile()
    except ValueError as exc:  # MuJoCo compile errors are ValueError with its message
        raise ModelError(f"native model: MuJoCo compile failed: {exc}") from None
    skip = {"numeric_adr", "numeric_size", "numeric_data", "names", "names_map", "name_numericadr", "paths"}
    for name in dir(src):
        if name.startswith("_") or name in skip:
            continue
        a = getattr(src, name, None)
        if not isinstance(a, np.ndarray) or a.dtype == object:
            continue
        b = getattr(model, name)
        if not isinstance(b, np.ndarray) or b.shape != a.shape:
            raise ModelError(f"native model: model field {name} differs in shape after recompiling")
        if not np.array_equal(a, b, equal_nan=True):
            b[...] = a
    for name in ("timestep", "gravity", "integrator", "disableflags", "enableflags", "iterations", "tolerance"):
        setattr(model.opt, name, getattr(src.opt, name))
    return model


def native_model(vehicle, *, duration: float, force_elements: Sequence = (), track_input=None,
                 point_forces: Callable | None = None, controller=None, actuator_voltages=None) -> NativeModel:
    """The :class:`NativeModel` of ``vehicle`` for runs of up to ``duration`` s.

    vehicle : a built (settled) vehicle, e.g. ``Simulation(...).vehicle``.
    force_elements : bound ForceElements with compiled kernels (``compiled(vehicle)``), e.g.
        the wheel-rail contact; elements without a kernel are refused.
    track_input, point_forces : as :meth:`railflex.mjcf.simulate.Simulation.run`, tabulated
        at the steps ``0 .. duration / dt`` (past the table the last row is held and a flag set).
    controller : object with ``compiled()`` (:class:`railflex.compiled.CompiledController`),
        ``dt`` and ``reset()``; it is reset and, for noise, prepared for the calls in ``duration``.
    actuator_voltages : optional (n_act,) V held when there is no controller.
    """
    v = vehicle
    m = v.model
    vehicle.check_timestep()
    dt = float(m.opt.timestep)
    if not duration > 0:
        raise InputError(f"duration: expected > 0 s, got {duration}")
    if m.opt.integrator not in (mujoco.mjtIntegrator.mjINT_EULER, mujoco.mjtIntegrator.mjINT_IMPLICITFAST):
        raise ModelError("native model: expected the Euler or implicitfast integrator (forces held over a step)")
    n_steps = round(duration / dt) + 1
    n_act, n_s, nm = len(v.actuators), len(v.sensors), v.n_modes
    if controller is not None and n_act == 0:
        raise InputError("controller: the vehicle has no actuators")
    if track_input is not None and v.n_prescribed == 0:
        raise InputError("track_input: only for mode 'kinematic' (the vehicle has no prescribed wheelsets)")
    if point_forces is not None and v.n_point_forces == 0:
        raise InputError("point_forces: the vehicle has no force points")
    if n_act and not v.piezo_kernel:
        raise ModelError("native model: expected BuildOptions(piezo='kernel') for the piezo actuators")
    tt = dt * np.arange(n_steps)
    presc = np.zeros((n_steps, v.n_prescribed, 6))
    if track_input is not None:
        presc[:] = np.asarray(track_input.wheelset_motion(tt, v.wheelset_x), float).reshape(n_steps, v.n_prescribed, 6)
    pf = np.zeros((n_steps, v.n_point_forces, 3))
    if point_forces is not None:
        pf[:] = np.asarray(point_forces(tt), float).reshape(n_steps, v.n_point_forces, 3)
    force_elements = in_apply_order(force_elements)
    kernels = []
    for el in force_elements:
        k = el.compiled(v) if hasattr(el, "compiled") else None
        if k is None:
            raise ModelError(f"native model: force element {getattr(el, 'name', el)!r} has no compiled kernel")
        kernels.append(k)
    ctl_every, cctl, max_calls = 1, None, 0
    if controller is not None:
        ctl_every = round(float(controller.dt) / dt)
        if ctl_every < 1 or abs(ctl_every * dt - float(controller.dt)) > 1e-9 * max(1.0, controller.dt):
            raise InputError(f"controller.dt: expected a multiple of the time step {dt} s, got {controller.dt}")
        controller.reset()
        make = getattr(controller, "compiled", None)
        cctl = make() if make is not None else None
        if cctl is None:
            raise ModelError("native model: the controller has no compiled() form (it cannot run inside mj_step)")
        for name, want, have in zip(("sensors", "modal coordinates", "actuators"), cctl.sizes, (n_s, nm, n_act)):
            if want >= 0 and want != have:
                raise InputError(f"controller.compiled(): expected {want} {name}, the vehicle has {have}")
        max_calls = -(-n_steps // ctl_every)
        if cctl.prepare is not None:
            cctl.prepare(max_calls)
        else:
            max_calls = np.iinfo(np.int64).max
    nb = v.work[0].shape[0]
    npt = v.work[4].shape[0]
    lay = _layout(m.nv, v.n_series, n_act, v.n_kernel_outputs, nb, npt, n_s, nm)
    model = _recompiled(v, lay.size)
    off = struct_offsets()
    if off.model_nnumeric_bytes != 8:
        raise ModelError("native model: expected 64-bit size fields in mjModel (MuJoCo >= 3)")
    lim = piezo.actuator_limits(v.actuators) if n_act else {"voltage_min": np.zeros(0), "voltage_max": np.zeros(0)}
    ipar = np.zeros(_N_IPAR, np.int64)
    ipar[[_NQ, _NV, _NBODY, _NSE, _NACT, _NS, _NM, _NB, _NPT, _NOUT, _NSTEPS, _NPRESC, _NPF]] = (
        m.nq, m.nv, m.nbody, v.n_series, n_act, n_s, nm, nb, npt, v.n_kernel_outputs, n_steps, v.n_prescribed,
        v.n_point_forces)
    if cctl is not None:
        ipar[_CTL_FN], ipar[_CTL_CTX] = cctl.address, cctl.context.ctypes.data
    ipar[_CTL_EVERY] = ctl_every
    ipar[_CTL_MAXCALLS] = max_calls
    ipar[_PIEZO] = int(bool(v.piezo_kernel) and n_act > 0)
    ipar[_NEXT] = len(kernels)
    ipar[[_OFF_TIME, _OFF_QPOS, _OFF_QVEL, _OFF_XPOS, _OFF_XMAT, _OFF_QFRC, _OFF_USER]] = ((off.data_time,)
                                                                                       + off.data_ptr)
    ipar[[_U_AUX, _U_RATE, _U_CTRL, _U_QFRC, _U_OUT, _U_WORK, _U_CY, _U_CQ, _U_CQD, _U_CU, _U_CB, _U_VEL,
          _U_END]] = (lay.aux, lay.rate, lay.ctrl, lay.qfrc, lay.out, lay.work, lay.ctl_y, lay.ctl_q, lay.ctl_qd,
                      lay.ctl_u, lay.ctl_held, lay.vel_held, lay.size)
    fpar = np.array([dt])
    voltages0 = np.zeros(n_act) if actuator_voltages is None else np.asarray(actuator_voltages, float).reshape(n_act)
    arrays = [np.ascontiguousarray(t) for t in v.tables] + [
        ipar, fpar, presc, pf, np.ascontiguousarray(v.aux0, float),
        np.ascontiguousarray(v.act_G, float).reshape(n_act, nm), np.ascontiguousarray(v.act_fv, float),
        np.ascontiguousarray(v.act_k, float), np.ascontiguousarray(v.sen_C, float).reshape(n_s, nm),
        np.ascontiguousarray(lim["voltage_min"], float), np.ascontiguousarray(lim["voltage_max"], float),
        np.array([k.address for k in kernels] or [0], np.int64),
        np.array([k.context.ctypes.data for k in kernels] or [0], np.int64), voltages0]
    ctx = pack_arrays(*arrays)
    model.numeric_data[:2] = (MAGIC, float(ctx.ctypes.data))
    if int(model.numeric_data[1]) != ctx.ctypes.data:  # pragma: no cover - addresses beyond 2**53
        raise ModelError("native model: the context address does not fit a double exactly")
    return NativeModel(model=model, vehicle=v, dt=dt, n_steps=n_steps, layout=lay, context=ctx,
                       force_elements=tuple(force_elements), controller=controller, track_input=track_input,
                       point_forces=point_forces, initial_voltages=voltages0, keep=(arrays, tuple(kernels), cctl))


def native_simulation(sim, duration: float, *, track_input=None, point_forces: Callable | None = None,
                      controller=None) -> NativeModel:
    """The :class:`NativeModel` of a :class:`~railflex.mjcf.simulate.Simulation`: its (settled,
    started) vehicle and its force elements, with the inputs of ``sim.run``."""
    return native_model(sim.vehicle, duration=duration, force_elements=sim.force_elements,
                        track_input=track_input, point_forces=point_forces, controller=controller)


# --- the callback ------------------------------------------------------------------------------
@numba.njit(cache=True)
def _native_forces(tab, ipar, fpar, presc, pf, aux0, act_G, act_fv, act_k, sen_C, vmin, vmax, ext_fn, ext_ctx,
                   volt0, t, qpos, qvel, xpos_a, xmat_a, qpos_a, qvel_a, qfrc_passive, user, user_a, work):
    nv = ipar[_NV]
    nse = ipar[_NSE]
    n_act = ipar[_NACT]
    n_s = ipar[_NS]
    nm = ipar[_NM]
    dt = fpar[0]
    aux = user[ipar[_U_AUX]:ipar[_U_AUX] + nse]
    rate = user[ipar[_U_RATE]:ipar[_U_RATE] + nse]
    ctrl = user[ipar[_U_CTRL]:ipar[_U_CTRL] + n_act]
    qfrc = user[ipar[_U_QFRC]:ipar[_U_QFRC] + nv]
    out = user[ipar[_U_OUT]:ipar[_U_OUT] + ipar[_NOUT]]
    cb = ipar[_U_CB]
    c_before = user[cb:cb + n_act]  # voltages held during the previous step
    c_last = user[cb + n_act:cb + 2 * n_act]  # those of the last evaluation (the user may write ctrl since)
    c_step = user[cb + 2 * n_act:cb + 3 * n_act]  # the ones this step integrates
    vb = ipar[_U_VEL]
    v_before = user[vb:vb + nv]  # qvel of the previous step
    v_last = user[vb + nv:vb + 2 * nv]  # qvel of the last evaluation
    v_mid = user[vb + 2 * nv:vb + 3 * nv]  # the dampers' velocity (kernel.mid_velocity)
    # series elements: commit the end-of-step states of the previous step, or start afresh
    if user[_H_PENDING] != 0.0 and t > user[_H_TIME]:
        for e in range(nse):
            aux[e] = rate[e]
        for j in range(n_act):
            c_before[j] = c_last[j]
        for i in range(nv):
            v_before[i] = v_last[i]
    elif user[_H_PENDING] == 0.0 or t < user[_H_TIME]:
        for e in range(nse):
            aux[e] = aux0[e]
        for j in range(n_act):
            if user[_H_VOLT_SET] == 0.0:  # a host reset the data (userdata zeroed): the initial voltages
                ctrl[j] = volt0[j]
            c_before[j] = volt0[j]
        for i in range(nv):  # no step before: the dampers take qvel
            v_before[i] = qvel[i]
        user[_H_VOLT_SET] = 0.0
        user[_H_CTL_STEP] = -1.0
        user[_H_CTL_CALLS] = 0.0
        user[_H_FLAGS] = 0.0
    k = int(np.floor(t / dt + 0.5))
    row = k
    if row >= ipar[_NSTEPS]:
        row = ipar[_NSTEPS] - 1
        user[_H_FLAGS] = float(int(user[_H_FLAGS]) | FLAG_BEYOND_TABLE)
    row = max(row, 0)
    m_qadr = tab[5]
    m_dadr = tab[6]
    kernel.mid_velocity(qvel, v_before, v_mid)  # the velocity at the step's time: dampers and controller
    for i in range(nv):
        v_last[i] = qvel[i]
    ctl_fn = ipar[_CTL_FN]
    if ctl_fn != 0 and k % ipar[_CTL_EVERY] == 0 and float(k) != user[_H_CTL_STEP]:
        if user[_H_CTL_CALLS] < float(ipar[_CTL_MAXCALLS]):
            cy = ipar[_U_CY]
            cq = ipar[_U_CQ]
            cqd = ipar[_U_CQD]
            cu = ipar[_U_CU]
            for i in range(nm):
                user[cq + i] = qpos[m_qadr[i]]
                user[cqd + i] = v_mid[m_dadr[i]]
            for j in range(n_s):
                y = 0.0
                for i in range(nm):
                    y += sen_C[j, i] * user[cq + i]
                user[cy + j] = y
            call_controller(ctl_fn, k * dt, user_a + 8 * cy, n_s, user_a + 8 * cq, user_a + 8 * cqd, nm,
                            user_a + 8 * cu, 0, user_a + 8 * cu, n_act, ipar[_CTL_CTX])
            for j in range(n_act):
                u = user[cu + j]
                u = max(u, vmin[j])
                u = min(u, vmax[j])
                ctrl[j] = u
            user[_H_CTL_CALLS] += 1.0
        else:
            user[_H_FLAGS] = float(int(user[_H_FLAGS]) | FLAG_CONTROLLER_EXHAUSTED)
        user[_H_CTL_STEP] = float(k)
    kernel.compute_forces(tab, qpos, qvel, v_mid, aux, presc[row], pf[row], qfrc, rate, out, work, dt)
    if ipar[_PIEZO] != 0:
        kernel.held_mean(c_before, ctrl, c_step)
        kernel.piezo_forces(qpos, m_qadr, m_dadr, c_step, act_G, act_fv, act_k, qfrc)
    for j in range(n_act):
        c_last[j] = ctrl[j]
    qfrc_a = user_a + 8 * ipar[_U_QFRC]
    for j in range(ipar[_NEXT]):
        call_kernel(ext_fn[j], t, qpos_a, qvel_a, xpos_a, xmat_a, qfrc_a, ipar[_NQ], nv, ipar[_NBODY], ext_ctx[j])
    for i in range(nv):
        qfrc_passive[i] += qfrc[i]
    user[_H_PENDING] = 1.0
    user[_H_TIME] = t


@numba.njit(cache=True, inline="always")
def _word(addr):
    return numba.carray(address_i64(addr), (1,))[0]


@numba.njit(cache=True, inline="always")
def _take(w, n, m):
    """(n, m) float64 view at address ``w`` and the address after it."""
    return numba.carray(address_f64(w), (n, m)), w + 8 * n * m


@numba.njit(cache=True, inline="always")
def _take3(w, n):
    """(n, 3, 3) float64 view at address ``w`` and the address after it."""
    return numba.carray(address_f64(w), (n, 3, 3)), w + 8 * n * 9


@numba.njit(cache=True)
def _callback_core(ctx_addr, d):
    """Everything after the model check: views of the context and of ``d``, then the forces."""
    ctx = numba.carray(address_i64(ctx_addr), (6 * 60,))
    ipar = ctx_i64(ctx, 46, 1)
    nv = ipar[_NV]
    nb = ipar[_NB]
    npt = ipar[_NPT]
    t = numba.carray(address_f64(d + ipar[_OFF_TIME]), (1,))[0]
    qpos_a = _word(d + ipar[_OFF_QPOS])
    qvel_a = _word(d + ipar[_OFF_QVEL])
    user_a = _word(d + ipar[_OFF_USER])
    qpos = numba.carray(address_f64(qpos_a), (ipar[_NQ],))
    qvel = numba.carray(address_f64(qvel_a), (nv,))
    qfrc_passive = numba.carray(address_f64(_word(d + ipar[_OFF_QFRC])), (nv,))
    w = user_a + 8 * ipar[_U_WORK]
    user = numba.carray(address_f64(user_a), (ipar[_U_END],))
    # the scratch arrays of kernel.make_work, in its order, carved from userdata
    X, w = _take(w, nb, 3)
    R, w = _take3(w, nb)
    V, w = _take(w, nb, 3)
    W, w = _take(w, nb, 3)
    RL, w = _take(w, npt, 3)
    P, w = _take(w, npt, 3)
    PV, w = _take(w, npt, 3)
    PR, w = _take3(w, npt)
    PW, w = _take(w, npt, 3)
    FP, w = _take(w, npt, 3)
    LP, w = _take(w, npt, 3)
    S3, w = _take3(w, 2)
    V3, w = _take(w, 8, 3)
    PVm, w = _take(w, npt, 3)
    PWm, w = _take(w, npt, 3)
    work = (X, R, V, W, RL, P, PV, PR, PW, FP, LP, S3, V3, PVm, PWm)
    tab = (ctx_i64(ctx, 0, 1), ctx_i64(ctx, 1, 1), ctx_i64(ctx, 2, 1), ctx_i64(ctx, 3, 1), ctx_f64(ctx, 4, 2),
           ctx_i64(ctx, 5, 1), ctx_i64(ctx, 6, 1), ctx_i64(ctx, 7, 1), ctx_f64(ctx, 8, 2), ctx_f64(ctx, 9, 3),
           ctx_f64(ctx, 10, 3), ctx_i64(ctx, 11, 1), ctx_i64(ctx, 12, 1), ctx_f64(ctx, 13, 3), ctx_f64(ctx, 14, 2),
           ctx_f64(ctx, 15, 2), ctx_f64(ctx, 16, 2), ctx_f64(ctx, 17, 2), ctx_f64(ctx, 18, 2), ctx_f64(ctx, 19, 2),
           ctx_i64(ctx, 20, 1), ctx_i64(ctx, 21, 1), ctx_f64(ctx, 22, 1), ctx_f64(ctx, 23, 1), ctx_f64(ctx, 24, 1),
           ctx_f64(ctx, 25, 1), ctx_i64(ctx, 26, 1), ctx_i64(ctx, 27, 1), ctx_f64(ctx, 28, 2), ctx_f64(ctx, 29, 1),
           ctx_f64(ctx, 30, 1), ctx_f64(ctx, 31, 1), ctx_i64(ctx, 32, 1), ctx_i64(ctx, 33, 1), ctx_f64(ctx, 34, 2),
           ctx_f64(ctx, 35, 1), ctx_f64(ctx, 36, 2), ctx_f64(ctx, 37, 2), ctx_i64(ctx, 38, 1), ctx_f64(ctx, 39, 1),
           ctx_i64(ctx, 40, 2), ctx_f64(ctx, 41, 2), ctx_f64(ctx, 42, 1), ctx_f64(ctx, 43, 1), ctx_i64(ctx, 44, 1),
           ctx_f64(ctx, 45, 1))
    _native_forces(tab, ipar, ctx_f64(ctx, 47, 1), ctx_f64(ctx, 48, 3), ctx_f64(ctx, 49, 3), ctx_f64(ctx, 50, 1),
                   ctx_f64(ctx, 51, 2), ctx_f64(ctx, 52, 1), ctx_f64(ctx, 53, 1), ctx_f64(ctx, 54, 2),
                   ctx_f64(ctx, 55, 1), ctx_f64(ctx, 56, 1), ctx_i64(ctx, 57, 1), ctx_i64(ctx, 58, 1),
                   ctx_f64(ctx, 59, 1), t, qpos, qvel, _word(d + ipar[_OFF_XPOS]), _word(d + ipar[_OFF_XMAT]),
                   qpos_a, qvel_a, qfrc_passive, user, user_a, work)



#: C signature of MuJoCo's ``mjfGeneric``: ``void f(const mjModel* m, mjData* d)`` (pointers as int64)
CALLBACK_SIGNATURE = types.void(types.int64, types.int64)


_CALLBACK_LOCK = threading.Lock()


def native_callback():
    """The numba ``cfunc`` of :data:`CALLBACK_SIGNATURE`. The two mjModel offsets it needs to
    recognise a railflex model are constants of the loaded MuJoCo build, closed over, so this
    thin wrapper is compiled once per process (well under a second); the work is in the
    disk-cached :func:`_callback_core`.

    One object per process, also when threads ask for it at once (a lock around the first
    compile): two threads of a fresh Dask worker once compiled two, one was installed as
    MuJoCo's global callback while only the other was kept, and the worker died (SIGSEGV) when
    the installed one was collected."""
    with _CALLBACK_LOCK:
        return _native_callback()


@functools.lru_cache(maxsize=1)
def _native_callback():
    off = struct_offsets()
    o_nn = np.int64(off.model_nnumeric)
    o_nd = np.int64(off.model_numeric_data)

    def body(m, d):
        if _word(m + o_nn) < 1:  # nnumeric (ours is the only one, 2 values)
            return
        num = numba.carray(address_f64(_word(m + o_nd)), (2,))
        if num[0] != MAGIC:
            return
        _callback_core(np.int64(num[1]), d)

    return numba.cfunc(CALLBACK_SIGNATURE)(body)


_INSTALL_LOCK = threading.Lock()
_installed = [0, None, None]  # nesting depth over all threads, the callback saved by the outermost entry, ours


@contextlib.contextmanager
def passive_callback():
    """Within the context MuJoCo's passive callback is railflex's native one (models without
    the ``railflex_native`` numeric are not affected); the previous callback is restored on
    exit, also on errors. Refuses to replace another library's callback.

    Safe from several threads at once (native runs on a ThreadPoolExecutor): the entries are
    counted over all threads, the first installs the callback and only the last one out
    restores what was there before, so no thread's steps lose the callback while another
    thread leaves its context."""
    fn = native_callback()
    with _INSTALL_LOCK:
        if _installed[0] == 0:
            saved = mujoco.get_mjcb_passive()
            if saved is not None and saved is not fn.ctypes:
                raise ModelError("native step: another passive callback is installed (mujoco.set_mjcb_passive)")
            _installed[1] = saved
            _installed[2] = fn  # the installed function stays referenced while it is installed
            mujoco.set_mjcb_passive(fn.ctypes)
        _installed[0] += 1
    try:
        yield fn
    finally:
        with _INSTALL_LOCK:
            _installed[0] -= 1
            if _installed[0] == 0:
                mujoco.set_mjcb_passive(_installed[1])
                _installed[1] = None
                _installed[2] = None
